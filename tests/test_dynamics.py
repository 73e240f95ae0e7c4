"""Equations of motion (eq. 27): golden values from a second transcription, batching,
energy balance, signs, bad input."""

import math

import numpy as np
import pytest

import rover_gym.physics.drives
from rover_gym.physics import dynamics, steering
from rover_gym.physics.vehicles import LRV, MER


def _reference_derivatives(veh, state, steer, drive, slope, interaction=True):
    """Independent transcription of the equations (docs/model.md), wheel by wheel, written
    for this test."""
    X, Y, psi, u, v, r = state
    fz = veh.mass * veh.gravity * math.cos(slope) / veh.n_wheels
    fx_sum = fy_sum = n_sum = 0.0
    for i, xi in enumerate(veh.axle_x):
        for j, yj in enumerate((veh.track[i] / 2, -veh.track[i] / 2)):
            k = 2 * i + j
            d, F = steer[k], drive[k]
            vx, vy = u - r * yj, v + r * xi
            vl = vx * math.cos(d) + vy * math.sin(d)
            vt = -vx * math.sin(d) + vy * math.cos(d)
            a = math.atan2(vt, abs(vl))
            s = (a > 0) - (a < 0)
            sat = 1 - math.exp(-veh.cornering_stiffness * abs(a) / (veh.mu_y_max * fz))
            Fy = -s * veh.mu_y_max * fz * sat
            if interaction:
                Fy *= math.sqrt(1 - (F / (veh.mu_x_max * fz)) ** 2)
            Mz = s * veh.aligning_m0 * sat * math.exp(-veh.aligning_c1 * abs(a))
            fx = F * math.cos(d) - Fy * math.sin(d)
            fy = F * math.sin(d) + Fy * math.cos(d)
            fx_sum += fx
            fy_sum += fy
            n_sum += xi * fy - yj * fx + Mz
    W = veh.mass * veh.gravity * math.sin(slope)
    return np.array(
        [
            u * math.cos(psi) - v * math.sin(psi),
            u * math.sin(psi) + v * math.cos(psi),
            r,
            (fx_sum - W * math.sin(psi)) / veh.mass + v * r,
            (fy_sum - W * math.cos(psi)) / veh.mass - u * r,
            n_sum / veh.yaw_inertia,
        ]
    )


CASES = [
    (
        MER,
        [1.0, -2.0, 0.3, 1.2, 0.05, 0.2],
        [0.2, 0.15, 0.0, 0.0, -0.15, -0.2],
        [5, -3, 2, 8, 0, 1],
        0.0,
    ),
    (MER, [0.0, 0.0, -1.0, -0.6, 0.1, -0.4], [0.0] * 6, [-10, 10, -10, 10, -10, 10], 0.2),
    (LRV, [3.0, 1.0, 2.0, 2.0, -0.3, 0.5], [0.3, 0.25, -0.1, -0.12], [20, -20, 40, 0], -0.15),
    (LRV, [0.0, 0.0, 0.0, 0.01, 0.002, 0.03], [0.0] * 4, [0.0] * 4, 0.17),
]


@pytest.mark.parametrize("veh, state, steer, drive, slope", CASES)
def test_golden_values_against_a_second_transcription(veh, state, steer, drive, slope):
    expected = _reference_derivatives(veh, state, steer, drive, slope)
    got = dynamics.derivatives(
        veh, np.array(state), np.array(steer, float), np.array(drive, float), slope
    )
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)
    batched = dynamics.derivatives(
        veh,
        np.array([state] * 3),
        np.array([steer] * 3, float),
        np.array([drive] * 3, float),
        slope,
    )
    np.testing.assert_allclose(batched, np.tile(expected, (3, 1)), rtol=1e-12, atol=1e-12)


def test_single_and_batched_paths_are_identical():
    rng = np.random.default_rng(7)
    for veh in (MER, LRV):
        n = veh.n_wheels
        states = rng.normal(size=(50, 6))
        steer = rng.normal(scale=0.4, size=(50, n))
        drive = rng.uniform(-1, 1, size=(50, n)) * veh.mu_x_max * veh.wheel_loads()[0]
        batch = dynamics.derivatives(veh, states, steer, drive, 0.1)
        single = np.array(
            [dynamics.derivatives(veh, states[k], steer[k], drive[k], 0.1) for k in range(50)]
        )
        np.testing.assert_array_max_ulp(batch, single, maxulp=64)


