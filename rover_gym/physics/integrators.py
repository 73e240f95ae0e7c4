"""Fixed-step integrators with substeps for any ``f(x, u)`` (batched over leading dimensions).

The environments integrate the rover with :func:`rk4` at a fixed substep inside each control
period, so a rollout is a deterministic function of its seed and actions. The three-stage
third-order methods (:func:`kutta3_step`, :func:`heun3_step`) and the linearly implicit,
L-stable Rosenbrock methods (:func:`ros2_step`, :func:`rosenbrock_step` with
:data:`ROS34PW2`), which stay stable however stiff the tire lag, are here for the
comparison of ``python -m benchmarks.integrators``: accuracy against right-hand-side
evaluations and stability at the top wheel speed.

:func:`etdrk4_step` is Cox and Matthews' exponential fourth-order Runge-Kutta method for a
right-hand side with a stiff diagonal linear part (the tire lag's relaxation of each slip,
ds/dt = -|v_l| s / sigma + ...), which it takes exactly: stable at any step for that part.
The environments offer it as ``integrator="etdrk4"``.

The stage formulas of both (:func:`rk4_stage`, :func:`rk4_update`, :func:`etd_stage`,
:func:`etd_third_stage`, :func:`etd_update`) and the exponential weights
(:func:`etd_weights`) are compiled scalar functions: the environments' kernel inlines them
in its loops over the rovers, and the steps here apply the same functions to arrays.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numba import njit

from .. import _jit
from .._jit import JIT_OPTIONS
from .._vmath import exp, expm1

__all__ = [
    "rk4_step",
    "rk4_stage",
    "rk4_update",
    "lag_substeps",
    "kutta3_step",
    "heun3_step",
    "ros2_step",
    "dense_w_solve",
    "rosenbrock_step",
    "ROS2",
    "ROS34PW2",
    "RosenbrockTableau",
    "etdrk4_step",
    "etd_weights",
    "etd_stage",
    "etd_third_stage",
    "etd_update",
    "phi_functions",
    "rk4",
    "euler",
]


# The stage formulas of RK4 and of the exponential RK4, written once: compiled scalar
# functions that the environments' kernel inlines in its loops over the rovers, and whose
# Python functions the steps here apply to arrays.


@njit(**JIT_OPTIONS, inline="always")
def rk4_stage(x, weight, k):
    """The input of an RK4 stage, x + weight k (weight h/2, h/2, h after k1, k2, k3)."""
    return x + weight * k


@njit(**JIT_OPTIONS, inline="always")
def lag_substeps(speed, period, relaxation_length, bound):
    """The substeps (a real number: round it up) that an explicit method needs over
    ``period`` (s) to keep a first-order tire lag stable at contact speed ``speed`` (m/s):
    the lag's rate is speed / relaxation_length, and a substep h is stable while
    speed h / relaxation_length <= ``bound`` (the method's stability interval on the
    negative real axis, as the env's ``LAG_STEP`` gives it for RK4)."""
    return speed * period / (bound * relaxation_length)


@njit(**JIT_OPTIONS, inline="always")
def rk4_update(x, sixth, k1, k2, k3, k4):
    """The end of an RK4 step of length h, x + (h/6) (k1 + 2 (k2 + k3) + k4) (``sixth`` =
    h/6)."""
    return x + sixth * (k1 + 2.0 * (k2 + k3) + k4)


def rk4_step(f: Callable, x: np.ndarray, u, dt: float) -> np.ndarray:
    """One classical Runge-Kutta step of dx/dt = f(x, u) with u held over the step."""
    stage, update = _jit.python_function(rk4_stage), _jit.python_function(rk4_update)
    k1 = f(x, u)
    k2 = f(stage(x, 0.5 * dt, k1), u)
    k3 = f(stage(x, 0.5 * dt, k2), u)
    k4 = f(stage(x, dt, k3), u)
    return update(x, dt / 6.0, k1, k2, k3, k4)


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


# 1/(j + 3)!, j = 0 .. 15: the Taylor coefficients of phi_3 (the next one, 1/19!, is 8e-18,
# below 1e-16 phi_3(0) = 1/6 for |z| <= 1)
_PHI3_TAYLOR = tuple(1.0 / float(np.prod(np.arange(1, j + 4, dtype=float))) for j in range(16))


@njit(**JIT_OPTIONS, inline="always")
def phi_functions(z):
    """``(phi_1, phi_2, phi_3)`` of z <= 0, the functions of exponential integrators,
    phi_k(z) = sum_j z^j / (j + k)! (phi_1 = (e^z - 1) / z, phi_(k+1) = (phi_k - 1/k!) / z,
    all 1/k! at 0): for |z| <= 1 from phi_3's Taylor series by phi_k = 1/k! + z phi_(k+1),
    beyond from expm1 by the recurrence (tests: within 5 double epsilons of a 60-digit
    evaluation from 1e-12 to 1e3). Branch-free (both, then a select), so loops over z
    compile to SIMD code."""
    series = 0.0
    for j in range(len(_PHI3_TAYLOR) - 1, -1, -1):
        series = series * z + _PHI3_TAYLOR[j]
    near = abs(z) <= 1.0
    zb = -1.0 if near else z  # the recurrence's argument, kept off 0 where it is not used
    p1b = expm1(zb) / zb
    p2b = (p1b - 1.0) / zb
    p3b = (p2b - 0.5) / zb
    p3 = series if near else p3b
    p2 = 0.5 + z * series if near else p2b
    p1 = 1.0 + z * (0.5 + z * series) if near else p1b
    return p1, p2, p3


@njit(**JIT_OPTIONS, inline="always")
def etd_weights(z, h):
    """The weights of one :func:`etdrk4_step` of length h for a component with the linear
    part lambda, z = h lambda <= 0: ``(e^(z/2), e^z, P, B1, B2, B4)``, P = (h/2)
    phi_1(z/2), B1 = h (phi_1 - 3 phi_2 + 4 phi_3), B2 = h (2 phi_2 - 4 phi_3) (of each of
    the two middle stages), B4 = h (4 phi_3 - phi_2), the phi at z. At z = 0: 1, 1, h/2,
    h/6, h/3, h/6, RK4's."""
    half = exp(0.5 * z)
    p_half = phi_functions(0.5 * z)[0]
    p1, p2, p3 = phi_functions(z)
    return (half, half * half, 0.5 * h * p_half, h * (p1 - 3.0 * p2 + 4.0 * p3),
            h * (2.0 * p2 - 4.0 * p3), h * (4.0 * p3 - p2))  # fmt: skip


@njit(**JIT_OPTIONS, inline="always")
def etd_stage(half, x, p, n):
    """The input of the exponential RK4's second or third stage, e^(hL/2) x + P N (``half``
    = e^(hL/2) and P of :func:`etd_weights`, N of the stage before)."""
    return half * x + p * n


@njit(**JIT_OPTIONS, inline="always")
def etd_third_stage(half, a, p, n_b, n_x):
    """The input of the exponential RK4's last stage, e^(hL/2) a + P (2 N(b) - N(x))."""
    return half * a + p * (2.0 * n_b - n_x)


@njit(**JIT_OPTIONS, inline="always")
def etd_update(full, x, b1, b2, b4, n_x, n_a, n_b, n_c):
    """The end of an exponential RK4 step, e^(hL) x + B1 N(x) + B2 (N(a) + N(b)) + B4
    N(c) (weights of :func:`etd_weights`)."""
    return full * x + b1 * n_x + b2 * (n_a + n_b) + b4 * n_c


@njit(**JIT_OPTIONS)
def _etd_weights_loop(z, h, out):
    for i in range(z.size):
        w = etd_weights(z[i], h)
        for k in range(6):
            out[k, i] = w[k]


def etdrk4_step(f: Callable, rates: Callable, x: np.ndarray, u, dt: float) -> np.ndarray:
    """One step of Cox and Matthews' exponential fourth-order Runge-Kutta method (ETDRK4)
    of dx/dt = L x + N(x, u), N = f - L x, for L the diagonal ``rates(x, u)`` (<= 0, like
    x; 0 where a component has none) frozen over the step, u held:

        a = e^(hL/2) x + P N(x),   b = e^(hL/2) x + P N(a),
        c = e^(hL/2) a + P (2 N(b) - N(x)),
        x+ = e^(hL) x + B1 N(x) + B2 (N(a) + N(b)) + B4 N(c)

    with the weights of :func:`etd_weights`. The linear part is integrated exactly, so the
    step is stable however large -h L; a component whose L is 0 takes RK4's formulas (the
    same method there, to rounding: the environments' kernel does the same); a fixed point
    of f is one of the step. Four evaluations of f."""
    x = np.asarray(x, dtype=float)
    lin = np.asarray(rates(x, u), dtype=float) * np.ones_like(x)
    weights = np.empty((6, x.size))
    _etd_weights_loop(np.ascontiguousarray(lin * dt).reshape(-1), float(dt), weights)
    half, full, p, b1, b2, b4 = (w.reshape(x.shape) for w in weights)
    stiff = lin != 0.0

    rk_stage, rk_update = _jit.python_function(rk4_stage), _jit.python_function(rk4_update)
    stage, third = _jit.python_function(etd_stage), _jit.python_function(etd_third_stage)
    update = _jit.python_function(etd_update)

    def n(y):
        return f(y, u) - lin * y

    n0 = n(x)
    a = np.where(stiff, stage(half, x, p, n0), rk_stage(x, 0.5 * dt, n0))
    n1 = n(a)
    b = np.where(stiff, stage(half, x, p, n1), rk_stage(x, 0.5 * dt, n1))
    n2 = n(b)
    c = np.where(stiff, third(half, a, p, n2, n0), rk_stage(x, dt, n2))
    n3 = n(c)
    return np.where(
        stiff,
        update(full, x, b1, b2, b4, n0, n1, n2, n3),
        rk_update(x, dt / 6.0, n0, n1, n2, n3),
    )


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


@njit(cache=True)
def _compiled_fingerprint():
    return _jit.FINGERPRINT


_jit.check_cache(globals(), _compiled_fingerprint)
