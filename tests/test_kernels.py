"""The compiled env step (rover_gym.envs.kernels) against a reference assembled from the
public physics library (tests/env_reference.py), over randomly drawn configurations.

A configuration is drawn over the documented ranges of every keyword argument that reaches
the step (vehicle and randomisation, steering mode, reward weights all distinct, control
period and substeps, slope or slope range, drive and steering limits, tire lag, target
speed or its range, look-ahead, task), and some rovers are started from random states. At
every step the reference starts from the kernel's state before the step, so one bad input
shows at the step it is used. The two evaluate the same scalar formulas in another
arrangement: states and forces agree to a few ulps (tolerance 1e-12 relative), float32
observations to their resolution.
"""

import math
import os
import subprocess
import sys

import env_reference as ref
import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from strategies import configurations

import rover_gym
from rover_gym.envs import _compiled
from rover_gym.envs import layout as L
from rover_gym.envs.config import build_config
from rover_gym.envs.core import RoverCore
from rover_gym.physics import dynamics
from rover_gym.physics.vehicles import MER

TOL = 1e-12


def _actions(shape, steps, seed):
    """Smooth random actions (a random walk), forward drive: they wander off paths too."""
    rng = np.random.default_rng(seed)
    walk = np.cumsum(rng.normal(scale=0.15, size=(steps, *shape)), axis=0)
    act = np.clip(walk, -1.0, 1.0)
    act[..., 0] = 0.2 + 0.6 * np.abs(np.tanh(act[..., 0]))
    return act.astype(np.float32)


def _random_state(rng, core, i):
    """A random physical state of rover i near the start of its path (slips within +-1)."""
    y = np.zeros(core.state_dim)
    y[:3] = rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(-math.pi, math.pi)
    y[3:6] = rng.uniform(-2.5, 2.5), rng.uniform(-1.0, 1.0), rng.uniform(-2.0, 2.0)
    y[6 : 6 + core.n_wheels] = rng.uniform(-1.0, 1.0, core.n_wheels)
    core.y[i] = y


def _check_row(core, i, expected, obs, reward, terminated, truncated, info):
    np.testing.assert_allclose(core.y[i], expected["y"], rtol=TOL, atol=TOL)
    np.testing.assert_allclose(obs[i], expected["obs"], rtol=1e-6, atol=1e-6)
    assert reward[i] == pytest.approx(expected["reward"], rel=TOL, abs=TOL)
    for name, value in expected["terms"].items():
        assert info["reward_terms"][name][i] == pytest.approx(value, rel=TOL, abs=TOL), name
    assert bool(terminated[i]) == expected["terminated"]
    assert bool(truncated[i]) == expected["truncated"]
    for key, value in expected["info"].items():
        got = info[key][i]
        if isinstance(value, bool):
            assert bool(got) == value, key
        else:
            scale = max(1.0, float(np.max(np.abs(value))))
            np.testing.assert_allclose(got, value, rtol=TOL, atol=TOL * scale, err_msg=key)


@pytest.mark.property
@given(configurations(), st.integers(0, 2**16), st.booleans())
def test_the_kernel_equals_the_library_reference_over_random_configurations(
    configuration, seed, random_states
):
    _compare_with_the_reference(*configuration, seed, random_states)


@pytest.mark.parametrize("random_states", [False, True])
@pytest.mark.parametrize(
    "kwargs",
    [
        {"task": "point_turn", "vehicle": "mer"},
        {"task": "point_turn", "vehicle": "lrv", "turn_angle": -1.0, "turn_tolerance": 0.3,
         "slope_deg": 10.0, "target_speed": 0.4, "max_episode_steps": 12},
    ],
)  # fmt: skip
def test_the_kernel_equals_the_reference_on_turns_on_the_spot(kwargs, random_states):
    # the point_turn task every time (the random configurations draw it now and then)
    _compare_with_the_reference("slip", dict(kwargs), 7, random_states)


def _compare_with_the_reference(steering, kwargs, seed, random_states):
    core = RoverCore(build_config(steering, kwargs), 3)
    rng = np.random.default_rng(seed)
    for i in range(core.n):
        core.seed(i, seed + i)
        core.reset_row(i)
    if random_states:
        for i in range(core.n):
            _random_state(rng, core, i)
    for action in _actions((core.n, core.action_dim), 25, seed):
        expected = [ref.step_row(core, i, action[i]) for i in range(core.n)]
        obs, reward, terminated, truncated, info = core.step(action)
        for i in range(core.n):
            _check_row(core, i, expected[i], obs, reward, terminated, truncated, info)
            if terminated[i] or truncated[i]:
                core.reset_row(i)


