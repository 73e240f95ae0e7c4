"""Steady-state solvers for dynamic (conventional) and slip steering (Genta 2010, sections
3.3, 3.4, 4.2 and 4.3.1; docs/model.md "Steady states").

- :func:`dynamic_steady_state`: steered wheels held at given angles (by default the
  minimum-radius Ackermann angles of a kinematic radius, eq. 34 and 6) at speed V. Unknowns
  v, r and the drive force F_x shared by all wheels; equations: eq. 27 with
  du/dt = dv/dt = dr/dt = 0 (eq. 33).
- :func:`slip_steady_state`: unsteered wheels on a path of radius R at speed V. Unknowns v
  and the differential force dF_x, with F_x from the first equation (eq. 48); equations:
  the second and third of eq. 45 (vector p of eq. 47) with the Fx-Fy interaction.
- :func:`slip_slope_straight`: the closed form of straight running across a slope with
  slip steering (eq. 52).

Every solve uses Newton-Raphson with an analytic Jacobian (chain rule through eq. 26 and
the tire law), a backtracking line search on the residual norm (in place of the paper's
hand under-relaxation, section 6) and continuation in speed from the kinematic (dynamic
steering) or linearized (slip steering) solution when a direct solve fails. Unknowns are
scaled by the speed (v/V, r/V) so the problem stays well conditioned down to V -> 0.

Each result carries the handling stability with the speed held: the eigenvalues of the
lateral-yaw equations linearized about the steady state (v, r at fixed u, controls held,
heading frozen). A solver that does not converge says so (``converged=False``, a
``reason`` and the ``residual``); it never returns a silent wrong answer.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from scipy.optimize import brentq

from .. import _jit
from .._jit import JIT_OPTIONS
from .._vmath import sign
from ..physics import tires
from ..physics.dynamics import body_force, contact_velocity, wheel_constants, yaw_moment
from ..physics.kinematics import kinematic_steady_state
from ..physics.linear import LinearModel, linear_model
from ..physics.steering import min_radius_angle, min_radius_steer, slip_drive_forces
from ..physics.tires import (
    ellipse_factor,
    ellipse_factor_slope,
    exponential_law,
    exponential_law_slopes,
)
from ..physics.vehicles import VehicleParams
from ..physics.vehicles import get as get_vehicle

__all__ = [
    "SteadyState",
    "Sweep",
    "dynamic_steady_state",
    "slip_steady_state",
    "slip_slope_straight",
    "point_turn_breakaway",
    "sweep_speed",
    "linearize",
    "linear_model",
    "LinearModel",
]

_TOL = 1e-12  # scaled residual norm (forces over m g, moments over m g l)
_MAX_ITER = 60
_STABILITY_TOL = 1e-9  # real parts within this of 0 (relative) count as neutral, not unstable


@dataclass
class SteadyState:
    """A steady state and its handling stability.

    Attributes:
        mode: ``"dynamic"`` (steered wheels), ``"slip"`` or ``"slip_slope"``.
        speed: V, magnitude of the velocity of G (m/s).
        u, v, r: body velocities (m/s, m/s, rad/s).
        beta: vehicle sideslip angle atan2(v, u) (rad).
        radius: R = V / r (m, signed: positive left; inf when straight).
        fx: drive force per wheel (N): the shared F_x (dynamic) or the mean F_x (slip).
        dfx: differential force dF_x per wheel (N), eq. 44; None for dynamic steering.
        alpha: sideslip angle of every wheel (rad), (2n,).
        steer: steering angle of every wheel (rad), (2n,).
        drive: drive force of every wheel (N), (2n,).
        fy, mz: lateral force (N) and aligning moment (N m) of every wheel.
        slope, heading: ground slope and yaw angle the solution holds for (rad).
        kinematic_radius: the radius that set minimum-radius steering (m), if any.
        converged: True when the residual fell below tolerance at a physical point.
        iterations: Newton iterations of the final solve.
        residual: norm of the scaled residual (forces over m g, moments over m g l).
        reason: why it did not converge ("" when it did).
        eigenvalues: of the linearized lateral-yaw equations about the solution (1/s).
        stable: all eigenvalues have negative real parts (None when not converged).
        fz: normal load of every wheel (N), (2n,).
        friction: friction utilisation of every wheel (2n,),
            sqrt((F_x / mu_x F_z)^2 + (F_y / mu_y F_z)^2): 1 at the limit of its ellipse.
    """

    mode: str
    speed: float
    u: float
    v: float
    r: float
    beta: float
    radius: float
    fx: float
    dfx: float | None
    alpha: np.ndarray
    steer: np.ndarray
    drive: np.ndarray
    fy: np.ndarray
    mz: np.ndarray
    slope: float = 0.0
    heading: float = 0.0
    kinematic_radius: float | None = None
    converged: bool = False
    iterations: int = 0
    residual: float = math.inf
    reason: str = ""
    eigenvalues: np.ndarray = field(default_factory=lambda: np.full(2, np.nan + 0j))
    stable: bool | None = None
    vehicle: str = ""
    fz: np.ndarray = field(default_factory=lambda: np.zeros(0))
    friction: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def peak_friction(self) -> float:
        """The largest friction utilisation of any wheel (NaN when not converged)."""
        if not self.converged or self.friction.size == 0:
            return math.nan
        return float(np.max(self.friction))

    def to_dict(self) -> dict:
        """JSON-ready dict: angles in radians, eigenvalues as [real, imag] pairs, inf as None."""

        def num(x):
            if x is None:
                return None
            x = float(x)
            return x if math.isfinite(x) else None

        out = {
            "vehicle": self.vehicle,
            "mode": self.mode,
            "speed": num(self.speed),
            "u": num(self.u),
            "v": num(self.v),
            "r": num(self.r),
            "beta": num(self.beta),
            "radius": num(self.radius),
            "fx": num(self.fx),
            "dfx": num(self.dfx),
            "alpha": [num(a) for a in self.alpha],
            "steer": [num(a) for a in self.steer],
            "drive": [num(a) for a in self.drive],
            "fy": [num(a) for a in self.fy],
            "mz": [num(a) for a in self.mz],
            "slope": num(self.slope),
            "heading": num(self.heading),
            "kinematic_radius": num(self.kinematic_radius),
            "converged": bool(self.converged),
            "iterations": int(self.iterations),
            "residual": num(self.residual),
            "reason": self.reason,
            "eigenvalues": [[num(e.real), num(e.imag)] for e in self.eigenvalues],
            "stable": self.stable,
            "fz": [num(a) for a in self.fz],
            "friction": [num(a) for a in self.friction],
            "peak_friction": num(self.peak_friction),
        }
        return out


@dataclass
class Sweep:
    """Steady states over a list of speeds (continuation from one to the next).

    Attributes:
        results: one :class:`SteadyState` per requested speed, in order.
        branch_end: the highest speed (m/s) at which the branch was followed when it ended
            before the last requested speed (no steady state beyond it), else None.
    """

    results: list[SteadyState]
    branch_end: float | None = None

    @property
    def speeds(self) -> np.ndarray:
        return np.array([res.speed for res in self.results])

    def field(self, name: str) -> np.ndarray:
        """Array of one field over the sweep (NaN where not converged)."""
        values = []
        for res in self.results:
            value = getattr(res, name)
            if value is None or not res.converged:
                value = np.nan * np.ones_like(np.asarray(getattr(res, name), dtype=float))
            values.append(np.asarray(value, dtype=float))
        return np.array(values)


# --------------------------------------------------------------------------- forces


@njit(**JIT_OPTIONS)
def _forces_and_partials_loop(wheel_xy, steer, drive, fz, u, v, r, par, interaction, sums,
                              d_uvr, d_drive, wheel):  # fmt: skip
    """The wheels' sums of eq. 27 and their partial derivatives (see
    :func:`_forces_and_partials`), into ``sums`` (3,), ``d_uvr`` (3, 3), ``d_drive`` (3, 2n)
    and ``wheel`` (3, 2n) = alpha, F_y, M_z."""
    mu_y, mu_x, stiffness, m0, c1 = par
    sums[:] = 0.0
    d_uvr[:] = 0.0
    for w in range(steer.shape[0]):
        x, y = wheel_xy[0, w], wheel_xy[1, w]
        c, s = math.cos(steer[w]), math.sin(steer[w])
        vl, vt = contact_velocity(u, v, r, x, y, c, s, True)
        abs_vl = abs(vl)
        alpha = math.atan2(vt, abs_vl)  # eq. 26
        den = max(vt * vt + abs_vl * abs_vl, 1e-300)
        da_dvt = abs_vl / den
        da_dvl = -vt / den * sign(vl)
        da = (-s * da_dvt + c * da_dvl, c * da_dvt + s * da_dvl,
              (x * c + y * s) * da_dvt + (x * s - y * c) * da_dvl)  # fmt: skip
        limit, _, _, _, mu_fz, exp_rate = wheel_constants(fz[w], mu_y, mu_x, stiffness, 0.0)
        fy0, mz = exponential_law(alpha, mu_fz, exp_rate, m0, c1)
        dfy0, dmz = exponential_law_slopes(alpha, mu_fz, exp_rate, m0, c1)
        factor, dfactor = 1.0, 0.0
        if interaction:
            factor = ellipse_factor(drive[w], limit)
            dfactor = ellipse_factor_slope(drive[w], limit)
        fy = fy0 * factor
        dfy_da = dfy0 * factor
        dfy_dfx = fy0 * dfactor
        body_x, body_y = body_force(drive[w], fy, c, s, True)
        sums[0] += body_x
        sums[1] += body_y
        sums[2] += yaw_moment(body_x, body_y, mz, x, y)
        dw = (-s * dfy_da, c * dfy_da, (x * c + y * s) * dfy_da + dmz)
        for i in range(3):
            for j in range(3):
                d_uvr[i, j] += dw[i] * da[j]
        dx_dfx = c - s * dfy_dfx
        dy_dfx = s + c * dfy_dfx
        d_drive[0, w], d_drive[1, w], d_drive[2, w] = dx_dfx, dy_dfx, x * dy_dfx - y * dx_dfx
        wheel[0, w], wheel[1, w], wheel[2, w] = alpha, fy, mz


def _forces_and_partials(vehicle, u, v, r, steer, drive, fz, interaction):
    """Body-frame force sums [X, Y, N] (eq. 27) and their analytic partial derivatives.

    Returns ``(sums (3,), d_sums/d[u, v, r] (3, 3), d_sums/d drive (3, 2n), wheel dict)``.
    Chain rule through eqs. 1, 2, 26 and the tire law of section 5.1 (its compiled scalar
    forms and their slopes, :mod:`rover_gym.physics.tires`).
    """
    n = vehicle.n_wheels
    steer = np.ascontiguousarray(np.broadcast_to(np.asarray(steer, dtype=float), (n,)))
    drive = np.ascontiguousarray(np.broadcast_to(np.asarray(drive, dtype=float), (n,)))
    fz = np.ascontiguousarray(np.broadcast_to(np.asarray(fz, dtype=float), (n,)))
    sums, d_uvr, d_drive, wheel = np.empty(3), np.empty((3, 3)), np.empty((3, n)), np.empty((3, n))
    par = (vehicle.mu_y_max, vehicle.mu_x_max, vehicle.cornering_stiffness,
           vehicle.aligning_m0, vehicle.aligning_c1)  # fmt: skip
    _forces_and_partials_loop(
        vehicle.wheel_xy, steer, drive, fz, float(u), float(v), float(r), par,
        bool(interaction), sums, d_uvr, d_drive, wheel,
    )  # fmt: skip
    return sums, d_uvr, d_drive, {"alpha": wheel[0], "fy": wheel[1], "mz": wheel[2]}


def _lateral_jacobian(d_uvr, vehicle, u) -> np.ndarray:
    """d[dv/dt, dr/dt]/d[v, r] at fixed u (eq. 27) from the force sums' partials."""
    m, jz = vehicle.mass, vehicle.yaw_inertia
    return np.array(
        [
            [d_uvr[1, 1] / m, d_uvr[1, 2] / m - u],  # dv/dt = (Y - W cos psi)/m - u r
            [d_uvr[2, 1] / jz, d_uvr[2, 2] / jz],  # dr/dt = N / J_z
        ]
    )


