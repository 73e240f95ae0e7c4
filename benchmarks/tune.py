"""Hyperparameter tuning of the SB3 agents: ``python -m benchmarks.tune --env ID --algo ppo``.

Two ways. **An Optuna study** (``--n-trials N``; :mod:`benchmarks.study`): ``--storage`` a
journal file (default ``<out>/study.log``) or an SQLAlchemy URL (PostgreSQL for many
machines), ``--study-name`` (default ``<id>_<algo>``); a second worker is the same command
started again wherever the storage is reachable, and ``--n-trials`` counts the study's
trials over all workers. The named candidates below are queued first with their values
(``--no-candidates`` leaves them out), the rest sampled (``--sampler tpe|random``) from
:data:`benchmarks.study.SEARCH_SPACES`, each trained with every seed of ``--seeds`` and
pruned on the running mean (``--pruner median|none``); ``trials.csv`` and ``best.yml`` (the
best trial as a ready hyperparameter entry) go to ``--out``. ``optuna-dashboard <storage>``
shows the study. **The named candidates alone** (without ``--n-trials``), as follows.

The method (the same for every id): each named candidate overrides some entries of the
untuned starting point (the ``_base`` entry of ``agents/hyperparams/<algo>.yml`` with the id's
task settings, e.g. its slope range); every candidate is
trained by ``train.py`` with the same seed and evaluated by its table (10 random paths per
group). Candidates are **ranked on the training paths** (seeds 0-9 of the training
configuration) by completion rate, then RMS cross-track error; the held-out paths (seeds from
10000) are only reported, so the choice never sees them. The winner's values go into the YAML
file by hand, with the command that chose them.

Prints a Markdown table and writes ``<out>/tuning.csv`` (rows of candidates that an
earlier call ran and this one did not are kept, so tuning a subset adds to the table); each
run keeps its folder under ``<out>/<candidate>`` (``<out>/<candidate>_s<seed>`` for seeds
other than 0), and a run already evaluated with the same hyperparameters (compared as
data, whatever the order of the keys in its file) and the same code (the code fingerprint
of its ``versions.json``, :func:`agents.sb3_agents.code_fingerprint`) is reused, so an
interrupted tuning continues where it stopped; a run of other code is trained again.
``--seeds 0,1,2`` trains every candidate with each seed and ranks them on
the means over the seeds (the table also gives the spread: the lowest and highest RMS
error); ``--candidates a,b`` runs a subset, ``--timesteps`` overrides every candidate's
budget (for quick looks; the reported tuning uses the candidates' own budgets).
"""

from __future__ import annotations

import copy
import csv
import json
import subprocess
import time
from pathlib import Path

import yaml

from agents.evaluation import write_csv
from benchmarks.runs import CODE_ROOT, agent_rows, parse_seeds, train_command
from rover_gym.commands.cli import ArgumentParser
from rover_gym.files import write_text

# optuna is optional; the agents' module (torch) is imported where a study runs

# off-policy candidates: the replay buffer holds raw rewards that VecNormalize rescales at
# sampling time with its running statistics; "obsnorm" keeps the observation scaling only
_OFF_POLICY = {
    "base_300k": {"n_timesteps": 300_000},
    "tight_300k": {"n_timesteps": 300_000, "reward_weights": {"cross_track": 4.0}},
    "tight_obsnorm_300k": {
        "n_timesteps": 300_000,
        "reward_weights": {"cross_track": 4.0},
        "normalize": {"norm_obs": True, "norm_reward": False},
    },
}


def _speeds(n_timesteps: int, cross_track: float = 4.0, **more) -> dict:
    """A candidate with a random target speed per episode over the benchmark's speeds (0.2
    to 2.5 m/s, observed by the policy), a cross-track weight and ``more`` overrides."""
    return {
        "n_timesteps": n_timesteps,
        **more,
        "reward_weights": {"cross_track": cross_track},
        "env_kwargs": {"target_speed_range": [0.2, 2.5]},
    }


