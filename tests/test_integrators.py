"""Order and stability of the fixed-step integrators, against closed forms and solve_ivp."""

import numpy as np
import pytest

from rover_gym.physics import integrators

LAM = np.array([[-1.0, -2.0], [-0.5, 0.3]])  # a batch (2, 2) of scalar test equations


def _f(x, u):
    return u * x


def _error(step, n):
    # n equal steps over t = 1; exact x(1) = exp(lambda)
    x = np.ones_like(LAM)
    for _ in range(n):
        x = step(_f, x, LAM, 1.0 / n)
    return np.abs(x - np.exp(LAM)).max()


@pytest.mark.parametrize(
    "step, order",
    [(integrators.rk4_step, 4), (integrators.kutta3_step, 3), (integrators.heun3_step, 3)],
)
def test_error_falls_by_2_to_the_order_per_halving(step, order):
    ratio = _error(step, 20) / _error(step, 40)
    assert ratio == pytest.approx(2.0**order, rel=0.1)


def test_euler_is_first_order_and_substeps_split_the_interval():
    # euler(f, x, u, h) with one substep is one Euler step
    assert _error(integrators.euler, 20) / _error(integrators.euler, 40) == pytest.approx(
        2.0, rel=0.1
    )
    # rk4 with 4 substeps over dt = 1: on dx/dt = lambda x each RK4 step of h multiplies x
    # by its stability polynomial R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24, z = h lambda
    z = LAM / 4
    polynomial = 1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24
    got = integrators.rk4(_f, np.ones_like(LAM), LAM, 1.0, substeps=4)
    np.testing.assert_allclose(got, polynomial**4, rtol=1e-14)


def test_substeps_must_be_positive():
    with pytest.raises(ValueError, match="substeps"):
        integrators.rk4(_f, np.ones(1), -1.0, 1.0, substeps=0)
    with pytest.raises(ValueError, match="substeps"):
        integrators.euler(_f, np.ones(1), -1.0, 1.0, substeps=0)


# ---------------------------------------------------------------- linearly implicit methods


def _nonlinear(x, u):
    return -x * x + u * np.sin(x)


def _nonlinear_jacobian(x, u):
    return np.diag(-2.0 * x + u * np.cos(x))


@pytest.mark.parametrize(
    "step, order",
    [(integrators.ros2_step, 2), (integrators.rosenbrock_step, 3)],  # ROS2, ROS34PW2
)
def test_rosenbrock_methods_have_their_order_on_a_nonlinear_problem(step, order):
    # with the exact Jacobian, against a tight-tolerance solve_ivp solution (a second
    # method): the error falls by 2^order per halving of the step
    from scipy.integrate import solve_ivp

    x0, u = np.array([1.0, 2.0]), np.array([0.5, -0.3])
    ref = solve_ivp(lambda t, x: _nonlinear(x, u), (0, 1), x0, rtol=1e-13, atol=1e-14).y[:, -1]
    solve = integrators.dense_w_solve(_nonlinear_jacobian)
    errors = []
    for n in (20, 40):
        x = x0.copy()
        for _ in range(n):
            x = step(_nonlinear, solve, x, u, 1.0 / n)
        errors.append(np.abs(x - ref).max())
    assert errors[0] / errors[1] == pytest.approx(2.0**order, rel=0.15)


def test_ros2_without_a_jacobian_is_heuns_explicit_method():
    # a W-method with W = 0: (I - 0) k = ..., so x+ = x + h/2 (f(x) + f(x + h f(x)))
    solve = integrators.dense_w_solve(lambda x, u: np.zeros((x.size, x.size)))
    x, u, h = np.array([0.7, -1.2]), np.array([0.5, -0.3]), 0.1
    k1 = _nonlinear(x, u)
    heun = x + 0.5 * h * (k1 + _nonlinear(x + h * k1, u))
    np.testing.assert_allclose(integrators.ros2_step(_nonlinear, solve, x, u, h), heun,
                               rtol=1e-14)  # fmt: skip


@pytest.mark.parametrize("step", [integrators.ros2_step, integrators.rosenbrock_step])
def test_rosenbrock_methods_are_l_stable(step):
    # dx/dt = lambda x with h lambda = -1e8: an L-stable method's amplification R(z) -> 0
    # as z -> -inf (here O(1/z)); RK4's polynomial is ~z^4/24
    lam = np.array([-1e8])
    solve = integrators.dense_w_solve(lambda x, u: np.diag(lam))
    amplification = step(lambda x, u: lam * x, solve, np.array([1.0]), None, 1.0)[0]
    assert abs(amplification) < 1e-6
    assert abs(integrators.rk4_step(lambda x, u: lam * x, np.array([1.0]), None, 1.0)[0]) > 1e30


