"""Native vector environment: N rovers stepped as one batch by the shared core.

``gym.make_vec("SlipSteerRover-v0", num_envs=N, vectorization_mode="vector_entry_point")``
returns a :class:`RoverVectorEnv` with Gymnasium 1.x next-step autoreset: the step after a
sub-env ends resets it (its action is ignored) and returns the first observation of the new
episode with reward 0. Sub-env i is seeded with ``seed + i`` exactly as Gymnasium's
``SyncVectorEnv`` seeds its copies, so N single envs and one vector env of size N give the
same trajectories.
"""

from __future__ import annotations

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .. import tasks
from .config import build_config
from .core import RoverCore
from .render import Renderer
from .rover_env import ActionScales

__all__ = ["RoverVectorEnv", "make_slip_vector", "make_conventional_vector"]


def _vector_info(info: dict, n: int) -> dict:
    out = {}
    mask = np.ones(n, dtype=bool)
    for key, value in info.items():
        if isinstance(value, dict):
            out[key] = {**value, **{f"_{k}": mask for k in value}}
        else:
            out[key] = value
        out[f"_{key}"] = mask
    return out


class RoverVectorEnv(ActionScales, VectorEnv):
    """N rovers in one batch (see :class:`~rover_gym.envs.rover_env.SlipSteerRoverEnv` for
    the task, spaces and keyword arguments)."""

    metadata = {
        "autoreset_mode": AutoresetMode.NEXT_STEP,
        "render_modes": ["rgb_array"],
        "render_fps": 10,
    }

    def __init__(self, num_envs: int = 1, steering: str = "slip", **kwargs):
        self.cfg = build_config(steering, kwargs)
        self.core = RoverCore(self.cfg, num_envs, autoreset=True)
        self.num_envs = num_envs
        self.render_mode = self.cfg.render_mode
        self.single_action_space = self.core.action_layout.space()
        self.single_observation_space = self.core.obs_layout.space()
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self._autoreset = np.zeros(num_envs, dtype=bool)
        self._renderer = None

    def reset(self, *, seed=None, options=None):
        # like Gymnasium's SyncVectorEnv: an int seeds sub-env i with seed + i; None keeps
        # each sub-env's generator running (random at construction)
        if seed is not None:
            seeds = (
                [seed + i for i in range(self.num_envs)] if isinstance(seed, int) else list(seed)
            )
            if len(seeds) != self.num_envs:
                raise ValueError(f"need {self.num_envs} seeds, got {len(seeds)}")
            for i, s in enumerate(seeds):
                if s is not None:
                    self.core.seed(i, s)
        if options and "path" in options:  # fitted once for all the rovers
            options = dict(options, path=tasks.as_path(options["path"], self.cfg.min_path_radius))
        if options:
            for i in range(self.num_envs):
                self.core.reset_row(i, options)
        else:
            self.core.reset_rows(np.arange(self.num_envs))
        self._autoreset[:] = False
        obs = self.core.observe()
        info = {
            "state": self.core.y[:, :6].copy(),
            "slope": self.core.slope.copy(),
            "target_speed": self.core.target_speed.copy(),
        }
        return obs, _vector_info(info, self.num_envs)

    def step(self, actions):
        # the rows whose episodes ended get their new one instead of this step, in the
        # same compiled call
        obs, reward, terminated, truncated, *_ = self.core.step_autoreset(actions, self._autoreset)
        info = self.core.batch_info()
        self._autoreset = terminated | truncated
        return (
            obs,
            reward.astype(np.float64),
            terminated,
            truncated,
            _vector_info(info, self.num_envs),
        )

    def episode_height_field(self, i: int = 0):
        """The :class:`~rover_gym.terrain.heightfield.HeightField` under rover i's episode
        (see the single env's :meth:`~rover_gym.envs.rover_env.RoverEnv.episode_height_field`)."""
        if not (isinstance(i, (int, np.integer)) and 0 <= i < self.num_envs):
            raise ValueError(f"rover index must be in [0, {self.num_envs}), got {i!r}")
        return self.core.height_field(int(i))

    def render(self):
        if self.render_mode != "rgb_array":
            return None

        if self._renderer is None:
            self._renderer = Renderer(self.cfg, mode="rgb_array")
        return self._renderer.draw(self.core, 0, {})

    def close_extras(self, **kwargs):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def make_slip_vector(num_envs: int = 1, **kwargs) -> RoverVectorEnv:
    """Vector entry point of the SlipSteerRover ids."""
    return RoverVectorEnv(num_envs=num_envs, steering="slip", **kwargs)


def make_conventional_vector(num_envs: int = 1, **kwargs) -> RoverVectorEnv:
    """Vector entry point of the ConventionalSteerRover ids."""
    return RoverVectorEnv(num_envs=num_envs, steering="conventional", **kwargs)
