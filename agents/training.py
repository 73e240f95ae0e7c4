"""Training and evaluation of Stable-Baselines3 agents on the rover envs: the command behind
``python train.py`` and the installed ``rover-train``.

The main job is PPO on SlipSteerRover-v0 with the hyperparameters of
``agents/hyperparams/ppo.yml``, then an evaluation against the reference controllers (the
benchmark's metrics on the training paths and on held-out seeded paths), printed as a table
and saved in the run folder.

Examples::

    rover-train                                       # the main job (or python train.py)
    rover-train --env ConventionalSteerRover-v0 --timesteps 200000 --seed 3
    rover-train --env-kwargs '{"vehicle": "lrv"}' --output runs/lrv
    rover-train --resume runs/lrv                     # continue from its last checkpoint
    rover-train --residual lqr --timesteps 500000     # learn a correction to lqr's action
    rover-train --eval-only --model runs/lrv/model.zip --video

``--eval-only`` evaluates on the env id, env kwargs and algorithm of the model's run
(its ``config.yml``) unless ``--env``, ``--env-kwargs`` or ``--algo`` say otherwise.

A run folder holds ``model.zip`` and ``model_vecnormalize.pkl`` (final), ``checkpoint*`` (the
latest atomic checkpoint), ``best_model.zip`` with its statistics, ``config.yml`` (the
resolved configuration), ``command.txt``, ``versions.json``, ``eval.csv`` and ``eval.md``,
and TensorBoard logs under ``tb/``. Ctrl-C saves a checkpoint and exits with status 130.
"""

from __future__ import annotations

import json
import pickle
import shlex
import sys
import time
from pathlib import Path

import yaml

from rover_gym.commands.cli import ArgumentParser, make_output_folder
from rover_gym.files import write_json, write_text

# torch, stable-baselines3 and the compiled env are imported in the functions that use
# them: rover-train --help and a bad argument answer without their seconds of import
# (python -X importtime train.py --help)

__all__ = ["EVAL_SEED", "build_parser", "evaluate", "train", "main"]

EVAL_SEED = 10_000  # held-out paths: seeds never used by a training env
DEFAULT_ENV, DEFAULT_ALGO = "SlipSteerRover-v0", "ppo"


def build_parser(prog: str | None = None) -> ArgumentParser:
    """The command's parser; ``prog`` defaults to the program's name (train.py or
    rover-train)."""
    p = ArgumentParser(prog=prog, description="Train and evaluate SB3 agents on rover_gym envs.")
    p.add_argument(
        "--env", default=None, help=f"env id (default {DEFAULT_ENV}; --eval-only: the run's)"
    )
    p.add_argument(
        "--algo", default=None, choices=["ppo", "sac", "td3"],
        help=f"algorithm (default {DEFAULT_ALGO}; --eval-only: the run's)",
    )  # fmt: skip
    p.add_argument("--timesteps", type=int, default=None, help="total env steps (default: yml)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--n-envs", type=int, default=None, help="parallel rovers (default: yml)")
    p.add_argument("--env-kwargs", default=None, help='JSON, e.g. \'{"vehicle": "lrv"}\'')
    p.add_argument("--hyperparams", default=None, help="YAML file keyed by env id")
    p.add_argument("--output", default=None, help="run folder (default runs/<env>_<algo>_s<seed>)")
    p.add_argument("--resume", default=None, metavar="DIR", help="continue the run in DIR")
    p.add_argument("--eval-only", action="store_true", help="evaluate --model, no training")
    p.add_argument("--model", default=None, help="model .zip for --eval-only")
    p.add_argument("--eval-episodes", type=int, default=10, help="episodes per group (default 10)")
    p.add_argument("--video", action="store_true", help="record an evaluation episode (mp4)")
    p.add_argument("--device", default="cpu", help="torch device (default cpu)")
    p.add_argument(
        "--torch-threads", type=int, default=None,
        help="torch's threads (default: the cores the process may run on)",
    )  # fmt: skip
    p.add_argument(
        "--residual",
        default=None,
        metavar="NAME",
        help="learn a correction to this controller's action (for example lqr); the "
        "hyperparameter entry's residual settings otherwise",
    )
    p.add_argument(
        "--residual-scale",
        type=float,
        default=None,
        metavar="S",
        help="with a residual: the largest correction, in action units (default 0.25)",
    )
    p.add_argument("--checkpoint-every", type=int, default=50_000)
    p.add_argument("--eval-every", type=int, default=100_000, help="periodic evaluation (steps)")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    p.add_argument("--no-eval", action="store_true", help="skip the final evaluation table")
    p.add_argument(
        "--eval-agent-only", action="store_true",
        help="evaluate the agent alone, without the reference controllers (tuning trials)",
    )  # fmt: skip
    return p


