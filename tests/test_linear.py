"""Linearized model (eqs. 31, 32, 39, 40, 49): limits and agreement with the nonlinear solvers."""

import math

import numpy as np
import pytest

from rover_gym.analysis import steady_state
from rover_gym.physics import dynamics, linear
from rover_gym.physics.vehicles import LRV, MER


@pytest.mark.parametrize("vehicle", [MER, LRV], ids=["mer", "lrv"])
def test_derivatives_of_stability_are_the_nonlinear_model_linearised(vehicle):
    # second method: central differences of the nonlinear equations of motion
    # (dynamics.derivatives, eq. 27 with the exponential tire law, no drive) at straight
    # running, against the analytic eq. 32. Y and N are the lateral force sum and the yaw
    # moment, m (dv/dt + u r) and J dr/dt; beta = v / V, each axle steers by K_i delta.
    speed = 1.7
    lm = linear.linear_model(vehicle, speed)
    gains = np.repeat(np.asarray(lm.steer_gains), 2)  # per wheel

    def forces(v=0.0, r=0.0, delta=0.0):
        state = np.array([0.0, 0.0, 0.0, speed, v, r])
        rates = dynamics.derivatives(vehicle, state, gains * delta, 0.0)
        return vehicle.mass * (rates[4] + speed * r), vehicle.yaw_inertia * rates[5]

    # the law's second-order term, C^2 alpha |alpha| / (2 mu_y F_z), is not smooth at 0: it
    # leaves the central difference an error of that size times h, under 1e-3 N at 1e-9
    h = 1e-9

    def slope(**step):
        (y_plus, n_plus), (y_minus, n_minus) = (
            forces(**step),
            forces(**{k: -x for k, x in step.items()}),
        )
        width = 2 * next(iter(step.values()))
        return (y_plus - y_minus) / width, (n_plus - n_minus) / width

    y_v, n_v = slope(v=h * speed)
    y_r, n_r = slope(r=h)
    y_d, n_d = slope(delta=h)
    scale = vehicle.cornering_stiffness * vehicle.n_wheels
    for analytic, numeric in (
        (lm.Y_beta, y_v * speed),
        (lm.N_beta, n_v * speed),
        (lm.Y_r, y_r),
        (lm.N_r, n_r),
        (lm.Y_delta, y_d),
        (lm.N_delta, n_d),
    ):
        assert analytic == pytest.approx(numeric, rel=1e-6, abs=1e-6 * scale)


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
