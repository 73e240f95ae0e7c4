"""The project's benchmarks and experiment tools (``python -m benchmarks.<name>``)."""

from __future__ import annotations

from .runs import train_command

__all__ = ["train_command"]