def _run_folder(args) -> Path:
    """The folder this call writes to: the --resume folder, --output, the model's folder
    for --eval-only, else runs/<env>_<algo>_s<seed>."""
    if args.resume:
        return Path(args.resume)
    if args.output:
        return Path(args.output)
    if args.eval_only:
        return _model_folder(args.model)
    return Path(f"runs/{args.env}_{args.algo}_s{args.seed}")


def _model_folder(model: str) -> Path:
    """The run folder of ``--model`` (a model file's folder, or the folder given)."""
    return Path(model).parent if Path(model).is_file() else Path(model)


def _resolve(args) -> dict:
    """Fill in --env and --algo: for --eval-only from the model's run where not given, else
    the defaults; returns the run's config.yml for --eval-only ({} otherwise)."""
    config = {}
    if args.eval_only and args.model and Path(args.model).exists():
        from .sb3_agents import run_config

        config = run_config(args.model)
    args.env = args.env or config.get("env") or DEFAULT_ENV
    args.algo = args.algo or config.get("algo") or DEFAULT_ALGO
    return config


def _validate(args, fail) -> tuple[dict, dict | None]:
    """Check the arguments before any work (``fail(message)`` exits 2 in one line); returns
    the parsed env kwargs and the hyperparameter entry this run trains with (None for
    --eval-only and --resume)."""
    import rover_gym
    from rover_gym.envs.config import EnvConfig
    from rover_gym.envs.rover_env import ENV_KWARGS, steering_of

    if args.env not in rover_gym.ENV_IDS:
        fail(f"--env must be one of {', '.join(rover_gym.ENV_IDS)}, got {args.env!r}")
    if args.timesteps is not None and args.timesteps < 1:
        fail("--timesteps must be a positive integer")
    if args.n_envs is not None and args.n_envs < 1:
        fail("--n-envs must be a positive integer")
    if args.eval_episodes < 1:
        fail("--eval-episodes must be a positive integer")
    if args.torch_threads is not None and args.torch_threads < 1:
        fail("--torch-threads must be a positive integer")
    if args.eval_only and not args.model:
        fail("--eval-only needs --model PATH")
    if args.model and not args.eval_only:
        fail("--model applies to --eval-only")
    if args.model and not Path(args.model).exists():
        fail(f"--model {args.model} does not exist")
    if args.resume:
        folder = Path(args.resume)
        if not (folder / "config.yml").is_file():
            fail(f"--resume {args.resume}: no config.yml there")
        if not (folder / "checkpoint.zip").is_file() and not (folder / "model.zip").is_file():
            fail(f"--resume {args.resume}: no checkpoint.zip or model.zip there")
    if args.hyperparams and not Path(args.hyperparams).is_file():
        fail(f"--hyperparams {args.hyperparams} does not exist")
    params = None
    if not args.eval_only and not args.resume:
        import yaml

        from . import sb3_agents

        try:  # the entry this run uses: a missing id or a bad value stops it here
            params = sb3_agents.load_hyperparams(args.algo, args.env, args.hyperparams)
        except (ValueError, yaml.YAMLError) as exc:
            fail(f"--hyperparams: {exc}")
    if (args.residual is not None or args.residual_scale is not None) and (
        args.eval_only or args.resume
    ):
        fail("--residual and --residual-scale apply to a new training run (a run's residual "
             "settings are in its config.yml)")  # fmt: skip
    if params is not None:
        residual = params.get("residual")
        if args.residual is not None:
            residual = {"controller": args.residual}
        if args.residual_scale is not None:
            if residual is None:
                fail("--residual-scale needs --residual NAME (or an entry's residual settings)")
            residual = {**({"controller": residual} if isinstance(residual, str) else residual),
                        "scale": args.residual_scale}  # fmt: skip
        if residual is not None:
            from .residual import residual_settings

            try:
                params["residual"] = residual_settings(residual, steering_of(args.env))
            except ValueError as exc:
                fail(f"--residual: {exc}")
    env_kwargs = {}
    if args.env_kwargs is not None:
        try:
            env_kwargs = json.loads(args.env_kwargs)
        except json.JSONDecodeError as exc:
            fail(f"--env-kwargs is not valid JSON: {exc.msg}")
        if not isinstance(env_kwargs, dict):
            fail("--env-kwargs must be a JSON object")
        unknown = sorted(set(env_kwargs) - set(ENV_KWARGS))
        if unknown:
            fail(f"--env-kwargs: unknown keys {unknown}")
        import gymnasium as gym

        try:
            EnvConfig.build(steering_of(args.env), **{**gym.spec(args.env).kwargs, **env_kwargs})
        except (TypeError, ValueError) as exc:
            fail(f"--env-kwargs: {exc}")
    # last: made only once every other argument is good, and before any work
    make_output_folder("--output", _run_folder(args), fail)
    return env_kwargs, params


