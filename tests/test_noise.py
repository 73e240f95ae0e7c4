"""Observation noise, actuator noise and actuator delay (``obs_noise``, ``action_noise``,
``action_delay``): off by default, seeded, and nowhere but where they are documented."""

import gymnasium as gym
import numpy as np
import pytest

import rover_gym  # noqa: F401  (registers the ids)
from rover_gym.envs.rollout import Rollouts


def _episode(env, actions, seed=0):
    """Observations and full states of an episode under a fixed action sequence."""
    obs, _ = env.reset(seed=seed)
    observations, states = [obs], [env.unwrapped.core.y[0].copy()]
    applied = []
    for a in actions:
        obs, *_ = env.step(a)
        observations.append(obs)
        states.append(env.unwrapped.core.y[0].copy())
        applied.append(env.unwrapped.core.prev_action[0].copy())
    return np.array(observations), np.array(states), np.array(applied)


def _actions(n=300, dim=2, seed=0):
    return np.random.default_rng(seed).uniform(-0.5, 0.5, (n, dim)).astype(np.float32)


def test_the_defaults_are_noise_free():
    env = gym.make("SlipSteerRover-v0")
    cfg = env.unwrapped.cfg
    assert (cfg.obs_noise, cfg.action_noise, cfg.action_delay) == (0.0, 0.0, 0) and not cfg.noisy
    # zeros given explicitly are the defaults, bit for bit
    explicit = gym.make("SlipSteerRover-v0", obs_noise=0, action_noise=[0, 0], action_delay=0)
    a = _actions()
    for x, y in zip(_episode(env, a), _episode(explicit, a), strict=True):
        np.testing.assert_array_equal(x, y)


def test_observation_noise_is_seeded_per_element_and_leaves_the_physics_alone():
    env_id = "ConventionalSteerRover-v0"
    clean = gym.make(env_id, task="circle", radius=20.0)
    dim = clean.observation_space.shape[0]
    sigma = np.full(dim, 0.02)
    sigma[3] = 0.1  # the cross-track error noisier
    sigma[0] = 0.0  # and u exact
    noisy = gym.make(env_id, task="circle", radius=20.0, obs_noise=sigma)
    a = _actions()
    obs0, states0, _ = _episode(clean, a)
    obs1, states1, _ = _episode(noisy, a)
    np.testing.assert_array_equal(states1, states0)  # the noise never reaches the rover
    diff = (obs1 - obs0).astype(float)
    inside = np.abs(obs0) < 9.0  # away from the clip
    assert np.all(diff[:, 0] == 0.0)
    for j in range(1, dim):
        d = diff[inside[:, j], j]
        # 301 draws: the sample std within 15% of sigma (its relative error ~ 1/sqrt(600))
        assert abs(d.std() / sigma[j] - 1.0) < 0.15, j
        assert abs(d.mean()) < 4 * sigma[j] / np.sqrt(d.size), j
    assert np.all(np.abs(obs1) <= 10.0) and noisy.observation_space.contains(obs1[0])
    again = _episode(gym.make(env_id, task="circle", radius=20.0, obs_noise=sigma), a)[0]
    np.testing.assert_array_equal(again, obs1)  # seeded
    other = _episode(noisy, a, seed=1)[0]
    assert not np.array_equal(other[5:], obs1[5:])


def test_actuator_noise_is_what_the_rover_applies():
    # the applied action (the rover's previous action) is the given one plus N(0, sigma^2),
    # clipped; a noise-free env fed those applied actions drives the same trajectory
    sigma = np.array([0.05, 0.2])
    noisy = gym.make("SlipSteerRover-v0", task="straight", action_noise=sigma)
    a = np.zeros((400, 2), np.float32)
    a[:, 0] = 0.3
    _, states, applied = _episode(noisy, a)
    noise = applied - a
    inside = np.abs(applied) < 1.0
    for j in range(2):
        assert abs(noise[inside[:, j], j].std() / sigma[j] - 1.0) < 0.15
    clean = gym.make("SlipSteerRover-v0", task="straight")
    _, states_clean, _ = _episode(clean, applied)
    np.testing.assert_array_equal(states_clean, states)


@pytest.mark.parametrize("delay", [1, 3])
def test_a_delayed_action_is_applied_delay_periods_late(delay):
    # the env with action_delay = d under a_0, a_1, ... is the env without it under
    # 0 (d times), a_0, a_1, ...: an episode starts with d periods of zero action
    env_id = "ConventionalSteerRover-v0"
    a = _actions(200, 2, seed=3)
    late = gym.make(env_id, action_delay=delay)
    shifted = np.concatenate([np.zeros((delay, 2), np.float32), a[:-delay]])
    obs0, states0, _ = _episode(gym.make(env_id), shifted)
    obs1, states1, _ = _episode(late, a)
    np.testing.assert_array_equal(states1, states0)
    np.testing.assert_array_equal(obs1, obs0)
    # a reset forgets the actions not yet applied: the next episode starts the same way
    obs2, states2, _ = _episode(late, a)
    np.testing.assert_array_equal(states2, states1)


def test_a_non_finite_action_is_refused_when_given_not_when_applied():
    env = gym.make("SlipSteerRover-v0", action_delay=2)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"not finite at index \(1,\)"):
        env.step(np.array([0.0, np.nan], np.float32))


def test_rollouts_model_the_delay_but_not_the_noise():
    env = gym.make("SlipSteerRover-v0", action_delay=2, action_noise=0.1, obs_noise=0.1)
    env.reset(seed=0)
    for a in _actions(5):
        env.step(a)
    rollouts = Rollouts(env, 2)
    rollouts.load(env.unwrapped.core)
    np.testing.assert_array_equal(rollouts.core.pending[1], env.unwrapped.core.pending[0])
    plan = np.repeat(_actions(10)[None], 2, axis=0)
    first = rollouts.run(plan)
    rollouts.load(env.unwrapped.core)
    second = rollouts.run(plan)
    # noise-free: both rows and both runs are the same rollout
    np.testing.assert_array_equal(first.cross_track[0], first.cross_track[1])
    np.testing.assert_array_equal(first.cross_track, second.cross_track)
    # and it is the env's trajectory under the pending actions, then the plan
    quiet = gym.make("SlipSteerRover-v0", action_delay=2)
    quiet.reset(seed=0)
    quiet.unwrapped.core.y[:] = env.unwrapped.core.y
    quiet.unwrapped.core.pending[:] = env.unwrapped.core.pending
    for attr in ("prev_action", "control_angles", "steps", "path_index", "progress"):
        getattr(quiet.unwrapped.core, attr)[:] = getattr(env.unwrapped.core, attr)
    errors = [quiet.step(p)[4]["cross_track"] for p in plan[0]]
    np.testing.assert_array_equal(first.cross_track[0], errors)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"obs_noise": -0.1}, "obs_noise"),
        ({"obs_noise": float("nan")}, "obs_noise"),
        ({"obs_noise": "loud"}, "obs_noise"),
        ({"obs_noise": [0.1, 0.2]}, "obs_noise must be one number or"),
        ({"action_noise": [0.1, 0.2, 0.3]}, "action_noise must be one number or 2"),
        ({"action_noise": [[0.1]]}, "action_noise"),
        ({"action_delay": -1}, "action_delay"),
        ({"action_delay": 1.5}, "action_delay"),
        ({"action_delay": True}, "action_delay"),
    ],
)
def test_bad_noise_arguments_are_refused_naming_them(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make("SlipSteerRover-v0", **kwargs)
