"""Linearized handling model and its gains (Genta 2010, sections 2.4, 3.2, 3.3, 4.3).

Small angles and V >> r t/2: every wheel of axle i has the sideslip angle (eq. 30)
``alpha_i = beta + x_i r / V - K_i delta``, axle cornering stiffness C_i = 2C and axle
aligning stiffness M_a,i = 2 C M_0 / (mu_y F_z). The derivatives of stability (eq. 32):

    Y_beta = -sum(C_i)              Y_r = -(1/V) sum(x_i C_i)         Y_delta = sum(K_i C_i)
    N_beta = sum(M_a,i - x_i C_i)   N_r = (1/V) sum(x_i M_a,i - x_i^2 C_i)
    N_delta = sum(K_i (x_i C_i - M_a,i))

enter the lateral-yaw equations (eq. 31)

    m V (dbeta/dt + r) = Y_beta beta + Y_r r + Y_delta delta + F_ye
    J_z dr/dt          = N_beta beta + N_r r + N_delta delta + M_ze

Slip steering (section 4.3) has delta = 0 and the control yaw moment M_ze = dF_x sum(t_i).
The steady-state gains (eqs. 39, 40, 49) solve the 2x2 system with d/dt = 0; with
D = Y_beta N_r - N_beta (Y_r - m V):

    1/(R delta)            = (N_beta Y_delta - Y_beta N_delta) / (V D)   (eq. 39)
    beta/delta             = ((Y_r - m V) N_delta - N_r Y_delta) / D      (eq. 40)
    1/(R sum(t_i) dF_x)    = -Y_beta / (V D)                             (eq. 49)
    beta/(sum(t_i) dF_x)   = (Y_r - m V) / D                             (eq. 49)

(The seed text lost the signs; these follow from eq. 31 and reduce to 2/l, the kinematic
gain of minimum-radius steering, as V -> 0 without aligning moments.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .steering import linear_steer_gains
from .tires import aligning_stiffness
from .vehicles import VehicleParams

__all__ = ["LinearModel", "linear_model"]


@dataclass(frozen=True)
class LinearModel:
    """Derivatives of stability (eq. 32) at speed V and the gains built from them.

    Attributes are in SI units: Y_* in N (per rad of beta/delta, per rad/s of r times s),
    N_* in N m likewise. ``steer_gains`` are the K_i of each axle.
    """

    vehicle: VehicleParams
    speed: float
    steer_gains: tuple[float, ...]
    Y_beta: float
    Y_r: float
    Y_delta: float
    N_beta: float
    N_r: float
    N_delta: float

    @property
    def determinant(self) -> float:
        """D = Y_beta N_r - N_beta (Y_r - m V) of the steady-state system (sections 3.3, 4.3)."""
        m_v = self.vehicle.mass * self.speed
        return self.Y_beta * self.N_r - self.N_beta * (self.Y_r - m_v)

    @property
    def curvature_gain(self) -> float:
        """Trajectory curvature gain 1/(R delta) (1/(m rad)), eq. 39."""
        return (self.N_beta * self.Y_delta - self.Y_beta * self.N_delta) / (
            self.speed * self.determinant
        )

    @property
    def sideslip_gain(self) -> float:
        """Sideslip angle gain beta/delta (-), eq. 40."""
        m_v = self.vehicle.mass * self.speed
        return ((self.Y_r - m_v) * self.N_delta - self.N_r * self.Y_delta) / self.determinant

    @property
    def slip_curvature_gain(self) -> float:
        """Slip-steering curvature gain 1/(R sum(t_i) dF_x) (1/(m N m)), eq. 49."""
        return -self.Y_beta / (self.speed * self.determinant)

    @property
    def slip_sideslip_gain(self) -> float:
        """Slip-steering sideslip gain beta/(sum(t_i) dF_x) (1/(N m)), eq. 49."""
        return (self.Y_r - self.vehicle.mass * self.speed) / self.determinant

    def dfx_for_radius(self, radius: float) -> float:
        """Differential force dF_x (N) that the linear model says gives radius R (eq. 49)."""
        return 1.0 / (radius * sum(self.vehicle.track) * self.slip_curvature_gain)

    def steer_for_radius(self, radius: float) -> float:
        """Control angle delta (rad) that the linear model says gives radius R (eq. 39)."""
        return 1.0 / (radius * self.curvature_gain)

    def state_matrix(self) -> np.ndarray:
        """A of d[beta, r]/dt = A [beta, r] + B u, from eq. 31 (1/s)."""
        m_v = self.vehicle.mass * self.speed
        jz = self.vehicle.yaw_inertia
        return np.array(
            [
                [self.Y_beta / m_v, self.Y_r / m_v - 1.0],
                [self.N_beta / jz, self.N_r / jz],
            ]
        )

    def input_matrix(self, steering: str = "conventional") -> np.ndarray:
        """B of d[beta, r]/dt = A [beta, r] + B u (eq. 31): u = delta_1 (rad) for
        ``"conventional"``, u = dF_x (N, M_ze = dF_x sum(t_i), section 4.3) for ``"slip"``."""
        m_v = self.vehicle.mass * self.speed
        jz = self.vehicle.yaw_inertia
        if steering == "slip":
            return np.array([0.0, sum(self.vehicle.track) / jz])
        if steering == "conventional":
            return np.array([self.Y_delta / m_v, self.N_delta / jz])
        raise ValueError(f"steering must be 'slip' or 'conventional', got {steering!r}")

    def tracking_matrices(self, steering: str = "conventional") -> tuple[np.ndarray, np.ndarray]:
        """The lateral-yaw model (eq. 31) with the path errors and an integral, linearized
        about straight running along the path: states ``[beta, r, e, e_psi, z]``,

            de/dt = V (e_psi + beta),   de_psi/dt = r - V k,   dz/dt = e

        with the cross-track error e (m, positive left of the path), the heading error
        e_psi = psi - path heading (rad) and z the integral of e (m s). Returns (A (5, 5),
        B (5,)) of dx/dt = A x + B u (u as :meth:`input_matrix`); about a curve of
        curvature k the same holds for the deviations from its steady state.
        """
        a = np.zeros((5, 5))
        a[:2, :2] = self.state_matrix()
        a[2, 0] = a[2, 3] = self.speed
        a[3, 1] = 1.0
        a[4, 2] = 1.0
        b = np.zeros(5)
        b[:2] = self.input_matrix(steering)
        return a, b

    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of :meth:`state_matrix` (1/s); stable when all real parts are negative."""
        return np.linalg.eigvals(self.state_matrix())

    def critical_speed(self) -> float:
        """Speed (m/s) at which D vanishes (oversteering rover: N_beta < 0); inf otherwise."""
        v = self.vehicle
        num = self.Y_beta * self.N_r * self.speed - self.N_beta * self.Y_r * self.speed
        if self.N_beta >= 0.0:
            return math.inf
        return math.sqrt(num / (-v.mass * self.N_beta))


