"""Animated GIFs of reference controllers on a slope: ``python -m benchmarks.animate``.

Renders, with the environment's rgb_array drawing, the steady-state feedforward controller on
the traverse-and-turn path of a 10 degree slope, once per steering mode, into
``docs/slip_slope.gif`` and ``docs/conventional_slope.gif``.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import imageio.v2 as imageio
import numpy as np

import rover_gym  # noqa: F401
from agents import make_controller
from rover_gym.commands.cli import ArgumentParser
from rover_gym.envs.render import Renderer


def record(env_id: str, path: Path, every: int = 3, size=(320, 320), seed: int = 0) -> int:
    env = gym.make(
        env_id, task="traverse_turn", slope_deg=10.0, target_speed=1.0, max_episode_steps=2000
    )
    ctrl = make_controller("steady_state_feedforward", env)
    renderer = Renderer(env.unwrapped.cfg, mode="rgb_array", size=size)
    obs, info = env.reset(seed=seed)
    frames, done, step = [], False, 0
    while not done:
        action, _ = ctrl.predict(obs)
        obs, _, term, trunc, info = env.step(action)
        done = term or trunc
        if step % every == 0:
            frames.append(renderer.draw(env.unwrapped.core, 0, info))
        step += 1
    path.parent.mkdir(parents=True, exist_ok=True)
    imageio.mimsave(path, [np.asarray(f) for f in frames], duration=0.1 * every, loop=0)
    renderer.close()
    return len(frames)


def main(argv=None) -> int:
    parser = ArgumentParser(prog="python -m benchmarks.animate", description=__doc__)
    parser.add_argument("--out", default="docs")
    args = parser.parse_args(argv)
    out = parser.make_output_folder("--out", args.out)
    for env_id, name in (
        ("SlipSteerRover-v0", "slip_slope.gif"),
        ("ConventionalSteerRover-v0", "conventional_slope.gif"),
    ):
        n = record(env_id, out / name)
        print(f"{out / name}: {n} frames")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
