"""The compiled step kernel (backend="numba") against the numpy reference path of the core.

The two backends evaluate the same equations in the same order; they are not bitwise equal
because numpy's vectorised sin/exp/atan/tanh and the kernels' own (rover_gym.envs._vmath,
within 2 epsilons of numpy's: tests/test_vmath.py) round some results differently in the
last bit. Every comparison below is therefore step by step, with
tolerances that follow from that: states to 1e-9 (last-bit differences grow little over a
few hundred steps of a damped system), float32 observations to their own resolution, except
where noted for the cross-track error at path vertices.
"""

import gymnasium as gym
import numpy as np
import pytest

import rover_gym
from rover_gym.envs import core as core_module
from rover_gym.envs import layout as L
from rover_gym.envs.sb3 import make_sb3_vec_env

pytestmark = pytest.mark.skipif(not core_module.numba_available(), reason="numba is not installed")

# At a path vertex the closest point of two adjacent segments is the same point, and which
# segment wins is decided by last-bit rounding. The cross-track error is then e.n_k or
# e.n_k+1 for the same vector e (vertex -> G), and e lies between the two normals, so the two
# differ by at most |e| (1 - cos(dtheta)) <= |e| dtheta^2 / 2, with |e| <= max_cross_track =
# 2 m and dtheta = spacing / min_path_radius = 0.1 / 5 rad: 4e-4 m, or 2e-4 in the
# observation (cross_track / 2 m) and 2e-4 in the reward's cross-track term.
VERTEX_TOL = 2.0 * 0.02**2 / 2
CROSS_TRACK_OBS = 3  # index of cross_track in the observation


CASES = [
    ("SlipSteerRover-v0", {}),
    ("SlipSteerRoverSlope-v0", {"randomize": True}),
    ("SlipSteerRoverSlope-v0", {"target_speed_range": (0.2, 2.5)}),
    ("ConventionalSteerRover-v0", {}),
    ("ConventionalSteerRoverSlope-v0", {"steer_mode": "two_angle", "max_steer_rate": 1.0}),
    ("ConventionalSteerRover-v0", {"steer_mode": "front", "vehicle": "lrv"}),
    ("SlipSteerRover-v0", {"vehicle": "lrv", "rolling_resistance": 0.0, "interaction": False}),
]


def _actions(shape, steps, seed):
    """Smooth random actions (a random walk), forward drive: they wander off paths too."""
    rng = np.random.default_rng(seed)
    walk = np.cumsum(rng.normal(scale=0.15, size=(steps, *shape)), axis=0)
    act = np.clip(walk, -1.0, 1.0)
    act[..., 0] = 0.2 + 0.6 * np.abs(np.tanh(act[..., 0]))
    return act.astype(np.float32)


def _vector(env_id, backend, n, **kwargs):
    return gym.make_vec(
        env_id, num_envs=n, vectorization_mode="vector_entry_point", backend=backend, **kwargs
    )


def _close_info(a, b):
    assert set(a) == set(b)
    for key in a:
        if isinstance(a[key], dict):
            assert set(a[key]) == set(b[key])
            for term in a[key]:
                tol = VERTEX_TOL if term == "cross_track" else 1e-9
                np.testing.assert_allclose(a[key][term], b[key][term], rtol=0, atol=tol)
        elif key.startswith("_"):
            np.testing.assert_array_equal(a[key], b[key])
        else:
            tol = 2.0 * VERTEX_TOL if key == "cross_track" else 1e-9
            va, vb = np.asarray(a[key], dtype=float), np.asarray(b[key], dtype=float)
            scale = max(1.0, float(np.abs(va).max(initial=0.0)))
            np.testing.assert_allclose(va, vb, rtol=0, atol=tol * scale, err_msg=key)


