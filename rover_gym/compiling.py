"""What the package's compilation says and measures: the one-line notice while numba
compiles, and a record of where compile time goes.

The env step and the physics library's batched functions are compiled by numba at their
first use on a machine and cached on disk (see :mod:`rover_gym._jit`); a first env step on
a cold cache waits for the compile of the whole kernel. numba broadcasts an event when it
starts and ends compiling a function (``numba:compile``, not sent when a function loads from
its cache), which this module listens to:

- :class:`CompileNotice`, installed when :mod:`rover_gym` is imported, writes
  :data:`NOTICE` to stderr once per process when a compile of the package's functions has
  run :data:`NOTICE_AFTER_S` seconds (a warm start, which compiles nothing, stays silent);
  ``ROVER_GYM_COMPILE_NOTICE=0`` in the environment silences it;
- :class:`CompileRecord` collects the compile events inside a ``with`` block, for
  ``python -m benchmarks.throughput``'s breakdown of compile time by function.

``python -m rover_gym.warmup`` compiles everything ahead (:mod:`rover_gym.warmup`).
"""

from __future__ import annotations

import os
import sys
import threading
import time
from dataclasses import dataclass

from numba.core import event

__all__ = [
    "NOTICE",
    "NOTICE_AFTER_S",
    "CompileNotice",
    "CompileRecord",
    "Compiled",
    "install_notice",
]

NOTICE = (
    "rover_gym: compiling {what} for this machine (first use, about a minute; cached "
    "afterwards; `python -m rover_gym.warmup` does it ahead)"
)
NOTICE_AFTER_S = 1.0  # a compile still running after this long gets the notice
_KIND = "numba:compile"


def _function_of(ev) -> tuple[str, str]:
    """(module, qualified name) of the Python function a compile event is about."""
    py_func = getattr(ev.data.get("dispatcher"), "py_func", None)
    return getattr(py_func, "__module__", "") or "", getattr(py_func, "__qualname__", "?")


def _ours(module: str) -> bool:
    return module == "rover_gym" or module.startswith("rover_gym.")


class CompileNotice(event.Listener):
    """Writes :data:`NOTICE` to ``stream`` (default: ``sys.stderr`` at the time) once, when a
    compile of one of the package's functions (with everything it compiles in turn) has run
    ``after`` seconds; a compile that ends sooner says nothing. ``timer`` makes the timer
    (``threading.Timer``'s arguments and ``start``/``cancel``)."""

    def __init__(self, after: float = NOTICE_AFTER_S, stream=None, timer=threading.Timer):
        self.after = after
        self.stream = stream
        self.make_timer = timer
        self.shown = False
        self._stack: list[bool] = []  # per open event: does it count (ours, notice due)
        self._depth = 0  # open events that count
        self._timer: threading.Timer | None = None
        self._lock = threading.Lock()

    def on_start(self, ev) -> None:
        module, _ = _function_of(ev)
        counts = _ours(module) and not self.shown
        self._stack.append(counts)
        if not counts:
            return
        self._depth += 1
        if self._depth == 1:
            what = "the env kernel" if module.startswith("rover_gym.envs") else module
            self._timer = self.make_timer(self.after, self._show, (what,))
            self._timer.daemon = True
            self._timer.start()

    def on_end(self, ev) -> None:
        if not (self._stack and self._stack.pop()):
            return
        self._depth -= 1
        if self._depth == 0 and self._timer is not None:
            self._timer.cancel()
            self._timer = None

    def _show(self, what: str) -> None:
        with self._lock:
            if self.shown:
                return
            self.shown = True
        stream = self.stream if self.stream is not None else sys.stderr
        try:
            stream.write(NOTICE.format(what=what) + "\n")
            stream.flush()
        except (OSError, ValueError):  # a closed or broken stream: the notice is optional
            pass


_installed: CompileNotice | None = None


def install_notice() -> CompileNotice | None:
    """Register the process's :class:`CompileNotice` (once; again a no-op), unless
    ``ROVER_GYM_COMPILE_NOTICE`` is ``0``. Returns it (None when silenced)."""
    global _installed
    if os.environ.get("ROVER_GYM_COMPILE_NOTICE", "1").strip() == "0":
        return None
    if _installed is None:
        _installed = CompileNotice()
        event.register(_KIND, _installed)
    return _installed


@dataclass(frozen=True)
class Compiled:
    """One function's compile inside a :class:`CompileRecord`: ``inclusive`` seconds with
    the functions it compiled in turn, ``exclusive`` without them."""

    module: str
    name: str
    inclusive: float
    exclusive: float
    depth: int  # 0: compiled from Python, 1: by a depth-0 compile, ...


class CompileRecord(event.Listener):
    """``with CompileRecord() as rec:`` collects every compile in the block (numba's own
    helper functions too) as :class:`Compiled` entries in ``rec.entries``, in the order they
    end; ``rec.total`` is the seconds spent compiling."""

    def __init__(self):
        self.entries: list[Compiled] = []
        self._open: list[list] = []  # [module, name, start, seconds of nested compiles]

    def __enter__(self) -> CompileRecord:
        event.register(_KIND, self)
        return self

    def __exit__(self, *exc) -> None:
        event.unregister(_KIND, self)

    def on_start(self, ev) -> None:
        self._open.append([*_function_of(ev), time.perf_counter(), 0.0])

    def on_end(self, ev) -> None:
        if not self._open:
            return
        module, name, start, nested = self._open.pop()
        seconds = time.perf_counter() - start
        if self._open:
            self._open[-1][3] += seconds
        self.entries.append(Compiled(module, name, seconds, seconds - nested, len(self._open)))

    @property
    def total(self) -> float:
        return sum(e.inclusive for e in self.entries if e.depth == 0)

    def ours(self) -> list[Compiled]:
        """The package's own functions, most exclusive time first."""
        return sorted((e for e in self.entries if _ours(e.module)), key=lambda e: -e.exclusive)
