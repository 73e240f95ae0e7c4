"""Non-steady equations of motion of a rigid multi-wheel rover (Genta 2010, sections 3.1, 4.1).

State ``[X, Y, psi, u, v, r]`` (m, m, rad, m/s, m/s, rad/s): position of the centre of mass
G in the inertial ground frame (Y up-slope), yaw angle (counter-clockwise from X), and the
body-frame velocity of G and yaw rate. Inputs are per-wheel steering angles ``steer`` (rad)
and per-wheel drive forces ``drive`` (N, along each wheel's mid-plane), both of length 2n in
MODEL.md order ``[11, 12, 21, 22, ...]`` (left before right), or scalars applied to every
wheel. Slip steering is ``steer = 0`` with the drive split of eq. 44
(:func:`rover_gym.steering.slip_drive_forces`).

Every function is pure and broadcasts over leading dimensions: ``state`` of shape (..., 6),
``steer`` and ``drive`` of shape (..., 2n) or broadcastable, ``slope`` a scalar or of shape
(...). The tire law is quasi-static (slip angle from the current velocities, eq. 26); it is
stiff at low wheel speed, which the environments handle with a tire relaxation length.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .vehicles import VehicleParams

__all__ = [
    "STATE_FIELDS",
    "WheelForces",
    "derivatives",
    "wheel_velocities",
    "wheel_slip_angles",
    "wheel_forces",
    "kinetic_energy",
    "relaxed_derivatives",
    "critical_lag_damping",
    "slip_limit",
]

STATE_FIELDS = ("X", "Y", "psi", "u", "v", "r")


@dataclass(frozen=True)
class WheelForces:
    """Per-wheel quantities, each of shape (..., 2n), MODEL.md order.

    Attributes:
        alpha: sideslip angle (rad), eq. 26 / 42.
        fx: drive force along the mid-plane (N), the input.
        fy: lateral force across the mid-plane (N), with the Fx-Fy interaction.
        mz: aligning moment (N m).
        fz: normal load (N).
        wheel_speed: velocity of the contact centre along the mid-plane v_l (m/s), eq. 2;
            ``fx * wheel_speed`` is the drive power of the wheel (W).
        slip_speed: velocity of the contact centre across the mid-plane v_t (m/s), eq. 2;
            ``-fy * slip_speed`` (>= 0) is the power lost to lateral sliding (W).
    """

    alpha: np.ndarray
    fx: np.ndarray
    fy: np.ndarray
    mz: np.ndarray
    fz: np.ndarray
    wheel_speed: np.ndarray
    slip_speed: np.ndarray


def _check_state(state) -> np.ndarray:
    state = np.asarray(state, dtype=float)
    if state.ndim == 0 or state.shape[-1] != 6:
        raise ValueError(f"state must have shape (..., 6) [X, Y, psi, u, v, r], got {state.shape}")
    return state


def _check_wheels(name: str, value, n_wheels: int) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim > 0 and arr.shape[-1] not in (1, n_wheels):
        raise ValueError(
            f"{name} must be a scalar or have last dimension 2n = {n_wheels}, got shape {arr.shape}"
        )
    return arr


def _slope_terms(vehicle: VehicleParams, slope):
    """Normal loads (..., 2n) and the down-slope weight component W = m g sin(slope)."""
    if isinstance(slope, (int, float)):
        if not math.isfinite(slope) or abs(slope) >= math.pi / 2:
            raise ValueError(f"slope must be a finite angle in (-pi/2, pi/2) rad, got {slope}")
        if slope == 0.0:
            return vehicle._flat_loads, 0.0
        return vehicle._flat_loads * math.cos(slope), vehicle.weight * math.sin(slope)
    slope = np.asarray(slope, dtype=float)
    if not np.all(np.isfinite(slope)) or np.any(np.abs(slope) >= np.pi / 2):
        raise ValueError("slope must be finite angles in (-pi/2, pi/2) rad")
    return vehicle._flat_loads * np.cos(slope)[..., None], vehicle.weight * np.sin(slope)


def _velocities(vehicle: VehicleParams, u, v, r, steer):
    """Wheel-frame velocities of the contact centres (eqs. 1, 2) and cos/sin of the steer."""
    vx = u[..., None] - r[..., None] * vehicle.wheel_y  # eq. 1
    vy = v[..., None] + r[..., None] * vehicle.wheel_x  # eq. 1
    if steer.ndim == 0 and steer == 0.0:  # slip steering: wheel frame = body frame
        return vx, vy, 1.0, 0.0
    c, s = np.cos(steer), np.sin(steer)
    return vx * c + vy * s, vy * c - vx * s, c, s  # eq. 2


def _lateral(vehicle: VehicleParams, alpha, fz, drive, interaction: bool, extra_fy=None):
    """Lateral force and aligning moment of every wheel (section 5.1.1, 5.1.4).

    ``extra_fy`` (the tire lag's damping force) is added to the lateral force before the
    friction ellipse scales it.
    """
    abs_alpha = np.abs(alpha)
    mu_fz = vehicle.mu_y_max * fz
    # sign(alpha) * (exp(-C|alpha|/(mu F_z)) - 1), written to keep the ufunc count low
    neg_signed_sat = np.sign(alpha) * np.expm1(abs_alpha * (-vehicle.cornering_stiffness / mu_fz))
    fy = mu_fz * neg_signed_sat  # F_y0 = -s mu F_z (1 - exp(...))
    if extra_fy is not None:  # the lag's damping; the total stays within friction
        fy = np.minimum(np.maximum(fy + extra_fy, -mu_fz), mu_fz)  # np.clip, cheaper
    if interaction and not (drive.ndim == 0 and drive == 0.0):
        ratio = drive / (vehicle.mu_x_max * fz)
        fy = fy * np.sqrt(np.maximum(1.0 - ratio * ratio, 0.0))  # elliptical interaction
    mz = (-vehicle.aligning_m0 * neg_signed_sat) * np.exp(-vehicle.aligning_c1 * abs_alpha)
    return fy, mz


def _body_rates(vehicle, state, drive, fy, mz, c, s, weight_down) -> np.ndarray:
    """d[X, Y, psi, u, v, r]/dt from the wheel-frame forces of every wheel (eqs. 16, 27)."""
    psi, u, v, r = state[..., 2], state[..., 3], state[..., 4], state[..., 5]
    f_body_x = drive * c - fy * s
    f_body_y = drive * s + fy * c
    if f_body_x.shape[-1:] != (vehicle.n_wheels,):
        f_body_x = np.broadcast_to(f_body_x, f_body_y.shape)
    sum_x = np.add.reduce(f_body_x, axis=-1)
    sum_y = np.add.reduce(f_body_y, axis=-1)
    yaw_moment = np.add.reduce(
        f_body_y * vehicle.wheel_x - f_body_x * vehicle.wheel_y + mz, axis=-1
    )
    cos_psi, sin_psi = np.cos(psi), np.sin(psi)
    out = np.empty(np.broadcast_shapes(state.shape[:-1], sum_x.shape) + (6,))
    out[..., 0] = u * cos_psi - v * sin_psi  # eq. 16
    out[..., 1] = u * sin_psi + v * cos_psi  # eq. 16
    out[..., 2] = r
    out[..., 3] = (sum_x - weight_down * sin_psi) / vehicle.mass + v * r  # eq. 27
    out[..., 4] = (sum_y - weight_down * cos_psi) / vehicle.mass - u * r  # eq. 27
    out[..., 5] = yaw_moment / vehicle.yaw_inertia  # eq. 27
    return out


def _per_wheel_list(arr: np.ndarray, n_wheels: int) -> list[float]:
    return arr.tolist() if arr.size == n_wheels else [float(arr.reshape(-1)[0])] * n_wheels


def _derivatives_one(vehicle, state, steer, drive, fz, weight_down, interaction):
    """:func:`derivatives` for one rover in scalar Python: the same equations (eqs. 1, 2, 16,
    26, 27, section 5.1) wheel by wheel, four times faster than numpy on arrays of 2n.
    Tests hold it equal to the batched path."""
    _, _, psi, u, v, r = state.tolist()
    n_wheels = vehicle.n_wheels
    steer_list = _per_wheel_list(steer, n_wheels)
    drive_list = _per_wheel_list(drive, n_wheels)
    loads = fz.tolist()
    stiffness, mu_y, mu_x = vehicle.cornering_stiffness, vehicle.mu_y_max, vehicle.mu_x_max
    m0, c1 = vehicle.aligning_m0, vehicle.aligning_c1
    sum_x = sum_y = yaw_moment = 0.0
    for x, y, delta, f_x, f_z in zip(
        vehicle.wheel_x.tolist(),
        vehicle.wheel_y.tolist(),
        steer_list,
        drive_list,
        loads,
        strict=True,
    ):
        vx = u - r * y  # eq. 1
        vy = v + r * x
        c, s = math.cos(delta), math.sin(delta)
        vl = vx * c + vy * s  # eq. 2
        vt = vy * c - vx * s
        alpha = math.atan2(vt, abs(vl))  # eq. 26
        abs_alpha = abs(alpha)
        mu_fz = mu_y * f_z
        neg_signed_sat = math.expm1(-stiffness * abs_alpha / mu_fz)
        if alpha < 0.0:
            neg_signed_sat = -neg_signed_sat
        f_y = mu_fz * neg_signed_sat  # section 5.1.1
        if interaction and f_x != 0.0:
            ratio = f_x / (mu_x * f_z)
            f_y *= math.sqrt(max(1.0 - ratio * ratio, 0.0))  # section 5.1.4
        m_z = -m0 * neg_signed_sat * math.exp(-c1 * abs_alpha)
        body_x = f_x * c - f_y * s
        body_y = f_x * s + f_y * c
        sum_x += body_x
        sum_y += body_y
        yaw_moment += x * body_y - y * body_x + m_z
    cos_psi, sin_psi = math.cos(psi), math.sin(psi)
    return np.array(
        [
            u * cos_psi - v * sin_psi,  # eq. 16
            u * sin_psi + v * cos_psi,
            r,
            (sum_x - weight_down * sin_psi) / vehicle.mass + v * r,  # eq. 27
            (sum_y - weight_down * cos_psi) / vehicle.mass - u * r,
            yaw_moment / vehicle.yaw_inertia,
        ]
    )


def _nonfinite_input(state, steer, drive) -> None:
    for name, arr in (("state", state), ("steer", steer), ("drive", drive)):
        bad = ~np.isfinite(arr)
        if np.any(bad):
            index = tuple(int(i) for i in np.argwhere(bad)[0])
            raise ValueError(f"{name} is not finite at index {index}")
    raise ValueError("derivatives overflowed to a non-finite value (state beyond physical range)")


def derivatives(
    vehicle: VehicleParams,
    state,
    steer,
    drive,
    slope=0.0,
    interaction: bool = True,
) -> np.ndarray:
    """Time derivative of the state ``[X, Y, psi, u, v, r]`` (eqs. 16, 26, 27).

        m (du/dt - v r) = sum(F_x cos(delta) - F_y sin(delta)) - W sin(psi)
        m (dv/dt + u r) = sum(F_x sin(delta) + F_y cos(delta)) - W cos(psi)
        J_z dr/dt       = sum(x_i f_y - y_j f_x + M_z)
        dX/dt = u cos(psi) - v sin(psi),  dY/dt = u sin(psi) + v cos(psi),  dpsi/dt = r

    with W = m g sin(slope) (downhill is -Y) and F_y, M_z from the exponential tire law at
    the wheel sideslip angle alpha = atan2(v_t, |v_l|) (eq. 26).

    Args:
        vehicle: the rover.
        state: shape (..., 6).
        steer: per-wheel steering angles (rad), (..., 2n) or scalar (0 for slip steering).
        drive: per-wheel drive forces along the mid-planes (N), (..., 2n) or scalar.
        slope: lateral slope of the ground (rad), scalar or shape (...).
        interaction: apply the elliptical Fx-Fy interaction (section 5.1.4).

    Returns:
        d(state)/dt, shape (..., 6).

    Raises:
        ValueError: wrong shapes, non-finite input (naming it), slope outside (-pi/2, pi/2).
    """
    state = _check_state(state)
    steer = _check_wheels("steer", steer, vehicle.n_wheels)
    drive = _check_wheels("drive", drive, vehicle.n_wheels)
    fz, weight_down = _slope_terms(vehicle, slope)
    if state.ndim == 1 and steer.ndim <= 1 and drive.ndim <= 1 and np.ndim(weight_down) == 0:
        out = _derivatives_one(vehicle, state, steer, drive, fz, weight_down, interaction)
        if not np.isfinite(out).all():
            _nonfinite_input(state, steer, drive)
        return out
    vl, vt, c, s = _velocities(vehicle, state[..., 3], state[..., 4], state[..., 5], steer)
    alpha = np.arctan2(vt, np.abs(vl))  # eq. 26
    fy, mz = _lateral(vehicle, alpha, fz, drive, interaction)
    out = _body_rates(vehicle, state, drive, fy, mz, c, s, weight_down)
    if not np.isfinite(out).all():
        _nonfinite_input(state, steer, drive)
    return out


def critical_lag_damping(vehicle, relaxation_length: float, ratio: float = 1.0):
    """Damping coefficient k_d (N s/m) of the tire lag, ``ratio`` times critical damping of
    one wheel's share of the mass m/2n on the lateral stiffness C/sigma (MODEL.md)."""
    return (
        ratio
        * 2.0
        * np.sqrt(vehicle.cornering_stiffness / relaxation_length * vehicle.mass / vehicle.n_wheels)
    )


SLIP_SATURATION = 14.0  # C |alpha| / (mu_y F_z) where 1 - exp(-x) is within 1e-6 of 1


def slip_limit(vehicle, fz):
    """Largest transient slip s = tan(alpha') of the tire lag: the angle at which the lateral
    force is within 1e-6 of mu_y F_z (and the aligning moment has decayed with C_1 alpha),
    capped at 1.5 rad. Beyond it the tire slides and its deflection stops growing (by 1.5
    times this slip); steady states beyond it change by under 1e-6 of the lateral force."""
    angle = np.minimum(SLIP_SATURATION * vehicle.mu_y_max * fz / vehicle.cornering_stiffness, 1.5)
    return np.tan(angle)


def _relaxed_rates(
    vehicle,
    state,
    slip,
    vl,
    vt,
    c,
    s,
    drive,
    fz,
    weight_down,
    interaction,
    relaxation_length,
    damping,
):
    """Body rates and slip rates of the lagged tire model, from precomputed wheel velocities."""
    slip_rate = (vt - np.abs(vl) * slip) / relaxation_length  # sigma ds/dt = v_t - |v_l| s
    # a sliding tire's deflection stops growing where its force has saturated: outward slip
    # rates fade smoothly, (1 - x^2)^2, from the slip limit to 1.5 times it
    limit = slip_limit(vehicle, fz)
    x = np.minimum(np.maximum((np.abs(slip) - limit) / (0.5 * limit), 0.0), 1.0)
    fade = (1.0 - x * x) ** 2
    slip_rate = np.where(slip * slip_rate > 0.0, slip_rate * fade, slip_rate)
    damping_force = -damping * relaxation_length * slip_rate  # vanishes in steady state
    fy, mz = _lateral(vehicle, np.arctan(slip), fz, drive, interaction, damping_force)
    return _body_rates(vehicle, state, drive, fy, mz, c, s, weight_down), slip_rate, fy, mz


def relaxed_derivatives(
    vehicle: VehicleParams,
    state,
    slip,
    steer,
    drive,
    slope=0.0,
    interaction: bool = True,
    relaxation_length: float = 0.1,
    damping=None,
):
    """Equations of motion (eq. 27) with a first-order tire lag (MODEL.md, integration notes).

    Each wheel carries a transient slip ``s = tan(alpha')`` obeying
    ``sigma ds/dt = v_t - |v_l| s``; its lateral force is ``F_y(atan s) - k_d sigma ds/dt``
    (then scaled by the friction ellipse) and its aligning moment ``M_z(atan s)``. In
    steady state ``s = v_t / |v_l|``, so ``atan s`` is the sideslip angle of eq. 26 and the
    damping vanishes: every steady state of :func:`derivatives` is one of this model. At
    standstill ``s`` integrates the lateral deflection, so the tire acts as a stiff spring
    rather than a singular slip angle, which keeps the low-speed equations well posed.
    While a tire slides its deflection stops growing past :func:`slip_limit` (where the
    lateral force has saturated to within 1e-6), and spring plus damping force never exceed
    the friction limit mu_y F_z.

    Args:
        state: ``[X, Y, psi, u, v, r]``, shape (..., 6).
        slip: transient slips s, shape (..., 2n).
        steer, drive, slope, interaction: as in :func:`derivatives`.
        relaxation_length: sigma (m), positive.
        damping: k_d (N s/m); default :func:`critical_lag_damping`.

    Returns:
        ``(d_state, d_slip)`` of shapes (..., 6) and (..., 2n).
    """
    state = _check_state(state)
    slip = _check_wheels("slip", slip, vehicle.n_wheels)
    steer = _check_wheels("steer", steer, vehicle.n_wheels)
    drive = _check_wheels("drive", drive, vehicle.n_wheels)
    if not (relaxation_length > 0.0 and math.isfinite(relaxation_length)):
        raise ValueError(f"relaxation_length must be positive, got {relaxation_length}")
    if damping is None:
        damping = critical_lag_damping(vehicle, relaxation_length)
    fz, weight_down = _slope_terms(vehicle, slope)
    vl, vt, c, s = _velocities(vehicle, state[..., 3], state[..., 4], state[..., 5], steer)
    rates, slip_rate, _, _ = _relaxed_rates(
        vehicle,
        state,
        slip,
        vl,
        vt,
        c,
        s,
        drive,
        fz,
        weight_down,
        interaction,
        relaxation_length,
        damping,
    )
    if not (np.isfinite(rates).all() and np.isfinite(slip_rate).all()):
        _nonfinite_input(state, steer, drive)
    return rates, np.broadcast_to(slip_rate, np.broadcast_shapes(slip_rate.shape, vl.shape))


def wheel_velocities(vehicle: VehicleParams, state, steer=0.0) -> tuple[np.ndarray, np.ndarray]:
    """Velocity of every wheel's contact centre in the wheel frame (eqs. 1, 2).

    Returns ``(v_l, v_t)``, each (..., 2n): along and across the wheel mid-plane (m/s).
    """
    state = _check_state(state)
    steer = _check_wheels("steer", steer, vehicle.n_wheels)
    vl, vt, _, _ = _velocities(vehicle, state[..., 3], state[..., 4], state[..., 5], steer)
    shape = np.broadcast_shapes(vl.shape, vt.shape)
    return np.broadcast_to(vl, shape).copy(), np.broadcast_to(vt, shape).copy()


def wheel_slip_angles(vehicle: VehicleParams, state, steer=0.0) -> np.ndarray:
    """Sideslip angle alpha of every wheel (rad), (..., 2n): atan2(v_t, |v_l|) (eqs. 26, 42).

    The absolute value keeps the lateral force opposed to lateral sliding when a wheel
    rolls backwards (MODEL.md).
    """
    vl, vt = wheel_velocities(vehicle, state, steer)
    return np.arctan2(vt, np.abs(vl))


def wheel_forces(
    vehicle: VehicleParams,
    state,
    steer,
    drive,
    slope=0.0,
    interaction: bool = True,
) -> WheelForces:
    """Per-wheel sideslip angle, forces and moment in the wheel frame (eq. 26, section 5.1)."""
    state = _check_state(state)
    steer = _check_wheels("steer", steer, vehicle.n_wheels)
    drive = _check_wheels("drive", drive, vehicle.n_wheels)
    fz, _ = _slope_terms(vehicle, slope)
    vl, vt = wheel_velocities(vehicle, state, steer)
    alpha = np.arctan2(vt, np.abs(vl))
    fy, mz = _lateral(vehicle, alpha, fz, drive, interaction)
    shape = alpha.shape
    return WheelForces(
        alpha=alpha,
        fx=np.broadcast_to(drive, shape).copy(),
        fy=fy,
        mz=mz,
        fz=np.broadcast_to(fz, shape).copy(),
        wheel_speed=vl,
        slip_speed=vt,
    )


def kinetic_energy(vehicle: VehicleParams, state) -> np.ndarray:
    """Kinetic energy (J): m (u^2 + v^2) / 2 + J_z r^2 / 2 (eq. 7)."""
    state = _check_state(state)
    u, v, r = state[..., 3], state[..., 4], state[..., 5]
    return 0.5 * vehicle.mass * (u * u + v * v) + 0.5 * vehicle.yaw_inertia * r * r
