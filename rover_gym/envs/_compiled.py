"""Calling the compiled env step from Python (private to :mod:`rover_gym.envs.core`).

- the kernel's entry point for the core's argument types, called without numba's per-call
  dispatch (resolving the types of the 22 arrays on every call is a large part of a single
  env's step: ``python -m benchmarks.throughput`` breaks the step down);
- compilation with Ctrl-C held back (numba's compiler is not safe against an interrupt);
- a Ctrl-C that lands while numba unboxes a typed list raised as the KeyboardInterrupt it is
  (numba replaces it with a TypeError);
- pickling: an entry point is a machine address, dropped from the pickle and looked up again.
"""

from __future__ import annotations

import contextlib
import signal
import threading

import numba
from numba import typed

from . import kernels

__all__ = [
    "PARALLEL_MIN_ENVS",
    "StepKernel",
    "interrupts_kept",
    "raise_lost_interrupt",
    "sigint_deferred",
]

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


# numba's message when unboxing a typed list fails because fetching the list's class (a call
# into Python) raised: the class is then NULL
_LOST_IN_UNBOXING = f"can't unbox a {typed.List!r} as a <NULL>"


def raise_lost_interrupt(exc: TypeError) -> None:
    """Raise the KeyboardInterrupt that ``exc``, a TypeError out of a compiled call that takes
    a typed list, replaced; return if it replaced none (the caller then re-raises ``exc``).

    To unbox a typed list, numba's wrapper calls into Python to fetch the list's class. A
    signal that arrived just before has its Python handler run there; when the handler
    raises (Ctrl-C: Python's default handler raises KeyboardInterrupt), numba discards that
    exception and raises ``TypeError: can't unbox a <class '...List'> as a <NULL>``, before
    the compiled function ran. With the default SIGINT handler in place the discarded
    exception was that KeyboardInterrupt, raised here from ``exc``. Under a handler of the
    program's own, which may have raised anything, ``exc`` gets a note saying so."""
    if str(exc) != _LOST_IN_UNBOXING:
        return
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        raise KeyboardInterrupt from exc
    exc.add_note(
        "a signal handler raised while numba unboxed the arguments of a compiled call; numba "
        "replaced its exception with this one (the compiled call did not run)"
    )


@contextlib.contextmanager
def interrupts_kept():
    """Raise, for the compiled calls in the block, the KeyboardInterrupt that numba's
    unboxing of a typed list replaces with a TypeError (:func:`raise_lost_interrupt`)."""
    try:
        yield
    except TypeError as exc:
        raise_lost_interrupt(exc)
        raise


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
        try:
            return self._entry(*args)
        except TypeError as exc:  # the resets' typed list (no cost unless raised)
            raise_lost_interrupt(exc)
            raise

    def __getstate__(self):
        return {"n": self.n}  # the entry point is looked up again after unpickling

    def __setstate__(self, state):
        self.n = state["n"]
        self._entry = None
