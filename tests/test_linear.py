"""Linearized model (eqs. 31, 32, 39, 40, 49): limits and agreement with the nonlinear solvers."""

import math

import numpy as np
import pytest

from rover_gym import linear, steady_state
from rover_gym.vehicles import LRV, MER


def test_derivatives_of_stability_by_hand_for_the_lunar_buggy():
    # eq. 32 by hand: C_i = 2 * 5000, M_a = 2 * 5000 * 2 / (0.6 * 660 * 1.62 / 4), x = [1.2, -1.1]
    lm = linear.linear_model(LRV, 2.0)
    c, ma = 10000.0, 2 * 5000 * 2 / (0.6 * 660 * 1.62 / 4)
    assert lm.Y_beta == pytest.approx(-2 * c)
    assert lm.Y_r == pytest.approx(-(1.2 - 1.1) * c / 2.0)
    assert lm.N_beta == pytest.approx(2 * ma - (1.2 - 1.1) * c)
    assert lm.N_r == pytest.approx(((1.2 - 1.1) * ma - (1.44 + 1.21) * c) / 2.0)
    assert lm.Y_delta == pytest.approx(c * (1 - 1))  # K = [1, -1]
    assert lm.N_delta == pytest.approx((1.2 * c - ma) - (-1.1 * c - ma))


def test_curvature_gain_tends_to_the_kinematic_value():
    # minimum-radius steering (delta_n = -delta_1), no aligning moment, V -> 0: 1/(R delta) = 2/l
    for vehicle in (MER, LRV):
        lm = linear.linear_model(vehicle.replace(aligning_m0=0.0), 1e-4)
        assert lm.curvature_gain == pytest.approx(2.0 / vehicle.wheelbase, rel=1e-6)


def test_understeer_and_oversteer_from_the_linear_gains():
    # understeering MER: the curvature gain falls with speed; oversteering LRV: it grows
    mer = [linear.linear_model(MER, v).curvature_gain for v in (0.5, 2.0, 5.0)]
    lrv = [linear.linear_model(LRV, v).curvature_gain for v in (0.5, 2.0, 5.0)]
    assert mer[0] > mer[1] > mer[2] and lrv[0] < lrv[1] < lrv[2]
    assert math.isinf(linear.linear_model(MER, 1.0).critical_speed())
    vcr = linear.linear_model(LRV, 1.0).critical_speed()
    assert (
        linear.linear_model(LRV, 0.999 * vcr).determinant
        > 0
        > linear.linear_model(LRV, 1.001 * vcr).determinant
    )
    assert np.all(linear.linear_model(LRV, 0.9 * vcr).eigenvalues().real < 0)
    assert np.any(linear.linear_model(LRV, 1.1 * vcr).eigenvalues().real > 0)


@pytest.mark.parametrize("vehicle", [MER, LRV], ids=["mer", "lrv"])
@pytest.mark.parametrize("speed", [0.5, 2.0, 5.0])
def test_linear_and_nonlinear_slip_agree_at_10_km(vehicle, speed):
    # the paper (section 5.1.4): linearized and nonlinear solutions agree on very large radii
    radius = 10_000.0
    lm = linear.linear_model(vehicle, speed)
    nonlinear = steady_state.slip_steady_state(vehicle, radius, speed)
    assert nonlinear.converged
    assert nonlinear.dfx == pytest.approx(lm.dfx_for_radius(radius), rel=0.01)
    beta = lm.slip_sideslip_gain * sum(vehicle.track) * lm.dfx_for_radius(radius)
    assert nonlinear.beta == pytest.approx(beta, rel=0.01)


def test_linear_and_nonlinear_conventional_agree_on_a_large_radius():
    for vehicle in (MER, LRV):
        speed, radius = 3.0, 5000.0
        lm = linear.linear_model(vehicle, speed)
        res = steady_state.dynamic_steady_state(vehicle, radius, speed)
        delta = math.atan(
            vehicle.wheelbase / math.sqrt(4 * radius**2 - (vehicle.b - vehicle.a) ** 2)
        )
        assert 1.0 / res.radius == pytest.approx(lm.curvature_gain * delta, rel=0.01)
        assert res.beta == pytest.approx(lm.sideslip_gain * delta, rel=0.01)


def test_linear_eigenvalues_match_the_nonlinear_stability_near_straight_running():
    res = steady_state.slip_steady_state(MER, 1e5, 2.0)
    np.testing.assert_allclose(
        np.sort_complex(res.eigenvalues),
        np.sort_complex(linear.linear_model(MER, 2.0).eigenvalues()),
        rtol=2e-3,
    )


def test_bad_input():
    with pytest.raises(ValueError, match="speed"):
        linear.linear_model(MER, 0.0)
    with pytest.raises(ValueError, match="steer_gains"):
        linear.linear_model(MER, 1.0, steer_gains=[1.0, 0.0])
