"""Fixed-step integrators with substeps for any ``f(x, u)`` (batched over leading dimensions).

The environments integrate the rover with :func:`rk4` at a fixed substep inside each control
period, so a rollout is a deterministic function of its seed and actions. The three-stage
third-order methods (:func:`kutta3_step`, :func:`heun3_step`) are here for the comparison of
``python -m benchmarks.integrators``: accuracy against right-hand-side evaluations.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["rk4_step", "kutta3_step", "heun3_step", "rk4", "euler"]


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