def test_broadcasting_over_leading_dimensions():
    states = np.zeros((4, 5, 6))
    states[..., 3] = 1.0
    out = dynamics.derivatives(MER, states, 0.0, np.zeros((5, 6)))
    assert out.shape == (4, 5, 6)
    slopes = np.linspace(0, 0.2, 5)
    out = dynamics.derivatives(MER, states, 0.0, 0.0, slope=slopes)
    # standing still across the slope pointing along X: the down-slope pull is -W/m along y
    np.testing.assert_allclose(out[0, :, 4], -MER.gravity * np.sin(slopes), atol=1e-12)


@pytest.mark.parametrize("veh", [MER, LRV], ids=["mer", "lrv"])
@pytest.mark.parametrize("with_drive", [False, True])
def test_energy_balance(veh, with_drive):
    # d(kinetic energy)/dt (central difference along the flow, exact for a quadratic) equals
    # the power of the tire forces at the contact points, the aligning moments, and gravity.
    rng = np.random.default_rng(3)
    for _ in range(20):
        state = np.concatenate([rng.normal(size=3), rng.normal(scale=[1.0, 0.3, 0.5])])
        steer = rng.normal(scale=0.3, size=veh.n_wheels)
        drive = rng.uniform(-0.5, 0.5, veh.n_wheels) * veh.wheel_loads()[0] * with_drive
        slope = 0.2
        rate = dynamics.derivatives(veh, state, steer, drive, slope)
        h = 1e-3
        dke = (
            dynamics.kinetic_energy(veh, state + h * rate)
            - dynamics.kinetic_energy(veh, state - h * rate)
        ) / (2 * h)
        w = dynamics.wheel_forces(veh, state, steer, drive, slope)
        power = np.sum(w.fx * w.wheel_speed + w.fy * w.slip_speed + w.mz * state[5])
        power -= veh.mass * veh.gravity * math.sin(slope) * rate[1]  # gravity: -W dY/dt
        assert dke == pytest.approx(power, rel=1e-9, abs=1e-9)
        # lateral sliding always dissipates
        assert np.all(w.fy * w.slip_speed <= 1e-12)


def test_rest_on_flat_ground_stays_at_rest_and_signs():
    np.testing.assert_array_equal(dynamics.derivatives(MER, np.zeros(6), 0.0, 0.0), np.zeros(6))
    # a rover sliding left (v > 0) gets a force to the right: dv/dt < 0
    out = dynamics.derivatives(MER, np.array([0, 0, 0, 1.0, 0.1, 0]), 0.0, 0.0)
    assert out[4] < 0
    w = dynamics.wheel_forces(MER, np.array([0, 0, 0, 1.0, 0.1, 0]), 0.0, 0.0)
    assert np.all(w.alpha > 0) and np.all(w.fy < 0)


def test_wheel_rolling_backwards_keeps_force_opposed_to_sliding():
    # u < 0: |v_l| in eq. 26 keeps F_y opposed to the lateral sliding velocity
    w = dynamics.wheel_forces(LRV, np.array([0, 0, 0, -1.0, 0.2, 0.0]), 0.0, 0.0)
    assert np.all(w.slip_speed > 0) and np.all(w.fy < 0)


def test_wheel_outputs_shapes_and_consistency():
    state = np.tile([0, 0, 0, 1.0, 0.02, 0.1], (7, 1))
    steer = steering.min_radius_steer(MER, 5.0)
    w = dynamics.wheel_forces(MER, state, steer, 2.0)
    for name in ("alpha", "fx", "fy", "mz", "fz", "wheel_speed", "slip_speed"):
        assert getattr(w, name).shape == (7, 6)
    # eqs. 1, 2 and 26 wheel by wheel, as _reference_derivatives transcribes them
    _, _, _, u, v, r = state[0]
    for k in range(MER.n_wheels):
        x, y, d = MER.wheel_x[k], MER.wheel_y[k], steer[k]
        vx, vy = u - r * y, v + r * x
        vl = vx * math.cos(d) + vy * math.sin(d)
        vt = -vx * math.sin(d) + vy * math.cos(d)
        assert w.wheel_speed[0, k] == pytest.approx(vl, rel=1e-14, abs=1e-15)
        assert w.slip_speed[0, k] == pytest.approx(vt, rel=1e-14, abs=1e-15)
        assert w.alpha[3, k] == pytest.approx(math.atan2(vt, abs(vl)), rel=1e-14, abs=1e-15)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"state": np.zeros(5)}, "state"),
        ({"steer": np.zeros(5)}, "steer"),
        ({"drive": np.zeros((2, 3))}, "drive"),
        ({"state": np.array([0, 0, 0, np.nan, 0, 0])}, r"state is not finite at index \(3,\)"),
        ({"drive": np.array([0, 0, np.inf, 0, 0, 0])}, r"drive is not finite at index \(2,\)"),
        ({"steer": np.array([0, 0, 0, 0, np.nan, 0])}, "steer is not finite"),
        ({"slope": math.pi / 2}, "slope"),
        ({"slope": float("nan")}, "slope"),
    ],
)
def test_bad_input_raises_value_error(kwargs, match):
    args = {
        "state": np.array([0, 0, 0, 1.0, 0, 0]),
        "steer": np.zeros(6),
        "drive": np.zeros(6),
        "slope": 0.0,
    }
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        dynamics.derivatives(MER, args["state"], args["steer"], args["drive"], slope=args["slope"])