def linear_model(vehicle: VehicleParams, speed: float, steer_gains=None) -> LinearModel:
    """Derivatives of stability of the linearized model at speed V (eq. 32).

    Args:
        vehicle: the rover (flat ground, its wheel loads set the aligning stiffness).
        speed: V (m/s), positive.
        steer_gains: K_i per axle; default: the linearized minimum-radius law (eq. 23 with
            delta_n = -delta_1, :func:`rover_gym.physics.steering.linear_steer_gains`).
    """
    speed = float(speed)
    if not math.isfinite(speed) or speed <= 0.0:
        raise ValueError(f"speed must be positive and finite, got {speed}")
    gains = linear_steer_gains(vehicle) if steer_gains is None else np.asarray(steer_gains, float)
    if gains.shape != (vehicle.n_axles,) or not np.all(np.isfinite(gains)):
        raise ValueError(f"steer_gains must be {vehicle.n_axles} finite numbers, got {steer_gains}")
    x = np.asarray(vehicle.axle_x)
    fz = vehicle.wheel_loads(0.0).reshape(vehicle.n_axles, 2)[:, 0]
    c_axle = np.full(vehicle.n_axles, 2.0 * vehicle.cornering_stiffness)
    m_axle = 2.0 * aligning_stiffness(
        fz, vehicle.mu_y_max, vehicle.cornering_stiffness, vehicle.aligning_m0
    )
    return LinearModel(
        vehicle=vehicle,
        speed=speed,
        steer_gains=tuple(float(k) for k in gains),
        Y_beta=float(-c_axle.sum()),  # eq. 32
        Y_r=float(-(x * c_axle).sum() / speed),
        Y_delta=float((gains * c_axle).sum()),
        N_beta=float((m_axle - x * c_axle).sum()),
        N_r=float((x * m_axle - x * x * c_axle).sum() / speed),
        N_delta=float((gains * (x * c_axle - m_axle)).sum()),
    )
