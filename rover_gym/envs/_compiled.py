"""Calling the compiled env step from Python (private to :mod:`rover_gym.envs.core`).

- the kernel's entry point for the core's argument types, called without numba's per-call
  dispatch (type resolution of the 22 arrays costs about 2 us of a 15 us step);
- compilation with Ctrl-C held back (numba's compiler is not safe against an interrupt);
- pickling: an entry point is a machine address, dropped from the pickle and looked up again.
"""

from __future__ import annotations

import contextlib
import signal
import threading

import numba

from . import kernels

__all__ = ["PARALLEL_MIN_ENVS", "StepKernel", "sigint_deferred"]

PARALLEL_MIN_ENVS = 64  # batches from this size step on all of numba's threads (measured)


def _entry(n: int, args: tuple):
    """The compiled step for these argument types (with the resets: a sixth argument),
    looked up (compiled, or loaded from numba's cache, if needed) once. Safe to call
    directly because the core always passes arrays of the same dtypes, dimensions and C
    layout (actions are made C-contiguous float64 first). With ``NUMBA_DISABLE_JIT=1`` it
    is the Python function itself."""
    parallel = n >= PARALLEL_MIN_ENVS
    if len(args) == 6:
        step = kernels.step_reset_parallel if parallel else kernels.step_reset_serial
    else:
        step = kernels.step_parallel if parallel else kernels.step_serial
    if numba.config.DISABLE_JIT:
        return step
    signature = tuple(step.typeof_pyval(a) for a in args)
    if signature not in step.overloads:
        step.compile(signature)
    return step.overloads[signature].entry_point


@contextlib.contextmanager
def sigint_deferred():
    """Hold Ctrl-C back until the block ends (then deliver it as usual). numba's compiler is
    not safe against a KeyboardInterrupt: one raised mid-compilation leaves its state
    inconsistent, and a later call fails or the interrupt is lost."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    received = []
    previous = signal.getsignal(signal.SIGINT)
    signal.signal(signal.SIGINT, lambda signum, frame: received.append(frame))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if received:
            if callable(previous):
                previous(signal.SIGINT, received[0])
            elif previous == signal.SIG_DFL:
                raise KeyboardInterrupt


class StepKernel:
    """The compiled step of a core of ``n`` rovers (:func:`kernels.step_serial` or
    ``step_parallel``; with the resets in the same call, :func:`kernels.step_reset_serial`
    or ``step_reset_parallel``, when the arguments hold the resets' tuple):
    ``kernel(args)`` runs it; ``prepare`` compiles it now, with Ctrl-C held back, and runs
    ``warmup`` (which calls the core's other compiled functions once, so that they compile
    here too)."""

    def __init__(self, n: int):
        self.n = n
        self._entry = None

    def prepare(self, args: tuple, warmup) -> None:
        with sigint_deferred():
            self._entry = _entry(self.n, args)
            warmup()

    def __call__(self, args: tuple) -> int:
        if self._entry is None:  # not prepared: compiled (or loaded) at the first call
            with sigint_deferred():
                self._entry = _entry(self.n, args)
        return self._entry(*args)

    def __getstate__(self):
        return {"n": self.n}  # the entry point is looked up again after unpickling

    def __setstate__(self, state):
        self.n = state["n"]
        self._entry = None