def _stability(vehicle, u, v, r, steer, drive, fz, interaction):
    """Eigenvalues of d[v, r]/dt linearized at fixed u and held controls (eq. 27)."""
    _, d_uvr, _, _ = _forces_and_partials(vehicle, u, v, r, steer, drive, fz, interaction)
    eig = np.linalg.eigvals(_lateral_jacobian(d_uvr, vehicle, u))
    scale = max(1.0, float(np.max(np.abs(eig))))
    stable = bool(np.all(eig.real < -_STABILITY_TOL * scale))
    return eig.astype(complex), stable


def linearize(res: SteadyState, vehicle: VehicleParams | str | None = None, interaction=True):
    """The lateral-yaw equations linearized about a solved steady state (eq. 27, analytic).

    Returns ``(A, B)``: ``A`` (2, 2) = d[dv/dt, dr/dt]/d[v, r] at fixed u with the inputs
    held (its eigenvalues are ``res.eigenvalues``); ``B`` (2,) = d[dv/dt, dr/dt]/d(dF_x)
    (per N of differential force, eq. 44) for a slip-steering state, None for a steered
    one. ``vehicle`` defaults to the preset ``res.vehicle`` names; ``interaction`` must be
    the one the state was solved with.
    """
    if not res.converged:
        raise ValueError(f"the steady state did not converge: {res.reason}")
    vehicle = get_vehicle(vehicle if vehicle is not None else res.vehicle)
    _, d_uvr, d_drive, _ = _forces_and_partials(
        vehicle, res.u, res.v, res.r, res.steer, res.drive, res.fz, interaction
    )
    a = _lateral_jacobian(d_uvr, vehicle, res.u)
    if res.dfx is None:
        return a, None
    side = vehicle.wheel_side
    b = (d_drive[1:] * side).sum(axis=1) / np.array([vehicle.mass, vehicle.yaw_inertia])
    return a, b