# overrides of the YAML entry; "reward_weights" goes into env_kwargs
CANDIDATES = {
    "ppo": {
        "base_1M": {},
        "base_3M": {"n_timesteps": 3_000_000},
        "wide_3M": {"n_timesteps": 3_000_000, "policy_kwargs": {"net_arch": [128, 128]}},
        "smooth_3M": {"n_timesteps": 3_000_000, "reward_weights": {"control_rate": 1.0}},
        "tight_3M": {"n_timesteps": 3_000_000, "reward_weights": {"cross_track": 4.0}},
        "wide_tight_3M": {
            "n_timesteps": 3_000_000,
            "policy_kwargs": {"net_arch": [128, 128]},
            "reward_weights": {"cross_track": 4.0},
        },
        "wide_smooth_3M": {
            "n_timesteps": 3_000_000,
            "policy_kwargs": {"net_arch": [128, 128]},
            "reward_weights": {"control_rate": 1.0},
        },
        "wide_6M": {"n_timesteps": 6_000_000, "policy_kwargs": {"net_arch": [128, 128]}},
        # a per-episode target speed over the benchmark's speeds, observed by the policy
        "tight_speeds_3M": _speeds(3_000_000),
        "tight_speeds_6M": _speeds(6_000_000),
        "tight_speeds_12M": _speeds(12_000_000),
        "tighter_speeds_6M": _speeds(6_000_000, cross_track=8.0),
        "wide_tight_speeds_3M": _speeds(3_000_000, policy_kwargs={"net_arch": [128, 128]}),
    },
    # SAC and TD3 share their candidates (below)
    "sac": _OFF_POLICY,
    "td3": _OFF_POLICY,
}


def candidate_params(base: dict, overrides: dict) -> dict:
    """The YAML entry ``base`` with ``overrides`` applied (nested dicts merged)."""
    params = copy.deepcopy(base)
    for key, value in overrides.items():
        if key == "reward_weights":
            env_kwargs = dict(params.get("env_kwargs") or {})
            weights = dict(env_kwargs.get("reward_weights") or {})
            weights.update(value)
            env_kwargs["reward_weights"] = weights
            params["env_kwargs"] = env_kwargs
        elif isinstance(value, dict) and isinstance(params.get(key), dict):
            params[key] = {**params[key], **value}
        else:
            params[key] = value
    return params


def tuning_base(algo: str, env_id: str) -> dict:
    """The starting point the candidates override: the file's untuned ``_base`` entry (when
    it has one) with the id's task settings (its env_kwargs other than reward weights, e.g.
    the slope range), so the tuning does not depend on the values it chose."""
    from agents.sb3_agents import HYPERPARAMS_DIR, load_hyperparams

    entry = load_hyperparams(algo, env_id)
    table = yaml.safe_load((HYPERPARAMS_DIR / f"{algo}.yml").read_text())
    if "_base" not in table:
        return entry
    base = copy.deepcopy(table["_base"])
    task = {k: v for k, v in entry.get("env_kwargs", {}).items() if k != "reward_weights"}
    base["env_kwargs"] = {**base.get("env_kwargs", {}), **task}
    return base


def _result(name: str, overrides: dict, params: dict, run_dir: Path, seconds) -> dict:
    if seconds is None and (run_dir / "wall_seconds.txt").is_file():
        seconds = float((run_dir / "wall_seconds.txt").read_text())
    rows = agent_rows(run_dir)
    train, held = rows["training paths"], rows["held-out paths"]
    return {
        "candidate": name,
        "overrides": yaml.safe_dump(overrides, default_flow_style=True, width=1000).strip(),
        "timesteps": params["n_timesteps"],
        "wall_s": "?" if seconds is None else round(seconds),
        "train_completed": float(train["completed"]),
        "train_rms_e": float(train["rms_cross_track"]),
        "heldout_completed": float(held["completed"]),
        "heldout_rms_e": float(held["rms_cross_track"]),
        "heldout_drive_J_per_m": float(held["drive_energy_per_m"]),
        "heldout_sliding_J_per_m": float(held["sliding_energy_per_m"]),
    }


