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
    # rk4 with k substeps over dt equals k single steps of dt / k
    x = np.ones_like(LAM)
    direct = x
    for _ in range(4):
        direct = integrators.rk4_step(_f, direct, LAM, 0.25)
    np.testing.assert_array_equal(integrators.rk4(_f, x, LAM, 1.0, substeps=4), direct)


def test_substeps_must_be_positive():
    with pytest.raises(ValueError, match="substeps"):
        integrators.rk4(_f, np.ones(1), -1.0, 1.0, substeps=0)
    with pytest.raises(ValueError, match="substeps"):
        integrators.euler(_f, np.ones(1), -1.0, 1.0, substeps=0)