# --------------------------------------------------------------------------- Newton


def _newton(fun: Callable, z0: np.ndarray, valid: Callable, max_iter: int = _MAX_ITER):
    """Damped Newton-Raphson with a backtracking line search on ||F||.

    ``fun(z)`` returns (F, J). Returns (z, converged, iterations, residual norm, reason).
    """
    z = np.array(z0, dtype=float)
    if not valid(z):
        return z, False, 0, math.inf, "initial guess outside the physical domain"
    res, jac = fun(z)
    norm = float(np.linalg.norm(res))
    for it in range(1, max_iter + 1):
        if not np.all(np.isfinite(jac)) or not math.isfinite(norm):
            return z, False, it, norm, "non-finite residual or Jacobian"
        if norm <= _TOL:
            return z, True, it - 1, norm, ""
        try:
            step = np.linalg.solve(jac, -res)
        except np.linalg.LinAlgError:
            return z, False, it, norm, "singular Jacobian"
        # keep v/V well inside (-1, 1): u = V sqrt(1 - (v/V)^2) must stay real
        big = np.max(np.abs(step[:1]))
        if big > 0.2:
            step *= 0.2 / big
        t = 1.0
        while t >= 1e-6:
            trial = z + t * step
            if valid(trial):
                res_t, jac_t = fun(trial)
                norm_t = float(np.linalg.norm(res_t))
                if math.isfinite(norm_t) and norm_t <= (1.0 - 1e-4 * t) * norm:
                    break
            t *= 0.5
        else:
            if norm < 1e-9 and np.linalg.norm(step) < 1e-12 * (1.0 + np.linalg.norm(z)):
                return z, True, it, norm, ""  # at the floor of round-off
            return z, False, it, norm, "line search failed (no descent direction)"
        z, res, jac, norm = trial, res_t, jac_t, norm_t
    if norm <= _TOL:
        return z, True, max_iter, norm, ""
    return z, False, max_iter, norm, f"no convergence in {max_iter} iterations"


# --------------------------------------------------------------------------- checks


def _check_speed(speed) -> float:
    try:
        speed = float(speed)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"speed must be a number, got {speed!r}") from exc
    if not math.isfinite(speed) or speed <= 0.0:
        raise ValueError(f"speed must be positive and finite, got {speed}")
    return speed


def _check_angle(name: str, value, limit: float = math.pi / 2) -> float:
    try:
        value = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a number, got {value!r}") from exc
    if not math.isfinite(value) or abs(value) >= limit:
        raise ValueError(f"{name} must be a finite angle below {limit:.4g} rad, got {value}")
    return value


def _check_radius(vehicle: VehicleParams, radius) -> float:
    try:
        radius = float(radius)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"radius must be a number, got {radius!r}") from exc
    if math.isnan(radius) or radius == 0.0:
        raise ValueError(f"radius must be non-zero (signed, inf for straight), got {radius}")
    return radius


# --------------------------------------------------------------------------- dynamic


