"""Plumbing shared by the commands that launch training runs (the tuner, the study, the seed
grid): the training command, the seeds option, reading a run's evaluation, and tying a
training subprocess to its worker."""

from __future__ import annotations

import csv
import signal
import sys
from pathlib import Path

__all__ = ["CODE_ROOT", "agent_rows", "die_with_parent", "parse_seeds", "train_command"]

# the folder that holds the packages (a checkout, or site-packages of an install): the
# training subprocesses run there, so that ``-m agents.training`` imports the same code
CODE_ROOT = Path(__file__).resolve().parents[1]


def train_command(env_id: str, algo: str, seed: int, *options) -> list[str]:
    """The command that trains on ``env_id`` with ``algo`` and ``seed`` (``train.py``'s, run
    as ``python -m agents.training``, which an installed copy has too), followed by
    ``options`` (flags and their values, as strings) in their order; run it with
    ``cwd=CODE_ROOT`` and absolute paths in ``options``."""
    return [
        sys.executable, "-m", "agents.training", "--env", env_id, "--algo", algo,
        "--seed", str(seed), *(str(o) for o in options),
    ]  # fmt: skip


def agent_rows(run_dir: Path) -> dict:
    """The agent's rows of a run's ``eval.csv``, by evaluation group (``training paths``,
    ``held-out paths``)."""
    with open(run_dir / "eval.csv") as fh:
        rows = [r for r in csv.DictReader(fh) if r["policy"] == "agent"]
    return {r["group"]: r for r in rows}


def parse_seeds(text: str, fail) -> list[int]:
    """Comma-separated seeds (``0,1,2``) or a range (``0-4``), distinct non-negative ints;
    ``fail(message)`` is called on bad input (``parser.error``)."""
    try:
        if "-" in text and "," not in text:
            low, high = (int(x) for x in text.split("-"))
            seeds = list(range(low, high + 1))
        else:
            seeds = [int(x) for x in text.split(",")]
    except ValueError:
        fail(f"--seeds must be comma-separated integers or a range like 0-4, got {text!r}")
    if not seeds or any(x < 0 for x in seeds) or len(set(seeds)) != len(seeds):
        fail(f"--seeds must be distinct non-negative integers, got {text!r}")
    return seeds


def die_with_parent():  # pragma: no cover - runs in the child before exec
    """Linux: the training subprocess is killed when its worker dies."""
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except Exception:
        pass
