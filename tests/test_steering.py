"""Steering laws: Ackermann (eq. 6), minimum radius (eq. 34), slip split (eq. 44)."""

import math

import numpy as np
import pytest

from rover_gym.physics import dynamics, kinematics, steering
from rover_gym.physics.vehicles import LRV, MER


@pytest.mark.parametrize("vehicle", [MER, LRV], ids=["mer", "lrv"])
@pytest.mark.parametrize("d1, dn", [(0.3, -0.3), (0.2, 0.05), (-0.4, 0.1), (0.0, 0.0), (0.5, -0.2)])
def test_ackermann_makes_every_wheel_roll_without_sideslip(vehicle, d1, dn):
    # The constraint velocities of eq. 5 with the angles of eq. 6: every wheel's contact
    # velocity lies in its mid-plane, so eq. 26 gives alpha = 0 on every wheel.
    u = 0.7
    v, r = kinematics.constraint_velocities(vehicle, u, d1, dn)
    steer = steering.ackermann_angles(vehicle, d1, dn)
    state = np.array([0.0, 0.0, 0.0, u, float(v), float(r)])
    alpha = dynamics.wheel_slip_angles(vehicle, state, steer)
    np.testing.assert_allclose(alpha, 0.0, atol=1e-12)
    # the front and rear axle angles of the monotrack law reappear at the axles' centre lines
    assert np.all(np.abs(steer) < math.pi / 2)


def test_minimum_radius_law_and_kinematic_radius_agree():
    # eq. 34 and eq. 19 are independent closed forms of the same geometry
    for vehicle in (MER, LRV):
        for radius in (2.0, 5.0, -7.5, 1000.0):
            delta = steering.min_radius_angle(vehicle, radius)
            assert steering.kinematic_radius(vehicle, delta, -delta) == pytest.approx(
                radius, rel=1e-12
            )
    assert steering.min_radius_angle(MER, math.inf) == 0.0
    with pytest.raises(ValueError, match="radius"):
        steering.min_radius_angle(MER, 0.05)  # |R| must exceed |b - a| / 2 = 0.1
    with pytest.raises(ValueError):
        steering.min_radius_angle(MER, float("nan"))


def test_central_wheels_of_the_mars_rover_do_not_steer():
    # paper, caption of Fig. 4: the middle axle sits at x = (a - b)/2 = -0.1 m
    steer = steering.min_radius_steer(MER, 3.0)
    np.testing.assert_allclose(steer[2:4], 0.0, atol=1e-15)
    assert steer[0] > steer[1] > 0  # inner (left) front wheel steers more in a left turn
    assert steer[4] < steer[5] < 0


def test_linear_steer_gains_are_the_small_angle_limit_of_eq_6():
    delta = 1e-6
    exact = steering.ackermann_angles(MER, delta, -delta).reshape(3, 2).mean(axis=1) / delta
    np.testing.assert_allclose(steering.linear_steer_gains(MER), exact, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(steering.linear_steer_gains(MER), [1.0, 0.0, -1.0], atol=1e-12)


def test_slip_split_and_positive_dfx_turns_left():
    drive = steering.slip_drive_forces(MER, 10.0, 3.0)
    np.testing.assert_allclose(drive, [7, 13, 7, 13, 7, 13])  # eq. 44: left F - dF, right F + dF
    state = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0])
    dstate = dynamics.derivatives(MER, state, 0.0, drive)
    # yaw moment dF_x * sum(t_i) with no lateral forces in straight running
    assert dstate[5] == pytest.approx(3.0 * 3 * 1.9 / MER.yaw_inertia)
    assert dstate[5] > 0
    batch = steering.slip_drive_forces(LRV, np.array([1.0, 2.0]), np.array([0.5, -0.5]))
    assert batch.shape == (2, 4)


def test_bad_steering_input():
    with pytest.raises(ValueError, match="finite"):
        steering.ackermann_angles(MER, float("nan"), 0.0)
    with pytest.raises(ValueError):
        steering.ackermann_angles(MER, math.pi / 2, 0.0)
    with pytest.raises(ValueError, match="dfx"):
        steering.slip_drive_forces(MER, 1.0, float("inf"))
