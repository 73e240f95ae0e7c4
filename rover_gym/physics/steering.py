"""Steering laws (Genta 2010, sections 2.1, 5.1.2 and 4.1).

- :func:`ackermann_angles`: the steering angle of every wheel from the two control angles
  delta_1 (front) and delta_n (rear) of the equivalent monotrack vehicle (eq. 6).
- :func:`min_radius_angle` / :func:`min_radius_steer`: minimum-radius steering
  delta_n = -delta_1 for a kinematic radius R (eq. 34).
- :func:`slip_drive_forces`: the slip-steering force split F_x -/+ dF_x (eq. 44).

Signs (docs/model.md): positive angles steer to the left; a positive radius is a left turn
(counter-clockwise), a negative one a right turn, ``inf`` a straight line.

Eqs. 6 and 44 are written once, as the compiled scalar functions :func:`ackermann_angle`
and :func:`slip_wheel_force` that the env kernel calls; the batched functions map them.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .. import _jit
from .._jit import JIT_OPTIONS
from .._vmath import at
from .vehicles import VehicleParams

__all__ = [
    "ackermann_angle",
    "slip_wheel_force",
    "ackermann_angles",
    "min_radius_angle",
    "min_radius_steer",
    "kinematic_radius",
    "slip_drive_forces",
    "linear_steer_gains",
    "control_steer",
    "kinematic_control_angle",
    "STEER_MODES",
    "STEERINGS",
]


def _finite(name: str, value) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return arr


@njit(**JIT_OPTIONS)
def ackermann_angle(x, y, a, b, wheelbase, tan_front, tan_rear):
    """Steering angle (rad) of the wheel at (x, y) by eq. 6, in (-pi/2, pi/2], from the
    tangents of the control angles delta_1 and delta_n (compiled scalar form; a, b: the
    distances of G from the front and rear axles, m)."""
    num = (b + x) * tan_front + (a - x) * tan_rear  # eq. 6
    den = wheelbase - y * (tan_front - tan_rear)  # eq. 6: y = +t/2 left
    angle = math.atan2(num, den)
    # atan of the ratio, without dividing by a vanishing denominator
    if angle > math.pi / 2:
        angle -= math.pi
    if angle <= -math.pi / 2:
        angle += math.pi
    return angle


@njit(**JIT_OPTIONS)
def slip_wheel_force(fx, dfx, side):
    """Drive force (N) of one wheel under slip steering (eq. 44): F_x - dF_x on the left
    (``side`` = -1), F_x + dF_x on the right (``side`` = +1)."""
    return fx + side * dfx


@njit(**JIT_OPTIONS)
def _ackermann_loop(wheel_x, wheel_y, a, b, wheelbase, delta_front, delta_rear, out):
    for i in range(out.shape[0]):
        tan_front, tan_rear = math.tan(at(delta_front, i)), math.tan(at(delta_rear, i))
        for w in range(wheel_x.size):
            out[i, w] = ackermann_angle(
                wheel_x[w], wheel_y[w], a, b, wheelbase, tan_front, tan_rear
            )


@njit(**JIT_OPTIONS)
def _slip_loop(side, fx, dfx, out):
    for i in range(out.shape[0]):
        for w in range(side.size):
            out[i, w] = slip_wheel_force(at(fx, i), at(dfx, i), side[w])


def ackermann_angles(vehicle: VehicleParams, delta_front, delta_rear) -> np.ndarray:
    """Ackermann steering angle of every wheel (rad), shape (..., 2n), axle by axle, left
    before right (eq. 6).

        tan(delta_ij) = ((b + x_i) tan(delta_1) + (a - x_i) tan(delta_n))
                        / (l -/+ (t_i/2) (tan(delta_1) - tan(delta_n)))   (minus: left wheel)

    With these angles the normal to every wheel's mid-plane passes through the kinematic
    instantaneous centre, so every wheel rolls with zero sideslip in the kinematic limit.
    Angles are returned in (-pi/2, pi/2] (the wheel may roll backwards beyond 90 degrees).

    Args:
        delta_front: delta_1, the front control angle (rad), |delta_1| < pi/2.
        delta_rear: delta_n, the rear control angle (rad), |delta_n| < pi/2.
    """
    d1 = _finite("delta_front", delta_front)
    dn = _finite("delta_rear", delta_rear)
    if np.any(np.abs(d1) >= np.pi / 2) or np.any(np.abs(dn) >= np.pi / 2):
        raise ValueError("control angles must lie in (-pi/2, pi/2) rad")
    shape, (d1, dn) = _jit.flat_broadcast(d1, dn)
    out = np.empty((math.prod(shape), vehicle.n_wheels))
    _ackermann_loop(
        vehicle.wheel_x, vehicle.wheel_y, vehicle.a, vehicle.b, vehicle.wheelbase, d1, dn, out
    )
    return out.reshape(*shape, vehicle.n_wheels)


def min_radius_angle(vehicle: VehicleParams, radius) -> np.ndarray:
    """Front control angle delta_1 (rad) of minimum-radius steering for radius R (eq. 34).

        tan(delta_1) = l / sqrt(4 R^2 - (b - a)^2),   delta_n = -delta_1

    ``radius`` (m) is signed (positive: left turn); ``inf`` gives 0. |R| must exceed
    |b - a| / 2 for the centre of the turn to lie beside the vehicle.
    """
    radius = np.asarray(radius, dtype=float)
    if np.any(np.isnan(radius)):
        raise ValueError("radius must not be NaN")
    if np.any(2.0 * np.abs(radius) <= abs(vehicle.b - vehicle.a)):
        raise ValueError(
            f"|radius| must exceed |b - a|/2 = {abs(vehicle.b - vehicle.a) / 2:.4g} m, got {radius}"
        )
    with np.errstate(invalid="ignore"):
        root = np.sqrt(4.0 * radius**2 - (vehicle.b - vehicle.a) ** 2)
    return np.sign(radius) * np.arctan(vehicle.wheelbase / root)  # eq. 34


def min_radius_steer(vehicle: VehicleParams, radius) -> np.ndarray:
    """Per-wheel Ackermann angles (rad), shape (..., 2n), of minimum-radius steering (eq. 34, 6)."""
    delta = min_radius_angle(vehicle, radius)
    return ackermann_angles(vehicle, delta, -delta)


STEERINGS = ("slip", "conventional")  # the two steering modes of the envs and controllers
STEER_MODES = ("ackermann", "two_angle", "front")  # the conventional envs' steering laws


def control_steer(vehicle: VehicleParams, delta, steer_mode: str = "ackermann") -> np.ndarray:
    """Per-wheel angles (rad), shape (..., 2n), for one control angle delta_1 (rad) as the
    conventional-steering envs apply it: ``"ackermann"`` and ``"two_angle"`` (with its two
    angles opposite) the minimum-radius law delta_n = -delta_1 (eqs. 34, 6), ``"front"`` the
    front axle's wheels at eq. 6 with delta_n = 0 and the other axles unsteered."""
    if steer_mode not in STEER_MODES:
        raise ValueError(f"steer_mode must be one of {STEER_MODES}, got {steer_mode!r}")
    delta = np.asarray(delta, dtype=float)
    if steer_mode != "front":
        return ackermann_angles(vehicle, delta, -delta)
    angles = ackermann_angles(vehicle, delta, np.zeros_like(delta))
    angles[..., 2:] = 0.0
    return angles