def _dynamic_system(vehicle, speed, steer, fz, weight_down, heading, interaction):
    """Residual and Jacobian of eq. 33 in scaled unknowns z = [v/V, r/V, F_x/(m g/2n)]."""
    m, g, n_w, l = vehicle.mass, vehicle.gravity, vehicle.n_wheels, vehicle.wheelbase
    f_unit = m * g / n_w
    scale = np.array([m * g, m * g, m * g * l])
    sin_h, cos_h = math.sin(heading), math.cos(heading)

    def fun(z):
        p, q, f = z
        root = math.sqrt(1.0 - p * p)
        u, v, r = speed * root, speed * p, speed * q
        drive = np.full(n_w, f * f_unit)
        sums, d_uvr, d_drive, _ = _forces_and_partials(
            vehicle, u, v, r, steer, drive, fz, interaction
        )
        res = sums + np.array(
            [m * v * r - weight_down * sin_h, -m * u * r - weight_down * cos_h, 0.0]
        )
        du_dp = -speed * p / root
        jac = np.empty((3, 3))
        jac[:, 0] = d_uvr[:, 0] * du_dp + d_uvr[:, 1] * speed
        jac[:, 1] = d_uvr[:, 2] * speed
        jac[:, 2] = d_drive.sum(axis=1) * f_unit
        jac[0, 0] += m * r * speed
        jac[0, 1] += m * v * speed
        jac[1, 0] += -m * r * du_dp
        jac[1, 1] += -m * u * speed
        return res / scale, jac / scale[:, None]

    return fun


def _dynamic_guess(vehicle, speed, steer, kinematic_radius, weight_down, heading):
    """Kinematic steady state (minimum-radius steering) or the linear model (explicit steer)."""
    f_unit = vehicle.weight / vehicle.n_wheels
    if kinematic_radius is not None and math.isfinite(kinematic_radius):
        delta = float(min_radius_angle(vehicle, kinematic_radius))
        kin = kinematic_steady_state(vehicle, delta, -delta, speed, 0.0, heading)
        fx = kin.fx + weight_down * math.sin(heading) / vehicle.n_wheels
        return np.array([kin.v / speed, kin.r / speed, fx / f_unit])
    # linear model with the axle-mean steering angles and the slope's side force (eq. 31)
    lin = linear_model(vehicle, speed, steer_gains=np.ones(vehicle.n_axles))
    axle_steer = np.asarray(steer).reshape(vehicle.n_axles, 2).mean(axis=1)
    x = np.asarray(vehicle.axle_x)
    c_axle = 2.0 * vehicle.cornering_stiffness
    m_a = 2.0 * tires.aligning_stiffness(
        vehicle.wheel_loads(0.0)[::2],
        vehicle.mu_y_max,
        vehicle.cornering_stiffness,
        vehicle.aligning_m0,
    )
    side = (c_axle * axle_steer).sum() - weight_down * math.cos(heading)
    moment = ((x * c_axle - m_a) * axle_steer).sum()
    mat = np.array([[lin.Y_beta, lin.Y_r - vehicle.mass * speed], [lin.N_beta, lin.N_r]])
    beta, r = np.linalg.solve(mat, -np.array([side, moment]))
    fx = weight_down * math.sin(heading) / vehicle.n_wheels
    return np.array([math.sin(float(np.clip(beta, -1.2, 1.2))), r / speed, fx / f_unit])


def dynamic_steady_state(
    vehicle: VehicleParams | str,
    radius: float | None,
    speed: float,
    slope: float = 0.0,
    heading: float = 0.0,
    steer=None,
    interaction: bool = True,
    initial_guess: SteadyState | None = None,
    continuation: bool = True,
) -> SteadyState:
    """Steady state of a rover with steered wheels held at fixed angles (eqs. 27, 33).

    Args:
        vehicle: a :class:`VehicleParams` or preset name.
        radius: kinematic radius R (m, signed: positive left; inf straight) that sets the
            minimum-radius Ackermann angles (eqs. 34, 6); ignored (may be None) when
            ``steer`` is given.
        speed: V (m/s), positive.
        slope: lateral slope of the ground (rad); Y points up-slope.
        heading: yaw angle psi the solution holds for (rad). With a slope and r != 0 the
            heading changes, so the solution is a quasi-steady snapshot (section 3.4).
        steer: explicit per-wheel steering angles (rad), e.g. zeros for locked wheels.
        interaction: apply the Fx-Fy interaction (section 5.1.4).
        initial_guess: a nearby solution to start Newton from (continuation).
        continuation: when the direct solve fails, follow the branch up from low speed.

    Returns:
        A :class:`SteadyState` with ``mode="dynamic"``; ``fx`` is the shared drive force.
    """
    vehicle = get_vehicle(vehicle)
    speed = _check_speed(speed)
    slope = _check_angle("slope", slope)
    heading = _check_angle("heading", heading, limit=math.inf)
    if steer is None:
        if radius is None:
            raise ValueError("give a kinematic radius or explicit per-wheel steer angles")
        radius = _check_radius(vehicle, radius)
        kin_radius = radius
        steer = (
            np.zeros(vehicle.n_wheels) if math.isinf(radius) else min_radius_steer(vehicle, radius)
        )
    else:
        kin_radius = None
        steer = np.asarray(steer, dtype=float)
        if steer.shape != (vehicle.n_wheels,) or not np.all(np.isfinite(steer)):
            raise ValueError(f"steer must be {vehicle.n_wheels} finite angles (rad)")
        if np.any(np.abs(steer) >= math.pi / 2):
            raise ValueError("steer angles must lie in (-pi/2, pi/2) rad")
    fz = vehicle.wheel_loads(slope)
    weight_down = vehicle.weight * math.sin(slope)
    fun = _dynamic_system(vehicle, speed, steer, fz, weight_down, heading, interaction)

    def valid(z):
        return abs(z[0]) < 0.999

    def finish(z, ok, iters, norm, reason):
        return _dynamic_result(
            vehicle,
            speed,
            steer,
            fz,
            slope,
            heading,
            kin_radius,
            interaction,
            z,
            ok,
            iters,
            norm,
            reason,
        )

    guesses = []
    if initial_guess is not None and initial_guess.converged:
        f_unit = vehicle.weight / vehicle.n_wheels
        guesses.append(
            np.array(
                [
                    initial_guess.v / initial_guess.speed,
                    initial_guess.r / initial_guess.speed,
                    initial_guess.fx / f_unit,
                ]
            )
        )
    guesses.append(_dynamic_guess(vehicle, speed, steer, kin_radius, weight_down, heading))

    def solve_at(v_, guess):  # continuation in speed from a low-speed solution, where the
        return dynamic_steady_state(  # kinematic guess is good
            vehicle, radius, v_, slope, heading, None if kin_radius is not None else steer,
            interaction, guess, False,
        )  # fmt: skip

    def start_of(res):
        return np.array(
            [res.v / res.speed, res.r / res.speed, res.fx * vehicle.n_wheels / vehicle.weight]
        )

    return _solve(
        fun, guesses, valid, finish, (solve_at, speed) if continuation else None, start_of,
        lambda reason: _explain_failure(vehicle, speed, kin_radius, slope, reason),
    )  # fmt: skip