_METRICS = {
    "train_completed", "train_rms_e", "heldout_completed", "heldout_rms_e",
    "heldout_drive_J_per_m", "heldout_sliding_J_per_m",
    "train_rms_e_min", "train_rms_e_max", "heldout_rms_e_min", "heldout_rms_e_max",
}  # fmt: skip


def _same_params(hp_file: Path, entry: dict) -> bool:
    """Whether ``hp_file`` holds the hyperparameters ``entry`` (compared as data: the order
    of the keys in the file does not matter)."""
    return hp_file.is_file() and yaml.safe_load(hp_file.read_text()) == entry


def _same_code(run_dir: Path) -> bool:
    """Whether the run in ``run_dir`` was trained with this code (its ``versions.json``
    holds the current :func:`agents.sb3_agents.code_fingerprint`; runs older than the
    fingerprint have none and count as other code)."""
    from agents.sb3_agents import code_fingerprint

    versions = run_dir / "versions.json"
    if not versions.is_file():
        return False
    return json.loads(versions.read_text()).get("code_fingerprint") == code_fingerprint()


def _merge(table: Path, results: list[dict]) -> list[dict]:
    """``results`` with the rows of ``table`` (an earlier run's CSV) of the candidates not in
    them, so that tuning a subset adds to the table instead of replacing it."""
    names = {r["candidate"] for r in results}
    kept = []
    if table.is_file():
        with open(table) as fh:
            for row in csv.DictReader(fh):
                if row["candidate"] in names:
                    continue
                # the metrics back to numbers (the other columns print as they were read)
                kept.append({k: float(v) if k in _METRICS and v else v for k, v in row.items()})
    rows = kept + results
    rows.sort(key=lambda r: (-r["train_completed"], r["train_rms_e"]))
    return rows


def _run(args, out: Path, name: str, params: dict, overrides: dict, seed: int) -> dict:
    """Train and evaluate one candidate with one seed (or reuse the evaluated run)."""
    run_dir = out / (name if seed == 0 else f"{name}_s{seed}")
    hp_file = out / f"{name}.yml"
    text = yaml.safe_dump({args.env: params}, sort_keys=False)
    if _same_params(hp_file, {args.env: params}) and (run_dir / "eval.csv").is_file():
        if _same_code(run_dir):
            print(f"[{name} seed {seed}] reusing {run_dir} (same hyperparameters and code)")
            return {**_result(name, overrides, params, run_dir, None), "seeds": str(seed)}
        print(f"[{name} seed {seed}] training again: {run_dir} was trained with other code")
    write_text(hp_file, text)
    cmd = train_command(args.env, args.algo, seed, "--hyperparams", hp_file, "--output", run_dir)
    print(f"[{name} seed {seed}] {' '.join(cmd)}", flush=True)
    start = time.perf_counter()
    subprocess.run(cmd, check=True, cwd=CODE_ROOT, stdout=subprocess.DEVNULL)
    seconds = time.perf_counter() - start
    write_text(run_dir / "wall_seconds.txt", f"{seconds:.0f}\n")
    return {**_result(name, overrides, params, run_dir, seconds), "seeds": str(seed)}


def _combine(runs: list[dict]) -> dict:
    """One row for a candidate over several seeds: the means, and the RMS errors' range."""
    row = {k: runs[0][k] for k in ("candidate", "overrides", "timesteps")}
    row["seeds"] = " ".join(r["seeds"] for r in runs)
    walls = [r["wall_s"] for r in runs if r["wall_s"] != "?"]
    row["wall_s"] = round(sum(walls) / len(walls)) if walls else "?"
    for key in runs[0]:
        if isinstance(runs[0][key], float):
            row[key] = sum(r[key] for r in runs) / len(runs)
    for key in ("train_rms_e", "heldout_rms_e"):
        row[f"{key}_min"] = min(r[key] for r in runs)
        row[f"{key}_max"] = max(r[key] for r in runs)
    return row


