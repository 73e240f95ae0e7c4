"""Reference controllers: path following, determinism, and the paper's feedforward analysis."""

import math

import gymnasium as gym
import numpy as np
import pytest
from scipy.optimize import brentq
from stable_baselines3.common.evaluation import evaluate_policy

import rover_gym  # noqa: F401  (registers the ids)
from agents import CONTROLLERS, make_controller
from rover_gym import steady_state, steering

FEEDBACK = {
    "SlipSteerRover-v0": ["linear_feedforward", "steady_state_feedforward", "pid"],
    "ConventionalSteerRover-v0": [
        "kinematic_ackermann",
        "linear_feedforward",
        "steady_state_feedforward",
        "pid",
    ],
}


def _episode(env_id, name, seed=0, **kw):
    env = gym.make(env_id, **kw)
    ctrl = make_controller(name, env)
    obs, _ = env.reset(seed=seed)
    errors, actions, done = [], [], False
    while not done:
        action, _ = ctrl.predict(obs)
        obs, _, term, trunc, info = env.step(action)
        errors.append(info["cross_track"])
        actions.append(action)
        done = term or trunc
    return np.array(errors), np.array(actions), info


@pytest.mark.parametrize("env_id, name", [(e, n) for e, names in FEEDBACK.items() for n in names])
def test_feedback_controllers_follow_the_20m_circle(env_id, name):
    errors, actions, info = _episode(
        env_id, name, task="circle", radius=20.0, target_speed=1.0, max_episode_steps=2000
    )
    assert info["success"]
    assert np.sqrt(np.mean(errors**2)) < 0.1
    again, actions2, _ = _episode(
        env_id, name, task="circle", radius=20.0, target_speed=1.0, max_episode_steps=2000
    )
    np.testing.assert_array_equal(actions, actions2)  # deterministic


@pytest.mark.parametrize("name", ["steady_state_feedforward", "pid"])
def test_controllers_drive_at_the_episode_target_speed_read_from_the_observation(name):
    # with target_speed_range the controllers read the episode's target from the observation
    # (its last element); their speed loop must settle there, checked against the env's draw
    env = gym.make(
        "SlipSteerRover-v0", task="circle", radius=20.0, target_speed_range=(0.3, 2.0),
        max_episode_steps=600,
    )  # fmt: skip
    ctrl = make_controller(name, env)
    for v_ref in (0.4, 1.8):
        ctrl.reset()
        obs, info = env.reset(seed=0, options={"target_speed": v_ref})
        speeds, done = [], False
        while not done:
            obs, _, term, trunc, info = env.step(ctrl.predict(obs)[0])
            speeds.append(info["speed"])
            done = term or trunc
        assert info["success"] or len(speeds) == 600
        assert np.mean(speeds[-100:]) == pytest.approx(v_ref, rel=0.03)


def test_controllers_work_with_sb3_evaluate_policy_on_a_vector_env():
    from stable_baselines3.common.vec_env import DummyVecEnv

    env = DummyVecEnv(
        [lambda: gym.make("ConventionalSteerRover-v0", task="circle", max_episode_steps=50)] * 3
    )
    ctrl = make_controller(
        "linear_feedforward", gym.make("ConventionalSteerRover-v0", task="circle")
    )
    mean, std = evaluate_policy(ctrl, env, n_eval_episodes=3, warn=False)
    assert np.isfinite(mean) and mean > 0


def test_state_is_carried_and_episode_start_clears_it():
    env = gym.make("SlipSteerRover-v0")
    ctrl = make_controller("pid", env)
    obs, _ = env.reset(seed=0)
    _, state = ctrl.predict(obs)
    _, state = ctrl.predict(obs, state=state)
    assert np.any(state != 0)
    # a started episode begins from a zero state: the same action and state as a fresh
    # controller's first step on the same observation
    action, cleared = ctrl.predict(obs, state=state, episode_start=np.array([True]))
    fresh_action, fresh = make_controller("pid", env).predict(obs)
    np.testing.assert_array_equal(cleared, fresh)
    np.testing.assert_array_equal(action, fresh_action)
    assert not np.array_equal(cleared, ctrl.predict(obs, state=state)[1])
    batch = np.stack([obs, obs])
    actions, states = ctrl.predict(batch, state=np.zeros((2, 2)))
    assert actions.shape == (2, 2) and states.shape == (2, 2)
    np.testing.assert_array_equal(actions[0], actions[1])