def _solve(fun, guesses, valid, finish, continuation, start_of, explain):
    """Newton from each guess in turn; then, if ``continuation`` (``solve_at(v, guess)``),
    from the solution :func:`_continue_in_speed` reaches below this speed (``start_of(res)``
    its unknowns); else the best attempt, unconverged, with ``explain(reason)``."""
    best = None
    for z0 in guesses:
        z, ok, iters, norm, reason = _newton(fun, z0, valid)
        if ok:
            return finish(z, ok, iters, norm, reason)
        if best is None or norm < best[3]:
            best = (z, ok, iters, norm, reason)
    if continuation is not None:
        result = _continue_in_speed(*continuation)
        if result is not None:
            z, ok, iters, norm, reason = _newton(fun, start_of(result), valid)
            if ok:
                return finish(z, ok, iters, norm, reason)
    z, ok, iters, norm, reason = best
    return finish(z, False, iters, norm, explain(reason))


def _continue_in_speed(solve_at: Callable, speed: float, start: float = 0.05, steps: int = 40):
    """Follow the branch from a low speed up towards ``speed``; the last converged solution
    before ``speed`` (or None). ``solve_at(v, guess)`` solves at speed v."""
    low = min(start, 0.5 * speed)
    current = solve_at(low, None)
    if current is None or not current.converged:
        return None
    v_now, dv = low, (speed - low) / 8.0
    for _ in range(steps):
        v_next = min(v_now + dv, speed)
        if v_next >= speed:
            return current
        trial = solve_at(v_next, current)
        if trial is not None and trial.converged:
            current, v_now = trial, v_next
            dv *= 1.5
        else:
            dv *= 0.25
            if dv < 1e-4 * speed:
                return current
    return current


def _explain_failure(vehicle, speed, radius, slope, reason):
    limit = vehicle.mu_y_max * vehicle.gravity * math.cos(slope)
    parts = [reason]
    if radius is not None and math.isfinite(radius) and speed**2 / abs(radius) > limit:
        parts.append(
            f"V^2/R = {speed**2 / abs(radius):.4g} m/s^2 exceeds mu_y g cos(slope) = {limit:.4g}:"
            " beyond the friction limit"
        )
    if abs(math.tan(slope)) > vehicle.mu_y_max:
        parts.append("slope steeper than the friction limit tan(slope) > mu_y")
    parts.append("no steady state found")
    return "; ".join(p for p in parts if p)


def _friction(vehicle: VehicleParams, drive, fy, fz) -> np.ndarray:
    """Friction utilisation of every wheel
    (:func:`rover_gym.physics.tires.friction_utilisation`)."""
    return np.array([
        tires.friction_utilisation(float(x), float(y), vehicle.mu_x_max * z, vehicle.mu_y_max * z)
        for x, y, z in zip(np.broadcast_to(drive, fz.shape), fy, fz, strict=True)
    ])  # fmt: skip


def _finish(
    mode,
    vehicle,
    speed,
    u,
    v,
    r,
    steer,
    drive,
    fx,
    dfx,
    fz,
    slope,
    heading,
    interaction,
    ok,
    iters,
    norm,
    reason,
    kin_radius=None,
):
    """Wheel outputs, the friction check and the stability of a solved point (both modes)."""
    _, _, _, wheel = _forces_and_partials(vehicle, u, v, r, steer, drive, fz, interaction)
    if ok and np.any(np.abs(drive) >= vehicle.mu_x_max * fz):
        ok, reason = False, "drive force beyond the friction limit mu_x F_z"
    eig, stable = _stability(vehicle, u, v, r, steer, drive, fz, interaction)
    return SteadyState(
        mode=mode,
        speed=speed,
        u=u,
        v=v,
        r=r,
        beta=math.atan2(v, u),
        radius=speed / r if r != 0.0 else math.inf,
        fx=fx,
        dfx=dfx,
        alpha=wheel["alpha"],
        steer=np.asarray(steer, dtype=float).copy(),
        drive=drive,
        fy=wheel["fy"],
        mz=wheel["mz"],
        slope=slope,
        heading=heading,
        kinematic_radius=kin_radius,
        converged=bool(ok),
        iterations=iters,
        residual=norm,
        reason=reason,
        eigenvalues=eig,
        stable=stable if ok else None,
        vehicle=vehicle.name,
        fz=np.asarray(fz, dtype=float).copy(),
        friction=_friction(vehicle, drive, wheel["fy"], np.asarray(fz, dtype=float)),
    )


