"""Stable-Baselines3 agents for the rover envs: hyperparameters, training, saving, loading.

Hyperparameters live in ``agents/hyperparams/{ppo,sac,td3}.yml`` keyed by env id, in the
style of rl-baselines3-zoo: ``n_envs``, ``n_timesteps``, ``policy``, ``normalize``,
``env_kwargs``, ``policy_kwargs`` and the algorithm's own arguments. Schedules are written
``lin_3e-4`` (linear from 3e-4 to 0). Everything is parsed from YAML data: names such as
``activation_fn: tanh`` map through a fixed table, nothing is ever evaluated.
"""

from __future__ import annotations

import ast
import hashlib
import json
import os
import pickle
import platform
from pathlib import Path

import gymnasium
import numpy as np
import scipy
import stable_baselines3
import torch
import torch.nn as nn
import yaml
from stable_baselines3 import PPO, SAC, TD3
from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

import rover_gym
from rover_gym.envs.sb3 import make_sb3_vec_env
from rover_gym.files import atomic_write, write_text

from .evaluation import NormalizedPolicy

__all__ = [
    "ALGOS",
    "HYPERPARAMS_DIR",
    "load_hyperparams",
    "make_training_env",
    "normalize_options",
    "make_model",
    "save_run",
    "run_config",
    "load_agent",
    "package_versions",
    "code_fingerprint",
    "available_cores",
]

HYPERPARAMS_DIR = Path(__file__).parent / "hyperparams"
ALGOS = ("ppo", "sac", "td3")
_RUN_KEYS = {
    "n_envs",
    "n_timesteps",
    "policy",
    "normalize",
    "env_kwargs",
    "policy_kwargs",
    "noise_type",
    "noise_std",
    "residual",
}


def _algo_class(algo: str):
    return {"ppo": PPO, "sac": SAC, "td3": TD3}[algo]


def linear_schedule(initial: float):
    """progress_remaining (1 -> 0) times ``initial``: SB3 evaluates it from the step count,
    so a resumed run continues where it stopped."""

    def schedule(progress_remaining: float) -> float:
        return progress_remaining * initial

    schedule.initial = initial
    return schedule


def _parse_value(key: str, value):
    if isinstance(value, str) and value.startswith("lin_"):
        try:
            return linear_schedule(float(value[4:]))
        except ValueError as exc:
            raise ValueError(f"{key}: bad schedule {value!r} (expected lin_<number>)") from exc
    return value


def _policy_kwargs(raw: dict) -> dict:
    activations = {"tanh": nn.Tanh, "relu": nn.ReLU, "elu": nn.ELU, "leaky_relu": nn.LeakyReLU}
    out = dict(raw or {})
    if "activation_fn" in out:
        name = out["activation_fn"]
        if name not in activations:
            raise ValueError(f"policy_kwargs.activation_fn must be one of {sorted(activations)}")
        out["activation_fn"] = activations[name]
    if "net_arch" in out:
        arch = out["net_arch"]
        if isinstance(arch, dict):
            out["net_arch"] = {k: [int(x) for x in v] for k, v in arch.items()}
        else:
            out["net_arch"] = [int(x) for x in arch]
    return out


def load_hyperparams(algo: str, env_id: str, path: str | os.PathLike | None = None) -> dict:
    """The hyperparameters of ``algo`` for ``env_id`` (from ``path`` if given)."""
    if algo not in ALGOS:
        raise ValueError(f"algo must be one of {ALGOS}, got {algo!r}")
    path = Path(path) if path is not None else HYPERPARAMS_DIR / f"{algo}.yml"
    if not path.is_file():
        raise ValueError(f"hyperparameter file {path} does not exist")
    with open(path) as fh:
        table = yaml.safe_load(fh)
    if not isinstance(table, dict) or env_id not in table:
        raise ValueError(f"{path} has no entry for {env_id}")
    params = dict(table[env_id])
    if not isinstance(params.get("env_kwargs", {}), dict):
        raise ValueError(f"{path}: env_kwargs of {env_id} must be a mapping")
    try:
        normalize_options(params.get("normalize", True))
    except ValueError as exc:
        raise ValueError(f"{path}: {env_id}: {exc}") from None
    return params