def test_a_non_default_reward_weight_read_from_another_slot_is_caught():
    # the bug this file was written for: the control-rate weight read from the control
    # period's slot gives another reward than the reference at these settings
    kwargs = {"reward_weights": {"control_rate": 1.0}, "control_dt": 0.05, "substeps": 2}
    core = RoverCore(build_config("slip", kwargs), 2)
    for i in range(2):
        core.seed(i, i)
        core.reset_row(i)
    action = np.array([[0.5, 1.0], [0.5, -1.0]])
    expected = [ref.step_row(core, i, action[i]) for i in range(2)]
    _, reward, *_ = core.step(action)
    # the reference at the control period's value instead of the weight differs by this much
    assert abs(expected[0]["terms"]["control_rate"]) > 0.4
    np.testing.assert_allclose(reward, [e["reward"] for e in expected], rtol=TOL, atol=TOL)


def _drive_states(env_id):
    env = gym.make(env_id, randomize=True)
    env.reset(seed=3)
    states = []
    for k in range(40):
        env.step(np.array([0.6, 0.3 * (-1) ** k], np.float32))
        states.append(env.unwrapped.core.y.copy())
    return np.array(states)


def _library_etd_steps():
    """Three exponential RK4 steps of the library's relaxed model (the env's integrator
    option, from the library side: the stage formulas' Python functions on arrays)."""
    from rover_gym.physics import integrators

    vehicle = MER
    n = vehicle.n_wheels
    y = np.zeros(9 + n)
    y[3], y[5], y[6 : 6 + n] = 1.0, 0.05, np.linspace(-0.1, 0.1, n)
    command = np.full(n, 20.0)
    out = [y]
    for _ in range(3):
        out.append(integrators.etdrk4_step(
            lambda x, u: dynamics.relaxed_rhs(vehicle, x, 0.0, u),
            lambda x, u: dynamics.relaxed_lag_rates(vehicle, x, 0.0), out[-1], command, 0.025,
        ))  # fmt: skip
    return np.array(out)


def test_the_same_functions_run_as_python_give_the_same_steps(tmp_path):
    # NUMBA_DISABLE_JIT=1 runs the kernel's and the library's functions in the interpreter
    # (for a debugger): IEEE arithmetic in the same order, the same libm calls, so the
    # same trajectories as compiled, to the last bit
    ids = ("SlipSteerRoverSlope-v0", "ConventionalSteerRover-v0")
    script = (
        "import sys, numba, numpy as np\n"
        "assert numba.config.DISABLE_JIT\n"
        "sys.path.insert(0, sys.argv[2])\n"
        "from test_kernels import _drive_states, _library_etd_steps\n"
        f"np.savez(sys.argv[1], library_etd=_library_etd_steps(),\n"
        f"         **{{eid: _drive_states(eid) for eid in {ids!r}}})\n"
    )
    out = tmp_path / "interpreted.npz"
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    here = os.path.dirname(__file__)
    subprocess.run([sys.executable, "-c", script, str(out), here], env=env, check=True, timeout=600)
    interpreted = np.load(out)
    for eid in ids:
        np.testing.assert_array_equal(interpreted[eid], _drive_states(eid))
    np.testing.assert_array_equal(interpreted["library_etd"], _library_etd_steps())


def test_bad_actions_raise_and_change_nothing():
    env = gym.make("SlipSteerRover-v0").unwrapped
    env.reset(seed=0)
    env.step(np.array([0.5, 0.1], np.float32))
    before = env.core.y.copy(), env.core.prev_action.copy(), env.core.steps.copy()
    with pytest.raises(ValueError, match=r"not finite at index \(1,\)"):
        env.step(np.array([0.0, np.nan], np.float32))
    with pytest.raises(ValueError, match=r"shape \(2,\), got \(3,\)"):
        env.step(np.zeros(3, np.float32))
    with pytest.raises(ValueError, match=r"shape \(2,\), got \(1, 2\)"):
        env.step(np.zeros((1, 2), np.float32))  # a batch of one is not an action
    after = env.core.y, env.core.prev_action, env.core.steps
    for x, y in zip(before, after, strict=True):
        np.testing.assert_array_equal(x, y)
    vec = gym.make_vec("SlipSteerRover-v0", num_envs=3, vectorization_mode="vector_entry_point")
    vec.reset(seed=0)
    act = np.zeros((3, 2), np.float32)
    act[2, 0] = np.inf
    with pytest.raises(ValueError, match=r"not finite at index \(2, 0\)"):
        vec.step(act)
    with pytest.raises(ValueError, match=r"shape \(3, 2\), got \(2,\)"):
        vec.step(np.zeros(2, np.float32))


