"""Fixed-step integrators with substeps for any ``f(x, u)`` (batched over leading dimensions).

The environments integrate the rover with :func:`rk4` at a fixed substep inside each control
period, so a rollout is a deterministic function of its seed and actions. The three-stage
third-order methods (:func:`kutta3_step`, :func:`heun3_step`) and the linearly implicit,
L-stable Rosenbrock methods (:func:`ros2_step`, :func:`rosenbrock_step` with
:data:`ROS34PW2`), which stay stable however stiff the tire lag, are here for the
comparison of ``python -m benchmarks.integrators``: accuracy against right-hand-side
evaluations and stability at the top wheel speed.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = [
    "rk4_step",
    "kutta3_step",
    "heun3_step",
    "ros2_step",
    "dense_w_solve",
    "rosenbrock_step",
    "ROS2",
    "ROS34PW2",
    "RosenbrockTableau",
    "rk4",
    "euler",
]


def rk4_step(f: Callable, x: np.ndarray, u, dt: float) -> np.ndarray:
    """One classical Runge-Kutta step of dx/dt = f(x, u) with u held over the step."""
    k1 = f(x, u)
    k2 = f(x + (0.5 * dt) * k1, u)
    k3 = f(x + (0.5 * dt) * k2, u)
    k4 = f(x + dt * k3, u)
    return x + (dt / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)


def kutta3_step(f: Callable, x: np.ndarray, u, dt: float) -> np.ndarray:
    """One step of Kutta's third-order method (three evaluations of f)."""
    k1 = f(x, u)
    k2 = f(x + (0.5 * dt) * k1, u)
    k3 = f(x + dt * (2.0 * k2 - k1), u)
    return x + (dt / 6.0) * (k1 + 4.0 * k2 + k3)


def heun3_step(f: Callable, x: np.ndarray, u, dt: float) -> np.ndarray:
    """One step of Heun's third-order method (three evaluations of f)."""
    k1 = f(x, u)
    k2 = f(x + (dt / 3.0) * k1, u)
    k3 = f(x + (2.0 * dt / 3.0) * k2, u)
    return x + (0.25 * dt) * (k1 + 3.0 * k3)


class RosenbrockTableau:
    """A Rosenbrock (W-)method given as (gamma_ij including the diagonal gamma, alpha_ij,
    b_i) of the form (I - gamma dt W) k_i = dt f(x + sum_j alpha_ij k_j) + dt W sum_j
    gamma_ij k_j, x+ = x + sum_i b_i k_i, stored transformed (u_i = sum_j gamma_ij k_j) so
    that a step needs no products with W:

        (I - gamma dt W) u_i = gamma dt f(x + sum_j a_ij u_j) + gamma sum_j c_ij u_j,
        x+ = x + sum_i m_i u_i,

    a = alpha Gamma^-1, c = diag(1/gamma) - Gamma^-1, m = b Gamma^-1."""

    def __init__(self, name: str, order: int, gamma, alpha, b):
        g, al, b = (np.asarray(v, dtype=float) for v in (gamma, alpha, b))
        inverse = np.linalg.inv(g)
        self.name, self.order, self.stages = name, int(order), len(b)
        self.gamma = float(g[0, 0])
        if not np.allclose(np.diag(g), self.gamma):
            raise ValueError("the tableau's diagonal gamma_ii must be one value")
        self.a = al @ inverse
        self.c = np.diag(1.0 / np.diag(g)) - inverse
        self.m = b @ inverse


# Verwer et al.'s ROS2: two stages, order 2 for any W, L-stable with gamma = 1 + 1/sqrt(2)
_G2 = 1.0 + 1.0 / np.sqrt(2.0)
ROS2 = RosenbrockTableau(
    "ros2", 2, gamma=[[_G2, 0.0], [-2.0 * _G2, _G2]], alpha=[[0.0, 0.0], [1.0, 0.0]],
    b=[0.5, 0.5],
)  # fmt: skip