def _optuna_main(args, parser) -> int:
    """The Optuna study (``--n-trials``): see :mod:`benchmarks.study`."""
    try:
        import optuna
    except ImportError:
        parser.error("Optuna is not installed: pip install -e '.[tune]'")
    from benchmarks import study as st

    if args.candidates is not None or args.seed is not None or args.timesteps is not None:
        parser.error("--n-trials runs a study: use --n-timesteps and --seeds, not "
                     "--candidates, --seed or --timesteps")  # fmt: skip
    if args.n_trials < 1:
        parser.error("--n-trials must be a positive integer")
    if args.n_timesteps is not None and args.n_timesteps < 1:
        parser.error("--n-timesteps must be a positive integer")
    if args.heartbeat <= 0:
        parser.error("--heartbeat must be a positive number of seconds")
    if args.eval_episodes < 1:
        parser.error("--eval-episodes must be a positive integer")
    seeds = parse_seeds(args.seeds or "0", parser.error)
    try:
        base = tuning_base(args.algo, args.env)
    except ValueError as exc:
        parser.error(f"--env {args.env}: {exc}")
    out = parser.make_output_folder(
        "--out", args.out or Path("runs") / "tune" / f"{args.env}_{args.algo}"
    ).resolve()
    storage_spec = args.storage or str(out / "study.log")
    try:
        storage = st.make_storage(storage_spec)
    except ValueError as exc:
        parser.error(str(exc))
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    candidates = {}
    budgets = None
    if args.n_timesteps is None:
        budgets = sorted({int(base["n_timesteps"])} | {
            int(o["n_timesteps"]) for o in CANDIDATES[args.algo].values() if "n_timesteps" in o
        })  # fmt: skip
    budget = args.n_timesteps or int(base["n_timesteps"])
    if not args.no_candidates:
        for name, overrides in CANDIDATES[args.algo].items():
            values = st.params_of_entry(candidate_params(base, overrides), args.algo, budgets)
            if values is not None and values not in candidates.values():  # one of equals
                candidates[name] = values
    sampler = (optuna.samplers.RandomSampler(seed=args.sampler_seed) if args.sampler == "random"
               else optuna.samplers.TPESampler(seed=args.sampler_seed))  # fmt: skip
    pruner = (optuna.pruners.MedianPruner(n_startup_trials=2) if args.pruner == "median"
              else optuna.pruners.NopPruner())  # fmt: skip
    meta = {"env": args.env, "algo": args.algo, "n_timesteps": args.n_timesteps,
            "seeds": seeds}  # fmt: skip
    name = args.study_name or f"{args.env}_{args.algo}"
    try:
        study = st.open_study(storage, name, meta, args.n_trials, candidates, sampler, pruner)
    except st.StudyMismatch as exc:
        parser.error(str(exc))
    runner = st.trial_runner(args.env, args.algo, base, budget, budgets, seeds, out,
                             args.eval_episodes)  # fmt: skip
    ran = st.run_worker(study, runner, args.heartbeat)
    rows = st.trials_table(study)
    columns = list(dict.fromkeys(k for r in rows for k in r))
    write_csv(out / "trials.csv", rows, columns)
    best = st.best_entry(study, base, args.algo, budget)
    print(f"\n{name}: this worker ran {ran} trial(s); the study has "
          f"{sum(r['state'] == 'COMPLETE' for r in rows)} complete of {len(rows)} "
          f"({out / 'trials.csv'})")  # fmt: skip
    if best is not None:
        number, entry = best
        write_text(out / "best.yml", f"# best trial: {number} of study {name} ({storage_spec})\n"
                   + yaml.safe_dump({args.env: entry}, sort_keys=False))  # fmt: skip
        print(f"best trial {number}: {out / 'best.yml'} (train.py --hyperparams takes it)")
    return 0


