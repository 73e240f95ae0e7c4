"""Feasibility certificate of a path-following case: can the physics hold the path at all?

A case is a rover, a steering mode, a path, a target speed and a side slope. Following the
path at constant speed asks, at every point, for the steady state of the rover on a curve of
the path's curvature at that point, with the slope's components at the path's heading there
(quasi-steady: the heading changes slowly against the handling's time constants). The
certificate solves that steady state at every distinct (curvature, heading) of the path:

- slip steering: :func:`rover_gym.analysis.steady_state.slip_steady_state` (eqs. 45-48 on the sloped
  curve; at zero curvature the straight traverse of eq. 52 with the Fx-Fy interaction);
- conventional steering: the control angle delta_1 (under the env's ``steer_mode``) whose
  dynamic steady state (:func:`rover_gym.analysis.steady_state.dynamic_steady_state`, eq. 33)
  has the yaw rate r = V k, found by bracketing and Brent's method from the kinematic angle.

and reports whether every point has one, the peak friction utilisation of the worst wheel
over the path (1 = at the limit of its friction ellipse), the friction margin
``1 - peak``, and whether every steady state is open-loop stable with its input held.

Verdicts: ``"infeasible"`` (some point has no steady state: no controller can follow the
path at that speed), ``"marginal"`` (a steady state everywhere, but a wheel above
``1 - MARGIN`` of its friction somewhere: any disturbance or transient saturates it) and
``"feasible"``. The certificate is about steady states: it knows nothing of transients
between them, of the drive's power and wheel-speed limits, or of how a controller gets there.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace

import numpy as np
from gymnasium.utils import seeding
from scipy.optimize import brentq

from .. import tasks
from ..physics.drives import DriveLimits
from ..physics.steering import STEER_MODES, STEERINGS, control_steer, kinematic_control_angle
from ..physics.vehicles import VehicleParams
from ..physics.vehicles import get as get_vehicle
from .steady_state import SteadyState, dynamic_steady_state, slip_steady_state
from .steady_state.course import solve_at_course
from .steady_state.solver import check_angle, check_speed
from .steady_state.terrain import equivalent_vehicle, soil_contact

__all__ = [
    "MARGIN", "Certificate", "curve_steady_state", "solve_at_course", "certify", "certify_task",
]  # fmt: skip

MARGIN = 0.2  # friction margin a "feasible" case keeps on every wheel (peak use <= 0.8)


def _check(vehicle, steering: str, speed, slope, steer_mode: str) -> tuple:
    vehicle = get_vehicle(vehicle)
    if steering not in STEERINGS:
        raise ValueError(f"steering must be one of {STEERINGS}, got {steering!r}")
    if steer_mode not in STEER_MODES:
        raise ValueError(f"steer_mode must be one of {STEER_MODES}, got {steer_mode!r}")
    if isinstance(speed, bool) or not isinstance(speed, (int, float, np.floating)):
        raise ValueError(f"speed must be a number (m/s), got {speed!r}")
    return vehicle, check_speed(speed), check_angle("slope", slope)


def curve_steady_state(
    vehicle: VehicleParams | str,
    steering: str,
    curvature: float,
    speed: float,
    slope: float = 0.0,
    heading: float = 0.0,
    steer_mode: str = "ackermann",
    max_steer_angle: float = math.radians(30.0),
    interaction: bool = True,
    terrain="firm",
    course: bool = False,
) -> SteadyState:
    """The steady state of the rover on a curve of ``curvature`` (1/m, signed, positive
    left; 0 straight) at ``speed`` (m/s), across a ``slope`` (rad) at ``heading`` (rad,
    in the slope's frame: 0 along the contour line, pi/2 straight up), on ``terrain``
    (``"firm"``, a soil preset name or a :class:`~rover_gym.physics.soil.Soil`).

    ``heading`` is the body's yaw angle, or with ``course=True`` the direction of travel of
    the centre of mass, yaw + beta, as when the rover follows a path whose tangent points
    there: the yaw is then found by fixed-point iteration, yaw = heading - beta(yaw), from
    yaw = heading (on a slope the sideslip, and so the share of the slope's pull along the
    body, depends on the yaw; on level ground the two are the same). The result's
    ``heading`` is the yaw.

    Slip steering: :func:`~rover_gym.analysis.steady_state.slip_steady_state` with R = 1/k.
    Conventional: the control angle delta_1 within ``max_steer_angle`` whose steady state has
    r = V k (returned in ``control_angle``, the wheels' angles in ``steer``;
    ``converged=False`` with the reason when none does).
    """
    vehicle, speed, slope = _check(vehicle, steering, speed, slope, steer_mode)
    k = float(curvature)
    if not math.isfinite(k):
        raise ValueError(f"curvature must be finite (1/m), got {curvature}")
    heading = float(heading)
    if not math.isfinite(heading):
        raise ValueError(f"heading must be finite (rad), got {heading}")

    def at_yaw(yaw: float) -> SteadyState:
        return _curve_at_yaw(
            vehicle, steering, k, speed, slope, yaw, steer_mode, max_steer_angle, interaction,
            terrain,
        )  # fmt: skip

    if not course or slope == 0.0:
        return at_yaw(heading)
    return solve_at_course(at_yaw, heading)


def _curve_at_yaw(
    vehicle, steering, k, speed, slope, heading, steer_mode, max_steer_angle, interaction,
    terrain,
) -> SteadyState:  # fmt: skip
    """:func:`curve_steady_state` at the body's yaw ``heading``, its arguments checked."""
    if steering == "slip":

        def slip_at(kappa: float, guess: SteadyState | None = None) -> SteadyState:
            radius = math.inf if kappa == 0.0 else 1.0 / kappa
            return slip_steady_state(
                vehicle, radius, speed, interaction, slope, heading, guess, guess is None,
                terrain,
            )  # fmt: skip

        res = slip_at(k)
        mu_y = equivalent_vehicle(vehicle, soil_contact(vehicle, terrain)).mu_y_max
        beyond = speed * speed * abs(k) > mu_y * vehicle.gravity * math.cos(slope)
        if res.converged or k == 0.0 or beyond:
            return res  # solved, or refused before Newton (beyond V^2/R = mu_y g cos(slope))
        return _continue_in_curvature(slip_at, k, res)
    target = speed * k
    last: list[SteadyState] = []
    solved: dict[float, SteadyState] = {}

    def solve(delta: float) -> SteadyState:
        if delta in solved:  # Brent's method re-evaluates the bracket's ends
            return solved[delta]
        guess = last[-1] if last and last[-1].converged else None
        res = dynamic_steady_state(
            vehicle, None, speed, slope, heading, control_steer(vehicle, delta, steer_mode),
            interaction, initial_guess=guess, terrain=terrain,
        )  # fmt: skip
        last.append(res)
        solved[delta] = res
        return res

    def excess(res: SteadyState) -> float:
        return res.r - target if res.converged else math.nan

    limit = float(max_steer_angle)
    start = float(np.clip(kinematic_control_angle(vehicle, k, steer_mode), -limit, limit))
    here = solve(start)
    f_here = excess(here)
    if f_here == 0.0:
        return replace(here, control_angle=start)
    if not math.isfinite(f_here):  # walk from straight-ahead steering instead
        start = 0.0
        here = solve(start)
        f_here = excess(here)
        if not math.isfinite(f_here):
            return replace(here, reason=f"no steady state with the wheels straight: {here.reason}")
    # walk from the kinematic angle toward the root (the yaw rate grows with delta_1 on the
    # branch a driver uses) until the sign changes
    direction = -1.0 if f_here > 0.0 else 1.0
    step = math.radians(0.5)
    lo, f_lo = start, f_here
    while True:
        hi = float(np.clip(lo + direction * step, -limit, limit))
        if hi == lo:
            return replace(
                here, converged=False, stable=None,
                reason=f"no control angle within +-{math.degrees(limit):.3g} deg gives "
                f"r = V k = {target:.4g} rad/s",
            )  # fmt: skip
        res = solve(hi)
        f_hi = excess(res)
        if not math.isfinite(f_hi):
            return replace(
                res, reason=f"the steady-state branch ends at delta_1 = {math.degrees(hi):.3g}"
                f" deg before r = V k = {target:.4g} rad/s: {res.reason}",
            )  # fmt: skip
        if f_hi * f_lo <= 0.0:
            break
        lo, f_lo, step = hi, f_hi, step * 1.6

    delta = _root_on_branch(lambda d: excess(solve(d)), lo, f_lo, hi, f_hi)
    if not math.isfinite(delta):
        return replace(
            res, converged=False, stable=None,
            reason=f"no steady state on the way between delta_1 = {math.degrees(lo):.3g} and "
            f"{math.degrees(hi):.3g} deg, where r = V k = {target:.4g} rad/s lies",
        )  # fmt: skip
    return replace(solve(delta), control_angle=delta)


def _root_on_branch(fun, lo: float, f_lo: float, hi: float, f_hi: float, depth: int = 4):
    """The root of ``fun`` between ``lo`` and ``hi`` (``f_lo``, ``f_hi`` its values there,
    of opposite signs) by Brent's method. Where ``fun`` has no value on the way (NaN: a
    steady state missing, as on soft soil), the bracket is sampled at 9 inner points and
    the search goes on between the neighbours nearest ``lo`` that hold values of opposite
    signs, up to ``depth`` times; NaN when no such pair is left."""
    try:
        return float(brentq(fun, lo, hi, xtol=1e-12, rtol=1e-12))
    except ValueError:  # a NaN inside the bracket
        if depth == 0:
            return math.nan
    grid = np.linspace(lo, hi, 11)
    values = [f_lo, *(fun(x) for x in grid[1:-1]), f_hi]
    for i in range(10):
        a, b = values[i], values[i + 1]
        if math.isfinite(a) and math.isfinite(b) and a * b <= 0.0:
            if a == 0.0:
                return float(grid[i])
            return _root_on_branch(fun, grid[i], a, grid[i + 1], b, depth - 1)
    return math.nan


def _continue_in_curvature(solve_at, k: float, failed: SteadyState) -> SteadyState:
    """Follow the branch of steady states from straight running (curvature 0) to ``k``,
    each solve started from the previous one, halving the step where one fails; a branch
    that ends before ``k`` is reported with the curvature where it ended."""
    prev = solve_at(0.0)
    if not prev.converged:
        return failed
    done, step = 0.0, k / 8.0
    while done != k:
        nxt = k if abs(done + step) >= abs(k) else done + step
        res = solve_at(nxt, prev)
        if res.converged:
            prev, done, step = res, nxt, step * 1.5
            continue
        step *= 0.5
        if abs(step) < 1e-3 * abs(k):
            return replace(
                failed, stable=None,
                reason=f"the branch of steady states from straight running ends at curvature "
                f"{done:.4g} 1/m (R = {1 / done if done else math.inf:.4g} m): {res.reason}",
            )  # fmt: skip
    return prev


@dataclass(frozen=True)
class Certificate:
    """What the steady states along a path say about a case.

    Attributes:
        vehicle, steering, speed, slope: the case (slope in rad).
        verdict: ``"feasible"``, ``"marginal"`` or ``"infeasible"`` (see the module).
        feasible: a steady state exists at every point of the path.
        peak_friction: the largest friction utilisation of any wheel over the path's points
            (over the points that have a steady state; NaN when none has).
        margin: ``1 - peak_friction``.
        stable: every steady state is open-loop stable with its input held (None when a
            point has none).
        points: the (curvature, heading) points solved.
        worst: the point of the peak utilisation, or the first point without a steady
            state: ``{"curvature", "heading", "reason"}``.
        unstable_points: how many points are open-loop unstable.
        terrain: ``"firm"`` or the soil's name. On soil the friction utilisation is taken
            in the soil's capacities (the command's torque over what the soil takes, the
            lateral force over its largest; ``steady_state.SteadyState.friction``).
    """

    vehicle: str
    steering: str
    speed: float
    slope: float
    verdict: str
    feasible: bool
    peak_friction: float
    margin: float
    stable: bool | None
    points: int
    worst: dict
    unstable_points: int
    terrain: str = "firm"

    def to_dict(self) -> dict:
        """JSON-ready (NaN as None)."""
        out = asdict(self)
        for key in ("peak_friction", "margin"):
            if not math.isfinite(out[key]):
                out[key] = None
        return out


def _beyond_drive_limits(vehicle, res: SteadyState, limits: DriveLimits | None) -> str:
    """Why the motors cannot hold the solved steady state ``res`` ("" when they can, or
    without ``limits``): a wheel's power |F v_l| past ``max_power`` or its speed |v_l| past
    ``max_wheel_speed`` (the motors' limits of :func:`~rover_gym.physics.drives.drive_force`,
    at the wheel's speed along its mid-plane, eqs. 1 and 2)."""
    if limits is None:
        return ""
    x, y = vehicle.wheel_xy
    c, s = np.cos(res.steer), np.sin(res.steer)
    l_speed = (res.u - res.r * y) * c + (res.v + res.r * x) * s
    power = np.abs(res.drive * l_speed)
    if np.any(np.abs(l_speed) > limits.max_wheel_speed):
        return (f"a wheel at {np.max(np.abs(l_speed)):.4g} m/s, past the motors' top speed "
                f"{limits.max_wheel_speed:.4g} m/s")  # fmt: skip
    if np.any(power > limits.max_power):
        return (f"a wheel asks {np.max(power):.4g} W of its motor, past its "
                f"{limits.max_power:.4g} W")  # fmt: skip
    return ""


def _points(path: tasks.Path, slope: float, curvature_step: float, heading_step: float):
    """The distinct (curvature, heading) points of ``path``: its samples grouped in bins of
    ``curvature_step`` and (only with a slope: on flat ground the heading does not matter)
    of ``heading_step``, each bin giving its sharpest sample, at that sample's own
    curvature and heading. The bins are [k step, (k + 1) step), so that a step divided by
    an integer splits every bin: the finer points hold the coarser ones, and a finer step
    never lowers the peak."""
    kappa = np.asarray(path.curvature, dtype=float)
    if slope == 0.0:
        heading = np.zeros_like(kappa)
        kappa_key = np.abs(kappa)  # left and right turns are mirror images on flat ground
    else:
        heading = np.asarray(tasks.wrap_angle(path.heading), dtype=float)
        kappa_key = kappa
    k_bin = np.floor(kappa_key / curvature_step).astype(np.int64)
    h_bin = np.floor(heading / heading_step).astype(np.int64)
    chosen: dict = {}
    for i, key in enumerate(zip(k_bin.tolist(), h_bin.tolist(), strict=True)):
        if key not in chosen or abs(kappa_key[i]) > abs(kappa_key[chosen[key]]):
            chosen[key] = i
    return [(float(kappa_key[i]), float(heading[i])) for _, i in sorted(chosen.items())]


def _ground_points(
    path: tasks.Path, vehicle, field, curvature_step: float, heading_step: float, slope_step: float
):
    """``(points, off_map)`` on a height field: for each sample of ``path`` the ground under
    the rover posed there (:func:`~rover_gym.terrain.ground.local_ground`, as the env
    finds it), its slope and the path's heading measured from that ground's contour line,
    grouped in bins of ``curvature_step``, ``heading_step`` and ``slope_step`` with the
    sharpest sample of each bin, as (curvature, heading, slope) triples; and the first
    sample whose wheels are off the map (None when none is)."""
    from ..terrain.ground import heading_on_ground, local_ground

    (x0, y0), cell = field.origin, field.cell_size
    kappa = np.asarray(path.curvature, dtype=float)
    chosen: dict = {}
    values = []
    off_map = None
    for i in range(len(kappa)):
        psi = float(path.heading[i])
        slope, fall_cos, fall_sin, off = local_ground(
            field.heights, x0, y0, cell, float(path.x[i]), float(path.y[i]), psi,
            vehicle.wheel_x, vehicle.wheel_y,
        )  # fmt: skip
        if off and off_map is None:
            off_map = i
        sin_h, cos_h = heading_on_ground(math.sin(psi), math.cos(psi), fall_cos, fall_sin)
        heading = math.atan2(sin_h, cos_h)
        values.append((float(kappa[i]), heading, float(slope)))
        key = (math.floor(kappa[i] / curvature_step), math.floor(heading / heading_step),
               math.floor(slope / slope_step))  # fmt: skip
        if key not in chosen or abs(kappa[i]) > abs(kappa[chosen[key]]):
            chosen[key] = i
    return [values[i] for _, i in sorted(chosen.items())], off_map


def certify(
    vehicle: VehicleParams | str,
    steering: str,
    path: tasks.Path,
    speed: float,
    slope: float = 0.0,
    steer_mode: str = "ackermann",
    max_steer_angle: float = math.radians(30.0),
    interaction: bool = True,
    curvature_step: float = 0.002,
    heading_step: float = math.radians(5.0),
    terrain="firm",
    drive_limits: DriveLimits | None = None,
    height_field=None,
    slope_step: float = math.radians(0.25),
) -> Certificate:
    """The feasibility certificate of following ``path`` at ``speed`` (m/s) across ``slope``
    (rad; the path's x axis along the contour line, y up-slope, as in the envs).

    Args:
        vehicle: a :class:`~rover_gym.physics.vehicles.VehicleParams` or preset name.
        steering: ``"slip"`` or ``"conventional"``.
        path: a :class:`rover_gym.tasks.Path`.
        steer_mode: the conventional env's steering law.
        max_steer_angle: the conventional env's angle limit (rad).
        curvature_step: the bin width (1/m) that groups the path's curvatures into
            distinct points.
        heading_step: the bin width (rad) that groups the path's headings.
        terrain: ``"firm"`` (the paper's tire law), a soil preset name or a
            :class:`~rover_gym.physics.soil.Soil` (the env's soil model).
        drive_limits: the motors' :class:`~rover_gym.physics.drives.DriveLimits` (the
            env's ``drive_limits``), or None to leave them out: a point whose steady state
            asks a wheel for more than the motor's power at its speed, or runs a wheel
            past its top speed, then has no steady state the motors can hold (on soil,
            where a wheel needs its towing command just to roll, this is what bounds the
            speed).
        height_field: a :class:`~rover_gym.terrain.heightfield.HeightField` under the path
            (the env's ``height_field``), or None: each point then takes the slope of the
            ground under the rover posed on it, as the env finds it, with the path's
            heading measured from that ground's contour line (``slope`` must be 0: the
            field sets it), the local slopes grouped in bins of ``slope_step`` (rad); a
            point whose wheels are off the map has no steady state. The certificate's
            ``slope`` is then the steepest local slope.
    """
    vehicle, speed, slope = _check(vehicle, steering, speed, slope, steer_mode)
    contact = soil_contact(vehicle, terrain)  # checked before any solve
    if not isinstance(path, tasks.Path):
        raise ValueError(f"path must be a rover_gym.tasks.Path, got {type(path).__name__}")
    if not (curvature_step > 0 and heading_step > 0):
        raise ValueError("curvature_step and heading_step must be positive")
    failure = None
    if height_field is None:
        points = [(k, h, slope) for k, h in _points(path, slope, curvature_step, heading_step)]
    else:
        from ..terrain.heightfield import height_field_or_none

        height_field_or_none(height_field)
        if slope != 0.0:
            raise ValueError("slope must be 0 with a height_field: the field sets the slope")
        if not slope_step > 0:
            raise ValueError("slope_step must be positive")
        points, off_map = _ground_points(path, vehicle, height_field, curvature_step,
                                         heading_step, slope_step)  # fmt: skip
        if off_map is not None:
            reason = f"the path leaves the height field at sample {off_map}"
            failure = {"curvature": float(path.curvature[off_map]), "heading": math.nan,
                       "reason": reason}  # fmt: skip
        slope = max(p[2] for p in points)
    peak, worst, unstable = -math.inf, {}, 0
    for k, heading, point_slope in points:
        res = curve_steady_state(
            vehicle, steering, k, speed, point_slope, heading, steer_mode, max_steer_angle,
            interaction, terrain, course=True,
        )  # fmt: skip
        reason = (
            res.reason if not res.converged else _beyond_drive_limits(vehicle, res, drive_limits)
        )
        if reason:
            if failure is None:
                failure = {"curvature": k, "heading": heading, "reason": reason}
            continue
        unstable += not res.stable
        if res.peak_friction > peak:
            peak = res.peak_friction
            worst = {"curvature": k, "heading": heading, "reason": ""}
    feasible = failure is None
    if not math.isfinite(peak):
        peak = math.nan
    if not feasible:
        verdict = "infeasible"
    elif peak > 1.0 - MARGIN:
        verdict = "marginal"
    else:
        verdict = "feasible"
    return Certificate(
        vehicle=vehicle.name,
        steering=steering,
        speed=speed,
        slope=slope,
        verdict=verdict,
        feasible=feasible,
        peak_friction=peak,
        margin=1.0 - peak,
        stable=(unstable == 0) if feasible else None,
        points=len(points),
        worst=worst if feasible else failure,
        unstable_points=unstable,
        terrain="firm" if contact is None else contact.soil.name,
    )


def certify_task(
    vehicle: VehicleParams | str,
    steering: str,
    task: str,
    speed: float,
    slope_deg: float = 0.0,
    seed: int | None = 0,
    steer_mode: str = "ackermann",
    terrain="firm",
    **path_kwargs,
) -> Certificate:
    """:func:`certify` on a named task's path (:func:`rover_gym.tasks.make_path`; the
    ``random`` task draws its path as the env does at ``reset(seed=seed)`` with the default
    configuration), on ``terrain``."""

    rng = seeding.np_random(seed)[0] if task == "random" else None
    path = tasks.make_path(task, rng, **path_kwargs)
    return certify(
        vehicle, steering, path, speed, math.radians(slope_deg), steer_mode, terrain=terrain
    )
