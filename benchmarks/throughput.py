"""Environment throughput against Gymnasium's own envs: ``python -m benchmarks.throughput``.

In one process, median over repeats (the single-env timings taken in turn, so that a drift of
the machine's speed affects every env alike):

(a) single-env step time of ``gym.make("SlipSteerRover-v0")`` and
    ``gym.make("ConventionalSteerRover-v0")`` (default wrappers, default substeps, the
    default compiled backend) beside ``gym.make("Pendulum-v1")``, and their ratio; and
    where SlipSteerRover's goes: its one rover's compiled step, the share of its 4
    substeps in it and of the unboxing of the kernel's arguments, and the Python around it
    (wrappers, action checks, the info dict), the parts' timings taken in turn too (the
    ratio sits near its target: three times the repeats of the other rows);
(b) env-steps per second of the native vector env for N in {1, 64, 1024, 4096} under
    random actions (drawn beforehand; episodes end and autoreset as in training), with
    Gymnasium's native vector CartPole at the same N beside it;
(c) SB3 PPO training frames per second on SlipSteerRover-v0 with 8 envs (the batched SB3
    adapter) beside Pendulum-v1 (DummyVecEnv) with the same settings;
(d) the steady-state solver's median solve time over the paper's sweep;
(e) env-steps per second of SlipSteerRover-v0 through the batched SB3 adapter against SB3's
    DummyVecEnv of single envs, at 16 envs (train.py's choice);
(f) for 3 to 10 RK4 substeps: the single-env step time and the position error of a 20 s
    drive against 80 substeps (how the default of 4 was chosen);
(g) where the time of (b) goes at N=4096: the kernel's cost per RK4 substep and its fixed
    per-rover work (one thread, fitted over 3 to 8 substeps), the threaded kernel, and the
    resets (the compiled draw and start of the rows whose episodes ended, which the step
    runs inside its call; one rover's reset_row beside it), beside the budget that 1e6
    steps/s leaves (``benchmarks.integrators`` says why the substeps cannot be fewer);
(h) the cold start: in fresh processes with numba's cache pointed at an empty folder
    (``NUMBA_CACHE_DIR``, the package's own cache untouched), first as a user meets it (the
    kernel compiling in a child process while the env steps interpreted: the first single
    and vector steps, when the compiled kernel is in; ``--cold-start`` measures only this),
    then the compile itself in the process, as the warm-up command runs it: the import and each
    part of ``python -m rover_gym.warmup`` in turn (the first single-env step, the first
    step of a vector env on threads, the rollouts, the steady-state solvers, the physics
    library), medians over repeats, and the package's functions that take the most compile
    time of their own (numba's compile events, without what they compile in turn);
(i) one control step of the ``mppi`` controller (K = 512 rollouts of H = 30 steps through
    :class:`rover_gym.envs.rollout.Rollouts`) on SlipSteerRover-v0, the rollouts'
    rover-steps per second, and the rollouts alone (one compiled call of the whole horizon)
    beside the same rollouts stepped by the env's step H times from Python, and per rover
    step against the threaded kernel of (g) (another workload: a vector env's rovers), and
    the floor the target leaves: the K H rover steps' substeps alone at (g)'s cost;
(j) soft soil (``terrain="lunar_nominal"``) beside firm ground, in turn: the single-env step
    time and the vector env's steps per second at N=4096, and their ratios (target: at most
    2x firm ground's);
(k) a generated height field (``height_field=``, a 300 m map at 0.25 m cells) beside flat
    ground, in turn: the same two, and their ratios (target: at most 1.25x flat ground's).
(l) generated terrain per episode (``terrain_profile=``, the default profile: a pool of 16
    maps, 150 m square at 0.25 m cells) beside flat ground: the same two and their ratios
    (target: 1.25x), and the peak memory of a fresh process that makes the vector env of
    N=4096 rovers and steps it, beside the same on flat ground (target: under 2 GB).

Prints a table and writes JSON (``--json PATH``). ``--quick`` uses fewer repeats and
shorter runs. The last column says whether the performance targets are met (single step
<= 1.5x Pendulum, >= 1e6 vector steps/s at N = 4096, PPO within 10% of Pendulum, the first
single-env step from a cold cache <= 10 s and the first vector step <= 5 s after it, one
mppi step <= 25 ms).

``--compare-with DIR`` measures only the warm single steps and the vector env at N=4096
against another checkout of the repository at DIR (its kernels compiled beforehand, for
example by its own ``python -m rover_gym.warmup``), in fresh processes taken in turn; the
ratio is this checkout's time over the peer's (target: within 5%).

One module: the rows of one table, each a short measurement of the env against its peer
in the same run.
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time

import gymnasium as gym
import numpy as np
from numba import njit
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import DummyVecEnv

import rover_gym  # noqa: F401
from agents import make_controller
from agents.sb3_agents import available_cores
from benchmarks.physics import solve_time_median
from rover_gym.commands.cli import ArgumentParser, table_to
from rover_gym.envs import kernels
from rover_gym.envs.sb3 import make_sb3_vec_env
from rover_gym.files import write_json


def _median(fn, number: int, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn(number)
        times.append((time.perf_counter() - start) / number)
    return statistics.median(times)


def _random_action_runner(env):
    """``run(n)``: n steps of ``env`` under 64 random actions drawn beforehand (seeded),
    resetting where an episode ends, as in training."""
    env.reset(seed=0)
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(64)]

    def run(n):
        for k in range(n):
            _, _, term, trunc, _ = env.step(actions[k % 64])
            if term or trunc:
                env.reset()

    run(10)
    return run


def interleaved_medians(runners: dict, counts: dict, repeats: int) -> dict:
    """Median seconds per step of each runner, the repeats taken in turn (A, B, C, A, B, C,
    ...) so that a drift of the machine's speed hits every env alike."""
    times = {name: [] for name in runners}
    for _ in range(repeats):
        for name, run in runners.items():
            start = time.perf_counter()
            run(counts[name])
            times[name].append((time.perf_counter() - start) / counts[name])
    return {name: statistics.median(t) for name, t in times.items()}