def main(argv=None) -> int:
    parser = ArgumentParser(prog="python -m benchmarks.tune", description=__doc__)
    parser.add_argument("--env", default="SlipSteerRover-v0")
    parser.add_argument("--algo", default="ppo", choices=sorted(CANDIDATES))
    parser.add_argument("--candidates", default=None, help="comma-separated subset")
    parser.add_argument("--timesteps", type=int, default=None)
    parser.add_argument("--seed", type=int, default=None, help="one seed (default 0)")
    parser.add_argument("--seeds", default=None, help="comma-separated seeds, e.g. 0,1,2")
    parser.add_argument("--out", default=None, help="default runs/tune/<env>_<algo>")
    study = parser.add_argument_group("Optuna study (given --n-trials)")
    study.add_argument("--n-trials", type=int, default=None,
                       help="the study's trials, counted over all its workers")  # fmt: skip
    study.add_argument(
        "--storage", default=None,
        help="a journal file (default <out>/study.log) or an SQLAlchemy URL",
    )  # fmt: skip
    study.add_argument("--study-name", default=None, help="default <env>_<algo>")
    study.add_argument(
        "--n-timesteps", type=int, default=None,
        help="every trial's budget (default: searched over the candidates')",
    )  # fmt: skip
    study.add_argument("--sampler", choices=("tpe", "random"), default="tpe")
    study.add_argument("--sampler-seed", type=int, default=None)
    study.add_argument("--pruner", choices=("median", "none"), default="median")
    study.add_argument("--eval-episodes", type=int, default=10)
    study.add_argument("--heartbeat", type=float, default=30.0,
                       help="seconds between a running trial's heartbeats")  # fmt: skip
    study.add_argument("--no-candidates", action="store_true",
                       help="do not queue the named candidates first")  # fmt: skip
    args = parser.parse_args(argv)
    optuna_flags = ("storage", "study_name", "n_timesteps")
    if args.n_trials is not None:
        return _optuna_main(args, parser)
    if any(getattr(args, f) is not None for f in optuna_flags):
        parser.error("--storage, --study-name and --n-timesteps belong to a study: give --n-trials")
    table = CANDIDATES[args.algo]
    names = list(table) if args.candidates is None else args.candidates.split(",")
    unknown = [n for n in names if n not in table]
    if unknown:
        parser.error(f"unknown candidates {unknown}; known: {list(table)}")
    if args.seed is not None and args.seeds is not None:
        parser.error("give --seed or --seeds, not both")
    try:
        seeds = [args.seed or 0] if args.seeds is None else [int(x) for x in args.seeds.split(",")]
    except ValueError:
        parser.error(f"--seeds must be comma-separated integers, got {args.seeds!r}")
    try:
        base = tuning_base(args.algo, args.env)
    except ValueError as exc:  # no entry for this id
        parser.error(f"--env {args.env}: {exc}")
    out = parser.make_output_folder(
        "--out", args.out or Path("runs") / "tune" / f"{args.env}_{args.algo}"
    ).resolve()
    results = []
    for name in names:
        params = candidate_params(base, table[name])
        if args.timesteps is not None:
            params["n_timesteps"] = args.timesteps
        runs = [_run(args, out, name, params, table[name], seed) for seed in seeds]
        results.append(_combine(runs) if len(runs) > 1 else runs[0])
    table = out / ("tuning.csv" if seeds == [0] else f"tuning_s{'-'.join(map(str, seeds))}.csv")
    results = _merge(table, results)
    columns = list(dict.fromkeys(key for r in results for key in r))  # rows of older runs
    write_csv(table, results, columns)
    print(f"\n{args.env} {args.algo}, seeds {seeds}, ranked on the training paths ({table}):")
    print("| " + " | ".join(columns) + " |")
    print("|" + "---|" * len(columns))
    for r in results:
        cells = (r.get(k, "") for k in columns)
        print(
            "| " + " | ".join(f"{v:.4g}" if isinstance(v, float) else str(v) for v in cells) + " |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