def _dynamic_result(
    vehicle, speed, steer, fz, slope, heading, kin_radius, interaction, z, ok, iters, norm, reason
):
    p, q, f = (float(t) for t in z)
    u = speed * math.sqrt(max(1.0 - p * p, 0.0))
    v, r = speed * p, speed * q
    fx = f * vehicle.weight / vehicle.n_wheels
    drive = np.full(vehicle.n_wheels, fx)
    return _finish(
        "dynamic",
        vehicle,
        speed,
        u,
        v,
        r,
        steer,
        drive,
        fx,
        None,
        fz,
        slope,
        heading,
        interaction,
        ok,
        iters,
        norm,
        reason,
        kin_radius,
    )


# --------------------------------------------------------------------------- slip


def _slip_system(vehicle, speed, r, fz, weight_down, heading, interaction):
    """Residual and Jacobian of eq. 47 in scaled unknowns z = [v/V, dF_x/(m g/2n)],
    with F_x from the first of eq. 45 (eq. 48 on flat ground)."""
    m, g, n_w, l = vehicle.mass, vehicle.gravity, vehicle.n_wheels, vehicle.wheelbase
    f_unit = m * g / n_w
    scale = np.array([m * g, m * g * l])
    side = vehicle.wheel_side
    steer = np.zeros(n_w)
    sin_h, cos_h = math.sin(heading), math.cos(heading)

    def fun(z):
        p, d = z
        root = math.sqrt(1.0 - p * p)
        u, v = speed * root, speed * p
        fx = (weight_down * sin_h - m * v * r) / n_w  # eq. 48 (first of eq. 45)
        drive = fx + side * (d * f_unit)  # eq. 44
        sums, d_uvr, d_drive, _ = _forces_and_partials(
            vehicle, u, v, r, steer, drive, fz, interaction
        )
        res = np.array([sums[1] - m * u * r - weight_down * cos_h, sums[2]])
        du_dp = -speed * p / root
        dfx_dp = -m * r * speed / n_w
        jac = np.empty((2, 2))
        jac[:, 0] = d_uvr[1:, 0] * du_dp + d_uvr[1:, 1] * speed + d_drive[1:].sum(axis=1) * dfx_dp
        jac[0, 0] += -m * r * du_dp
        jac[:, 1] = (d_drive[1:] * side).sum(axis=1) * f_unit
        return res / scale, jac / scale[:, None]

    return fun


def _slip_guess(vehicle, speed, radius, weight_down, heading):
    """Linearized solution (eq. 49, with the slope's side force) as [v/V, dF_x/(m g/2n)]."""
    lin = linear_model(vehicle, speed)
    curvature = 0.0 if math.isinf(radius) else 1.0 / radius
    r = speed * curvature
    side = -weight_down * math.cos(heading)
    # eq. 31 at steady state with r given: Y_beta beta = m V r - Y_r r - F_ye
    beta = ((vehicle.mass * speed - lin.Y_r) * r - side) / lin.Y_beta
    moment = -(lin.N_beta * beta + lin.N_r * r)
    dfx = moment / sum(vehicle.track)
    return np.array(
        [math.sin(float(np.clip(beta, -1.2, 1.2))), dfx * vehicle.n_wheels / vehicle.weight]
    )


def slip_steady_state(
    vehicle: VehicleParams | str,
    radius: float,
    speed: float,
    interaction: bool = True,
    slope: float = 0.0,
    heading: float = 0.0,
    initial_guess: SteadyState | None = None,
    continuation: bool = True,
) -> SteadyState:
    """Steady state of a slip-steered rover on a path of radius R at speed V (eqs. 45-48).

    Args:
        vehicle: a :class:`VehicleParams` or preset name.
        radius: radius R of the path of G (m, signed: positive left; inf straight).
        speed: V (m/s), positive.
        interaction: apply the Fx-Fy interaction (section 5.1.4), as the paper does.
        slope: a side slope (rad); with r != 0 a quasi-steady snapshot.
        heading: the heading (rad) the slope's components are taken at; ``radius=inf``
            with a slope is the straight traverse of section 4.3.1 solved by Newton
            (compare :func:`slip_slope_straight`).
        initial_guess: a nearby solution to start Newton from (continuation).
        continuation: when the direct solve fails, follow the branch up from low speed.

    Returns:
        A :class:`SteadyState` with ``mode="slip"``: ``fx`` the mean and ``dfx`` the
        differential force per wheel (eq. 44).
    """
    vehicle = get_vehicle(vehicle)
    speed = _check_speed(speed)
    radius = _check_radius(vehicle, radius)
    slope = _check_angle("slope", slope)
    heading = _check_angle("heading", heading, limit=math.inf)
    r = 0.0 if math.isinf(radius) else speed / radius
    fz = vehicle.wheel_loads(slope)
    weight_down = vehicle.weight * math.sin(slope)
    fun = _slip_system(vehicle, speed, r, fz, weight_down, heading, interaction)

    def finish(z, ok, iters, norm, reason):
        return _slip_result(
            vehicle, speed, r, fz, slope, heading, interaction, z, ok, iters, norm, reason
        )

    lateral_limit = vehicle.mu_y_max * vehicle.gravity * math.cos(slope)
    if r != 0.0 and speed * abs(r) > lateral_limit:
        return finish(
            np.zeros(2),
            False,
            0,
            math.inf,
            f"V^2/R = {speed * abs(r):.4g} m/s^2 exceeds mu_y g cos(slope) = "
            f"{lateral_limit:.4g}: beyond the friction limit, no steady state",
        )

    f_unit = vehicle.weight / vehicle.n_wheels
    drive_limit = vehicle.mu_x_max * fz / f_unit  # scaled friction limit of each wheel
    side = vehicle.wheel_side

    def valid(z):
        # the domain: u real, and (with the interaction) every drive force inside the ellipse
        if abs(z[0]) >= 0.999:
            return False
        if not interaction:
            return True
        fx = (weight_down * math.sin(heading) - vehicle.mass * speed * z[0] * r) / f_unit
        return bool(np.all(np.abs(fx / vehicle.n_wheels + side * z[1]) < drive_limit))

    guesses = []
    if initial_guess is not None and initial_guess.converged:
        guesses.append(
            np.array([initial_guess.v / initial_guess.speed, initial_guess.dfx / f_unit])
        )
    linear_guess = _slip_guess(vehicle, speed, radius, weight_down, heading)
    if interaction:  # the linear dF_x can lie beyond friction on sharp bends
        cap = 0.8 * float(np.min(drive_limit))
        linear_guess[1] = float(np.clip(linear_guess[1], -cap, cap))
    guesses.append(linear_guess)

    def solve_at(v_, guess):
        return slip_steady_state(vehicle, radius, v_, interaction, slope, heading, guess, False)

    return _solve(
        fun, guesses, valid, finish, (solve_at, speed) if continuation else None,
        lambda res: np.array([res.v / res.speed, res.dfx / f_unit]),
        lambda reason: _explain_failure(vehicle, speed, radius, slope, reason),
    )  # fmt: skip


