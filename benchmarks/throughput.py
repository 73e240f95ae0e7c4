"""Environment throughput against Gymnasium's own envs: ``python -m benchmarks.throughput``.

In one process, median over repeats:

(a) single-env step time of ``gym.make("SlipSteerRover-v0")`` and
    ``gym.make("ConventionalSteerRover-v0")`` (default wrappers, default substeps) beside
    ``gym.make("Pendulum-v1")``, and their ratio;
(b) env-steps per second of the native vector env for N in {1, 64, 1024, 4096}, with
    Gymnasium's native vector CartPole at the same N beside it;
(c) SB3 PPO training frames per second on SlipSteerRover-v0 with 8 envs (the batched SB3
    adapter) beside Pendulum-v1 (DummyVecEnv) with the same settings;
(d) the steady-state solver's median solve time over the paper's sweep;
(e) env-steps per second of SlipSteerRover-v0 through the batched SB3 adapter against SB3's
    DummyVecEnv of single envs, at 16 envs (train.py's choice).

Prints a table and writes JSON (``--json PATH``). ``--quick`` uses fewer repeats and N up to
1024.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time

import numpy as np


def _median(fn, number: int, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn(number)
        times.append((time.perf_counter() - start) / number)
    return statistics.median(times)


def single_step_times(repeats: int, number: int) -> dict:
    import gymnasium as gym

    import rover_gym  # noqa: F401

    out = {}
    for env_id in ("Pendulum-v1", "SlipSteerRover-v0", "ConventionalSteerRover-v0"):
        env = gym.make(env_id)
        env.reset(seed=0)
        action = env.action_space.sample() * 0.0

        def run(n, env=env, action=action):
            for _ in range(n):
                _, _, term, trunc, _ = env.step(action)
                if term or trunc:
                    env.reset()

        run(10)
        out[env_id] = _median(run, number, repeats)
    return out


def vector_rates(sizes, repeats: int, steps: int) -> dict:
    import gymnasium as gym

    import rover_gym  # noqa: F401

    out = {}
    for env_id in ("CartPole-v1", "SlipSteerRover-v0"):
        for n in sizes:
            vec = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point")
            vec.reset(seed=0)
            action = vec.action_space.sample()
            if env_id != "CartPole-v1":
                action = np.zeros_like(action)

            def run(k, vec=vec, action=action):
                for _ in range(k):
                    vec.step(action)

            run(2)
            per_step = _median(run, steps, repeats)
            out[f"{env_id}@{n}"] = n / per_step
            vec.close()
    return out


def ppo_fps(timesteps: int) -> dict:
    import gymnasium as gym
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv

    from rover_gym.envs.sb3 import make_sb3_vec_env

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


def adapter_vs_dummy(n: int = 16, steps: int = 100) -> dict:
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv

    import rover_gym  # noqa: F401
    from rover_gym.envs.sb3 import make_sb3_vec_env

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


def solve_times() -> float:
    from benchmarks.physics import solve_time_median

    return solve_time_median()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.throughput", description=__doc__)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--json", default=None)
    args = parser.parse_args(argv)
    repeats = 3 if args.quick else 7
    sizes = (1, 64, 1024) if args.quick else (1, 64, 1024, 4096)
    single = single_step_times(repeats, 200 if args.quick else 1000)
    vector = vector_rates(sizes, repeats, 5 if args.quick else 20)
    ppo = ppo_fps(4096 if args.quick else 16384)
    solve = solve_times()
    sb3 = adapter_vs_dummy(16, 30 if args.quick else 100)
    pend = single["Pendulum-v1"]
    print(f"{'measurement':<46} {'value':>14} {'vs peer':>10}")
    for env_id in ("Pendulum-v1", "SlipSteerRover-v0", "ConventionalSteerRover-v0"):
        label, value = "(a) step " + env_id, single[env_id]
        print(f"{label:<46} {value * 1e6:>11.1f} us {value / pend:>9.1f}x")
    for n in sizes:
        ours, cart = vector[f"SlipSteerRover-v0@{n}"], vector[f"CartPole-v1@{n}"]
        print(
            f"{f'(b) vector N={n} SlipSteerRover steps/s':<46} {ours:>14,.0f} {ours / cart:>9.3f}x"
        )
        print(f"{f'    vector N={n} CartPole steps/s':<46} {cart:>14,.0f}")
    print(
        f"{'(c) PPO fps SlipSteerRover (8 envs)':<46} {ppo['SlipSteerRover-v0']:>14,.0f} "
        f"{ppo['SlipSteerRover-v0'] / ppo['Pendulum-v1']:>9.3f}x"
    )
    print(f"{'    PPO fps Pendulum (8 envs)':<46} {ppo['Pendulum-v1']:>14,.0f}")
    print(f"{'(d) steady-state solve, median':<46} {solve * 1e6:>11.1f} us")
    print(
        f"{'(e) SB3 adapter, 16 envs, steps/s':<46} {sb3['adapter']:>14,.0f} "
        f"{sb3['adapter'] / sb3['dummy']:>9.2f}x"
    )
    print(f"{'    DummyVecEnv, 16 envs, steps/s':<46} {sb3['dummy']:>14,.0f}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(
                {
                    "single_step_s": single,
                    "vector_steps_per_s": vector,
                    "ppo_fps": ppo,
                    "steady_state_solve_median_s": solve,
                    "sb3_vec_steps_per_s": sb3,
                    "python": platform.python_version(),
                    "numpy": np.__version__,
                },
                fh,
                indent=2,
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