@pytest.mark.parametrize(("env_id", "kwargs"), CASES)
def test_compiled_vector_env_equals_the_numpy_reference_step_by_step(env_id, kwargs):
    n, steps = 4, 300
    ref, fast = _vector(env_id, "numpy", n, **kwargs), _vector(env_id, "numba", n, **kwargs)
    assert ref.unwrapped.core.backend == "numpy" and fast.unwrapped.core.backend == "numba"
    obs_r, _ = ref.reset(seed=7)
    obs_f, _ = fast.reset(seed=7)
    np.testing.assert_array_equal(obs_r, obs_f)
    ends = 0
    for act in _actions(ref.action_space.shape, steps, seed=1):
        out_r, out_f = ref.step(act), fast.step(act)
        np.testing.assert_allclose(
            ref.unwrapped.core.y, fast.unwrapped.core.y, rtol=1e-9, atol=1e-9
        )
        obs_r, obs_f = out_r[0], out_f[0]
        other = np.arange(obs_r.shape[1]) != CROSS_TRACK_OBS
        np.testing.assert_allclose(obs_r[:, other], obs_f[:, other], rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(
            obs_r[:, CROSS_TRACK_OBS], obs_f[:, CROSS_TRACK_OBS], atol=VERTEX_TOL
        )
        np.testing.assert_allclose(out_r[1], out_f[1], rtol=0, atol=VERTEX_TOL)
        np.testing.assert_array_equal(out_r[2], out_f[2])  # terminated
        np.testing.assert_array_equal(out_r[3], out_f[3])  # truncated
        _close_info(out_r[4], out_f[4])
        ends += int(out_r[2].sum() + out_r[3].sum())
    assert ends > 0  # the autoreset path ran too


@pytest.mark.parametrize("env_id", rover_gym.ENV_IDS)
def test_single_env_info_has_the_same_keys_types_and_values(env_id):
    envs = [gym.make(env_id, backend=b) for b in ("numpy", "numba")]
    for env in envs:
        env.reset(seed=3)
    for act in _actions(envs[0].action_space.shape, 40, seed=2):
        outs = [env.step(act) for env in envs]
        (obs_r, rew_r, term_r, trunc_r, info_r), (obs_f, rew_f, term_f, trunc_f, info_f) = outs
        assert type(rew_r) is type(rew_f) is float
        assert type(term_f) is bool and type(trunc_f) is bool
        assert obs_f.dtype == np.float32 and obs_f.shape == obs_r.shape
        assert (term_r, trunc_r) == (term_f, trunc_f)
        for key, value in info_r.items():
            assert type(info_f[key]) is type(value), key
            if isinstance(value, np.ndarray):
                assert info_f[key].shape == value.shape, key
        _close_info(info_r, info_f)
        if term_r or trunc_r:
            for env in envs:
                env.reset()


def test_sb3_adapter_compiled_equals_numpy():
    ref = make_sb3_vec_env("SlipSteerRover-v0", 3, seed=4, backend="numpy")
    fast = make_sb3_vec_env("SlipSteerRover-v0", 3, seed=4, backend="numba")
    np.testing.assert_array_equal(ref.reset(), fast.reset())
    for act in _actions((3, 2), 200, seed=5):
        ref.step_async(act)
        fast.step_async(act)
        (o_r, r_r, d_r, i_r), (o_f, r_f, d_f, i_f) = ref.step_wait(), fast.step_wait()
        np.testing.assert_allclose(o_r, o_f, atol=VERTEX_TOL)
        np.testing.assert_array_equal(d_r, d_f)
        np.testing.assert_allclose(r_r, r_f, atol=VERTEX_TOL)
        for a, b in zip(i_r, i_f, strict=True):
            if "terminal_observation" in a:
                assert a["TimeLimit.truncated"] == b["TimeLimit.truncated"]
                a, b = dict(a), dict(b)
                term_a, term_b = a.pop("terminal_observation"), b.pop("terminal_observation")
                np.testing.assert_allclose(term_a, term_b, atol=VERTEX_TOL)
            _close_info(a, b)


def test_bad_actions_raise_the_same_errors_and_change_nothing():
    for backend in ("numpy", "numba"):
        env = gym.make("SlipSteerRover-v0", backend=backend).unwrapped
        env.reset(seed=0)
        env.step(np.array([0.5, 0.1], np.float32))
        before = env.core.y.copy(), env.core.prev_action.copy(), env.core.steps.copy()
        with pytest.raises(ValueError, match=r"not finite at index \(1,\)"):
            env.step(np.array([0.0, np.nan], np.float32))
        with pytest.raises(ValueError, match="shape"):
            env.step(np.zeros(3, np.float32))
        after = env.core.y, env.core.prev_action, env.core.steps
        for x, y in zip(before, after, strict=True):
            np.testing.assert_array_equal(x, y)
    vec = _vector("SlipSteerRover-v0", "numba", 3)
    vec.reset(seed=0)
    act = np.zeros((3, 2), np.float32)
    act[2, 0] = np.inf
    with pytest.raises(ValueError, match=r"not finite at index \(2, 0\)"):
        vec.step(act)


def test_backend_selection(monkeypatch):
    assert gym.make("SlipSteerRover-v0").unwrapped.core.backend == "numba"  # auto
    with pytest.raises(ValueError, match="backend"):
        gym.make("SlipSteerRover-v0", backend="cuda")
    monkeypatch.setattr(core_module, "numba_available", lambda: False)
    assert gym.make("SlipSteerRover-v0").unwrapped.core.backend == "numpy"
    with pytest.raises(ImportError, match="numba"):
        gym.make("SlipSteerRover-v0", backend="numba")


def test_a_large_batch_spread_over_threads_equals_single_envs():
    # the same rovers as rows of one batch split over numba's threads and alone: rows of
    # full SIMD blocks, and the last block of SIMD_MIN - 1 rovers that goes rover by rover
    n = 4 * core_module.PARALLEL_MIN_ENVS + L.SIMD_MIN - 1
    assert n % L.BLOCK == L.SIMD_MIN - 1  # the layout this test is about
    big = _vector("SlipSteerRover-v0", "numba", n)
    big.reset(seed=0)
    rows = [*range(8), *range(n - L.SIMD_MIN + 1, n)]
    singles = [gym.make("SlipSteerRover-v0", backend="numba").unwrapped for _ in rows]
    for i, env in zip(rows, singles, strict=True):
        env.reset(seed=i)
    done = np.zeros(len(singles), dtype=bool)
    for act in _actions((n, 2), 60, seed=3):
        obs, _, term, trunc, _ = big.step(act)
        for k, (i, env) in enumerate(zip(rows, singles, strict=True)):
            if done[k]:  # next-step autoreset of the vector env
                o, _ = env.reset()
                done[k] = False
            else:
                o, _, t1, t2, _ = env.step(act[i])
                done[k] = t1 or t2
                assert (t1, t2) == (term[i], trunc[i])
            np.testing.assert_array_equal(o, obs[i])  # same code, same rounding


def test_a_coasting_rover_leaves_no_subnormal_floats():
    # coasting to rest, speeds decay exponentially towards 0; both backends flush values
    # below FLUSH_BELOW to exactly 0 instead of running into subnormal (slow) floats
    for backend in ("numpy", "numba"):
        env = gym.make("SlipSteerRover-v0", backend=backend, task="straight").unwrapped
        env.reset(seed=0, options={"initial_state": [0, 0, 0, 0.3, 0, 0]})
        for _ in range(900):
            env.step(np.zeros(2, np.float32))
        y = np.abs(env.core.y)
        assert not np.any((y > 0) & (y < 1e-100))
        assert np.all(y[0, 3:6] == 0.0)  # at rest exactly


def test_ctrl_c_during_compilation_is_held_back_until_it_ends():
    # numba's compiler is not safe against a KeyboardInterrupt mid-compilation (a later call
    # then fails with "no compiled object yet", or the interrupt is lost): the core compiles
    # inside _sigint_deferred, which delivers the interrupt when the block is done
    import os
    import signal

    # Python's own handler, installed here: a shell starting this run in the background may
    # have left SIGINT ignored
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        reached_end = False
        with pytest.raises(KeyboardInterrupt):
            with core_module._sigint_deferred():
                os.kill(os.getpid(), signal.SIGINT)
                reached_end = True
        assert reached_end
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored
    finally:
        signal.signal(signal.SIGINT, previous)
