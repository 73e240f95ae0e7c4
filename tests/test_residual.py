"""agents.residual: a learned correction on top of a reference controller."""

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import rover_gym  # noqa: F401
from agents import make_controller
from agents.residual import ResidualWrapper


def _controller_run(env_id, name, seed, steps, **kwargs):
    """The states and actions of the controller driving the raw env (the SB3-style loop of
    agents.evaluation.run_episode)."""
    env = gym.make(env_id, **kwargs)
    ctrl = make_controller(name, env)
    obs, _ = env.reset(seed=seed)
    state, start, states, actions = None, np.array([True]), [], []
    for _ in range(steps):
        action, state = ctrl.predict(obs, state=state, episode_start=start)
        start = np.array([False])
        obs, _, term, trunc, info = env.step(action)
        states.append(info["state"])
        actions.append(action)
        if term or trunc:
            break
    return np.array(states), np.array(actions)


@pytest.mark.parametrize(
    "env_id, name",
    [("SlipSteerRover-v0", "lqr"), ("ConventionalSteerRoverSlope-v0", "steady_state_feedforward")],
)
def test_a_zero_correction_runs_the_controller_bit_for_bit(env_id, name):
    # a second route: the controller on the raw env, in run_episode's loop
    states, actions = _controller_run(env_id, name, seed=3, steps=150, task="random")
    env = ResidualWrapper(gym.make(env_id, task="random"), controller=name)
    obs, _ = env.reset(seed=3)
    n_obs = env.env.observation_space.shape[0]
    for k in range(len(states)):
        # the observation ends with the controller's action for it
        np.testing.assert_array_equal(obs[n_obs:], actions[k])
        obs, _, term, trunc, info = env.step(np.zeros(env.action_space.shape, np.float32))
        np.testing.assert_array_equal(info["state"], states[k])
        np.testing.assert_array_equal(info["applied_action"], actions[k])
        if term or trunc:
            break


def test_a_correction_moves_the_action_by_its_scale_within_the_bounds():
    env = ResidualWrapper(gym.make("SlipSteerRover-v0"), controller="lqr", scale=0.3)
    env.reset(seed=0)
    *_, info = env.step(np.array([0.5, -1.0], np.float32))
    command = info["controller_action"]
    expected = np.clip(command + 0.3 * np.array([0.5, -1.0]), -1.0, 1.0)
    np.testing.assert_allclose(info["applied_action"], expected, rtol=1e-6)
    *_, info = env.step(np.array([5.0, 0.0], np.float32))  # clipped to the action space first
    assert math.isclose(info["applied_action"][0], min(info["controller_action"][0] + 0.3, 1.0),
                        rel_tol=1e-6)  # fmt: skip


def test_a_reset_restarts_the_controller():
    env = ResidualWrapper(gym.make("SlipSteerRover-v0"), controller="pid")
    first, _ = env.reset(seed=5)
    for _ in range(30):
        env.step(np.zeros(2, np.float32))
    again, _ = env.reset(seed=5)
    np.testing.assert_array_equal(first, again)


@pytest.mark.filterwarnings("ignore:.*is different from the unwrapped version")  # it is a wrapper
def test_the_wrapper_passes_gymnasium_s_checks():
    env = ResidualWrapper(gym.make("ConventionalSteerRover-v0"), controller="lqr")
    check_env(env, skip_render_check=True)
    n_act = env.action_space.shape[0]
    assert env.observation_space.shape[0] == env.env.observation_space.shape[0] + n_act


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(controller="mppi"), "read only the observation"),
        (dict(controller="kinematic_ackermann"), "slip-steering controllers"),
        (dict(controller="nope"), "controllers"),
        (dict(scale=0.0), r"scale must lie in \(0, 2\]"),
        (dict(scale=math.nan), "scale"),
        (dict(scale=True), "scale"),
        (dict(controller_kwargs=[1]), "controller_kwargs must be a dict"),
    ],
)
def test_bad_settings_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ResidualWrapper(gym.make("SlipSteerRover-v0"), **kwargs)
    env = ResidualWrapper(gym.make("SlipSteerRover-v0"))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([math.nan, 0.0], np.float32))


def test_the_batched_residual_env_is_the_wrapper_rover_by_rover():
    # VecResidual over the SB3 batch env against ResidualWrapper over single envs of the
    # vector env's seeds (seed + i): the same observations (controller action appended),
    # rewards and ends, with random corrections, across episode ends (autoreset)
    from agents.residual import VecResidual
    from rover_gym.envs.sb3 import make_sb3_vec_env

    n, kwargs = 3, dict(task="random", path_length=8.0, max_episode_steps=40)
    vec = VecResidual(make_sb3_vec_env("SlipSteerRover-v0", n, seed=7, **kwargs),
                      "SlipSteerRover-v0", kwargs, {"controller": "lqr", "scale": 0.5})  # fmt: skip
    singles = [ResidualWrapper(gym.make("SlipSteerRover-v0", **kwargs), "lqr", 0.5)
               for _ in range(n)]  # fmt: skip
    obs = vec.reset()
    single_obs = [env.reset(seed=7 + i)[0] for i, env in enumerate(singles)]
    np.testing.assert_array_equal(obs, np.stack(single_obs))
    rng, ends = np.random.default_rng(0), 0
    for _ in range(60):
        corrections = rng.uniform(-1, 1, (n, 2)).astype(np.float32)
        obs, rewards, dones, infos = vec.step(corrections)
        for i, env in enumerate(singles):
            o, r, term, trunc, _ = env.step(corrections[i])
            if term or trunc:
                np.testing.assert_array_equal(infos[i]["terminal_observation"], o)
                o, _ = env.reset()
                ends += 1
            assert dones[i] == (term or trunc)
            np.testing.assert_array_equal(obs[i], o)
            assert rewards[i] == np.float32(r)
    assert ends >= n  # every rover's episode ended at least once


def test_a_zero_correction_of_the_batched_env_runs_the_controller():
    from agents.residual import VecResidual
    from rover_gym.envs.sb3 import make_sb3_vec_env

    kwargs = dict(task="circle", max_episode_steps=50)
    plain = make_sb3_vec_env("ConventionalSteerRover-v0", 2, seed=1, **kwargs)
    vec = VecResidual(make_sb3_vec_env("ConventionalSteerRover-v0", 2, seed=1, **kwargs),
                      "ConventionalSteerRover-v0", kwargs, "lqr")  # fmt: skip
    ctrl = make_controller("lqr", gym.make("ConventionalSteerRover-v0", **kwargs))
    obs, got = plain.reset(), vec.reset()
    state, start = None, np.ones(2, dtype=bool)
    for _ in range(30):
        action, state = ctrl.predict(obs, state=state, episode_start=start)
        np.testing.assert_array_equal(got[:, -2:], action)
        obs, _, start, _ = plain.step(action)
        got, *_ = vec.step(np.zeros((2, 2), np.float32))
        np.testing.assert_array_equal(got[:, :-2], obs)
