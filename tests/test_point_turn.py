"""The turn on the spot: the ``point_turn`` task of the slip-steering ids, its breakaway force
(closed form) and the ``breakaway_turn`` controller."""

import math

import gymnasium as gym
import numpy as np
import pytest

import rover_gym  # noqa: F401  (registers the ids)
from agents import make_controller
from agents.evaluation import run_episode
from rover_gym import tasks
from rover_gym.analysis.steady_state import point_turn_breakaway
from rover_gym.physics.vehicles import get


def _turn_env(vehicle="mer", **kwargs):
    kwargs.setdefault("turn_angle", math.pi)
    return gym.make(
        "SlipSteerRover-v0", task="point_turn", vehicle=vehicle, initial_offset=(0, 0, 0),
        **kwargs,
    )  # fmt: skip


def _yaw_after(env, differential_force, steps=100):
    """Heading change (rad) after ``steps`` with the differential held, no drive."""
    env.reset(seed=0)
    a = np.array([0.0, differential_force / env.unwrapped.max_differential_force], np.float32)
    for _ in range(steps):
        _, _, _, _, info = env.step(a)
    return abs(info["state"][2])


def test_breakaway_closed_form_with_equal_loads():
    # with equal loads F_z: dF_b = mu_y F_z X / sqrt(T^2 + (mu_y X / mu_x)^2), T = sum|y_i|,
    # X = min_c sum|x_i - c| (the load-weighted median of the x_i: the middle axle of the
    # Mars rover, anywhere between the axles of the buggy); mu_y F_z X / T without the
    # interaction
    for name, median in (("mer", -0.1), ("lrv", 0.0)):
        veh = get(name)
        fz = veh.wheel_loads()[0]
        x, y = np.asarray(veh.wheel_x), np.asarray(veh.wheel_y)
        big_x, big_t = np.abs(x - median).sum(), np.abs(y).sum()
        mu_x, mu_y = veh.mu_x_max, veh.mu_y_max
        expect = mu_y * fz * big_x / math.hypot(big_t, mu_y * big_x / mu_x)
        assert point_turn_breakaway(name) == pytest.approx(expect, rel=1e-10)
        assert point_turn_breakaway(name, interaction=False) == pytest.approx(
            mu_y * fz * big_x / big_t, rel=1e-12
        )


@pytest.mark.parametrize("vehicle, interaction", [("mer", True), ("mer", False), ("lrv", True)])
def test_the_rover_breaks_away_at_the_closed_form(vehicle, interaction):
    # held 3% below the breakaway force the rover stays put (its tires only deflect), 3%
    # above it turns; rolling resistance off (the closed form leaves it out)
    env = _turn_env(vehicle, interaction=interaction, rolling_resistance=0.0)
    force = point_turn_breakaway(vehicle, interaction)
    assert _yaw_after(env, 0.97 * force) < 0.1
    assert _yaw_after(env, 1.03 * force) > 1.0


def test_the_buggy_cannot_turn_on_the_spot_without_the_interaction():
    # without the Fx-Fy interaction its breakaway force exceeds what the drive can give
    env = _turn_env("lrv", interaction=False, rolling_resistance=0.0)
    assert point_turn_breakaway("lrv", interaction=False) > env.unwrapped.max_differential_force
    assert _yaw_after(env, env.unwrapped.max_differential_force) < 0.1


@pytest.mark.parametrize("vehicle", ["mer", "lrv"])
@pytest.mark.parametrize("angle", [math.radians(30.0), -math.pi / 2, math.pi])
def test_breakaway_turn_finishes_at_standstill_within_the_tolerance(vehicle, angle):
    env = _turn_env(vehicle, turn_angle=angle)
    ep = run_episode(env, make_controller("breakaway_turn", env), seed=0)
    assert ep["success"]
    # the env's own success: heading within turn_tolerance at standstill
    core = env.unwrapped.core
    u, v, r = core.y[0, 3:6]
    assert math.hypot(u, v) < tasks.STANDSTILL_SPEED and abs(r) < tasks.STANDSTILL_YAW_RATE
    err = tasks.wrap_angle(core.y[0, 2] - core.turn_target(0))
    assert abs(err) < env.unwrapped.cfg.turn_tolerance


def test_the_progress_reward_counts_the_angle_turned():
    # progress per step: (reduction of |e_psi|) / (r_ref dt) with r_ref = V_ref / (the
    # farthest wheel's distance from G), capped at 1; a slow turn is never capped, so the
    # terms sum to the angle turned over r_ref dt; the speed term penalises any speed of G
    env = _turn_env("lrv", turn_angle=math.pi / 3, target_speed=3.0)
    veh = env.unwrapped.vehicle
    r_ref = 3.0 / np.max(np.hypot(veh.wheel_x, veh.wheel_y))
    ctrl = make_controller("breakaway_turn", env, gain=0.0)
    obs, info = env.reset(seed=0)
    core = env.unwrapped.core
    start = abs(tasks.wrap_angle(core.y[0, 2] - core.turn_target(0)))
    total, done = 0.0, False
    while not done:
        obs, _, term, trunc, info = env.step(ctrl.predict(obs)[0])
        terms = info["reward_terms"]
        assert terms["progress"] < 1.0
        assert terms["speed"] == pytest.approx(-0.5 * (info["speed"] / 3.0) ** 2)
        total += terms["progress"]
        done = term or trunc
    assert info["success"], info["heading_error"]
    turned = start - abs(info["heading_error"])
    assert total == pytest.approx(turned / (r_ref * 0.1), rel=1e-9)