def test_backend_selection():
    assert gym.make("SlipSteerRover-v0", backend="numba").unwrapped.cfg.backend == "numba"
    with pytest.raises(ValueError, match="backend"):
        gym.make("SlipSteerRover-v0", backend="cuda")
    # the removed second implementation: the error says how to run the one step as Python
    for name in ("numpy", "python"):
        with pytest.raises(ValueError, match="NUMBA_DISABLE_JIT"):
            gym.make("SlipSteerRover-v0", backend=name)


@pytest.mark.parametrize(
    "env_id, kwargs",
    [
        ("SlipSteerRover-v0", {}),  # 6 wheels: two chunks of wheel lanes, two lanes padded
        ("ConventionalSteerRover-v0", {"vehicle": "lrv"}),  # 4 steered wheels: one chunk
        # the exponential integrator's weights, computed per lane from each rover's state
        ("ConventionalSteerRover-v0", {"integrator": "etdrk4", "max_wheel_speed": 10.0}),
    ],
)
def test_a_large_batch_spread_over_threads_equals_single_envs(env_id, kwargs):
    # the same rovers as rows of one batch split over numba's threads and alone: rows of
    # full SIMD blocks (the rovers as SIMD lanes), the last block of SIMD_MIN - 1 rovers and
    # the single envs (each rover's wheels as the lanes): the same operations, so the same
    # bits of the full state, not only of the float32 observation
    n = 4 * _compiled.PARALLEL_MIN_ENVS + L.SIMD_MIN - 1
    assert n % L.BLOCK == L.SIMD_MIN - 1  # the layout this test is about
    big = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    big.reset(seed=0)
    core = big.unwrapped.core
    rows = [*range(8), *range(n - L.SIMD_MIN + 1, n)]
    singles = [gym.make(env_id, **kwargs).unwrapped for _ in rows]
    for i, env in zip(rows, singles, strict=True):
        env.reset(seed=i)
    done = np.zeros(len(singles), dtype=bool)
    for act in _actions((n, big.single_action_space.shape[0]), 60, seed=3):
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
            np.testing.assert_array_equal(env.core.y[0], core.y[i])


def test_shares_cover_the_range_once_in_order():
    # an independent count: every index in exactly one share, the shares contiguous and
    # their sizes within one of each other
    for count in (1, 5, 64, 130):
        for parts in (1, 2, 3, 7):
            ranges = _compiled.shares(count, parts)
            assert [i for lo, hi in ranges for i in range(lo, hi)] == list(range(count))
            sizes = [hi - lo for lo, hi in ranges]
            assert max(sizes) - min(sizes) <= 1


@pytest.mark.parametrize("threads", [1, 3, 7])
def test_a_batch_steps_to_the_same_bits_on_any_number_of_threads(monkeypatch, threads):
    # the blocks of a batch are split over the threads (more shares than this machine's
    # cores with 3 and 7, blocks of several sizes); the reference is the same batch on the
    # calling thread alone, stepped with same-step resets (SB3's) so that resets run inside
    # the threads' shares too; the resets draw the same episodes, so the states agree bit
    # for bit
    n = 4 * L.BLOCK + 5
    assert n >= _compiled.PARALLEL_MIN_ENVS

    def run(count):
        monkeypatch.setattr(_compiled, "thread_count", lambda: count)
        core = RoverCore(build_config("slip", {"max_episode_steps": 40}), n, autoreset=True)
        for i in range(n):
            core.seed(i, i)
        core.reset_rows(np.arange(n))
        states = []
        for act in _actions((n, 2), 60, seed=5):
            *_, last_state = core.step_autoreset(act, at_end=True)
            states.append(np.concatenate([core.y.ravel(), last_state.ravel()]))
        return np.array(states)

    alone = run(1)
    np.testing.assert_array_equal(run(threads), alone)


def test_a_coasting_rover_leaves_no_subnormal_floats():
    # coasting to rest, speeds decay exponentially towards 0; the kernel flushes values
    # below FLUSH_BELOW to exactly 0 instead of running into subnormal (slow) floats
    env = gym.make("SlipSteerRover-v0", task="straight").unwrapped
    env.reset(seed=0, options={"initial_state": [0, 0, 0, 0.3, 0, 0]})
    for _ in range(900):
        env.step(np.zeros(2, np.float32))
    y = np.abs(env.core.y)
    assert not np.any((y > 0) & (y < 1e-100))
    assert np.all(y[0, 3:6] == 0.0)  # at rest exactly