def normalize_options(normalize) -> dict | None:
    """VecNormalize's ``norm_obs`` / ``norm_reward`` from the ``normalize`` entry: ``true``
    (both), ``false`` (no VecNormalize) or, as in rl-baselines3-zoo, a mapping such as
    ``{norm_obs: true, norm_reward: false}`` (YAML data, never evaluated); None for none."""
    if isinstance(normalize, bool):
        return {"norm_obs": True, "norm_reward": True} if normalize else None
    if isinstance(normalize, dict):
        unknown = sorted(set(normalize) - {"norm_obs", "norm_reward"})
        if unknown or not all(isinstance(v, bool) for v in normalize.values()):
            raise ValueError(
                "normalize must be true, false or a mapping of norm_obs / norm_reward to "
                f"true or false, got {normalize!r}"
            )
        options = {"norm_obs": normalize.get("norm_obs", True),
                   "norm_reward": normalize.get("norm_reward", True)}  # fmt: skip
        return options if any(options.values()) else None
    raise ValueError(f"normalize must be true, false or a mapping, got {normalize!r}")


def make_training_env(
    env_id: str, n_envs: int, seed: int, env_kwargs: dict, normalize=True, gamma: float = 0.99,
    residual=None,
):  # fmt: skip
    """The batched SB3 VecEnv (one numpy core for all n_envs rovers), with ``residual``
    settings (a controller name or :func:`agents.residual.residual_settings`' dict) a
    :class:`~agents.residual.VecResidual` over a controller, monitored and, unless
    ``normalize`` is false, wrapped in VecNormalize (see :func:`normalize_options`)."""

    options = normalize_options(normalize)
    env = make_sb3_vec_env(env_id, n_envs, seed=seed, **env_kwargs)
    if residual is not None:
        from .residual import VecResidual

        env = VecResidual(env, env_id, env_kwargs, residual)
    env = VecMonitor(env, info_keywords=("success",))
    if options is not None:
        env = VecNormalize(env, gamma=gamma, **options)
    return env


def make_model(
    algo: str,
    env,
    params: dict,
    seed: int,
    device: str = "cpu",
    tensorboard_log: str | None = None,
    verbose: int = 0,
):
    """Build an SB3 model from resolved hyperparameters."""
    cls = _algo_class(algo)
    kwargs = {k: _parse_value(k, v) for k, v in params.items() if k not in _RUN_KEYS}
    kwargs["policy_kwargs"] = _policy_kwargs(params.get("policy_kwargs"))
    if algo == "td3" and params.get("noise_type"):
        from stable_baselines3.common.noise import NormalActionNoise

        dim = env.action_space.shape[0]
        kwargs["action_noise"] = NormalActionNoise(
            np.zeros(dim), params.get("noise_std", 0.1) * np.ones(dim)
        )
    return cls(
        params.get("policy", "MlpPolicy"),
        env,
        seed=seed,
        device=device,
        tensorboard_log=tensorboard_log,
        verbose=verbose,
        **kwargs,
    )


def save_model_and_stats(model, folder: Path, stem: str = "model") -> None:
    """Save ``model.zip`` and (if any) ``vecnormalize.pkl`` atomically into ``folder``."""

    folder = Path(folder)
    atomic_write(folder / f"{stem}.zip", lambda p: model.save(p))
    env = model.get_env()
    if isinstance(env, VecNormalize):
        atomic_write(folder / f"{stem}_vecnormalize.pkl", lambda p: env.save(p))
    meta = {"num_timesteps": int(model.num_timesteps)}
    write_text(folder / f"{stem}_meta.json", json.dumps(meta))


def save_run(model, folder: Path) -> None:
    """The final model and statistics of a run."""
    save_model_and_stats(model, folder, "model")