def single_step_times(repeats: int, number: int) -> dict:
    cases = {
        "Pendulum-v1": ("Pendulum-v1", {}, number),
        "SlipSteerRover-v0": ("SlipSteerRover-v0", {}, number),
        "ConventionalSteerRover-v0": ("ConventionalSteerRover-v0", {}, number),
    }
    runners = {
        name: _random_action_runner(gym.make(eid, **kw)) for name, (eid, kw, _) in cases.items()
    }
    counts = {name: max(count, 10) for name, (_, _, count) in cases.items()}
    return interleaved_medians(runners, counts, repeats)


def _restore(state: tuple, saved: list) -> None:
    """Copy the saved arrays back into a core's state arrays (a timed step repeated from
    the same states)."""
    for a, v in zip(state, saved, strict=True):
        a[...] = v


def single_step_breakdown(repeats: int, number: int) -> dict:
    """Where (a)'s single SlipSteerRover-v0 step goes: the compiled step of its one rover
    (the kernel's entry point on prepared arguments, the same state every call), at 4 and
    8 substeps (their difference: 4 substeps of one rover, its wheels as the SIMD lanes),
    and numba's unboxing of the 22 arrays the kernel takes (a compiled function that
    returns at once)."""

    def runners(substeps):
        env = gym.make("SlipSteerRover-v0", substeps=substeps).unwrapped
        env.reset(seed=0)
        core = env.core
        state = core.kernel_state()
        saved = [a.copy() for a in state]
        action = np.array([[0.3, 0.1]])
        args = (action, state, core.kernel_model(), core.kernel_paths(), core.new_outputs())
        kernel = core.step_kernel

        def run(k):
            for _ in range(k):
                _restore(state, saved)
                kernel(args)

        def restore(k):
            for _ in range(k):
                _restore(state, saved)

        run(10)
        return run, restore, args

    run4, restore, args = runners(4)
    run8, _, _ = runners(8)

    @njit
    def noop(action, state, model, paths, out):
        return -1

    noop(*args)
    entry = noop.overloads[noop.signatures[0]].entry_point

    def unbox(k):
        for _ in range(k):
            entry(*args)

    # taken in turn, so that a drift of the machine's speed hits the differences' terms alike
    times = interleaved_medians(
        {"four": run4, "eight": run8, "restore": restore, "unbox": unbox},
        dict.fromkeys(("four", "eight", "restore", "unbox"), number),
        repeats,
    )
    return {
        "kernel_s": times["four"] - times["restore"],
        "four_substeps_s": times["eight"] - times["four"],
        "unboxing_s": times["unbox"],
    }


def _vector_runner(env_id: str, n: int, **kwargs):
    """``(vec, run)``: a native vector env of ``n`` and ``run(k)``, k steps of it under 16
    seeded random actions in turn, already run twice (compiled)."""
    vec = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    vec.reset(seed=0)
    vec.action_space.seed(0)
    actions = [vec.action_space.sample() for _ in range(16)]

    def run(k):
        for j in range(k):
            vec.step(actions[j % 16])

    run(2)
    return vec, run


def vector_rates(sizes, repeats: int, steps: int) -> dict:
    out = {}
    for env_id in ("CartPole-v1", "SlipSteerRover-v0"):
        for n in sizes:
            vec, run = _vector_runner(env_id, n)
            per_step = _median(run, steps, repeats)
            out[f"{env_id}@{n}"] = n / per_step
            vec.close()
    return out


def _beside(kinds: dict, repeats: int, number: int, steps: int, n: int) -> dict:
    """The single-env step time and the vector env's steps per second at N=``n`` of
    SlipSteerRover-v0 under each of ``kinds`` (name -> env kwargs), in turn (the same random
    actions); the rates' key names the table's N=4096 (a test runs a smaller batch)."""
    runners = {
        k: _random_action_runner(gym.make("SlipSteerRover-v0", **kw)) for k, kw in kinds.items()
    }
    single = interleaved_medians(runners, {k: number for k in kinds}, repeats)
    vectors = {k: _vector_runner("SlipSteerRover-v0", n, **kw)[1] for k, kw in kinds.items()}
    per_step = interleaved_medians(vectors, {k: steps for k in kinds}, repeats)
    return {
        "single_step_s": single,
        "vector_4096_steps_per_s": {k: n / t for k, t in per_step.items()},
    }


def soil_costs(
    repeats: int, number: int, steps: int, soil: str = "lunar_nominal", n: int = 4096
) -> dict:
    """(j): :func:`_beside` of ``soil`` and firm ground (the same id and vehicle)."""
    return {"soil": soil, **_beside({"firm": {}, "soil": {"terrain": soil}}, repeats, number,
                                    steps, n)}  # fmt: skip


def height_field_costs(repeats: int, number: int, steps: int, n: int = 4096) -> dict:
    """(k): :func:`_beside` of a generated height field (a 300 m map at 0.25 m cells, one
    shared by every rover) and flat ground, and the map's size."""
    from rover_gym.terrain import TerrainProfile, generate_terrain

    field = generate_terrain(TerrainProfile(size=(300.0, 300.0), cell_size=0.25), 0)
    costs = _beside({"flat": {}, "field": {"height_field": field}}, repeats, number, steps, n)
    return {**costs, "map_nodes": int(field.heights.size), "map_bytes": int(field.heights.nbytes)}


