"""Tire laws (section 5.1): signs, slopes, the paper's aligning stiffnesses, interaction."""

import numpy as np
import pytest

from rover_gym.physics import tires
from rover_gym.physics.vehicles import LRV, MER


def _fz(vehicle):
    return vehicle.wheel_loads()[0]


def test_wheel_sliding_left_gets_force_to_the_right():
    # positive alpha: contact velocity has a leftward component -> force to the right (-y)
    fz = _fz(MER)
    assert tires.lateral_force(0.1, fz, 0.6, 1100.0) < 0
    assert tires.lateral_force(-0.1, fz, 0.6, 1100.0) > 0
    assert tires.lateral_force(0.0, fz, 0.6, 1100.0) == 0.0


def test_cornering_stiffness_and_saturation():
    fz = _fz(MER)
    h = 1e-7
    slope0 = (
        tires.lateral_force(h, fz, 0.6, 1100.0) - tires.lateral_force(-h, fz, 0.6, 1100.0)
    ) / (2 * h)
    assert slope0 == pytest.approx(-1100.0, rel=1e-6)  # dF_y/dalpha = -C at 0 (docs/model.md)
    # saturates at mu_y F_z for large alpha (limit of the exponential law)
    assert tires.lateral_force(1.5, fz, 0.6, 1100.0) == pytest.approx(-0.6 * fz, rel=1e-6)


@pytest.mark.parametrize("alpha", [-0.7, -0.05, 0.003, 0.2, 1.2])
def test_analytic_slopes_match_finite_differences(alpha):
    fz, h = _fz(LRV), 1e-6
    args = (fz, 0.6, 5000.0)
    fd = (tires.lateral_force(alpha + h, *args) - tires.lateral_force(alpha - h, *args)) / (2 * h)
    # abs: the central difference's own round-off, eps |F_y| / h ~ 2e-8 N/rad
    assert tires.lateral_force_slope(alpha, *args) == pytest.approx(fd, rel=1e-6, abs=1e-7)
    margs = (fz, 0.6, 5000.0, 2.0, 20.0)
    fd = (tires.aligning_moment(alpha + h, *margs) - tires.aligning_moment(alpha - h, *margs)) / (
        2 * h
    )
    assert tires.aligning_moment_slope(alpha, *margs) == pytest.approx(fd, rel=1e-5, abs=1e-9)
    fx = 0.3 * 0.6 * fz
    fd = (tires.interaction_factor(fx + h, fz, 0.6) - tires.interaction_factor(fx - h, fz, 0.6)) / (
        2 * h
    )
    assert tires.interaction_factor_slope(fx, fz, 0.6) == pytest.approx(fd, rel=1e-6)


def test_aligning_stiffness_matches_the_paper():
    # The paper quotes 17.85 N m/rad (MER) and 62.5 N m/rad (LRV); equal loads give
    # C M_0 / (mu_y F_z) = 17.83 and 62.35, equal to the paper's rounding (docs/model.md).
    mer = tires.aligning_stiffness(_fz(MER), 0.6, 1100.0, 1.1)
    lrv = tires.aligning_stiffness(_fz(LRV), 0.6, 5000.0, 2.0)
    assert mer == pytest.approx(17.85, abs=0.05)
    assert lrv == pytest.approx(62.5, abs=0.2)
    # and it is the slope of the aligning moment at 0
    h = 1e-8
    fd = (
        tires.aligning_moment(h, _fz(MER), 0.6, 1100.0, 1.1, 20.0)
        - tires.aligning_moment(-h, _fz(MER), 0.6, 1100.0, 1.1, 20.0)
    ) / (2 * h)
    assert fd == pytest.approx(mer, rel=1e-6)


def test_linear_laws_are_the_tangents():
    fz = _fz(MER)
    assert tires.linear_lateral_force(0.01, 1100.0) == pytest.approx(-11.0)
    small = 1e-6
    assert tires.linear_lateral_force(small, 1100.0) == pytest.approx(
        tires.lateral_force(small, fz, 0.6, 1100.0), rel=1e-4
    )
    assert tires.linear_aligning_moment(small, fz, 0.6, 1100.0, 1.1) == pytest.approx(
        tires.aligning_moment(small, fz, 0.6, 1100.0, 1.1, 20.0), rel=1e-3
    )


def test_friction_ellipse():
    fz = 100.0
    # sqrt(1 - (Fx/(mu Fz))^2): 0.6 of the limit leaves 0.8 of the lateral force
    assert tires.interaction_factor(36.0, fz, 0.6) == pytest.approx(0.8)
    assert tires.interaction_factor(0.0, fz, 0.6) == 1.0
    assert tires.interaction_factor(100.0, fz, 0.6) == 0.0  # beyond friction: none, not NaN
    assert tires.interaction_factor_slope(100.0, fz, 0.6) == 0.0
    np.testing.assert_allclose(tires.saturate_longitudinal([-200, 10, 200], fz, 0.6), [-60, 10, 60])
    fy = tires.combined_lateral_force(0.1, 36.0, fz, 0.6, 0.6, 1100.0)
    assert fy == pytest.approx(0.8 * tires.lateral_force(0.1, fz, 0.6, 1100.0))


def test_inverse_lateral_force_round_trip_and_limit():
    fz = _fz(MER)
    alpha = np.array([-0.3, -0.01, 0.0, 0.02, 0.4])
    fy = tires.lateral_force(alpha, fz, 0.6, 1100.0)
    np.testing.assert_allclose(
        tires.sideslip_for_lateral_force(fy, fz, 0.6, 1100.0), alpha, atol=1e-12
    )
    with pytest.raises(ValueError):
        tires.sideslip_for_lateral_force(0.6 * fz, fz, 0.6, 1100.0)


def test_batched_shapes():
    alpha = np.linspace(-1, 1, 24).reshape(2, 3, 4)
    out = tires.lateral_force(alpha, np.full(4, 50.0), 0.6, 1100.0)
    assert out.shape == (2, 3, 4)
    assert np.all(np.sign(out) == -np.sign(alpha))


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda: tires.lateral_force(np.nan, 100.0, 0.6, 1100.0), "alpha"),
        (lambda: tires.lateral_force(0.1, -1.0, 0.6, 1100.0), "fz"),
        (lambda: tires.aligning_moment(0.1, 100.0, 0.6, 1100.0, -1.0, 20.0), "m0"),
        (lambda: tires.interaction_factor(np.inf, 100.0, 0.6), "fx"),
        (lambda: tires.aligning_stiffness(100.0, 0.0, 1100.0, 1.1), "mu_y"),
        (lambda: tires.combined_lateral_force(0.1, 1.0, 100.0, 0.6, 0.6, np.nan), "stiffness"),
    ],
)
def test_bad_tire_input_raises_value_error_naming_it(call, name):
    with pytest.raises(ValueError, match=name):
        call()