def test_wheel_force_sums_are_eq_27s_projections():
    # by hand: each wheel's forces along (F_x) and across (F_y) its mid-plane, rotated by
    # its steering angle into the body frame, and their moment about G with M_z
    rng = np.random.default_rng(11)
    for veh in (MER, LRV):
        n = veh.n_wheels
        steer, fx, fy, mz = (rng.normal(size=(3, n)) for _ in range(4))
        got = dynamics.wheel_force_sums(veh, steer, fx, fy, mz)
        bx = fx * np.cos(steer) - fy * np.sin(steer)
        by = fx * np.sin(steer) + fy * np.cos(steer)
        expected = np.stack(
            [bx.sum(-1), by.sum(-1), (veh.wheel_x * by - veh.wheel_y * bx + mz).sum(-1)], -1
        )
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)
    # scalars broadcast: a unit drive force on straight wheels pushes along x only
    np.testing.assert_allclose(dynamics.wheel_force_sums(MER, 0.0, 1.0), [6.0, 0.0, 0.0])


def test_bad_drive_limits_raise():
    from rover_gym.physics.drives import DriveLimits

    state, slip = np.array([0, 0, 0, 1.0, 0, 0]), np.zeros(6)
    with pytest.raises(TypeError, match="DriveLimits"):
        dynamics.relaxed_derivatives(MER, state, slip, 0.0, 1.0, drives={"max_power": 10.0})
    for kwargs, match in (
        ({"max_power": 0.0, "max_wheel_speed": 1.0}, "max_power"),
        ({"max_power": 5.0, "max_wheel_speed": math.inf}, "max_wheel_speed"),
        ({"max_power": 5.0, "max_wheel_speed": 1.0, "rolling_resistance": -0.1}, "rolling"),
    ):
        with pytest.raises(ValueError, match=match):
            DriveLimits(**kwargs)
    with pytest.raises(ValueError, match="finite"):
        rover_gym.physics.drives.drive_forces(np.nan, 1.0, 100.0, 0.6, DriveLimits(5.0, 1.0))


def test_relaxed_lag_rates_are_the_lag_s_relaxation_at_each_wheel_speed():
    # straight running at u with yaw rate r: wheel i's speed along its mid-plane is
    # u - r y_i (eq. 1), and sigma ds/dt = v_t - |v_l| s makes d(ds/dt)/ds = -|u - r y_i| /
    # sigma at the slips' entries, 0 at the others (a batch of two states)
    veh = MER
    y = np.zeros((2, 9 + veh.n_wheels))
    y[:, 3], y[:, 5] = (1.2, -0.4), (0.3, 0.0)
    got = dynamics.relaxed_lag_rates(veh, y, 0.0, 0.2)
    expected = np.zeros_like(y)
    expected[:, 6 : 6 + veh.n_wheels] = -np.abs(y[:, 3:4] - y[:, 5:6] * veh.wheel_y) / 0.2
    np.testing.assert_allclose(got, expected, rtol=1e-15)
    # against the model's own slip rate: its derivative in each slip, by a difference
    # (exact for a linear term, where the slip is inside the friction limit)
    rhs = dynamics.relaxed_rhs(veh, y[0], 0.0, 0.0, 0.0, True, 0.2)
    for w in range(veh.n_wheels):
        bumped = y[0].copy()
        bumped[6 + w] += 1e-3
        slope = (dynamics.relaxed_rhs(veh, bumped, 0.0, 0.0, 0.0, True, 0.2) - rhs)[6 + w] / 1e-3
        assert slope == pytest.approx(got[0, 6 + w], rel=1e-9)
    with pytest.raises(ValueError, match="shape"):
        dynamics.relaxed_lag_rates(veh, np.zeros(6))
    with pytest.raises(ValueError, match="relaxation_length"):
        dynamics.relaxed_lag_rates(veh, y, 0.0, 0.0)
