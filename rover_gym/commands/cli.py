"""The argument parser of every command-line tool of the project: one-line errors with exit
status 2, and outputs checked before any work."""

from __future__ import annotations

import argparse
import contextlib
import io
import sys
import tempfile
from pathlib import Path

from ..files import write_text


class ArgumentParser(argparse.ArgumentParser):
    """``argparse.ArgumentParser`` whose errors are one line, ``<prog>: error: <message>``,
    with exit status 2 (argparse's own prints its usage block first)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")

    def check_output_file(self, option: str, path: str | None) -> None:
        """Reject (exit 2, one line) an output file that could not be written at the end:
        its folder missing or not writable, or the path a folder. Called right after
        parsing, before any measurement runs."""
        check_output_file(option, path, self.error)

    def make_output_folder(self, option: str, path) -> Path:
        """:func:`make_output_folder` with this parser's one-line error."""
        return make_output_folder(option, path, self.error)


def _probe(option: str, path, folder: Path, error) -> None:
    try:  # a real write: os.access says yes to root on a read-only file system
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        error(f"{option} {path}: cannot write in {folder} ({exc.strerror or exc})")


def check_output_file(option: str, path, error) -> None:
    """Call ``error(message)`` unless ``path`` (None: nothing to check) could be written:
    its folder exists and takes a file, and the path is not a folder."""
    if path is None:
        return
    target = Path(path)
    if target.is_dir():
        error(f"{option} {path}: is a folder, not a file")
    if not target.parent.is_dir():
        error(f"{option} {path}: folder {target.parent} does not exist")
    _probe(option, path, target.parent, error)


def make_output_folder(option: str, path, error) -> Path:
    """Make the output folder ``path`` (and its parents) and check that it takes a file;
    ``error(message)`` (one line, exit 2) if not. Called once the other arguments are
    checked, so a bad argument never leaves an empty folder behind, and before the work,
    so an unwritable folder never costs a whole run."""
    folder = Path(path)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        error(f"{option} {path}: cannot make the folder ({exc.strerror or exc})")
    _probe(option, path, folder, error)
    return folder


class _Tee:
    """A text stream that writes to several at once."""

    def __init__(self, *streams):
        self.streams = streams

    def write(self, text):
        for s in self.streams:
            s.write(text)
        return len(text)

    def flush(self):
        for s in self.streams:
            s.flush()


@contextlib.contextmanager
def table_to(path):
    """Print as usual and, where ``path`` is given, also write everything printed inside
    the block to ``path`` (atomically, at its end) as a Markdown code block: the file a
    documentation page includes (``--table`` of the benchmarks)."""
    if path is None:
        yield
        return

    buffer = io.StringIO()
    with contextlib.redirect_stdout(_Tee(sys.stdout, buffer)):
        yield
    write_text(path, "```\n" + buffer.getvalue() + "```\n")