_PEAK_MEMORY = """
import ast, resource, sys, numpy as np, gymnasium as gym, rover_gym
kwargs = ast.literal_eval(sys.argv[1]); n = int(sys.argv[2])
vec = gym.make_vec("SlipSteerRover-v0", num_envs=n, vectorization_mode="vector_entry_point",
                   **kwargs)
vec.reset(seed=0); vec.action_space.seed(0)
for _ in range(20):
    vec.step(vec.action_space.sample())
try:  # this address space's peak (ru_maxrss would carry the parent's across the exec)
    with open("/proc/self/status") as fh:
        peak = next(int(l.split()[1]) for l in fh if l.startswith("VmHWM:"))
except (OSError, StopIteration):
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(peak * 1024)
"""


def peak_memory(kwargs: dict, n: int = 4096) -> int:
    """The peak resident memory (bytes) of a fresh process that makes the vector env of
    ``n`` rovers of SlipSteerRover-v0 with ``kwargs`` (a literal dict), resets it and steps
    it 20 times: its address space's high-water mark (Linux's VmHWM; ru_maxrss elsewhere,
    which on Linux keeps the forking parent's peak across the exec)."""
    done = subprocess.run([sys.executable, "-c", _PEAK_MEMORY, repr(kwargs), str(n)],
                          capture_output=True, text=True, check=True)  # fmt: skip
    return int(done.stdout.split()[-1])


def generated_terrain_costs(repeats: int, number: int, steps: int, n: int = 4096,
                            profile: dict | None = None) -> dict:  # fmt: skip
    """(l): :func:`_beside` of generated terrain (``terrain_profile=``, the default profile
    unless ``profile``) and flat ground, the pool's size, and :func:`peak_memory` of both."""
    from rover_gym.terrain import TerrainProfile, terrain_pool

    profile = {} if profile is None else profile
    kinds = {"flat": {}, "generated": {"terrain_profile": profile}}
    costs = _beside(kinds, repeats, number, steps, n)
    pool = terrain_pool(TerrainProfile(**profile))
    memory = {k: peak_memory(kw, n) for k, kw in kinds.items()}
    return {**costs, "maps": len(pool), "pool_bytes": int(pool.heights.nbytes),
            "peak_memory_bytes": memory}  # fmt: skip


def ppo_fps(timesteps: int) -> dict:
    out = {}
    settings = {"n_steps": 256, "batch_size": 256, "n_epochs": 10, "seed": 0, "device": "cpu"}
    envs = {
        "Pendulum-v1": DummyVecEnv([lambda: gym.make("Pendulum-v1")] * 8),
        "SlipSteerRover-v0": make_sb3_vec_env("SlipSteerRover-v0", 8, seed=0),
    }
    for name, env in envs.items():
        model = PPO("MlpPolicy", env, verbose=0, **settings)
        start = time.perf_counter()
        model.learn(timesteps)
        out[name] = timesteps / (time.perf_counter() - start)
    return out


def drive_actions() -> np.ndarray:
    """The 20 s accuracy drive's 200 actions: drive 0.3, a smooth random differential (the
    environment tests' halving case); also driven by ``benchmarks.integrators``."""
    rng = np.random.default_rng(0)
    steering = np.clip(np.cumsum(rng.normal(scale=0.05, size=(200, 2)), 0), -1, 1)
    steering[:, 0] = 0.3
    return steering.astype(np.float32)


def substep_sweep(repeats: int, number: int, counts=(3, 4, 5, 8, 10)) -> dict:
    """Single-env step time (random actions) and the accuracy of a 20 s drive (a smooth
    random steering sequence at 0.3 drive, the environment tests' halving case) for each
    number of RK4 substeps: the position error against 80 substeps (m)."""

    steering = drive_actions()

    def end_position(substeps):
        env = gym.make(
            "SlipSteerRover-v0",
            task="straight",
            path_length=200.0,
            max_cross_track=50.0,
            substeps=substeps,
        ).unwrapped
        env.reset(seed=0, options={"initial_state": [0, 0, 0, 0.5, 0, 0]})
        for act in steering:
            env.step(act)
        return env.core.y[0, :2].copy()

    reference = end_position(80)
    out = {}
    for substeps in counts:
        env = gym.make("SlipSteerRover-v0", substeps=substeps)
        error = float(np.hypot(*(end_position(substeps) - reference)))
        out[substeps] = {"error_20s_m": error, "runner": _random_action_runner(env)}
    times = interleaved_medians(
        {k: v.pop("runner") for k, v in out.items()}, dict.fromkeys(out, number), repeats
    )
    for substeps, seconds in times.items():
        out[substeps]["step_s"] = seconds
    return out


