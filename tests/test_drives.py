"""The drive limits (rover_gym.physics.drives) against their documented rules, case by case."""

import math

import numpy as np
import pytest

from rover_gym.physics.drives import DriveLimits, drive_forces

FZ, MU = 200.0, 0.5  # a wheel's load (N) and friction: the friction limit is 100 N
LIMITS = DriveLimits(max_power=60.0, max_wheel_speed=2.0, rolling_resistance=0.03)


def test_each_limit_where_it_binds():
    commands = np.array([150.0, 80.0, 80.0, 80.0, -80.0, 80.0, 80.0])
    speeds = np.array([0.2, 0.5, 1.5, 2.1, 1.5, 2.3, -1.0])
    motor, net = drive_forces(commands, speeds, FZ, MU, LIMITS)
    expected = [
        100.0,  # friction: the command clipped to mu_x F_z
        80.0,  # nothing binds: 80 N at 0.5 m/s is 40 W
        40.0,  # power: 60 W / 1.5 m/s
        60.0 / 2.1 * (2.2 - 2.1) / 0.2,  # power, then tapered between 2.0 and 2.2 m/s
        -80.0,  # braking (force against the motion) is neither power-capped nor tapered
        0.0,  # past 1.1 times the top wheel speed the motor gives nothing
        80.0,  # pushing against a wheel rolling backwards: braking again
    ]
    np.testing.assert_allclose(motor, expected, rtol=1e-12)
    rolling = 0.03 * FZ * np.tanh(speeds / 0.01)
    np.testing.assert_allclose(
        net, np.clip(np.array(expected) - rolling, -100.0, 100.0), rtol=1e-12
    )
    # motors deliver at most their power
    assert np.all(motor * speeds <= LIMITS.max_power * (1 + 1e-12))


def test_broadcasting_and_no_rolling_resistance():
    limits = DriveLimits(max_power=60.0, max_wheel_speed=2.0)
    motor, net = drive_forces(np.full((3, 4), 30.0), np.linspace(0.1, 1.0, 4), FZ, MU, limits)
    assert motor.shape == net.shape == (3, 4)
    np.testing.assert_array_equal(motor, net)  # f_r = 0: the motor force reaches the ground
    motor, _ = drive_forces(30.0, 0.5, FZ, MU, limits)
    assert motor == pytest.approx(30.0) and np.ndim(motor) == 0
    assert math.isclose(float(drive_forces(30.0, 0.0, FZ, MU, limits)[0]), 30.0)  # at rest
