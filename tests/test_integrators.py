"""Order of the fixed-step integrators, against the closed form of dx/dt = lambda x."""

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