def test_turn_angles_drawn_seeded_and_in_the_documented_range():
    env = gym.make("SlipSteerRover-v0", task="point_turn", initial_offset=(0, 0, 0))
    angles = []
    for seed in range(40):
        env.reset(seed=seed)
        angles.append(env.unwrapped.core.turn_target(0))
    angles = np.array(angles)
    lo, hi = tasks.TURN_ANGLE_RANGE
    assert np.all((np.abs(angles) >= lo) & (np.abs(angles) <= hi))
    assert (angles > 0).any() and (angles < 0).any()
    env.reset(seed=3)
    assert env.unwrapped.core.turn_target(0) == angles[3]
    _, info = env.reset(seed=3, options={"turn_angle": 0.5})
    assert env.unwrapped.core.turn_target(0) == 0.5 and info["path_length"] == 0.0
    obs, _ = env.reset(seed=3, options={"turn_angle": -0.5})
    assert obs[4] == pytest.approx(0.5, abs=1e-6)  # e_psi = psi - target, at rest at psi 0
    assert obs[5] == 0.0  # the speed error: the target speed of G is zero


def test_vector_point_turns_equal_single_envs():
    n, kw = 3, {"task": "point_turn", "max_episode_steps": 30}
    vec = gym.make_vec(
        "SlipSteerRover-v0", num_envs=n, vectorization_mode="vector_entry_point", **kw
    )
    singles = [gym.make("SlipSteerRover-v0", **kw) for _ in range(n)]
    obs, _ = vec.reset(seed=4)
    single = np.stack([e.reset(seed=4 + i)[0] for i, e in enumerate(singles)])
    np.testing.assert_array_equal(obs, single)
    a = np.tile(np.array([0.0, 0.8], np.float32), (n, 1))
    for _ in range(20):
        obs = vec.step(a)[0]
        single = np.stack([e.step(a[i])[0] for i, e in enumerate(singles)])
        np.testing.assert_array_equal(obs, single)


@pytest.mark.parametrize(
    "env_id, kwargs, match",
    [
        ("ConventionalSteerRover-v0", {"task": "point_turn"}, "needs slip steering"),
        ("ConventionalSteerRoverSlope-v0", {"task": "point_turn"}, "needs slip steering"),
        ("SlipSteerRover-v0", {"task": "point_turn", "turn_angle": 0.0}, "turn_angle"),
        ("SlipSteerRover-v0", {"task": "point_turn", "turn_angle": 4.0}, "turn_angle"),
        ("SlipSteerRover-v0", {"task": "point_turn", "turn_angle": "left"}, "turn_angle"),
        ("SlipSteerRover-v0", {"task": "point_turn", "radius": 5.0}, "radius"),
        ("SlipSteerRover-v0", {"task": "circle", "turn_angle": 1.0}, "point_turn task only"),
        ("SlipSteerRover-v0", {"task": "point_turn", "turn_tolerance": 0.0}, "turn_tolerance"),
    ],
)
def test_bad_point_turn_arguments_are_refused(env_id, kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make(env_id, **kwargs)


def test_bad_point_turn_reset_options_and_controllers():
    env = gym.make("SlipSteerRover-v0", task="point_turn")
    with pytest.raises(ValueError, match="turn_angle"):
        env.reset(seed=0, options={"turn_angle": float("nan")})
    with pytest.raises(ValueError, match="path"):
        env.reset(seed=0, options={"path": [[0, 0], [1, 0]]})
    with pytest.raises(ValueError, match="point_turn task only"):
        gym.make("SlipSteerRover-v0", task="circle").reset(options={"turn_angle": 1.0})
    with pytest.raises(ValueError, match="follows paths"):
        make_controller("lqr", env)
    with pytest.raises(ValueError, match="needs the point_turn task"):
        make_controller("breakaway_turn", gym.make("SlipSteerRover-v0"))
    for kwargs in ({"margin": -1.0}, {"gain": float("nan")}, {"band": 0.05}):
        with pytest.raises(ValueError, match=next(iter(kwargs))):
            make_controller("breakaway_turn", env, **kwargs)


def test_a_turn_is_done_within_the_tolerance_at_standstill_only():
    # the documented condition, at its edges (tolerance 0.02 rad, 0.01 m/s, 0.01 rad/s)
    done = tasks.turn_done
    assert done(0.019, 0.009, -0.009, 0.02) and done(-0.019, 0.0, 0.0, 0.02)
    assert not done(0.021, 0.0, 0.0, 0.02)
    assert not done(0.0, 0.011, 0.0, 0.02)
    assert not done(0.0, 0.0, -0.011, 0.02)
    # the errors of a turn: progress is -|e_psi|, the drift is the distance from the point
    seg, progress, drift, err, target = tasks.turn_errors(1.0, 2.0, 0.5, 4.0, 6.0, 0.5 + 0.2)
    assert (seg, target) == (0, 0.5)
    assert err == pytest.approx(0.2) and progress == pytest.approx(-0.2)
    assert drift == pytest.approx(5.0)
    assert tasks.turn_errors(0.0, 0.0, math.pi, 0.0, 0.0, -math.pi + 0.1)[3] == pytest.approx(0.1)
