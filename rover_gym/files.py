"""Atomic file writes for every output of the project: a file
is written in full under a temporary name beside its target, then renamed over it, so an
interrupted or failing write never leaves a partial file."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path


def atomic_write(target, write) -> None:
    """Write through ``write(path)`` to a temporary file beside ``target`` (its folder made
    if needed), then rename it over ``target``; on failure nothing is left behind."""
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    os.close(fd)
    try:
        write(tmp)
        written = tmp + ".zip" if os.path.exists(tmp + ".zip") else tmp  # SB3 may add .zip
        os.chmod(written, 0o644)  # mkstemp makes files private
        os.replace(written, target)
    finally:
        for leftover in (tmp, tmp + ".zip"):
            if os.path.exists(leftover):
                os.remove(leftover)


def write_text(path, text: str) -> None:
    """``text`` into ``path``, atomically."""
    atomic_write(path, lambda tmp: Path(tmp).write_text(text))


def write_json(path, data) -> None:
    """``data`` as indented JSON in ``path``, serialised in full before anything is
    written, then written atomically."""
    write_text(path, json.dumps(data, indent=2) + "\n")
