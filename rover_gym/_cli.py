"""The argument parser of every command-line tool of the project (RELIABILITY item 20)."""

from __future__ import annotations

import argparse
import os
from pathlib import Path


class ArgumentParser(argparse.ArgumentParser):
    """``argparse.ArgumentParser`` whose errors are one line, ``<prog>: error: <message>``,
    with exit status 2 (argparse's own prints its usage block first)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")

    def check_output_file(self, option: str, path: str | None) -> None:
        """Reject (exit 2, one line) an output file that could not be written at the end:
        a folder that does not exist or is not writable, or a path that is a folder. Called
        right after parsing, before any measurement runs."""
        if path is None:
            return
        target = Path(path)
        folder = target.parent
        if target.is_dir():
            self.error(f"{option} {path}: is a folder, not a file")
        if not folder.is_dir():
            self.error(f"{option} {path}: folder {folder} does not exist")
        if not os.access(folder, os.W_OK):
            self.error(f"{option} {path}: folder {folder} is not writable")
