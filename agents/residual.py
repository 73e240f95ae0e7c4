"""Residual policies: a learned correction on top of a reference controller.

:class:`ResidualWrapper` wraps a rover env so that an agent's action is a correction to a
reference controller's (``lqr``, the steady-state feedforward, ...): the env receives

    a = clip(a_controller + scale * clip(a_agent, -1, 1), -1, 1)

and the agent observes the env's observation followed by the controller's action for it,
so it sees what it corrects (the path errors are in the env's observation already). With a
zero correction the wrapped env runs the controller itself, bit for bit, so an agent
starts from the controller's tracking and learns only what improves on it. ``info`` gains
``controller_action`` (what the controller asked for this step) and ``applied_action``
(what the env received).

:class:`VecResidual` does the same to a Stable-Baselines3 VecEnv of the rover (the batch
env that ``train.py`` trains on, one controller state per rover), and
:class:`ResidualPolicy` is the trained agent as a policy of the plain env: it runs the
controller itself and adds the model's correction, so a residual agent is evaluated, and
benchmarked, as any other. ``train.py --residual NAME`` trains one and its run's
``config.yml`` keeps the controller's name and settings (:data:`RESIDUAL_KEYS`), from which
:func:`agents.sb3_agents.load_agent` rebuilds it.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import VecEnvWrapper

from .controllers import controllers_for, make_controller
from .evaluation import NormalizedPolicy

__all__ = [
    "ResidualWrapper", "VecResidual", "ResidualPolicy", "residual_action", "residual_settings",
    "RESIDUAL_KEYS",
]  # fmt: skip

RESIDUAL_KEYS = ("controller", "scale", "controller_kwargs")  # a run's residual settings


def residual_action(command, correction, scale: float) -> np.ndarray:
    """The action the env receives: clip(command + scale * clip(correction, -1, 1), -1, 1)
    (float32), batched over leading dimensions."""
    correction = np.asarray(correction, dtype=np.float32)
    applied = np.clip(command + scale * np.clip(correction, -1.0, 1.0), -1.0, 1.0)
    return applied.astype(np.float32)


def residual_settings(settings, steering: str) -> dict:
    """The residual settings ``settings`` (a controller name, or a dict of
    :data:`RESIDUAL_KEYS` with ``controller`` required) checked for an env of ``steering``
    and completed: ``{"controller", "scale", "controller_kwargs"}``. Raises ValueError
    naming what is wrong."""
    if isinstance(settings, str):
        settings = {"controller": settings}
    if not isinstance(settings, dict) or "controller" not in settings:
        raise ValueError(f"residual settings must be a controller name or a dict with "
                         f"'controller', got {settings!r}")  # fmt: skip
    unknown = sorted(set(settings) - set(RESIDUAL_KEYS))
    if unknown:
        raise ValueError(f"residual settings take {list(RESIDUAL_KEYS)}, got {unknown}")
    name = settings["controller"]
    choices = controllers_for(steering, privileged=False)
    if name not in choices:
        raise ValueError(
            f"controller must be one of the {steering}-steering controllers that read only "
            f"the observation, {', '.join(choices)}; got {name!r}"
        )
    scale = settings.get("scale", 0.25)
    if (
        isinstance(scale, (bool, np.bool_))
        or not isinstance(scale, (int, float))
        or not (math.isfinite(scale) and 0.0 < scale <= 2.0)
    ):
        raise ValueError(f"scale must lie in (0, 2], got {scale!r}")
    kwargs = settings.get("controller_kwargs")
    if kwargs is not None and not isinstance(kwargs, dict):
        raise ValueError(f"controller_kwargs must be a dict, got {kwargs!r}")
    return {"controller": name, "scale": float(scale), "controller_kwargs": dict(kwargs or {})}


def _reference(settings, env) -> tuple[dict, object]:
    """``(settings, controller)``: the residual ``settings`` checked for ``env``'s steering
    (:func:`residual_settings`) and the controller they name, built on ``env``."""
    settings = residual_settings(settings, env.unwrapped.cfg.steering)
    return settings, make_controller(settings["controller"], env, **settings["controller_kwargs"])


def _augmented_space(base, n_act: int) -> gym.spaces.Box:
    """The observation space of ``base`` followed by ``n_act`` actions in [-1, 1]."""
    return gym.spaces.Box(
        low=np.concatenate([base.low, -np.ones(n_act, np.float32)]),
        high=np.concatenate([base.high, np.ones(n_act, np.float32)]),
        dtype=np.float32,
    )


class ResidualWrapper(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """A rover env whose actions are corrections to a reference controller's (see the
    module).

    Args:
        env: a rover env (any of the ids, single).
        controller: the name of a controller of the env's steering mode that reads only the
            observation (:func:`agents.controllers_for` with ``privileged=False``).
        scale: the largest change (in the action's [-1, 1] units) a correction makes, in
            (0, 2].
        controller_kwargs: the controller's keyword arguments.

    The wrapper records its arguments (Gymnasium's ``RecordConstructorArgs``), so the env's
    spec recreates it.
    """

    def __init__(self, env, controller: str = "lqr", scale: float = 0.25,
                 controller_kwargs: dict | None = None):  # fmt: skip
        gym.utils.RecordConstructorArgs.__init__(
            self, controller=controller, scale=scale, controller_kwargs=controller_kwargs
        )
        gym.Wrapper.__init__(self, env)
        settings, self.controller = _reference(
            {"controller": controller, "scale": scale, "controller_kwargs": controller_kwargs},
            env,
        )
        self.controller_name = settings["controller"]
        self.controller_kwargs = settings["controller_kwargs"]
        self.scale = settings["scale"]
        n_act = env.action_space.shape[0]
        self.observation_space = _augmented_space(env.observation_space, n_act)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(n_act,), dtype=np.float32)
        self._state = None
        self._command = np.zeros(n_act, np.float32)

    def _observe(self, obs, start: bool) -> np.ndarray:
        """The controller's action for ``obs`` (its state carried on, or restarted at an
        episode's start), and the observation with it appended."""
        self._command, self._state = self.controller.predict(
            obs, state=None if start else self._state, episode_start=np.array([start])
        )
        return np.concatenate([np.asarray(obs, np.float32), self._command]).astype(np.float32)

    def reset(self, *, seed=None, options=None):
        obs, info = self.env.reset(seed=seed, options=options)
        self.controller.reset()
        return self._observe(obs, start=True), info

    def step(self, action):
        correction = np.asarray(action, dtype=np.float32).reshape(self.action_space.shape)
        if not np.all(np.isfinite(correction)):
            raise ValueError(f"the correction must be finite, got {correction}")
        command = self._command
        applied = residual_action(command, correction, self.scale)
        obs, reward, terminated, truncated, info = self.env.step(applied)
        info = dict(info, controller_action=command, applied_action=applied)
        return self._observe(obs, start=False), reward, terminated, truncated, info


class VecResidual(VecEnvWrapper):
    """:class:`ResidualWrapper` for a Stable-Baselines3 VecEnv of a rover env (the batch env
    of :func:`rover_gym.envs.sb3.make_sb3_vec_env`): each rover's action is its controller
    action plus the scaled correction, and its observation ends with that controller action.
    One controller, batched over the rovers, each with its own state, restarted where an
    episode starts; a finished episode's ``terminal_observation`` is extended with the
    controller's action for it (its value bootstraps a truncated episode).

    Args:
        venv: the VecEnv.
        env_id: the id of the env it batches (the controller reads its configuration).
        env_kwargs: that env's keyword arguments.
        settings: the residual settings (:func:`residual_settings`).
    """

    def __init__(self, venv, env_id: str, env_kwargs: dict, settings):
        import rover_gym  # noqa: F401  (registers the ids)

        self.settings, self.controller = _reference(settings, gym.make(env_id, **env_kwargs))
        self.scale = self.settings["scale"]
        n_act = venv.action_space.shape[0]
        super().__init__(venv, observation_space=_augmented_space(venv.observation_space, n_act))
        self._command = np.zeros((venv.num_envs, n_act), np.float32)
        self._state = None

    def _observe(self, obs, starts) -> np.ndarray:
        self._command, self._state = self.controller.predict(
            obs, state=self._state, episode_start=starts
        )
        return np.concatenate([np.asarray(obs, np.float32), self._command], axis=1)

    def reset(self):
        obs = self.venv.reset()
        self._state = None
        return self._observe(obs, np.ones(self.num_envs, dtype=bool))

    def step_async(self, actions):
        correction = np.asarray(actions, dtype=np.float32).reshape(self._command.shape)
        if not np.all(np.isfinite(correction)):
            raise ValueError("the corrections must be finite")
        self.venv.step_async(residual_action(self._command, correction, self.scale))

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        for i in np.flatnonzero(dones):  # the controller's action for the last observation
            last = infos[i].get("terminal_observation")
            if last is not None:
                command, _ = self.controller.predict(
                    last, state=self._state[i], episode_start=np.array([False])
                )
                infos[i]["terminal_observation"] = np.concatenate(
                    [np.asarray(last, np.float32), command]
                )
        return self._observe(obs, np.asarray(dones, dtype=bool)), rewards, dones, infos


class ResidualPolicy(NormalizedPolicy):
    """A residual agent as a policy of the plain env (see the module): :meth:`predict`
    takes the env's observation, runs the controller on it and returns
    :func:`residual_action` of the controller's action and the model's correction for the
    observation followed by that action. ``settings`` are the run's
    (:func:`residual_settings`); the controller is built on :meth:`make_env`'s env."""

    def __init__(self, model, vecnormalize, name, env_id, env_kwargs, settings):
        super().__init__(model, vecnormalize, name, env_id=env_id, env_kwargs=env_kwargs)
        probe = self.make_env()
        self.settings, self.controller = _reference(settings, probe)
        self._n_act = probe.action_space.shape[0]
        self._state = None

    @property
    def observation_size(self) -> int | None:
        """The length of the env's observation (the model's, less the controller action)."""
        size = super().observation_size
        return None if size is None else size - self._n_act

    def reset(self):
        self._state = None
        self.controller.reset()

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(obs, dtype=np.float32)
        self._check(obs)
        command, self._state = self.controller.predict(
            obs, state=self._state, episode_start=episode_start
        )
        augmented = np.concatenate([obs, command], axis=-1)
        if self.vecnormalize is not None:
            augmented = self.vecnormalize.normalize_obs(augmented)
        correction, _ = self.model.predict(augmented, deterministic=deterministic)
        return residual_action(command, correction, self.settings["scale"]), None