def test_mode_checks():
    with pytest.raises(ValueError, match="slip"):
        make_controller("kinematic_ackermann", gym.make("SlipSteerRover-v0"))
    with pytest.raises(ValueError, match="unknown controller"):
        make_controller("mpc", gym.make("SlipSteerRover-v0"))
    assert set(CONTROLLERS) >= {
        "kinematic_ackermann",
        "linear_feedforward",
        "pid",
        "steady_state_feedforward",
        "linear_feedforward_pure",
    }


def _held_radius(env_id, vehicle, radius, speed, seconds=80.0):
    """Run pure linear feedforward on a circle; the radius its path settles to."""
    env = gym.make(
        env_id,
        vehicle=vehicle,
        task="circle",
        radius=radius,
        target_speed=speed,
        max_cross_track=1e6,
        max_episode_steps=100000,
        initial_offset=(0, 0, 1),
    )
    ctrl = make_controller("linear_feedforward_pure", env)
    obs, info = env.reset(seed=0, options={"initial_state": [0, 0, 0, speed, 0, 0]})
    for _ in range(int(seconds / 0.1)):
        action, _ = ctrl.predict(obs)
        obs, _, term, _, info = env.step(action)
        assert not info["sim_unstable"]
    state = info["state"]
    return math.hypot(state[3], state[4]) / state[5], action, env.unwrapped


def test_pure_linear_feedforward_slip_on_large_and_small_circles():
    speed = 1.0
    # 1000 m: the linearized model is right (paper 5.1.4)
    got, _, _ = _held_radius("SlipSteerRover-v0", "mer", 1000.0, speed)
    assert got == pytest.approx(1000.0, rel=0.01)
    # 20 m: the linear dF_x is too large; the rover settles where the nonlinear steady state
    # for that dF_x lies, a tighter circle
    got, action, env = _held_radius("SlipSteerRover-v0", "mer", 20.0, speed)
    dfx = float(action[1]) * env.max_differential_force
    predicted = brentq(lambda r: steady_state.slip_steady_state("mer", r, speed).dfx - dfx, 5, 20)
    assert got == pytest.approx(predicted, rel=0.005)
    assert got < 0.9 * 20.0
    # 5 m: the linear dF_x exceeds the largest dF_x of any steady turn of the nonlinear model
    # at this speed, so no steady turn exists and the rover spins up to its wheel-speed limit
    _, action, env = _held_radius("SlipSteerRover-v0", "mer", 5.0, speed, seconds=30.0)
    dfx = float(action[1]) * env.max_differential_force
    peak = max(steady_state.slip_steady_state("mer", r, speed).dfx for r in np.geomspace(2, 50, 40))
    assert dfx > peak
    state = env.core.y[0, :6]
    assert state[5] * 0.5 * max(env.vehicle.track) > 0.9 * env.cfg.max_wheel_speed


def test_pure_linear_feedforward_conventional_on_large_and_small_circles():
    speed = 2.5
    got, _, _ = _held_radius("ConventionalSteerRover-v0", "mer", 1000.0, speed)
    assert got == pytest.approx(1000.0, rel=0.01)
    got, action, env = _held_radius("ConventionalSteerRover-v0", "mer", 5.0, speed)
    delta = float(action[1]) * env.max_steer_angle
    nonlinear = steady_state.dynamic_steady_state(
        "mer", None, speed, steer=steering.ackermann_angles(env.vehicle, delta, -delta)
    )
    assert got == pytest.approx(nonlinear.radius, rel=0.002)
    # the linear gain was asked for 5 m; the understeering rover runs wide, as the nonlinear
    # model says
    assert got > 1.02 * 5.0