def test_ctrl_c_during_compilation_is_held_back_until_it_ends():
    # numba's compiler is not safe against a KeyboardInterrupt mid-compilation (a later call
    # then fails with "no compiled object yet", or the interrupt is lost): the core compiles
    # inside sigint_deferred, which delivers the interrupt when the block is done
    import signal

    # Python's own handler, installed here: a shell starting this run in the background may
    # have left SIGINT ignored
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        reached_end = False
        with pytest.raises(KeyboardInterrupt):
            with _compiled.sigint_deferred():
                os.kill(os.getpid(), signal.SIGINT)
                reached_end = True
        assert reached_end
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored
    finally:
        signal.signal(signal.SIGINT, previous)


_UNBOXING_INTERRUPTED = r"""
import signal
import sys

import numba.core.serialize as serialize
import numpy as np

# numba's wrapper unboxes a typed list by calling this Python function (for the list's
# class); a Ctrl-C that arrives just before a compiled call has its handler run there, the
# race CI met (train.py interrupted inside a step). It is made to land there every time:
# armed, the function raises SIGINT, whose handler runs at its next bytecode
original, armed = serialize._numba_unpickle, []


def unpickle(*args):
    if armed:
        armed.clear()
        signal.raise_signal(signal.SIGINT)
    return original(*args)


serialize._numba_unpickle = unpickle  # before any compiled call looks it up (then cached)
from rover_gym.envs.sb3 import RoverSB3VecEnv


def outcome(call):
    armed.append(True)
    try:
        call()
    except KeyboardInterrupt as exc:
        return "KeyboardInterrupt" if isinstance(exc.__cause__, TypeError) else "held back"
    except TypeError as exc:
        return "TypeError, noted" if getattr(exc, "__notes__", None) else "TypeError"
    except RuntimeError:
        return "own handler's exception"
    return "no exception" if armed else "returned"


env = RoverSB3VecEnv(2)
env.reset()
action = np.zeros((2, env.action_space.shape[0]))
env.step(action)
signal.signal(signal.SIGINT, signal.default_int_handler)
for name, call in [
    ("step", lambda: env.step(action)),
    ("reset_row", lambda: env.core.reset_row(0)),
    ("reset_rows", lambda: env.core.reset_rows([0, 1])),
]:
    y = env.core.y.copy()
    print(name, outcome(call), np.array_equal(env.core.y, y))


def own_handler(signum, frame):
    raise RuntimeError("the program's own handler")


signal.signal(signal.SIGINT, own_handler)
y = env.core.y.copy()
print("own handler", outcome(lambda: env.step(action)), np.array_equal(env.core.y, y))
"""


def test_ctrl_c_while_numba_unboxes_the_resets_list_raises_keyboard_interrupt():
    # numba replaces an exception raised while it unboxes a typed list (the rovers'
    # Generators, passed to the compiled resets) with "TypeError: can't unbox ... as a
    # <NULL>"; the core raises the KeyboardInterrupt it was, the compiled call not having run
    # (the state is unchanged). A batch's step (the step, then the resets: two compiled
    # calls) holds Ctrl-C back until both are done, so there the interrupt (or the program's
    # own handler's exception) comes after a whole step and its resets, the state stepped.
    # A fresh interpreter: numba caches the function it calls into at its first use
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    proc = subprocess.run(
        [sys.executable, "-c", _UNBOXING_INTERRUPTED],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=root,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.splitlines() == [
        "step held back False",
        "reset_row KeyboardInterrupt True",
        "reset_rows KeyboardInterrupt True",
        "own handler own handler's exception False",
    ]


def test_every_registered_id_steps_as_the_library_reference():
    """Each registered id made by its id alone (its own defaults, the sloped ids' slope
    range among them) steps as the reference assembled from the library does
    (tests/env_reference.py), for 20 steps from its first reset."""
    for env_id in rover_gym.ENV_IDS:
        env = gym.make(env_id)
        obs, _ = env.reset(seed=0)
        assert obs.dtype == np.float32
        core = env.unwrapped.core
        for action in _actions((1, core.action_dim), 20, 0):
            expected = ref.step_row(core, 0, action[0])
            obs, reward, terminated, truncated, info = core.step(action)
            _check_row(core, 0, expected, obs, reward, terminated, truncated, info)
            if terminated[0] or truncated[0]:
                break