def run_config(model: str | os.PathLike) -> dict:
    """The ``config.yml`` a training run wrote beside its models ({} where there is none):
    ``model`` is a model file or its run folder."""
    folder = Path(model)
    if not folder.is_dir():
        folder = folder.parent
    config = folder / "config.yml"
    return (yaml.safe_load(config.read_text()) or {}) if config.is_file() else {}


def load_agent(path: str | os.PathLike, algo: str | None = None, device: str = "cpu"):
    """Load a saved model (``.zip``) with the VecNormalize statistics saved beside it.

    Returns :class:`~agents.evaluation.NormalizedPolicy`, with the env id and env kwargs of
    the ``config.yml`` of the run folder (its ``make_env``), or for a residual run (its
    ``config.yml`` has ``residual``) :class:`~agents.residual.ResidualPolicy`, which rebuilds
    the controller from the saved settings. ``algo`` defaults to that file's, else PPO.
    """

    path = Path(path)
    if path.is_dir():
        path = path / "model.zip"
    if not path.is_file():
        raise ValueError(f"no model at {path}")
    config = run_config(path)
    if algo is None:
        algo = config.get("algo", "ppo")
    model = _algo_class(algo).load(path, device=device)
    stats = path.with_name(path.stem + "_vecnormalize.pkl")
    vecnormalize = None
    if stats.is_file():
        with open(stats, "rb") as fh:
            vecnormalize = pickle.load(fh)
        vecnormalize.training = False
        vecnormalize.norm_reward = False
    name = f"{algo}:{path.parent.name}"
    env_id, env_kwargs = config.get("env"), config.get("env_kwargs")
    if config.get("residual") is not None:
        from .residual import ResidualPolicy

        return ResidualPolicy(model, vecnormalize, name, env_id, env_kwargs, config["residual"])
    return NormalizedPolicy(model, vecnormalize, name, env_id=env_id, env_kwargs=env_kwargs)


def available_cores() -> int:
    """The cores this process may run on (its affinity mask: ``taskset`` or a container's
    cpuset can give it fewer than the machine has); ``train.py`` gives torch that many
    threads."""
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


_ROOT = Path(__file__).resolve().parents[1]
# rover_gym's modules that do not change what an env does or a run learns
_NOT_FINGERPRINTED = ("analysis/figures/", "envs/render.py", "commands/cli.py", "files.py")


def _tree_digest(source: str) -> str:
    """SHA-256 of the syntax tree of ``source`` without its docstrings: comments, docstrings
    and layout do not change it, any change of the code does."""
    tree = ast.parse(source)
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                if isinstance(body[0].value.value, str):
                    node.body = body[1:] or [ast.Pass()]
    return hashlib.sha256(ast.dump(tree).encode()).hexdigest()


def code_fingerprint() -> str:
    """A digest of the code a training run's result depends on: the environments (every
    module of rover_gym but its figures, renderer and command-line helpers), this module,
    agents.evaluation and train.py, each by :func:`_tree_digest`. ``train.py`` records it in
    a run's ``versions.json``; ``benchmarks.tune`` reuses a run only when it matches."""
    package = _ROOT / "rover_gym"
    files = sorted(
        p
        for p in package.rglob("*.py")
        if not p.relative_to(package).as_posix().startswith(_NOT_FINGERPRINTED)
    )
    files += [_ROOT / "agents" / "sb3_agents.py", _ROOT / "agents" / "evaluation.py"]
    files += [p for p in (_ROOT / "train.py",) if p.is_file()]
    digest = hashlib.sha256()
    for path in files:
        digest.update(f"{path.relative_to(_ROOT)}:{_tree_digest(path.read_text())}\n".encode())
    return digest.hexdigest()[:16]


def package_versions() -> dict:
    return {
        "python": platform.python_version(),
        "rover_gym": rover_gym.__version__,
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "gymnasium": gymnasium.__version__,
        "stable_baselines3": stable_baselines3.__version__,
        "torch": torch.__version__,
        "code_fingerprint": code_fingerprint(),
    }