def _slip_result(vehicle, speed, r, fz, slope, heading, interaction, z, ok, iters, norm, reason):
    p, d = (float(t) for t in z)
    u = speed * math.sqrt(max(1.0 - p * p, 0.0))
    v = speed * p
    weight_down = vehicle.weight * math.sin(slope)
    fx = (weight_down * math.sin(heading) - vehicle.mass * v * r) / vehicle.n_wheels
    dfx = d * vehicle.weight / vehicle.n_wheels
    drive = slip_drive_forces(vehicle, fx, dfx)
    return _finish(
        "slip",
        vehicle,
        speed,
        u,
        v,
        r,
        np.zeros(vehicle.n_wheels),
        drive,
        fx,
        dfx,
        fz,
        slope,
        heading,
        interaction,
        ok,
        iters,
        norm,
        reason,
    )


def slip_slope_straight(
    vehicle: VehicleParams | str, slope: float, heading: float = 0.0, speed: float = 1.0
) -> SteadyState:
    """Straight running across a slope with slip steering, closed form (eqs. 50-52).

    All wheels share the sideslip angle alpha = atan(v/u) (eq. 51) and, neglecting the
    Fx-Fy interaction as eq. 52 does:

        F_x = W sin(psi) / 2n,   F_y = W cos(psi) / 2n (up-slope),
        dF_x = -(2 F_y sum(x_i) + 2n M_z) / sum(t_i)

    with W = m g sin(slope). The quasi-static tire law makes alpha independent of the
    speed; ``speed`` (m/s) sets u and v. Beyond the friction limit (F_y >= mu_y F_z) there
    is no solution: ``converged=False`` with the reason.
    """
    vehicle = get_vehicle(vehicle)
    slope = _check_angle("slope", slope)
    heading = _check_angle("heading", heading, limit=math.inf)
    speed = _check_speed(speed)
    n_w = vehicle.n_wheels
    weight_down = vehicle.weight * math.sin(slope)
    fz = vehicle.wheel_loads(slope)
    fx = weight_down * math.sin(heading) / n_w  # eq. 52
    fy = weight_down * math.cos(heading) / n_w  # eq. 52
    mu_y, stiff = vehicle.mu_y_max, vehicle.cornering_stiffness
    nan_wheels = np.zeros(n_w)
    if np.any(abs(fy) >= mu_y * fz):
        return SteadyState(
            mode="slip_slope",
            speed=speed,
            u=math.nan,
            v=math.nan,
            r=0.0,
            beta=math.nan,
            radius=math.inf,
            fx=fx,
            dfx=None,
            alpha=nan_wheels,
            steer=nan_wheels.copy(),
            drive=nan_wheels.copy(),
            fy=nan_wheels.copy(),
            mz=nan_wheels.copy(),
            slope=slope,
            heading=heading,
            converged=False,
            residual=math.inf,
            reason="the side force exceeds the lateral friction limit mu_y F_z of the wheels",
            vehicle=vehicle.name,
        )
    alpha = tires.sideslip_for_lateral_force(np.full(n_w, fy), fz, mu_y, stiff)
    mz = tires.aligning_moment.unchecked(
        alpha, fz, mu_y, stiff, vehicle.aligning_m0, vehicle.aligning_c1
    )
    dfx = -(2.0 * fy * sum(vehicle.axle_x) + n_w * float(mz[0])) / sum(vehicle.track)  # eq. 52
    beta = float(alpha[0])  # eq. 51: alpha = atan(v/u) on every wheel
    u, v = speed * math.cos(beta), speed * math.sin(beta)
    drive = slip_drive_forces(vehicle, fx, dfx)
    steer = np.zeros(n_w)
    eig, stable = _stability(vehicle, u, v, 0.0, steer, drive, fz, False)
    return SteadyState(
        mode="slip_slope",
        speed=speed,
        u=u,
        v=v,
        r=0.0,
        beta=beta,
        radius=math.inf,
        fx=fx,
        dfx=dfx,
        alpha=alpha,
        steer=steer,
        drive=drive,
        fy=np.full(n_w, fy),
        mz=mz,
        slope=slope,
        heading=heading,
        converged=True,
        iterations=0,
        residual=0.0,
        eigenvalues=eig,
        stable=stable,
        vehicle=vehicle.name,
        fz=fz.copy(),
        friction=_friction(vehicle, drive, np.full(n_w, fy), fz),
    )


