"""Experiment grids on Ray: every (env id, algorithm, seed) trained and evaluated as a Ray
task: ``python -m benchmarks.seeds --env ID[,ID...] --algo ppo --seeds 0-4 --out DIR``.

Each task runs ``train.py`` with its seed into ``DIR/<id>_<algo>/s<seed>`` (training, then
the evaluation table of the agent and the reference controllers) with torch's threads pinned
to the task's CPU share (``--cpus-per-task``, 1 by default), so that tasks sharing a machine
do not oversubscribe it and a run's weights do not depend on where it ran. The grid runs on
this machine by default (``ray.init`` with the process's cores) or on a cluster
(``--address auto`` after ``ray start``, or ``HOST:PORT``). A task whose worker dies is
retried by Ray (``--retries``, 2 by default); a run already evaluated in its folder with the
same command is reused. The rows of every run's evaluation go to ``DIR/runs.csv`` (one row
per env, algorithm, seed, path group and policy), the input of ``python -m
benchmarks.stats DIR/runs.csv --by algo,policy --task env,group``.

``--residual NAME [--residual-scale S]`` trains residual agents over a controller
(``train.py --residual``) into ``DIR/<id>_<algo>+<NAME>``, their rows under that ``algo``;
``--hyperparams FILE`` takes the entries of another hyperparameter file, under
``<algo>[<file stem>]``.

``--serial`` runs the same tasks one after another in this process's children, without Ray:
the reference its results are tested equal to.
"""

from __future__ import annotations

import contextlib
import csv
import json
import os
import socket
import subprocess
import sys
from pathlib import Path

from benchmarks.runs import CODE_ROOT, die_with_parent, parse_seeds, train_command
from rover_gym.commands.cli import ArgumentParser
from rover_gym.files import write_text

# ray is optional; the agents' module (torch) is imported where a grid runs, so --help and
# argument errors answer at once

__all__ = [
    "train_and_evaluate",
    "jobs_of",
    "run_grid",
    "ray_session",
    "check_ray",
    "collect",
    "main",
]


def _command(env_id, algo, seed, out, n_timesteps, eval_episodes, threads,
             residual=None, hyperparams=None) -> list[str]:  # fmt: skip
    cmd = train_command(
        env_id, algo, seed, "--output", out, "--eval-episodes", eval_episodes,
        "--torch-threads", threads, "--no-progress", "--eval-every", 10**12,
    )  # fmt: skip
    if n_timesteps is not None:
        cmd += ["--timesteps", str(n_timesteps)]
    if residual is not None:
        name, scale = residual
        cmd += ["--residual", name] + ([] if scale is None else ["--residual-scale", str(scale)])
    if hyperparams is not None:
        cmd += ["--hyperparams", str(hyperparams)]
    return cmd


def variant(algo: str, residual=None, hyperparams=None) -> str:
    """The grid's name of an algorithm run (its runs.csv ``algo`` column and folder):
    ``ppo``, ``ppo+lqr`` for a residual agent over ``lqr`` (``ppo+lqr@0.5`` at a
    correction scale of 0.5), ``ppo[ppo_terrain]`` for the entries of the hyperparameter
    file ``ppo_terrain.yml`` (``--hyperparams``)."""
    name = algo if hyperparams is None else f"{algo}[{Path(hyperparams).stem}]"
    if residual is None:
        return name
    controller, scale = residual
    return f"{name}+{controller}" + ("" if scale is None else f"@{scale:g}")


def _node_id() -> str | None:
    """The Ray node this runs on (None outside a Ray task)."""
    if "ray" not in sys.modules:
        return None
    import ray

    return ray.get_runtime_context().get_node_id() if ray.is_initialized() else None


def train_and_evaluate(job: dict) -> dict:
    """One (env, algo, seed): ``train.py`` into ``job["out"]`` (reused when its eval.csv and
    command are there already), torch on ``job["threads"]`` threads. Returns the job with the
    pid that ran it and whether the run was reused."""
    out = Path(job["out"])
    cmd = _command(job["env"], job["algo"], job["seed"], out, job["n_timesteps"],
                   job["eval_episodes"], job["threads"], job.get("residual"),
                   job.get("hyperparams"))  # fmt: skip
    marker = out / "grid_command.json"
    done_before = marker.is_file() and json.loads(marker.read_text()) == cmd[1:]
    if done_before and (out / "eval.csv").is_file():
        return {**job, "pid": os.getpid(), "node": _node_id(), "reused": True}
    out.mkdir(parents=True, exist_ok=True)
    env = {**os.environ, "OMP_NUM_THREADS": str(job["threads"]),
           "NUMBA_NUM_THREADS": str(job["threads"])}  # fmt: skip
    if job.get("pid_file"):
        Path(job["pid_file"]).write_text(str(os.getpid()))

    with open(out / "grid.log", "w") as log:
        done = subprocess.run(
            cmd, cwd=CODE_ROOT, stdout=log, stderr=subprocess.STDOUT, env=env,
            preexec_fn=die_with_parent if os.name == "posix" else None,
        )  # fmt: skip
    if done.returncode != 0:
        raise RuntimeError(f"train.py exited {done.returncode} for {job['env']} {job['algo']} "
                           f"seed {job['seed']}: see {out / 'grid.log'}")  # fmt: skip

    write_text(marker, json.dumps(cmd[1:]))
    return {**job, "pid": os.getpid(), "node": _node_id(), "reused": False}