def kinematic_control_angle(vehicle: VehicleParams, curvature, steer_mode: str = "ackermann"):
    """Control angle delta_1 (rad) that the kinematic model needs for a path curvature
    (1/m, signed) of G under ``steer_mode`` (see :func:`control_steer`).

    Minimum-radius law (eq. 34 with R = 1/k): tan(delta_1) = l |k| / sqrt(4 - (b - a)^2 k^2);
    front-axle steering (eq. 19 with delta_n = 0): tan(delta_1) = l |k| / sqrt(1 - b^2 k^2).
    Beyond the kinematic limit of the law the root is held at 1e-9 (delta_1 near 90 deg).
    """
    if steer_mode not in STEER_MODES:
        raise ValueError(f"steer_mode must be one of {STEER_MODES}, got {steer_mode!r}")
    k = _finite("curvature", curvature)
    if steer_mode == "front":
        root = np.sqrt(np.maximum(1.0 - (vehicle.b * k) ** 2, 1e-9))
    else:
        root = np.sqrt(np.maximum(4.0 - ((vehicle.b - vehicle.a) * k) ** 2, 1e-9))
    out = np.sign(k) * np.arctan(vehicle.wheelbase * np.abs(k) / root)
    return float(out) if out.ndim == 0 else out


def kinematic_radius(vehicle: VehicleParams, delta_front, delta_rear) -> np.ndarray:
    """Kinematic radius R of the path of G (m, signed) for control angles delta_1, delta_n (eq. 19).

    R = sqrt(l^2 + (b tan(delta_1) + a tan(delta_n))^2) / (tan(delta_1) - tan(delta_n))
    """
    t1 = np.tan(_finite("delta_front", delta_front))
    tn = np.tan(_finite("delta_rear", delta_rear))
    lateral = vehicle.b * t1 + vehicle.a * tn
    with np.errstate(divide="ignore"):
        return np.sqrt(vehicle.wheelbase**2 + lateral**2) / (t1 - tn)  # eq. 19


def slip_drive_forces(vehicle: VehicleParams, fx, dfx) -> np.ndarray:
    """Per-wheel drive forces (N), shape (..., 2n), of slip steering (eq. 44).

    Left wheels get ``F_x - dF_x`` and right wheels ``F_x + dF_x``, so the control yaw
    moment is ``dF_x * sum(t_i)`` and a positive dF_x turns left.

    Args:
        fx: mean drive force F_x per wheel (N).
        dfx: differential force dF_x per wheel (N).
    """
    shape, (fx, dfx) = _jit.flat_broadcast(_finite("fx", fx), _finite("dfx", dfx))
    out = np.empty((math.prod(shape), vehicle.n_wheels))
    _slip_loop(vehicle.wheel_side, fx, dfx, out)
    return out.reshape(*shape, vehicle.n_wheels)


def linear_steer_gains(vehicle: VehicleParams) -> np.ndarray:
    """Coefficients K_i linking each axle's steering angle to delta_1 under the linearized
    minimum-radius law (eq. 23 with delta_n = -delta_1): K_i = (b - a + 2 x_i) / l.

    K_1 = 1 at the front axle, K_n = -1 at the rear; an axle at x = (a - b)/2 does not steer.
    """
    x = np.asarray(vehicle.axle_x)
    return (vehicle.b - vehicle.a + 2.0 * x) / vehicle.wheelbase


@njit(cache=True)
def _compiled_fingerprint():
    return _jit.FINGERPRINT


_jit.check_cache(globals(), _compiled_fingerprint)
