"""The argument parser of every command-line tool of the project (RELIABILITY item 20)."""

from __future__ import annotations

import argparse


class ArgumentParser(argparse.ArgumentParser):
    """``argparse.ArgumentParser`` whose errors are one line, ``<prog>: error: <message>``,
    with exit status 2 (argparse's own prints its usage block first)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")
