"""Stable-Baselines3 ``VecEnv`` over the batched core (imports stable-baselines3).

SB3 resets a finished sub-env within the same step and hands the last observation of the
episode in ``info["terminal_observation"]`` (with ``info["TimeLimit.truncated"]``): this
adapter does exactly that on top of :class:`~rover_gym.envs.core.RoverCore`, so SB3 trains on
all N rovers stepped as one batch (one compiled call) instead of N Python envs.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from .config import build_config
from .core import RoverCore
from .rover_env import steering_of

__all__ = ["RoverSB3VecEnv", "make_sb3_vec_env"]


class RoverSB3VecEnv(VecEnv):
    """N rovers as an SB3 VecEnv. ``max_episode_steps`` truncates like gym's TimeLimit."""

    def __init__(
        self, num_envs: int, steering: str = "slip", max_episode_steps: int | None = 1000, **kwargs
    ):
        cfg = build_config(steering, dict(kwargs, max_episode_steps=max_episode_steps))
        self.core = RoverCore(cfg, num_envs, autoreset=True)
        self.cfg = cfg
        super().__init__(num_envs, self.core.obs_layout.space(), self.core.action_layout.space())
        self._actions = None
        self.render_mode = None

    def reset(self):
        for i in range(self.num_envs):
            seed = self._seeds[i] if self._seeds else None
            if seed is not None:
                self.core.seed(i, seed)
            self.core.reset_row(i, self._options[i] if self._options else None)
        self._reset_seeds()
        self._reset_options()
        return self.core.observe()

    def step_async(self, actions):
        self._actions = np.asarray(actions)

    def step_wait(self):
        # the rows whose episodes end get their new one in the same compiled call
        obs, reward, terminated, truncated, last, last_state = self.core.step_autoreset(
            self._actions, at_end=True
        )
        dones = terminated | truncated
        states = self.core.y[:, :6].copy()
        states[dones] = last_state[dones]  # the info of an episode's last step is of it
        infos = self.core.row_infos(states=states)
        for i in np.flatnonzero(dones):
            infos[i]["terminal_observation"] = last[i]
            infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        return obs, reward.astype(np.float32), dones, infos

    def close(self):
        pass

    def get_attr(self, attr_name, indices=None):
        """An attribute of the core (e.g. ``max_drive_force``) or of the config."""
        for source in (self.core, self.cfg):
            if hasattr(source, attr_name):
                value = getattr(source, attr_name)
                return [value for _ in self._get_indices(indices)]
        raise AttributeError(f"RoverSB3VecEnv has no attribute {attr_name!r}")

    def set_attr(self, attr_name, value, indices=None):
        raise AttributeError("RoverSB3VecEnv attributes are fixed at construction")

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        raise AttributeError(f"RoverSB3VecEnv has no per-env method {method_name!r}")

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False for _ in self._get_indices(indices)]


def make_sb3_vec_env(
    env_id: str, num_envs: int, seed: int | None = None, **kwargs
) -> RoverSB3VecEnv:
    """The SB3 VecEnv for a registered rover id (its registered kwargs, then ``kwargs``)."""
    steering = steering_of(env_id)
    spec = gym.spec(env_id)
    merged = dict(spec.kwargs)
    merged.update(kwargs)
    merged.setdefault("max_episode_steps", spec.max_episode_steps)
    env = RoverSB3VecEnv(num_envs, steering, **merged)
    if seed is not None:
        env.seed(seed)
    return env