def vector_breakdown(repeats: int, n: int = 4096, counts=(3, 4, 6, 8)) -> dict:
    """Where the vector env's time goes at N rovers: the compiled kernel on one thread, per
    rover, for several substep counts (a straight-line fit gives the cost of one substep and
    the fixed per-rover work: commands, path projection, reward, observation, info), the
    threaded kernel at the default 4 substeps, and the resets (the vector env's autoreset of
    the rovers whose episodes ended, under the random actions of (b))."""

    def kernel_time(substeps, threaded):
        vec = gym.make_vec(
            "SlipSteerRover-v0", num_envs=n, vectorization_mode="vector_entry_point",
            substeps=substeps,
        )  # fmt: skip
        vec.reset(seed=0)
        core = vec.unwrapped.core
        action = np.random.default_rng(0).uniform(-0.3, 0.3, (n, 2))
        action[:, 0] = 0.5
        state = core.kernel_state()
        saved = [a.copy() for a in state]
        args = (action, state, core.kernel_model(), core.kernel_paths(), core.new_outputs())
        blocks = core.step_kernel.blocks

        def run(k):
            for _ in range(k):
                _restore(state, saved)  # every repeat steps the same states
                if threaded:  # the vector env's step: the blocks split over the threads
                    core.step_kernel(args)
                else:
                    kernels.step_serial(*args, 0, blocks, True, None, None)  # RK4, firm

        run(1)
        return _median(run, 3, repeats) / n

    serial = {s: kernel_time(s, threaded=False) for s in counts}
    slope, fixed = np.polyfit(list(serial), list(serial.values()), 1)
    parallel = kernel_time(4, threaded=True)
    vec = gym.make_vec("SlipSteerRover-v0", num_envs=n, vectorization_mode="vector_entry_point")
    vec.reset(seed=0)
    vec.action_space.seed(0)
    actions = [vec.action_space.sample() for _ in range(16)]
    ends, steps = 0, 142  # as many steps as (b) takes (2 + 7 repeats of 20)
    for j in range(steps):
        _, _, term, trunc, _ = vec.step(actions[j % 16])
        ends += int((term | trunc).sum())
    core = vec.unwrapped.core
    per_step = max(int(round(ends / steps)), 1)
    rows = np.arange(per_step) * (n // per_step)

    def batch_resets(k):  # the draw and start functions the vector env's step runs
        for _ in range(k):
            core.reset_rows(rows)

    def python_resets(k):  # one rover's reset (the single env's, and with options)
        for i in range(k):
            core.reset_row(i % n)

    reset_s = _median(batch_resets, 20, repeats) / per_step
    python_reset_s = _median(python_resets, 50, repeats)
    return {
        "serial_s_per_rover": serial,
        "substep_s_per_rover": float(slope),
        "fixed_s_per_rover": float(fixed),
        "parallel_s_per_rover": parallel,
        "resets_per_step": ends / steps,
        "reset_s": reset_s,
        "python_reset_s": python_reset_s,
        "reset_s_per_rover_step": ends / steps * reset_s / n,
    }


def adapter_vs_dummy(n: int = 16, steps: int = 100) -> dict:
    out = {}
    for name, env in (
        ("adapter", make_sb3_vec_env("SlipSteerRover-v0", n, seed=0)),
        ("dummy", DummyVecEnv([lambda: gym.make("SlipSteerRover-v0")] * n)),
    ):
        env.seed(0)
        env.reset()
        action = np.zeros((n, 2), dtype=np.float32)
        start = time.perf_counter()
        for _ in range(steps):
            env.step(action)
        out[name] = n * steps / (time.perf_counter() - start)
    return out


_COMPILE_SCRIPT = """
import json, time
t0 = time.perf_counter()
import rover_gym
from rover_gym import compiling, warmup
imported = time.perf_counter() - t0
with compiling.CompileRecord() as record:
    parts = warmup.warm_up()
functions, counts = {}, {}
for e in record.ours():
    functions[e.name] = functions.get(e.name, 0.0) + e.exclusive
    counts[e.name] = counts.get(e.name, 0) + 1
helpers = sum(e.exclusive for e in record.entries) - sum(functions.values())
print(json.dumps({"import_s": imported, "parts": parts, "functions": functions,
                  "compilations": counts, "numba_helpers_s": helpers}))
"""


_COLD_START_SCRIPT = """
import json, os, time
t0 = time.perf_counter()
import gymnasium as gym, numpy as np
import rover_gym
imported = time.perf_counter() - t0
kwargs = json.loads(os.environ["COLD_START_KWARGS"])
env = gym.make("SlipSteerRover-v0", **kwargs); env.reset(seed=0)
action = np.zeros(env.action_space.shape, np.float32)
env.step(action)
first = time.perf_counter() - t0
vec = gym.make_vec("SlipSteerRover-v0", num_envs=64, vectorization_mode="vector_entry_point",
                   **kwargs)
vec.reset(seed=0); vec.step(np.zeros(vec.action_space.shape, np.float32))
vector = time.perf_counter() - t0 - first
kernel = env.unwrapped.core.step_kernel
steps = []
while kernel.pending is not None:
    start = time.perf_counter(); env.step(action); steps.append(time.perf_counter() - start)
compiled = time.perf_counter() - t0
start = time.perf_counter()
for _ in range(1000):
    env.step(action)
warm = (time.perf_counter() - start) / 1000
for job in (kernel.pending, vec.core.step_kernel.pending):  # the vector env's resets' child
    if job is not None:
        job.wait()
print(json.dumps({"import_s": imported, "first_s": first, "vector_s": vector,
                  "interpreted_step_s": float(np.median(steps[:-1] or [np.nan])),
                  "compiled_s": compiled, "compiled_step_s": warm}))
"""


_WARM_SCRIPT = """
import json, statistics, time
import gymnasium as gym, numpy as np
import rover_gym

def median_step(run, number, repeats):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        run(number)
        times.append((time.perf_counter() - start) / number)
    return statistics.median(times)

def single(env_id):
    env = gym.make(env_id); env.reset(seed=0); env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(64)]
    def run(n):
        for k in range(n):
            _, _, term, trunc, _ = env.step(actions[k % 64])
            if term or trunc:
                env.reset()
    run(10)
    return run

runs = {name: single(name) for name in ("SlipSteerRover-v0", "ConventionalSteerRover-v0")}
times = {name: [] for name in runs}
for _ in range(9):  # in turn
    for name, run in runs.items():
        times[name].append(median_step(run, 5000, 1))
vec = gym.make_vec("SlipSteerRover-v0", num_envs=4096, vectorization_mode="vector_entry_point")
vec.reset(seed=0); vec.action_space.seed(0)
actions = [vec.action_space.sample() for _ in range(16)]
def step_vec(k):
    for j in range(k):
        vec.step(actions[j % 16])
step_vec(2)
rate = 4096 / median_step(step_vec, 20, 7)
print(json.dumps({"source": rover_gym.__file__,
                  "single_step_s": {n: statistics.median(t) for n, t in times.items()},
                  "vector_4096_steps_per_s": rate}))
"""


def warm_against(peer: str, rounds: int = 5) -> dict:
    """``--compare-with``: the warm single-env steps of SlipSteerRover-v0 and
    ConventionalSteerRover-v0 and the vector env's steps per second at N=4096 of this
    checkout and of the checkout at ``peer`` (another revision of the repository, its
    kernels compiled beforehand), each in ``rounds`` fresh processes taken in turn (this,
    peer, this, ...) so that a drift of the machine's speed hits both alike; medians over
    the rounds. The processes run in an empty folder with ``PYTHONPATH`` at each checkout,
    so each imports its own ``rover_gym``."""

    ours = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    trees = {"this": ours, "peer": os.path.abspath(peer)}
    if not os.path.isfile(os.path.join(trees["peer"], "rover_gym", "__init__.py")):
        raise ValueError(f"--compare-with: {peer!r} is not a checkout of rover_gym")
    runs = {name: [] for name in trees}
    with tempfile.TemporaryDirectory() as empty:
        for _ in range(rounds):
            for name, tree in trees.items():
                env = dict(os.environ, PYTHONPATH=tree, ROVER_GYM_COMPILE_NOTICE="0")
                out = subprocess.run([sys.executable, "-c", _WARM_SCRIPT], env=env, cwd=empty,
                                     capture_output=True, text=True, check=True)  # fmt: skip
                row = json.loads(out.stdout.splitlines()[-1])
                if not row["source"].startswith(tree):
                    raise RuntimeError(f"{name} imported {row['source']}, not its own checkout")
                runs[name].append(row)
    medians = {}
    for name, rows in runs.items():
        medians[name] = {
            "single_step_s": {
                eid: statistics.median(r["single_step_s"][eid] for r in rows)
                for eid in rows[0]["single_step_s"]
            },
            "vector_4096_steps_per_s": statistics.median(
                r["vector_4096_steps_per_s"] for r in rows
            ),
        }
    return {"peer_dir": trees["peer"], "rounds": rounds, **medians}


def _print_warm_against(result: dict) -> None:
    """``--compare-with``'s rows: this checkout against the peer, with the 5% target."""
    this, peer = result["this"], result["peer"]
    print(f"{'warm, this checkout against the peer':<46} {'this':>14} {'peer':>10}  time ratio")
    for eid, seconds in this["single_step_s"].items():
        ratio = seconds / peer["single_step_s"][eid]
        print(f"{f'    single step {eid}':<46} {seconds * 1e6:>11.2f} us "
              f"{peer['single_step_s'][eid] * 1e6:>7.2f} us  {ratio:.3f}x  "
              f"{_verdict(ratio <= 1.05, 'within 5%')}")  # fmt: skip
    ours, theirs = this["vector_4096_steps_per_s"], peer["vector_4096_steps_per_s"]
    print(f"{'    vector N=4096 steps/s':<46} {ours:>14,.0f} {theirs:>10,.0f}  "
          f"{theirs / ours:.3f}x  {_verdict(theirs / ours <= 1.05, 'within 5%')}")  # fmt: skip
    print(f"    (medians over {result['rounds']} fresh processes each, taken in turn)")


def cold_start(repeats: int, soil: str = "lunar_nominal") -> dict:
    """(h) as a new user meets it: in fresh processes with numba's cache pointed at an empty
    folder and the background compile on (the default), the seconds from the start of the
    process to the first single-env step (the kernel compiling in a child process, the env
    stepping interpreted), then to the first step of a vector env of 64 rovers, and until
    the compiled kernel is loaded; the median interpreted and compiled single steps;
    medians over ``repeats`` processes. The same on ``soil`` (``terrain=soil``, its own
    kernel, from an empty cache too) under the key ``"soil"``."""

    def medians(kwargs):
        runs = []
        for _ in range(repeats):
            with tempfile.TemporaryDirectory() as cache:
                env = dict(os.environ, NUMBA_CACHE_DIR=cache, ROVER_GYM_COMPILE_NOTICE="0",
                           COLD_START_KWARGS=json.dumps(kwargs))  # fmt: skip
                env.pop("ROVER_GYM_BACKGROUND_COMPILE", None)
                out = subprocess.run([sys.executable, "-c", _COLD_START_SCRIPT], env=env,
                                     capture_output=True, text=True, check=True)  # fmt: skip
            runs.append(json.loads(out.stdout.splitlines()[-1]))
        return {key: statistics.median(r[key] for r in runs) for key in runs[0]}

    return {**medians({}), "soil": {"terrain": soil, **medians({"terrain": soil})}}


def _print_cold_start(cold: dict) -> None:
    """(h)'s first rows: the cold start as a user meets it, on firm ground and on soil,
    with the issue's targets."""
    print("(h) cold cache, as a user meets it:")
    for indent, run in (("    ", cold), ("      ", cold["soil"])):
        if run is cold["soil"]:
            print(f"    on soft soil ({run['terrain']}):")
        rows = (
            ("the first single env step (interpreted)", run["first_s"], 10.0),
            ("then a vector env step (64, interpreted)", run["vector_s"], 5.0),
            ("compiled kernel loaded, from the start", run["compiled_s"], None),
        )
        for label, seconds, target in rows:
            verdict = "" if target is None else _verdict(seconds <= target, f"<= {target:g} s")
            print(f"{indent + label:<46} {seconds:>12.1f} s {'':>10}  {verdict}".rstrip())
        ratio = run["interpreted_step_s"] / run["compiled_step_s"]
        print(f"{indent + 'a single step, interpreted meanwhile':<46} "
              f"{run['interpreted_step_s'] * 1e3:>11.2f} ms {ratio:>8.0f}x")  # fmt: skip


def compile_times(repeats: int) -> dict:
    """(h): in fresh processes compiling into an empty cache folder, the seconds of the
    import and of each part of ``python -m rover_gym.warmup`` in its order (the first
    single-env step, then the first vector step on threads, the rollouts, the steady-state
    solvers, the physics library: each part compiles what the earlier ones left), medians
    over ``repeats`` processes; and from the last one, each of the package's compiled
    functions' own compile time (numba's compile events, without the functions it compiled
    in turn; summed over its compilations for several argument types, counted) and that of
    numba's helpers (its typed list, array and builtin functions)."""

    runs = []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as cache:
            env = dict(os.environ, NUMBA_CACHE_DIR=cache, ROVER_GYM_COMPILE_NOTICE="0")
            out = subprocess.run(
                [sys.executable, "-c", _COMPILE_SCRIPT],
                env=env,
                capture_output=True,
                text=True,
                check=True,
            )
        runs.append(json.loads(out.stdout.splitlines()[-1]))
    parts = {
        label: statistics.median(r["parts"][label] for r in runs) for label in runs[0]["parts"]
    }
    return {
        "import_s": statistics.median(r["import_s"] for r in runs),
        "parts_s": parts,
        "functions_s": runs[-1]["functions"],
        "compilations": runs[-1]["compilations"],
        "numba_helpers_s": runs[-1]["numba_helpers_s"],
        "repeats": repeats,
    }


def mppi_step_time(repeats: int, samples: int = 512, horizon: int = 30) -> dict:
    """(i): median seconds of one ``mppi`` control step (``plan_step``) mid-episode."""

    env = gym.make("SlipSteerRover-v0")
    obs, _ = env.reset(seed=0)
    ctrl = make_controller("mppi", env, samples=samples, horizon=horizon)
    for _ in range(5):  # compiled, plans warm
        obs, *_ = env.step(ctrl.predict(obs)[0])

    def steps(number):
        for _ in range(number):
            ctrl.plan_step(0)

    step = _median(steps, 3, repeats)  # per step: _median divides by ``number``
    # the rollouts alone (load and one compiled run of the K sequences, without the
    # feedback), beside the same K rovers stepped H times by the env's threaded step from
    # Python (how the rollouts ran before they were one compiled call)
    rollouts, core = ctrl._rollouts, env.unwrapped.core
    white = np.random.default_rng(0).standard_normal((samples, horizon, 2))
    actions = np.clip(ctrl.last_plan[None] + ctrl.noise * white, -1.0, 1.0)  # as the step's

    def runs(number):
        for _ in range(number):
            rollouts.load(core, 0)
            rollouts.run(actions)

    def stepped(number):
        for _ in range(number):
            rollouts.load(core, 0)
            for t in range(horizon):
                rollouts.core.step_batch(np.ascontiguousarray(actions[:, t]))

    run, steps_run = interleaved_medians({"run": runs, "stepped": stepped},
                                          {"run": 3, "stepped": 3}, repeats).values()  # fmt: skip
    return {
        "step_s": step,
        "rover_steps_per_s": samples * horizon / step,
        "rollouts_s": run,
        "stepped_s": steps_run,
        "rollout_s_per_rover_step": run / (samples * horizon),
        "rover_steps": samples * horizon,
    }


def _print_beside(title: str, costs: dict, ours: tuple, peer: tuple, bound: float,
                  target: str) -> None:  # fmt: skip
    """Rows (j), (k) and (l): :func:`_beside`'s ``costs`` of ``ours`` against ``peer``, each a
    (key, label) pair, the ratios against ``bound`` (the ``target``)."""
    (key, label), (peer_key, peer_label) = ours, peer
    single, rates = costs["single_step_s"], costs["vector_4096_steps_per_s"]
    ratio = single[key] / single[peer_key]
    print(f"{f'{title}: single step':<46} {single[key] * 1e6:>11.1f} us "
          f"{ratio:>9.2f}x  {_verdict(ratio <= bound, target)}")  # fmt: skip
    print(f"{f'    {peer_label}: single step':<46} {single[peer_key] * 1e6:>11.1f} us")
    slower = rates[peer_key] / rates[key]
    print(f"{f'    {label}: vector N=4096 steps/s':<46} {rates[key]:>14,.0f} "
          f"{slower:>9.2f}x  {_verdict(slower <= bound, target)}")  # fmt: skip
    print(f"{f'    {peer_label}: vector N=4096 steps/s':<46} {rates[peer_key]:>14,.0f}")


def _verdict(ok: bool, target: str) -> str:
    return f"{'met' if ok else 'NOT met'} ({target})"


# (h)'s targets: the first single-env step, and the first vector step after it (seconds)


def _print_compile(compiled: dict, top: int = 8) -> None:
    """(h)'s rows of the compile in the process: the import, each warm-up part, the
    functions that take the most compile time of their own (the targets are the cold
    start's, :func:`_print_cold_start`)."""
    print("(h) compiled in the process (the warm-up command, ROVER_GYM_BACKGROUND_COMPILE=0):")
    print(f"{'    import rover_gym':<46} {compiled['import_s']:>12.1f} s")
    for k, (label, seconds) in enumerate(compiled["parts_s"].items()):
        name = ("then the " if k else "the first ") + label
        print(f"{'    ' + name:<46} {seconds:>12.1f} s")
    functions = sorted(compiled["functions_s"].items(), key=lambda kv: -kv[1])
    print(f"    own compile time of the package's functions ({len(functions)}), the largest:")
    for name, seconds in functions[:top]:
        times = compiled.get("compilations", {}).get(name, 1)
        label = name if times == 1 else f"{name} ({times} compilations)"
        print(f"{'      ' + label:<46} {seconds:>12.1f} s")
    rest = sum(s for _, s in functions[top:])
    print(f"{'      the other ' + str(max(len(functions) - top, 0)):<46} {rest:>12.1f} s")
    helpers = compiled["numba_helpers_s"]
    print(f"{'      numba helpers (typed list, arrays, ...)':<46} {helpers:>12.1f} s")


def solve_times() -> float:
    return solve_time_median()


def _numba_version() -> str | None:
    try:
        import numba
    except ImportError:
        return None
    return numba.__version__


def main(argv=None) -> int:
    parser = ArgumentParser(prog="python -m benchmarks.throughput", description=__doc__)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--json", default=None)
    parser.add_argument(
        "--cold-start", action="store_true",
        help="measure only (h)'s cold start as a user meets it (3 fresh processes)",
    )  # fmt: skip
    parser.add_argument(
        "--compare-with", default=None, metavar="DIR",
        help="measure only the warm single steps and the vector env at N=4096 against "
        "the checkout at DIR (another revision, its kernels compiled beforehand), in "
        "fresh processes taken in turn",
    )  # fmt: skip
    parser.add_argument(
        "--table", default=None, metavar="MD",
        help="also write the printed table to MD (a code block, for the documentation)",
    )  # fmt: skip
    args = parser.parse_args(argv)
    parser.check_output_file("--json", args.json)
    parser.check_output_file("--table", args.table)
    with table_to(args.table):
        if args.cold_start:
            _print_cold_start(cold_start(3))
            return 0
        if args.compare_with is not None:
            try:
                result = warm_against(args.compare_with, 3 if args.quick else 5)
            except ValueError as err:
                parser.error(str(err))
            _print_warm_against(result)
            if args.json is not None:
                write_json(args.json, result)
            return 0
        return _run(args)


def _run(args) -> int:
    repeats = 3 if args.quick else 7
    sizes = (1, 64, 1024, 4096)
    # the single steps' ratio sits near its target: three times the repeats (about 2 s)
    single = single_step_times(3 * repeats, 200 if args.quick else 1000)
    one = single_step_breakdown(repeats, 200 if args.quick else 2000)
    vector = vector_rates(sizes, repeats, 5 if args.quick else 20)
    ppo = ppo_fps(4096 if args.quick else 16384)
    solve = solve_times()
    sb3 = adapter_vs_dummy(16, 30 if args.quick else 100)
    sweep = substep_sweep(repeats, 200 if args.quick else 1000)
    parts = vector_breakdown(repeats)
    cold = cold_start(1 if args.quick else 3)
    compiled = compile_times(1 if args.quick else 3)
    mppi = mppi_step_time(repeats)
    soil = soil_costs(3 * repeats, 200 if args.quick else 1000, 5 if args.quick else 20)
    field = height_field_costs(3 * repeats, 200 if args.quick else 1000, 5 if args.quick else 20)
    generated = generated_terrain_costs(3 * repeats, 200 if args.quick else 1000,
                                        5 if args.quick else 20)  # fmt: skip
    pend = single["Pendulum-v1"]
    print(f"{'measurement':<46} {'value':>14} {'vs peer':>10}  target")
    for name in single:
        label, value = "(a) step " + name, single[name]
        target = ""
        if name in ("SlipSteerRover-v0", "ConventionalSteerRover-v0"):
            target = _verdict(value / pend <= 1.5, "<= 1.5x Pendulum")
        print(f"{label:<46} {value * 1e6:>11.1f} us {value / pend:>9.2f}x  {target}")
    slip = single["SlipSteerRover-v0"]
    for label, key in (
        ("    of SlipSteerRover: its compiled step", "kernel_s"),
        ("      of which its 4 substeps", "four_substeps_s"),
        ("      and the unboxing of its 22 arrays", "unboxing_s"),
    ):
        print(f"{label:<46} {one[key] * 1e6:>11.1f} us {one[key] / slip:>9.2f}x")
    print(
        f"    (Python around the compiled step: {(slip - one['kernel_s']) * 1e6:.1f} us, "
        f"{(slip - one['kernel_s']) / pend:.2f}x Pendulum's whole step)"
    )
    for n in sizes:
        ours, cart = vector[f"SlipSteerRover-v0@{n}"], vector[f"CartPole-v1@{n}"]
        target = _verdict(ours >= 1e6, ">= 1e6 steps/s") if n == 4096 else ""
        print(
            f"{f'(b) vector N={n} SlipSteerRover steps/s':<46} {ours:>14,.0f} "
            f"{ours / cart:>9.3f}x  {target}"
        )
        print(f"{f'    vector N={n} CartPole steps/s':<46} {cart:>14,.0f}")
    ratio = ppo["SlipSteerRover-v0"] / ppo["Pendulum-v1"]
    print(
        f"{'(c) PPO fps SlipSteerRover (8 envs)':<46} {ppo['SlipSteerRover-v0']:>14,.0f} "
        f"{ratio:>9.3f}x  {_verdict(ratio >= 0.9, 'within 10% of Pendulum')}"
    )
    print(f"{'    PPO fps Pendulum (8 envs)':<46} {ppo['Pendulum-v1']:>14,.0f}")
    print(f"{'(d) steady-state solve, median':<46} {solve * 1e6:>11.1f} us")
    print(
        f"{'(e) SB3 adapter, 16 envs, steps/s':<46} {sb3['adapter']:>14,.0f} "
        f"{sb3['adapter'] / sb3['dummy']:>9.2f}x"
    )
    print(f"{'    DummyVecEnv, 16 envs, steps/s':<46} {sb3['dummy']:>14,.0f}")
    for substeps, row in sweep.items():
        label = f"(f) {substeps} substeps: step, 20 s drive error"
        print(f"{label:<46} {row['step_s'] * 1e6:>11.1f} us {row['error_20s_m'] * 1e3:>7.2f} mm")
    us = 1e6
    for label, key in (
        ("(g) N=4096, one thread: one RK4 substep", "substep_s_per_rover"),
        ("    the fixed per-rover work of a step", "fixed_s_per_rover"),
        ("    threaded kernel, 4 substeps", "parallel_s_per_rover"),
        ("    resets, per rover step", "reset_s_per_rover_step"),
    ):
        print(f"{label:<46} {parts[key] * us:>8.2f} us/rover")
    print(
        f"    ({parts['resets_per_step']:.0f} resets per step of 4096 under random actions, "
        f"{parts['reset_s'] * us:.0f} us each in the compiled batch reset;\n"
        f"    one rover's reset_row {parts['python_reset_s'] * us:.0f} us)"
    )

    cores = available_cores()
    besides = parts["fixed_s_per_rover"] + parts["reset_s_per_rover_step"]
    print(
        f"    1e6 steps/s on {cores} cores leaves {cores} core-us per rover step; "
        f"4 substeps alone take {4 * parts['substep_s_per_rover'] * us:.2f},\n"
        f"    the work besides the substeps (fixed work and resets) {besides * us:.2f}"
    )
    _print_cold_start(cold)
    _print_compile(compiled)
    print(
        f"{'(i) one mppi step, K=512, H=30':<46} {mppi['step_s'] * 1e3:>11.1f} ms "
        f"{'':>10}  {_verdict(mppi['step_s'] <= 0.025, '<= 25 ms')}"
    )
    per_step = mppi["rollout_s_per_rover_step"]
    print(
        f"{'    its rollouts alone (one compiled call)':<46} {mppi['rollouts_s'] * 1e3:>11.1f} ms "
        f"{mppi['rollouts_s'] / mppi['stepped_s']:>9.2f}x"
    )
    print(f"{'    the same, the env step called H times':<46} {mppi['stepped_s'] * 1e3:>11.1f} ms")
    print(
        f"{'    per rover step, against (g) threaded':<46} {per_step * us:>8.2f} us/rover "
        f"{per_step / parts['parallel_s_per_rover']:>5.2f}x"
    )
    rover_steps = mppi["rover_steps"]
    floor = rover_steps * 4 * parts["substep_s_per_rover"] / cores
    print(
        f"    the floor: {rover_steps:,} rover steps of 4 substeps at (g)'s one-thread cost "
        f"on {cores} cores,\n    {floor * 1e3:.1f} ms, which leaves "
        f"{(0.025 - floor) * cores / rover_steps * us:.2f} core-us a rover step for the rest "
        f"(the rollouts take {per_step * cores * us - 4 * parts['substep_s_per_rover'] * us:.2f})"
    )
    _print_beside(f"(j) soft soil ({soil['soil']})", soil, ("soil", "soft soil"),
                  ("firm", "firm ground"), 2.0, "<= 2x firm")  # fmt: skip
    _print_beside("(k) height field", field, ("field", "height field"),
                  ("flat", "flat ground"), 1.25, "<= 1.25x flat")  # fmt: skip
    print(f"    (the map: {field['map_nodes']:,} nodes, {field['map_bytes'] / 2**20:.1f} MiB, "
          "one array every rover shares)")  # fmt: skip
    _print_beside("(l) generated terrain", generated, ("generated", "generated terrain"),
                  ("flat", "flat ground"), 1.25, "<= 1.25x flat")  # fmt: skip
    memory = generated["peak_memory_bytes"]
    print(f"{'    generated terrain: peak memory, N=4096':<46} "
          f"{memory['generated'] / 2**30:>12.2f} GiB "
          f"{memory['generated'] / memory['flat']:>9.2f}x  "
          f"{_verdict(memory['generated'] < 2e9, 'under 2 GB')}")  # fmt: skip
    print(f"{'    flat ground: peak memory, N=4096':<46} {memory['flat'] / 2**30:>12.2f} GiB")
    print(f"    (the pool: {generated['maps']} maps, {generated['pool_bytes'] / 2**20:.1f} MiB, "
          "shared by every rover)")  # fmt: skip
    if args.json:
        write_json(
            args.json,
            {
                "single_step_s": single,
                "single_step_breakdown": one,
                "vector_steps_per_s": vector,
                "ppo_fps": ppo,
                "steady_state_solve_median_s": solve,
                "sb3_vec_steps_per_s": sb3,
                "substep_sweep": sweep,
                "vector_breakdown": parts,
                "cold_start_s": cold,
                "compile_s": compiled,
                "soil": soil,
                "height_field": field,
                "generated_terrain": generated,
                "mppi_step": mppi,
                "python": platform.python_version(),
                "numpy": np.__version__,
                "numba": _numba_version(),
                "quick": args.quick,
            },
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