def evaluate(
    env_id: str,
    env_kwargs: dict,
    agent,
    seed: int,
    episodes: int,
    out: Path | None,
    video: bool = False,
    controllers: bool = True,
) -> list[dict]:
    """The evaluation table: the agent and (``controllers``) the reference controllers on the
    training paths (seeds seed .. seed + episodes - 1) and on held-out paths (seeds from
    EVAL_SEED)."""
    import gymnasium as gym

    from rover_gym.envs.rover_env import steering_of

    from .controllers import controllers_for, make_controller
    from .evaluation import TABLE_METRICS, markdown_table, run_episode, summarise, write_csv

    groups = {"training paths": seed, "held-out paths": EVAL_SEED}
    env = gym.make(env_id, **env_kwargs)
    policies = [("agent", agent)] if agent is not None else []
    steering = steering_of(env_id)
    if controllers:
        policies += [
            (name, make_controller(name, env))
            for name in controllers_for(steering, privileged=False)
        ]
    rows = []
    for group, first in groups.items():
        for name, policy in policies:
            print(f"  evaluating {name} on {group} ...", flush=True)
            results = [run_episode(env, policy, seed=first + k) for k in range(episodes)]
            rows.append({"group": group, "policy": name, **summarise(results)})
    columns = ["group", "policy"] + [key for key, _ in TABLE_METRICS]
    headers = ["paths", "policy"] + [header for _, header in TABLE_METRICS]
    table = markdown_table(rows, columns, headers)
    print(
        f"\n{env_id} {json.dumps(env_kwargs) if env_kwargs else ''}, {episodes} episodes "
        "per row (mean):\n" + table + "\n",
        flush=True,
    )
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        write_text(out / "eval.md", table + "\n")
        write_csv(out / "eval.csv", rows)
        if video and agent is not None:
            _record_video(env_id, env_kwargs, agent, out / "videos", EVAL_SEED)
    return rows


def _record_video(env_id, env_kwargs, agent, folder: Path, seed: int) -> None:
    import gymnasium as gym

    from .evaluation import run_episode

    env = gym.make(env_id, render_mode="rgb_array", **env_kwargs)
    env = gym.wrappers.RecordVideo(
        env, str(folder), episode_trigger=lambda e: e == 0, name_prefix="eval", disable_logger=True
    )
    run_episode(env, agent, seed=seed)
    env.close()
    print(f"  video written to {folder}", flush=True)


