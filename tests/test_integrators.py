"""Order and stability of the fixed-step integrators, against closed forms and solve_ivp."""

import numpy as np
import pytest

from rover_gym import integrators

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
