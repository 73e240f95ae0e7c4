"""Helpers of the tests that hold two routes of the env equal: N single envs stepped as a
vector env steps them, a twin env given another env's full state, and the step-by-step
comparison of SB3's DummyVecEnv with the native SB3 adapter."""

import gymnasium as gym
import numpy as np

# everything of a rover's state that a step reads, beyond the env's configuration
CORE_STATE = ("y", "prev_action", "control_angles", "table", "flat_loads", "steps",
              "path_index", "progress", "pending")  # fmt: skip


def run_singles(env_id, n, seed, actions, **kw):
    """(observations, rewards, (terminated, truncated)) of n single envs seeded seed + i
    under ``actions`` (steps, n, A), each reset at the step after its episode ended with
    reward 0 (the vector env's next-step autoreset)."""
    envs = [gym.make(env_id, **kw) for _ in range(n)]
    obs = [e.reset(seed=seed + i)[0] for i, e in enumerate(envs)]
    done, history, rewards, ends = [False] * n, [np.array(obs)], [], []
    for act in actions:
        step_obs, step_rew, step_end = [], [], []
        for i, e in enumerate(envs):
            if done[i]:
                o, r, term, trunc = e.reset()[0], 0.0, False, False
            else:
                o, r, term, trunc, _ = e.step(act[i])
            done[i] = term or trunc
            step_obs.append(o)
            step_rew.append(r)
            step_end.append((term, trunc))
        history.append(np.array(step_obs))
        rewards.append(step_rew)
        ends.append(step_end)
    return np.array(history), np.array(rewards), np.array(ends)


def hold_state(twin_core, core, paths: bool = True) -> None:
    """Give ``twin_core`` (a core of the same configuration) the full state of ``core``:
    its :data:`CORE_STATE` arrays and, with ``paths``, its paths (without, the twin keeps
    the paths it built itself)."""
    for name in CORE_STATE:
        getattr(twin_core, name)[:] = getattr(core, name)
    if paths:
        twin_core.paths = core.paths


def assert_sb3_steps_equal(dummy, native, actions) -> int:
    """Step SB3's DummyVecEnv and the native adapter (both seeded alike) from their reset
    with each of ``actions`` and assert equal observations, rewards, dones and infos (an
    episode's last info of that step, its terminal observation and truncation flag);
    returns how many episodes ended."""
    np.testing.assert_array_equal(dummy.reset(), native.reset())
    ended = 0
    for act in actions:
        o1, r1, d1, i1 = dummy.step(act)
        o2, r2, d2, i2 = native.step(act)
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(d1, d2)
        for a, b, done in zip(i1, i2, d1, strict=True):
            # the info of an episode's last step is of that step, not of the new episode
            np.testing.assert_array_equal(a["state"], b["state"])
            assert a["reward_terms"] == b["reward_terms"]
            if done:
                ended += 1
                np.testing.assert_array_equal(a["terminal_observation"], b["terminal_observation"])
                assert a["TimeLimit.truncated"] == b["TimeLimit.truncated"]
    return ended