# --------------------------------------------------------------------------- sweeps


def point_turn_breakaway(vehicle: VehicleParams | str, interaction: bool = True) -> float:
    """The differential force dF_x (N per wheel) at which a slip-steered rover at rest on
    flat ground starts to turn on the spot (closed form, quasi-static).

    The differential (eq. 44: F_x = -dF_x on the left wheels, +dF_x on the right, no net
    force) is a pure couple dF_x sum|y_i|. The body starts to turn about some point
    (c, .) of its x axis; every wheel then slides sideways (its rolling direction is free)
    with a lateral velocity proportional to x_i - c, so the lateral friction resists with
    the moment sum |x_i - c| mu_y F_z,i E_i, with E_i = sqrt(1 - (dF_x / (mu_x F_z,i))^2)
    the elliptical interaction (5.1.4; 1 without it). The rover turns first about the c
    that resists least (the load-weighted median of the x_i), so the breakaway is the
    least dF_x with

        dF_x sum|y_i| = min_c sum |x_i - c| mu_y F_z,i E_i(dF_x).

    With equal loads it is dF_x = mu_y F_z X / sqrt(T^2 + (mu_y X / mu_x)^2), with
    T = sum|y_i| and X = min_c sum|x_i - c| (X / T mu_y F_z without the interaction).
    Rolling resistance (zero at rest) and the aligning moments are left out.
    """
    vehicle = get_vehicle(vehicle) if isinstance(vehicle, str) else vehicle
    x, y = np.asarray(vehicle.wheel_x, float), np.asarray(vehicle.wheel_y, float)
    fz = np.asarray(vehicle.wheel_loads(), float)
    lever_sum = float(np.sum(np.abs(y)))

    def resisting(dfx: float) -> float:
        grip = vehicle.mu_y_max * fz
        if interaction:
            grip = grip * np.sqrt(np.clip(1.0 - (dfx / (vehicle.mu_x_max * fz)) ** 2, 0.0, 1.0))
        # sum |x_i - c| w_i is convex piecewise linear in c: its minimum is at an x_i
        return float(min(np.sum(np.abs(x - c) * grip) for c in x))

    if not interaction:
        return resisting(0.0) / lever_sum

    top = float(vehicle.mu_x_max * fz.min())  # the drive cannot give more
    excess = lambda dfx: dfx * lever_sum - resisting(dfx)  # noqa: E731
    if excess(top) < 0.0:
        return math.inf  # friction holds the rover at any differential the wheels can give
    return float(brentq(excess, 0.0, top, xtol=1e-12))


def sweep_speed(
    vehicle: VehicleParams | str,
    mode: str,
    radius: float | None,
    speeds: Sequence[float],
    **kwargs,
) -> Sweep:
    """Steady states over increasing speeds with continuation from one to the next.

    Args:
        mode: ``"dynamic"`` (:func:`dynamic_steady_state`) or ``"slip"``
            (:func:`slip_steady_state`).
        radius: kinematic radius (dynamic) or path radius (slip), m.
        speeds: strictly increasing positive speeds (m/s).
        kwargs: passed to the solver (slope, heading, steer, interaction).

    Where the branch ends (no steady state beyond a speed: the friction limit, or an
    oversteering rover's critical speed), the later points carry ``converged=False`` and
    the reason, and :attr:`Sweep.branch_end` is the last speed reached.
    """
    vehicle = get_vehicle(vehicle)
    speeds = np.asarray(speeds, dtype=float)
    if speeds.ndim != 1 or speeds.size == 0 or not np.all(np.isfinite(speeds)):
        raise ValueError("speeds must be a non-empty 1-D sequence of finite numbers")
    if np.any(speeds <= 0.0) or np.any(np.diff(speeds) <= 0.0):
        raise ValueError("speeds must be positive and strictly increasing")
    if mode == "dynamic":

        def solve(v, guess, continuation=None):
            cont = guess is None if continuation is None else continuation
            return dynamic_steady_state(
                vehicle, radius, v, initial_guess=guess, continuation=cont, **kwargs
            )
    elif mode == "slip":

        def solve(v, guess, continuation=None):
            cont = guess is None if continuation is None else continuation
            return slip_steady_state(
                vehicle, radius, v, initial_guess=guess, continuation=cont, **kwargs
            )
    else:
        raise ValueError(f"mode must be 'dynamic' or 'slip', got {mode!r}")
    results: list[SteadyState] = []
    previous: SteadyState | None = None
    branch_end = None
    for speed in speeds:
        if branch_end is not None:
            res = solve(float(speed), None, continuation=False)
            res.converged, res.stable = False, None
            res.reason = f"beyond the end of the steady-state branch at V = {branch_end:.6g} m/s"
            results.append(res)
            continue
        res = solve(float(speed), previous)
        if not res.converged and previous is not None:
            # refine the continuation between the last good speed and this one
            current, v_now = previous, previous.speed
            dv = (speed - v_now) / 4.0
            while dv > 1e-4 * speed:
                trial = solve(v_now + dv, current)
                if trial.converged:
                    current, v_now = trial, v_now + dv
                    if v_now + dv >= speed:
                        res = solve(float(speed), current)
                        if res.converged:
                            break
                else:
                    dv *= 0.5
            if not res.converged:
                branch_end = v_now
                res.reason = f"{res.reason}; the steady-state branch ends at V = {v_now:.6g} m/s"
        if res.converged:
            previous = res
        elif previous is None and branch_end is None:
            pass  # not started yet; the next point tries again from its own guess
        results.append(res)
    return Sweep(results=results, branch_end=branch_end)


@njit(cache=True)
def _compiled_fingerprint():
    return _jit.FINGERPRINT


_jit.check_cache(globals(), _compiled_fingerprint)
