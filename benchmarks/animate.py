"""Animations of reference controllers on a slope: ``python -m benchmarks.animate``.

Renders, with the environment's rgb_array drawing, the steady-state feedforward controller on
the traverse-and-turn path over generated terrain (:data:`TERRAIN`: the default profile's
roughness and craters on a 10 degree mean slope, map 0 of the pool), once per steering
mode, into ``docs/slip_slope.webp`` and ``docs/conventional_slope.webp``; ``--plane`` draws
the sloped env's plane instead. Animated WebP (lossy, quality :data:`QUALITY`), not GIF: the
shaded ground scrolls under the rover, and GIF's palette and compression suit flat colours,
not shading (a GIF of the same frames is several times larger).
"""

from __future__ import annotations

import math
from pathlib import Path

import gymnasium as gym
import numpy as np
from PIL import Image

import rover_gym  # noqa: F401
from agents import make_controller
from rover_gym.commands.cli import ArgumentParser
from rover_gym.envs.render import Renderer

TERRAIN = {"mean_slope": math.radians(10.0)}  # the default TerrainProfile's rest
QUALITY = 50  # the WebP encoder's quality (0-100)


def record(env_id: str, path: Path, every: int = 3, size=(320, 320), seed: int = 0,
           terrain: bool = True) -> int:  # fmt: skip
    """Record one run into the animated WebP ``path``; returns its frame count."""
    ground = {"terrain_profile": TERRAIN} if terrain else {"slope_deg": 10.0}
    env = gym.make(env_id, task="traverse_turn", target_speed=1.0, max_episode_steps=2000,
                   **ground)  # fmt: skip
    ctrl = make_controller("steady_state_feedforward", env)
    renderer = Renderer(env.unwrapped.cfg, mode="rgb_array", size=size)
    obs, info = env.reset(seed=seed, options={"terrain_map": 0} if terrain else None)
    frames, done, step = [], False, 0
    while not done:
        action, _ = ctrl.predict(obs)
        obs, _, term, trunc, info = env.step(action)
        done = term or trunc
        if step % every == 0:
            frames.append(renderer.draw(env.unwrapped.core, 0, info))
        step += 1
    path.parent.mkdir(parents=True, exist_ok=True)
    images = [Image.fromarray(np.asarray(f)) for f in frames]
    images[0].save(path, "WEBP", save_all=True, append_images=images[1:], loop=0,
                   duration=int(round(100 * every)), quality=QUALITY, method=6)  # fmt: skip
    renderer.close()
    return len(frames)


def main(argv=None) -> int:
    parser = ArgumentParser(prog="python -m benchmarks.animate", description=__doc__)
    parser.add_argument("--out", default="docs")
    parser.add_argument("--plane", action="store_true",
                        help="the sloped env's plane instead of generated terrain")  # fmt: skip
    args = parser.parse_args(argv)
    out = parser.make_output_folder("--out", args.out)
    for env_id, name in (
        ("SlipSteerRover-v0", "slip_slope.webp"),
        ("ConventionalSteerRover-v0", "conventional_slope.webp"),
    ):
        n = record(env_id, out / name, terrain=not args.plane)
        print(f"{out / name}: {n} frames")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