def jobs_of(env_ids, algos, seeds, out: Path, n_timesteps=None, eval_episodes=10, threads=1,
            residual=None, hyperparams=None):  # fmt: skip
    """The grid's jobs, one per (env id, algorithm, seed), in that order; ``residual``
    (controller name, scale or None) trains residual agents over that controller and
    ``hyperparams`` (a YAML file) takes its entries, in folders and under an ``algo`` of
    :func:`variant`'s name."""
    hyperparams = None if hyperparams is None else str(Path(hyperparams).resolve())
    return [
        {"env": e, "algo": a, "seed": s,
         "out": str(out / f"{e}_{variant(a, residual, hyperparams)}" / f"s{s}"),
         "n_timesteps": n_timesteps, "eval_episodes": eval_episodes, "threads": threads,
         "residual": residual, "hyperparams": hyperparams,
         "variant": variant(a, residual, hyperparams)}
        for e in env_ids for a in algos for s in seeds
    ]  # fmt: skip


def run_grid(jobs: list[dict], address: str | None = None, cpus: int = 1, retries: int = 2,
             serial: bool = False) -> list[dict]:  # fmt: skip
    """Run the jobs as Ray tasks (``cpus`` CPUs each, retried ``retries`` times when their
    worker dies) on a local Ray (``address`` None) or the cluster at ``address``; with
    ``serial``, one after another here. Returns the jobs' results in their order."""
    if serial:
        return [train_and_evaluate(job) for job in jobs]
    import ray

    with ray_session(address):
        task = ray.remote(num_cpus=cpus, max_retries=retries)(train_and_evaluate)
        return ray.get([task.remote(job) for job in jobs])


@contextlib.contextmanager
def ray_session(address: str | None):
    """Ray, started here with this process's cores (``address`` None) or connected to the
    cluster at ``address``, for the block; shut down after it."""
    import ray

    if address is None:
        from agents.sb3_agents import available_cores

        ray.init(num_cpus=available_cores(), include_dashboard=False, log_to_driver=False)
    else:
        ray.init(address=address, log_to_driver=False)
    try:
        yield
    finally:
        ray.shutdown()


def check_ray(address: str | None, fail) -> None:
    """``fail(message)`` (one line) unless Ray is installed and, where ``address`` is given,
    a cluster may answer there: the commands' check before any work."""
    try:
        import ray  # noqa: F401
    except ImportError:
        fail("Ray is not installed: pip install -e '.[ray]'")
    if address is not None:
        why = _reachable(address)
        if why is not None:
            fail(f"--address {address} cannot be reached: {why}")


def collect(jobs: list[dict]) -> list[dict]:
    """The evaluation rows of every job's run, each with its env, algorithm and seed."""
    rows = []
    for job in jobs:
        with open(Path(job["out"]) / "eval.csv", newline="") as fh:
            for r in csv.DictReader(fh):
                algo = job.get("variant", job["algo"])
                rows.append({"env": job["env"], "algo": algo, "seed": job["seed"], **r})
    return rows


def _reachable(address: str) -> str | None:
    """None when a Ray cluster may answer at ``address`` (``auto``: one is running here;
    ``HOST:PORT``: something listens there), else why not, in one line, within seconds
    (``ray.init`` itself waits minutes for an address where nothing listens)."""

    if address == "auto":
        import ray

        try:
            ray.init(address="auto", log_to_driver=False)
        except Exception as exc:  # ConnectionError: no cluster on this machine
            text = str(exc).strip().splitlines()
            return text[0] if text else type(exc).__name__
        ray.shutdown()
        return None
    host, _, port = address.removeprefix("ray://").rpartition(":")
    if not port.isdigit():
        return "expected auto or HOST:PORT"
    try:
        socket.create_connection((host or "127.0.0.1", int(port)), timeout=5).close()
    except OSError as exc:
        return f"nothing answers at {host or '127.0.0.1'}:{port} ({exc.strerror or exc})"
    return None


