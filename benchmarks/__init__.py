"""The project's benchmarks and experiment tools (``python -m benchmarks.<name>``)."""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]  # the repository


def train_command(env_id: str, algo: str, seed: int, *options) -> list[str]:
    """The command that runs the repository's ``train.py`` on ``env_id`` with ``algo`` and
    ``seed``, followed by ``options`` (flags and their values, as strings) in their order."""
    return [
        sys.executable, str(ROOT / "train.py"), "--env", env_id, "--algo", algo,
        "--seed", str(seed), *(str(o) for o in options),
    ]  # fmt: skip
