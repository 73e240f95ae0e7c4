"""Kinematic model (eqs. 5, 15, 17-20): closed forms and the no-work property of constraints."""

import math

import numpy as np
import pytest

from rover_gym.physics import dynamics, kinematics, steering
from rover_gym.physics.vehicles import LRV, MER


@pytest.mark.parametrize("vehicle", [MER, LRV], ids=["mer", "lrv"])
def test_steady_state_velocities_and_radius(vehicle):
    d1, dn = 0.25, -0.1
    ss = kinematics.kinematic_steady_state(vehicle, d1, dn, speed=1.3)
    # geometry, not eqs. 17-19: with the Ackermann angles (eq. 6) the normals to all wheel
    # mid-planes meet in the instantaneous centre C; intersect those of the front-left and
    # the rear-right wheel, then G moves at V = |r| |GC| perpendicular to GC
    steer = steering.ackermann_angles(vehicle, d1, dn)
    p0 = np.array([vehicle.wheel_x[0], vehicle.wheel_y[0]])
    p1 = np.array([vehicle.wheel_x[-1], vehicle.wheel_y[-1]])
    n0 = np.array([-math.sin(steer[0]), math.cos(steer[0])])
    n1 = np.array([-math.sin(steer[-1]), math.cos(steer[-1])])
    t = np.linalg.solve(np.stack([n0, -n1], axis=1), p1 - p0)
    centre = p0 + t[0] * n0
    distance = float(np.hypot(*centre))
    assert abs(ss.radius) == pytest.approx(distance, rel=1e-12)
    assert math.copysign(1.0, ss.radius) == math.copysign(1.0, centre[1])  # left turn: C left
    assert abs(ss.r) * distance == pytest.approx(1.3, rel=1e-12)
    assert ss.u * centre[0] + ss.v * centre[1] == pytest.approx(0.0, abs=1e-12)
    # and every wheel then rolls without sideslip (the velocities of eq. 5 at speed u)
    v, r = kinematics.constraint_velocities(vehicle, ss.u, d1, dn)
    alpha = dynamics.wheel_slip_angles(vehicle, np.array([0, 0, 0, ss.u, v, r]), steer)
    np.testing.assert_allclose(alpha, 0.0, atol=1e-12)
    # sideslip and radius do not depend on the speed in kinematic steering (section 5.1.2)
    slow = kinematics.kinematic_steady_state(vehicle, d1, dn, speed=0.01)
    assert slow.beta == pytest.approx(ss.beta) and slow.radius == pytest.approx(ss.radius)


def test_flat_ground_needs_no_drive_force():
    # Constraint forces do no work and nothing dissipates: on flat ground the equal drive
    # force of eq. 20 that holds a kinematic steady turn is zero.
    for vehicle in (MER, LRV):
        delta = float(steering.min_radius_angle(vehicle, 4.0))
        ss = kinematics.kinematic_steady_state(vehicle, delta, -delta, speed=2.0)
        assert ss.fx == pytest.approx(0.0, abs=1e-9 * vehicle.mass * vehicle.gravity)
        # the guide forces supply the centripetal force m u r (and m v r along x)
        assert abs(ss.multipliers).sum() > 0


def test_guide_forces_on_a_slope_match_section_2_3():
    # straight across a slope: lambda_1 = W b / l, lambda_2 = W a / l, F_x total = W sin(psi)
    slope = math.radians(10)
    w = MER.mass * MER.gravity * math.sin(slope)
    ss = kinematics.kinematic_steady_state(MER, 0.0, 0.0, speed=0.5, slope=slope)
    np.testing.assert_allclose(
        ss.multipliers, [w * MER.b / MER.wheelbase, w * MER.a / MER.wheelbase]
    )
    assert ss.r == 0.0 and ss.v == 0.0  # the kinematic model keeps the rover on its line
    heading = 0.4
    ss = kinematics.kinematic_steady_state(MER, 0.0, 0.0, speed=0.5, slope=slope, heading=heading)
    assert ss.fx * MER.n_wheels == pytest.approx(w * math.sin(heading))


def test_constrained_dynamics_conserve_energy_against_drive_power():
    # eq. 15: constraint forces do no work, so d(KE)/dt = drive power - W dY/dt
    slope, d1, dn = 0.15, 0.3, -0.3
    state = np.array([0.0, 0.0, 0.7, 1.1])
    drive = np.array([3.0, -1.0, 2.0, 4.0, 0.5, 1.0])
    d_state, lam = kinematics.kinematic_derivatives(MER, state, d1, dn, drive, slope)
    kv, kr = kinematics.constraint_velocities(MER, 1.0, d1, dn)
    u, du = state[3], d_state[3]
    dke = MER.mass * (1 + kv**2) * u * du + MER.yaw_inertia * kr**2 * u * du
    steer = steering.ackermann_angles(MER, d1, dn)
    v, r = u * kv, u * kr
    wheel_speed = (u - r * MER.wheel_y) * np.cos(steer) + (v + r * MER.wheel_x) * np.sin(steer)
    power = (drive * wheel_speed).sum() - MER.mass * MER.gravity * math.sin(slope) * d_state[1]
    assert dke == pytest.approx(power, rel=1e-10)
    assert lam.shape == (2,)


def test_kinematic_derivatives_batch_and_bad_input():
    states = np.tile([0.0, 0.0, 0.0, 1.0], (5, 1))
    d_state, lam = kinematics.kinematic_derivatives(LRV, states, 0.1, -0.1)
    assert d_state.shape == (5, 4) and lam.shape == (5, 2)
    with pytest.raises(ValueError, match="state"):
        kinematics.kinematic_derivatives(LRV, np.zeros(6), 0.1, -0.1)
    with pytest.raises(ValueError):
        kinematics.kinematic_steady_state(LRV, 0.1, -0.1, speed=float("nan"))