def train(args, env_kwargs: dict, params: dict | None = None) -> int:
    """Train (or with ``args.resume`` continue) the run; ``params`` is the hyperparameter
    entry (:func:`~agents.sb3_agents.load_hyperparams`, read by the argument check)."""
    import torch
    from stable_baselines3.common.callbacks import CallbackList, EvalCallback

    from . import sb3_agents
    from .callbacks import AtomicCheckpoint, CtrlCStops, SaveStatsOnBest

    torch.set_num_threads(args.torch_threads or sb3_agents.available_cores())
    resume = Path(args.resume) if args.resume else None
    if resume is not None:
        config = yaml.safe_load((resume / "config.yml").read_text())
        args.env, args.algo, args.seed = config["env"], config["algo"], config["seed"]
        params, env_kwargs = config["hyperparams"], config["env_kwargs"]
        total = int(args.timesteps or config["timesteps"])
        out = resume
    else:
        if params is None:
            params = sb3_agents.load_hyperparams(args.algo, args.env, args.hyperparams)
        env_kwargs = {**params.get("env_kwargs", {}), **env_kwargs}
        if args.n_envs is not None:
            params["n_envs"] = args.n_envs
        total = int(args.timesteps or params.get("n_timesteps", 1_000_000))
        out = _run_folder(args)
        config = {
            "env": args.env,
            "algo": args.algo,
            "seed": args.seed,
            "timesteps": total,
            "env_kwargs": env_kwargs,
            "hyperparams": params,
            "device": args.device,
            "residual": params.get("residual"),  # load_agent rebuilds the controller from it
        }
        write_text(out / "config.yml", yaml.safe_dump(config, sort_keys=False))
        # torch's thread count too: its reductions split by thread, so the trained weights
        # depend on it in the last bits (seeded runs are identical at the same count)
        versions = {**sb3_agents.package_versions(), "torch_threads": torch.get_num_threads()}
        write_json(out / "versions.json", versions)
    with open(out / "command.txt", "a") as fh:
        fh.write(shlex.join([sys.executable, *sys.argv]) + "\n")
    n_envs = int(params.get("n_envs", 8))
    gamma = float(params.get("gamma", 0.99))
    residual = params.get("residual")
    env = sb3_agents.make_training_env(
        args.env, n_envs, args.seed, env_kwargs, params.get("normalize", True), gamma, residual
    )
    if resume is not None:
        model, env = _restore(args.algo, resume, env, args.device)
    else:
        model = sb3_agents.make_model(
            args.algo, env, params, args.seed, args.device, tensorboard_log=str(out / "tb")
        )
    eval_env = sb3_agents.make_training_env(
        args.env, 4, EVAL_SEED, env_kwargs, params.get("normalize", True), gamma, residual
    )
    if hasattr(eval_env, "training"):
        eval_env.training, eval_env.norm_reward = False, False
    stop = CtrlCStops()
    callbacks = CallbackList(
        [
            stop,
            AtomicCheckpoint(out, args.checkpoint_every),
            EvalCallback(
                eval_env,
                n_eval_episodes=8,
                eval_freq=max(args.eval_every // n_envs, 1),
                best_model_save_path=str(out),
                deterministic=True,
                verbose=0,
                callback_on_new_best=SaveStatsOnBest(out),
            ),
        ]
    )
    remaining = total - model.num_timesteps
    print(
        f"training {args.algo} on {args.env} for {remaining} steps ({n_envs} envs) -> {out}",
        flush=True,
    )
    start = time.time()
    try:
        with stop:  # a first Ctrl-C ends training at the next step; a second at once
            if remaining > 0:
                model.learn(
                    remaining,
                    callback=callbacks,
                    reset_num_timesteps=resume is None,
                    progress_bar=not args.no_progress,
                    tb_log_name="run",
                )
    except KeyboardInterrupt:
        stop.requested = True
    if stop.requested:
        sb3_agents.save_model_and_stats(model, out, "checkpoint")
        print(
            f"\ninterrupted at {model.num_timesteps} steps: checkpoint saved in {out}; "
            f"continue with: {Path(sys.argv[0]).name} --resume {out}",
            flush=True,
        )
        return 130
    sb3_agents.save_run(model, out)
    sb3_agents.save_model_and_stats(model, out, "checkpoint")
    elapsed = time.time() - start
    print(
        f"trained {model.num_timesteps} steps in {elapsed:.0f} s "
        f"({remaining / max(elapsed, 1e-9):.0f} steps/s)",
        flush=True,
    )
    if not args.no_eval:
        try:
            agent = sb3_agents.load_agent(out / "model.zip", args.algo)
            evaluate(args.env, env_kwargs, agent, args.seed, args.eval_episodes, out,
                     args.video, controllers=not args.eval_agent_only)  # fmt: skip
        except KeyboardInterrupt:
            print(
                f"\ninterrupted during the evaluation: the model is saved in {out}; evaluate "
                f"it with: {Path(sys.argv[0]).name} --eval-only --model {out / 'model.zip'}",
                flush=True,
            )
            return 130
    return 0


def _restore(algo, folder: Path, env, device):
    from . import sb3_agents

    stem = "checkpoint" if (folder / "checkpoint.zip").is_file() else "model"
    stats = folder / f"{stem}_vecnormalize.pkl"
    if stats.is_file():
        from stable_baselines3.common.vec_env import VecNormalize

        with open(stats, "rb") as fh:
            saved = pickle.load(fh)
        if isinstance(env, VecNormalize):
            env.obs_rms, env.ret_rms = saved.obs_rms, saved.ret_rms
    model = sb3_agents._algo_class(algo).load(folder / f"{stem}.zip", env=env, device=device)
    print(f"resuming from {folder / stem}.zip at {model.num_timesteps} steps", flush=True)
    return model, env


def main(argv=None, prog: str | None = None) -> int:
    """The command: ``argv`` its arguments (default ``sys.argv[1:]``)."""
    parser = build_parser(prog)
    args = parser.parse_args(argv)
    config = _resolve(args)
    env_kwargs, params = _validate(args, parser.error)
    if args.eval_only:
        from . import sb3_agents

        try:
            agent = sb3_agents.load_agent(args.model, args.algo, device=args.device)
        except Exception as exc:  # a corrupt or foreign file
            parser.error(f"--model {args.model}: cannot load ({exc})")
        if args.env_kwargs is None:
            env_kwargs = config.get("env_kwargs") or {}
        out = _run_folder(args)
        evaluate(args.env, env_kwargs, agent, args.seed, args.eval_episodes, out, args.video,
                 controllers=not args.eval_agent_only)  # fmt: skip
        return 0
    try:
        return train(args, env_kwargs, params)
    except KeyboardInterrupt:  # before training started (while building the envs): no state
        print("\ninterrupted before training started: nothing to save", flush=True)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