def main(argv=None) -> int:
    parser = ArgumentParser(prog="python -m benchmarks.seeds", description=__doc__.split("\n")[0])
    parser.add_argument("--env", default="SlipSteerRover-v0", help="comma-separated env ids")
    parser.add_argument("--algo", default="ppo", help="comma-separated: ppo, sac, td3")
    parser.add_argument("--seeds", default="0-4", help="0,1,2 or a range 0-4")
    parser.add_argument("--n-timesteps", type=int, default=None, help="default: the yml's")
    parser.add_argument("--eval-episodes", type=int, default=10)
    parser.add_argument("--address", default=None, help="a Ray cluster (auto, HOST:PORT)")
    parser.add_argument("--cpus-per-task", type=int, default=1)
    parser.add_argument(
        "--retries", type=int, default=2, help="retries of a task whose worker dies"
    )
    parser.add_argument(
        "--residual", default=None, metavar="NAME",
        help="train residual agents over this controller (train.py --residual)",
    )  # fmt: skip
    parser.add_argument(
        "--residual-scale", type=float, default=None, metavar="S",
        help="with --residual: the largest correction (train.py's default otherwise)",
    )  # fmt: skip
    parser.add_argument(
        "--hyperparams", default=None, metavar="YML",
        help="the entries of this hyperparameter file (train.py --hyperparams)",
    )  # fmt: skip
    parser.add_argument("--serial", action="store_true", help="no Ray: one task after another")
    parser.add_argument("--out", required=True, help="the grid's folder")
    args = parser.parse_args(argv)
    import rover_gym

    env_ids = [e for e in args.env.split(",") if e]
    unknown = [e for e in env_ids if e not in rover_gym.ENV_IDS]
    if not env_ids or unknown:
        parser.error(f"--env must be among {', '.join(rover_gym.ENV_IDS)}, got {args.env!r}")
    algos = [a for a in args.algo.split(",") if a]
    if not algos or any(a not in ("ppo", "sac", "td3") for a in algos):
        parser.error(f"--algo must be among ppo, sac, td3, got {args.algo!r}")

    seeds = parse_seeds(args.seeds, parser.error)
    for flag in ("n_timesteps", "eval_episodes", "cpus_per_task"):
        value = getattr(args, flag)
        if value is not None and value < 1:
            parser.error(f"--{flag.replace('_', '-')} must be a positive integer")
    if args.retries < 0:
        parser.error("--retries must be a non-negative integer")
    if args.serial and args.address:
        parser.error("--serial runs without Ray: no --address")
    if not args.serial:
        check_ray(args.address, parser.error)
    residual = None
    if args.residual is not None:
        from agents.residual import residual_settings
        from rover_gym.envs.rover_env import steering_of

        for env_id in env_ids:  # checked here, not in every task's train.py
            try:
                residual_settings({"controller": args.residual,
                                   **({} if args.residual_scale is None
                                      else {"scale": args.residual_scale})},
                                  steering_of(env_id))  # fmt: skip
            except ValueError as exc:
                parser.error(f"--residual for {env_id}: {exc}")
        residual = (args.residual, args.residual_scale)
    elif args.residual_scale is not None:
        parser.error("--residual-scale needs --residual NAME")
    if args.hyperparams is not None:
        from agents.sb3_agents import load_hyperparams

        for env_id in env_ids:
            for algo in algos:
                try:
                    load_hyperparams(algo, env_id, args.hyperparams)
                except ValueError as exc:
                    parser.error(f"--hyperparams: {exc}")
    out = parser.make_output_folder("--out", args.out).resolve()
    jobs = jobs_of(env_ids, algos, seeds, out, args.n_timesteps, args.eval_episodes,
                   args.cpus_per_task, residual, args.hyperparams)  # fmt: skip
    print(f"{len(jobs)} runs ({len(env_ids)} ids x {len(algos)} algorithms x {len(seeds)} seeds)"
          + (" serially" if args.serial else f" on Ray ({args.address or 'this machine'})"),
          flush=True)  # fmt: skip
    results = run_grid(jobs, args.address, args.cpus_per_task, args.retries, args.serial)
    rows = collect(jobs)
    from agents.evaluation import write_csv

    write_csv(out / "runs.csv", rows, list(dict.fromkeys(k for r in rows for k in r)))
    reused = sum(r["reused"] for r in results)
    print(f"wrote {out / 'runs.csv'}: {len(rows)} rows ({reused} runs reused)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