# Rang & Angermann's ROS34PW2: four stages, order 3 for any W (a W-method), L-stable,
# stiffly accurate
ROS34PW2 = RosenbrockTableau(
    "ros34pw2", 3,
    gamma=[
        [0.43586652150845900, 0.0, 0.0, 0.0],
        [-0.87173304301691801, 0.43586652150845900, 0.0, 0.0],
        [-0.90338057013044082, 0.054180672388095326, 0.43586652150845900, 0.0],
        [0.24212380706095346, -1.2232505839045147, 0.54526025533510214, 0.43586652150845900],
    ],
    alpha=[
        [0.0, 0.0, 0.0, 0.0],
        [0.87173304301691801, 0.0, 0.0, 0.0],
        [0.84457060015369423, -0.11299064236484185, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
    ],
    b=[0.24212380706095346, -1.2232505839045147, 1.5452602553351020, 0.43586652150845900],
)  # fmt: skip


def rosenbrock_step(
    f: Callable, w_solve: Callable, x: np.ndarray, u, dt: float, tableau=ROS34PW2
) -> np.ndarray:
    """One step of a Rosenbrock (W-)method ``tableau`` (:class:`RosenbrockTableau`): one
    evaluation of f per stage, one factorisation. ``w_solve(x, u, c, b)`` returns k solving
    (I - c W(x, u)) k = b (batched like x); W needs only to hold the stiff part of the
    Jacobian (where it is 0 the method is explicit)."""
    t = tableau
    c = t.gamma * dt
    stages = []
    for i in range(t.stages):
        xi = x
        rhs = 0.0
        for j, uj in enumerate(stages):
            xi = xi + t.a[i, j] * uj
            rhs = rhs + (t.gamma * t.c[i, j]) * uj
        stages.append(w_solve(x, u, c, c * f(xi, u) + rhs))
    out = x
    for i, ui in enumerate(stages):
        out = out + t.m[i] * ui
    return out


def ros2_step(f: Callable, w_solve: Callable, x: np.ndarray, u, dt: float) -> np.ndarray:
    """One step of ROS2 (:data:`ROS2`, by :func:`rosenbrock_step`):

        (I - gamma dt W) k1 = f(x)
        (I - gamma dt W) k2 = f(x + dt k1) - 2 k1
        x+ = x + dt (3 k1 + k2) / 2,     gamma = 1 + 1/sqrt(2);

    with W = 0 it is Heun's explicit second-order method. Two evaluations of f."""
    return rosenbrock_step(f, w_solve, x, u, dt, ROS2)


def dense_w_solve(jacobian: Callable) -> Callable:
    """A ``w_solve`` for :func:`rosenbrock_step` from ``jacobian(x, u)`` (..., d, d), by dense
    LU (numpy.linalg.solve)."""

    def solve(x, u, c, b):
        jac = np.asarray(jacobian(x, u), dtype=float)
        eye = np.eye(jac.shape[-1])
        return np.linalg.solve(eye - c * jac, b[..., None])[..., 0]

    return solve


def rk4(f: Callable, x: np.ndarray, u, dt: float, substeps: int = 1) -> np.ndarray:
    """Integrate over ``dt`` with ``substeps`` equal RK4 steps, u held constant."""
    if substeps < 1:
        raise ValueError(f"substeps must be >= 1, got {substeps}")
    h = dt / substeps
    for _ in range(substeps):
        x = rk4_step(f, x, u, h)
    return x


def euler(f: Callable, x: np.ndarray, u, dt: float, substeps: int = 1) -> np.ndarray:
    """Explicit Euler with substeps (first order; for comparison in tests only)."""
    if substeps < 1:
        raise ValueError(f"substeps must be >= 1, got {substeps}")
    h = dt / substeps
    for _ in range(substeps):
        x = x + h * f(x, u)
    return x
