"""Two routes of the env give the same trajectories, bit for bit, over drawn non-default
configurations (tests/strategies.py: vehicles of 2 to 4 axles, reward weights all distinct,
control period, substeps and integrator, slope or slope range, drive and steering limits,
the tire lag, target speed or its range, look-ahead, task or the user's path, noise and
delay): the vector env against N single envs, the SB3 adapter against SB3's DummyVecEnv,
rollouts against the env stepped with the same actions, and the compiled kernel against
the same functions run by the interpreter (NUMBA_DISABLE_JIT).

The ``ci`` profile (tests/conftest.py) draws the same examples on every run; a failure
prints the example and its reproduction blob."""

import os
import pickle
import subprocess
import sys

import gymnasium as gym
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from routes import assert_sb3_steps_equal, hold_state, run_singles
from strategies import configurations, env_configurations, env_id, examples

import rover_gym  # noqa: F401  (registers the ids)
from rover_gym.envs.rollout import Rollouts
from rover_gym.envs.sb3 import make_sb3_vec_env
from rover_gym.tasks import POINT_TURN

STEPS = 30


def _actions(space, rows, steps, seed):
    return (
        np.random.default_rng(seed).uniform(-1, 1, (steps, rows, *space.shape)).astype(np.float32)
    )


@settings(max_examples=examples(100))
@given(env_configurations(), st.integers(0, 2**16), st.integers(2, 4))
def test_the_vector_env_equals_single_envs(configuration, seed, n):
    steering, kw = configuration
    eid = env_id(steering)
    vec = gym.make_vec(eid, num_envs=n, vectorization_mode="vector_entry_point", **kw)
    actions = _actions(vec.single_action_space, n, STEPS, seed)
    single_obs, single_rew, single_end = run_singles(eid, n, seed, actions, **kw)
    obs, _ = vec.reset(seed=seed)
    history, rewards, ends = [obs], [], []
    for act in actions:
        obs, rew, term, trunc, _ = vec.step(act)
        history.append(obs)
        rewards.append(rew)
        ends.append(np.stack([term, trunc], axis=-1))
    np.testing.assert_array_equal(np.array(history), single_obs)
    np.testing.assert_array_equal(np.array(rewards), single_rew)
    np.testing.assert_array_equal(np.array(ends), single_end)


@settings(max_examples=examples(60))
@given(env_configurations(), st.integers(0, 2**16), st.integers(2, 3))
def test_the_sb3_adapter_equals_dummy_vec_env(configuration, seed, n):
    from stable_baselines3.common.vec_env import DummyVecEnv

    steering, kw = configuration
    eid = env_id(steering)
    dummy = DummyVecEnv([lambda: gym.make(eid, **kw) for _ in range(n)])
    native = make_sb3_vec_env(eid, n, **kw)
    dummy.seed(seed)
    native.seed(seed)
    assert_sb3_steps_equal(dummy, native, _actions(native.action_space, n, STEPS, seed))


@settings(max_examples=examples(60))
@given(configurations(), st.integers(0, 2**16), st.integers(0, 12), st.integers(0, 3))
def test_rollouts_equal_the_env_stepped_with_the_same_actions(configuration, seed, warmup, delay):
    """From a mid-episode state (``warmup`` steps in), each rollout of a batch is the env
    stepped from that state with the rollout's actions (a twin env holding the env's full
    state, its queue of delayed actions too), to its end; rollouts model the action delay
    but no noise, so the configurations carry a delay and no noise."""
    steering, kw = configuration
    kw = dict(kw, max_episode_steps=None, action_delay=delay)
    eid = env_id(steering)
    env = gym.make(eid, **kw)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(warmup):
        *_, term, trunc, _ = env.step(rng.uniform(-1, 1, env.action_space.shape))
        if term or trunc:
            env.reset(seed=seed)
            break
    rollouts = Rollouts(env, 3)
    actions = rng.uniform(-1, 1, (3, 20, env.action_space.shape[0]))
    rollouts.load(env.unwrapped.core)
    result = rollouts.run(actions, states=True)
    for k in range(3):
        twin = gym.make(eid, **kw)
        twin.reset(seed=seed)
        hold_state(twin.unwrapped.core, env.unwrapped.core)
        for t in range(actions.shape[1]):
            _, reward, terminated, _, info = twin.step(actions[k, t])
            np.testing.assert_array_equal(result.states[k, t], info["state"])
            assert result.reward[k, t] == reward
            assert result.terminated[k, t] == terminated
            if terminated:
                break


_INTERPRETED = """
import pickle, sys
import numba, numpy as np
assert numba.config.DISABLE_JIT
sys.path.insert(0, sys.argv[3])
from test_equalities import _compiled_states
with open(sys.argv[1], "rb") as fh:
    eid, kw, seed, actions = pickle.load(fh)
np.save(sys.argv[2], _compiled_states(eid, kw, seed, actions))
"""


def _compiled_states(eid, kw, seed, actions):
    """The states of an env under ``actions``, reset where an episode ends (compiled, or
    interpreted in the subprocess of NUMBA_DISABLE_JIT=1)."""
    env = gym.make(eid, **kw)
    env.reset(seed=seed)
    states = []
    for act in actions:
        *_, term, trunc, info = env.step(act)
        states.append(info["state"])
        if term or trunc:
            env.reset()
    return np.array(states)


@settings(max_examples=examples(8))
@given(env_configurations(), st.integers(0, 2**16))
def test_the_compiled_step_equals_the_interpreted_one(tmp_path_factory, configuration, seed):
    """NUMBA_DISABLE_JIT=1 runs the kernel's functions in the interpreter: IEEE arithmetic
    in the same order and the same libm calls, so the same states to the last bit."""
    steering, kw = configuration
    eid = env_id(steering)
    if kw.get("task") == POINT_TURN:
        kw = dict(kw, max_episode_steps=12)
    space = gym.make(eid, **kw).action_space
    actions = _actions(space, 1, 12, seed)[:, 0]
    folder = tmp_path_factory.mktemp("interpreted")
    job, out = folder / "job.pkl", folder / "states.npy"
    with open(job, "wb") as fh:
        pickle.dump((eid, kw, seed, actions), fh)
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    here = os.path.dirname(__file__)
    subprocess.run([sys.executable, "-c", _INTERPRETED, str(job), str(out), here], env=env,
                   check=True, timeout=600)  # fmt: skip
    np.testing.assert_array_equal(np.load(out), _compiled_states(eid, kw, seed, actions))
