"""Kinematic (non-holonomic) steering model (Genta 2010, sections 2.1-2.3).

The wheels are constraints: the equivalent two-wheel monotrack vehicle has a front wheel at
x = a steered by delta_1 and a rear wheel at x = -b steered by delta_n, and their contact
velocities lie in their mid-planes (eq. 4), so (eq. 5)

    v = u (b tan(delta_1) + a tan(delta_n)) / l,     r = u (tan(delta_1) - tan(delta_n)) / l.

The Lagrange multipliers lambda_1, lambda_2 of eq. 15 are the guide forces of the
constraints at the two monotrack wheels, here defined as forces on the body along each
monotrack wheel's lateral axis (positive to its left). On a side slope they hold the
vehicle on its path, which the paper shows to be unphysical (section 2.3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .dynamics import wheel_force_sums
from .steering import ackermann_angles
from .vehicles import VehicleParams

__all__ = [
    "constraint_velocities",
    "kinematic_derivatives",
    "KinematicSteadyState",
    "kinematic_steady_state",
]


def _angles(delta_front, delta_rear):
    d1 = np.asarray(delta_front, dtype=float)
    dn = np.asarray(delta_rear, dtype=float)
    if not (np.all(np.isfinite(d1)) and np.all(np.isfinite(dn))):
        raise ValueError("steering angles must be finite")
    if np.any(np.abs(d1) >= np.pi / 2) or np.any(np.abs(dn) >= np.pi / 2):
        raise ValueError("control angles must lie in (-pi/2, pi/2) rad")
    return d1, dn


def constraint_velocities(vehicle: VehicleParams, u, delta_front, delta_rear):
    """Lateral velocity v and yaw rate r the constraints impose for forward speed u (eq. 5)."""
    d1, dn = _angles(delta_front, delta_rear)
    u = np.asarray(u, dtype=float)
    t1, tn = np.tan(d1), np.tan(dn)
    l = vehicle.wheelbase
    return u * (vehicle.b * t1 + vehicle.a * tn) / l, u * (t1 - tn) / l  # eq. 5


def kinematic_derivatives(
    vehicle: VehicleParams, state, delta_front, delta_rear, drive=0.0, slope=0.0
):
    """Equations of motion of the constrained rover (eq. 15) with constant control angles.

    Args:
        state: ``[X, Y, psi, u]`` of shape (..., 4): v and r follow from u (eq. 5).
        delta_front: control angle delta_1 (rad), scalar or (...).
        delta_rear: control angle delta_n (rad), scalar or (...).
        drive: drive force of every wheel along its mid-plane (N), scalar or (..., 2n); the
            wheels steer by the Ackermann law (eq. 6).
        slope: lateral slope of the ground (rad).

    Returns:
        ``(d_state, multipliers)``: d[X, Y, psi, u]/dt (..., 4) and the guide forces
        [lambda_1, lambda_2] (N) of eq. 15, shape (..., 2).
    """
    state = np.asarray(state, dtype=float)
    if state.ndim == 0 or state.shape[-1] != 4:
        raise ValueError(f"state must have shape (..., 4) [X, Y, psi, u], got {state.shape}")
    if not np.all(np.isfinite(state)):
        raise ValueError("state must be finite")
    slope = float(slope)
    if not math.isfinite(slope) or abs(slope) >= math.pi / 2:
        raise ValueError(f"slope must be a finite angle in (-pi/2, pi/2) rad, got {slope}")
    d1, dn = _angles(delta_front, delta_rear)
    drive = np.asarray(drive, dtype=float)
    if not np.all(np.isfinite(drive)):
        raise ValueError("drive must be finite")
    psi, u = state[..., 2], state[..., 3]
    kv, kr = constraint_velocities(vehicle, 1.0, d1, dn)
    v, r = u * kv, u * kr
    steer = ackermann_angles(vehicle, d1, dn)
    sums = wheel_force_sums(vehicle, steer, drive)  # eq. 27's drive-force terms
    force_x, force_y, moment = sums[..., 0], sums[..., 1], sums[..., 2]
    weight_down = vehicle.weight * math.sin(slope)
    m, jz, a, b = vehicle.mass, vehicle.yaw_inertia, vehicle.a, vehicle.b
    c1, s1, cn, sn = np.cos(d1), np.sin(d1), np.cos(dn), np.sin(dn)
    # Unknowns [du/dt, lambda_1, lambda_2] with dv/dt = kv du/dt, dr/dt = kr du/dt (eq. 15):
    #   m du/dt + s1 l1 + sn l2              = F_x + m v r - W sin(psi)
    #   m kv du/dt - c1 l1 - cn l2           = F_y - m u r - W cos(psi)
    #   J kr du/dt - a c1 l1 + b cn l2       = M
    shape = np.broadcast_shapes(np.shape(u), np.shape(kv), np.shape(force_x))
    mat = np.zeros(shape + (3, 3))
    mat[..., 0, 0] = m
    mat[..., 0, 1] = s1
    mat[..., 0, 2] = sn
    mat[..., 1, 0] = m * kv
    mat[..., 1, 1] = -c1
    mat[..., 1, 2] = -cn
    mat[..., 2, 0] = jz * kr
    mat[..., 2, 1] = -a * c1
    mat[..., 2, 2] = b * cn
    rhs = np.zeros(shape + (3,))
    rhs[..., 0] = force_x + m * v * r - weight_down * np.sin(psi)
    rhs[..., 1] = force_y - m * u * r - weight_down * np.cos(psi)
    rhs[..., 2] = moment
    sol = np.linalg.solve(mat, rhs[..., None])[..., 0]
    d_state = np.stack(
        [
            u * np.cos(psi) - v * np.sin(psi),  # eq. 16
            u * np.sin(psi) + v * np.cos(psi),
            np.broadcast_to(r, shape),
            sol[..., 0],
        ],
        axis=-1,
    )
    return d_state, sol[..., 1:]


@dataclass(frozen=True)
class KinematicSteadyState:
    """Kinematic steady state (eqs. 17-20): velocities, radius and the forces that hold it.

    Attributes:
        u, v, r: body velocities (m/s, m/s, rad/s), eqs. 17-18.
        beta: vehicle sideslip angle atan2(v, u) (rad).
        radius: R = V / r (m, signed, inf when straight), eq. 19.
        steer: Ackermann angles of every wheel (rad), eq. 6.
        fx: equal drive force of every wheel (N) that keeps the speed, eq. 20.
        multipliers: guide forces [lambda_1, lambda_2] (N), eq. 20.
    """

    speed: float
    u: float
    v: float
    r: float
    beta: float
    radius: float
    steer: np.ndarray
    fx: float
    multipliers: np.ndarray


def kinematic_steady_state(
    vehicle: VehicleParams,
    delta_front: float,
    delta_rear: float,
    speed: float,
    slope: float = 0.0,
    heading: float = 0.0,
) -> KinematicSteadyState:
    """Kinematic steady state at speed V for control angles delta_1, delta_n (eqs. 17-20).

    With S = sqrt(l^2 + (b tan(delta_1) + a tan(delta_n))^2):
    u = V l / S,  v = V (b tan(delta_1) + a tan(delta_n)) / S,
    r = V (tan(delta_1) - tan(delta_n)) / S.
    Eq. 20 (equal drive forces) then gives F_x and the guide forces; on a slope they hold
    for the instant the heading is ``heading`` (rad).
    """
    speed = float(speed)
    if not math.isfinite(speed) or speed < 0.0:
        raise ValueError(f"speed must be finite and non-negative, got {speed}")
    d1, dn = (float(d) for d in _angles(delta_front, delta_rear))
    t1, tn = math.tan(d1), math.tan(dn)
    l = vehicle.wheelbase
    lateral = vehicle.b * t1 + vehicle.a * tn
    norm = math.hypot(l, lateral)
    u = speed * l / norm  # eq. 17
    v = speed * lateral / norm  # eq. 17
    r = speed * (t1 - tn) / norm  # eq. 18
    radius = speed / r if r != 0.0 else math.inf  # eq. 19
    steer = ackermann_angles(vehicle, d1, dn)
    unit = wheel_force_sums(vehicle, steer, 1.0)  # eq. 27's terms of a unit drive force
    weight_down = vehicle.weight * math.sin(float(slope))
    m = vehicle.mass
    # eq. 20, unknowns [F_x, lambda_1, lambda_2]
    mat = np.array(
        [
            [unit[0], -math.sin(d1), -math.sin(dn)],
            [unit[1], math.cos(d1), math.cos(dn)],
            [unit[2], vehicle.a * math.cos(d1), -vehicle.b * math.cos(dn)],
        ]
    )
    rhs = np.array(
        [
            -m * v * r + weight_down * math.sin(heading),
            m * u * r + weight_down * math.cos(heading),
            0.0,
        ]
    )
    fx, lam1, lam2 = np.linalg.solve(mat, rhs)
    return KinematicSteadyState(
        speed=speed,
        u=u,
        v=v,
        r=r,
        beta=math.atan2(v, u),
        radius=radius,
        steer=steer,
        fx=float(fx),
        multipliers=np.array([lam1, lam2]),
    )