# ------------------------------------------------------------------ exponential integrator


def test_phi_functions_match_a_high_precision_evaluation():
    # phi_1 = (e^z - 1)/z, phi_(k+1) = (phi_k - 1/k!)/z evaluated with 60 digits (mpmath, a
    # second route: no series, no cancellation at that precision) over z from -1e-12 to -1e3,
    # through the switch from the series to the recurrence at |z| = 1
    import mpmath

    mpmath.mp.dps = 60
    worst = np.zeros(3)
    for z in np.concatenate([-np.logspace(-12, 3, 600), [0.0, -1.0, -np.nextafter(1.0, 2.0)]]):
        got = integrators.phi_functions(float(z))
        if z == 0.0:
            exact = (mpmath.mpf(1), mpmath.mpf(1) / 2, mpmath.mpf(1) / 6)
        else:
            zm = mpmath.mpf(float(z))
            p1 = mpmath.expm1(zm) / zm
            p2 = (p1 - 1) / zm
            exact = (p1, p2, (p2 - mpmath.mpf(1) / 2) / zm)
        for k in range(3):
            worst[k] = max(worst[k], float(abs((got[k] - exact[k]) / exact[k])))
    assert np.all(worst < 5 * np.finfo(float).eps), worst


def _stiff(x, u):
    # dx/dt = u x + sin(x): a stiff linear part u (the rates below) and a smooth remainder
    return u * x + np.sin(x)


def test_etdrk4_without_a_linear_part_is_rk4():
    x, u, h = np.array([0.7, -1.2]), np.array([0.5, -0.3]), 0.1
    got = integrators.etdrk4_step(_stiff, lambda x, u: np.zeros_like(x), x, u, h)
    np.testing.assert_allclose(got, integrators.rk4_step(_stiff, x, u, h), rtol=1e-14)


def test_etdrk4_is_exact_on_a_linear_equation_with_constant_forcing():
    # dx/dt = lambda x + c: x(h) = e^(h lambda) x + h phi_1(h lambda) c (closed form), however
    # stiff (h lambda down to -1e6, where RK4's polynomial is ~1e22)
    lam = np.array([-1e-3, -0.5, -3.0, -40.0, -1e6])
    c, x, h = 2.0, np.ones(5), 1.0
    got = integrators.etdrk4_step(lambda x, u: lam * x + c, lambda x, u: lam, x, None, h)
    z = h * lam
    exact = np.exp(z) * x + h * np.expm1(z) / z * c
    np.testing.assert_allclose(got, exact, rtol=1e-13)


def test_etdrk4_keeps_a_fixed_point():
    # f(x*) = 0 at x* = 0.5 for f = -8 (x - 0.5) + (x - 0.5)^2: every stage stays at x*
    def f(x, u):
        return -8.0 * (x - 0.5) + (x - 0.5) ** 2

    x = np.array([0.5])
    got = integrators.etdrk4_step(f, lambda x, u: np.full_like(x, -8.0), x, None, 0.7)
    np.testing.assert_allclose(got, x, rtol=0, atol=1e-15)


def test_etdrk4_has_order_4_on_a_stiff_nonlinear_problem():
    # against a tight-tolerance solve_ivp solution (a second method); the linear part is
    # evaluated at each step's start (as the env does), stiff: h lambda = -2.5 at 20 steps
    from scipy.integrate import solve_ivp

    x0, u = np.array([1.0, 2.0]), np.array([-50.0, -5.0])
    ref = solve_ivp(lambda t, x: _stiff(x, u), (0, 1), x0, method="Radau", rtol=1e-13,
                    atol=1e-15).y[:, -1]  # fmt: skip
    errors = []
    for n in (20, 40):
        x = x0.copy()
        for _ in range(n):
            x = integrators.etdrk4_step(_stiff, lambda x, u: u * np.ones_like(x), x, u, 1.0 / n)
        errors.append(np.abs(x - ref).max())
    assert errors[0] / errors[1] == pytest.approx(2.0**4, rel=0.2)
