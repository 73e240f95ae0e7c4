"""Calling the compiled env step from Python (private to :mod:`rover_gym.envs.core`).

- the kernel's entry point for the core's argument types, called without numba's per-call
  dispatch (resolving the types of the 22 arrays on every call is a large part of a single
  env's step: ``python -m benchmarks.throughput`` breaks the step down);
- a large batch split over threads: each runs the compiled step and then the resets of a
  share of the rovers with the GIL released, so that one compilation of the step serves
  the single env, the vector env and every batch (numba's ``parallel=True`` compiles a
  threaded copy of its own, seconds more at the first vector step);
- compilation with Ctrl-C held back (numba's compiler is not safe against an interrupt);
- a Ctrl-C that lands while numba unboxes a typed list raised as the KeyboardInterrupt it is
  (numba replaces it with a TypeError);
- pickling: an entry point is a machine address, dropped from the pickle and looked up again;
- a cold cache: a small core's kernels compile in a child process while the core runs
  their interpreter twins (:class:`CoreKernels`, :mod:`rover_gym.compiling`).
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
import warnings
from concurrent.futures import ThreadPoolExecutor

import numba
import numpy as np
from numba import typed

from .. import _jit, compiling, tasks
from . import kernels
from .layout import BLOCK

__all__ = [
    "INTERPRETED_MAX_ENVS",
    "PARALLEL_MIN_ENVS",
    "CoreKernels",
    "StepKernel",
    "interrupts_kept",
    "raise_lost_interrupt",
    "reset_rows",
    "run_split",
    "shares",
    "sigint_deferred",
    "thread_count",
]

PARALLEL_MIN_ENVS = 64  # batches from this size step on all the threads (measured)
# cores of at most this many rovers step interpreted while their kernel compiles in the
# background (an interpreted step costs milliseconds per rover: python -m
# benchmarks.throughput --cold-start); larger ones wait for the compile
INTERPRETED_MAX_ENVS = 256


def thread_count() -> int:
    """The threads a large batch steps on: numba's thread count (``NUMBA_NUM_THREADS``,
    by default the machine's cores)."""
    return max(1, int(numba.config.NUMBA_NUM_THREADS))


_pool: ThreadPoolExecutor | None = None
_pool_key: tuple | None = None


def _executor(workers: int) -> ThreadPoolExecutor:
    """This process's pool of ``workers`` threads (a forked child makes its own: threads do
    not survive a fork)."""
    global _pool, _pool_key
    key = (os.getpid(), workers)
    if _pool_key != key:
        _pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="rover_gym")
        _pool_key = key
    return _pool


def shares(count: int, parts: int) -> list[tuple[int, int]]:
    """``count`` items as ``parts`` contiguous ranges (lo, hi) of sizes that differ by at
    most one, the larger first."""
    base, extra = divmod(count, parts)
    out, lo = [], 0
    for k in range(parts):
        hi = lo + base + (k < extra)
        out.append((lo, hi))
        lo = hi
    return out


def run_split(call, count: int) -> list:
    """``call(lo, hi)`` for shares of ``range(count)`` on :func:`thread_count` threads (the
    calling thread takes the first share), with Ctrl-C held back until every share is done
    (an interrupt between them would leave the batch half stepped); the results in order.
    ``call`` must release the GIL (a ``nogil`` compiled function) to run in parallel."""
    parts = min(thread_count(), count)
    with sigint_deferred():
        if parts <= 1:
            return [call(0, count)]
        ranges = shares(count, parts)
        futures = [_executor(parts - 1).submit(call, lo, hi) for lo, hi in ranges[1:]]
        try:
            first = call(*ranges[0])
        finally:
            rest = [f.result() for f in futures]
    return [first, *rest]


def _entry(function, args: tuple, interpreted: bool = False):
    """The compiled ``function`` (:func:`kernels.step_serial` or
    :func:`kernels.reset_blocks`) for these argument types, looked up (compiled, or loaded
    from numba's cache, if needed) once. Safe to call directly because the core always
    passes arrays of the same dtypes, dimensions and C layout (actions are made C-contiguous
    float64 first). With ``NUMBA_DISABLE_JIT=1`` it is the Python function itself, and with
    ``interpreted`` its interpreter twin (:func:`rover_gym._jit.interpreted`)."""
    if numba.config.DISABLE_JIT:
        return function
    if interpreted:
        return _jit.interpreted(function)
    signature = tuple(function.typeof_pyval(a) for a in args)
    if signature not in function.overloads:
        function.compile(signature)
    return function.overloads[signature].entry_point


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
    """The compiled step of a core of ``n`` rovers: ``kernel(args)`` runs
    :func:`kernels.step_serial` on ``(action, state, model, paths, out)`` (compiled for
    ``exponential``, the exponential RK4 of ``integrator="etdrk4"``, or not, and for the
    soil table ``soil``, or None on firm ground), and with the
    resets' tuple as a sixth argument :func:`kernels.reset_blocks` after it. A batch of
    ``PARALLEL_MIN_ENVS`` rovers or more splits its blocks of BLOCK rovers over
    :func:`thread_count` threads, each stepping and then resetting its own (the same bits:
    each rover's step and reset are its own). Ctrl-C during a batch's call is held back
    until it is done (:func:`sigint_deferred`). Returns -1, or the flat index of the first
    non-finite action, in which case nothing was changed. ``prepare`` compiles it now, with
    Ctrl-C held back, and runs ``warmup`` (which calls the core's other compiled functions
    once, so that they compile here too)."""

    def __init__(self, n: int, exponential: bool = False, soil: np.ndarray | None = None):
        self.n = n
        self.pending = None  # a compiling Background while the kernels run interpreted
        self.on_ready = None  # called when the pending compile is done
        # the kernels' argument: True, or None for RK4 (numba prunes the exponential code)
        self.exponential = True if exponential else None
        self.soil = soil  # likewise: None prunes the soil's code
        self.blocks = (n + BLOCK - 1) // BLOCK
        self._step = self._reset = None

    def calls(self, args: tuple) -> list[tuple]:
        """``(function, arguments)`` of the compiled calls a step with ``args`` makes."""
        out = [(kernels.step_serial, (*args[:5], 0, self.blocks, True, self.exponential,
                                      self.soil))]  # fmt: skip
        if len(args) == 6:
            out.append((kernels.reset_blocks, (*args[1:], 0, self.blocks)))
        return out

    def _look_up(self, args: tuple) -> None:
        interpreted = self.pending is not None
        calls = self.calls(args)
        self._step = _entry(*calls[0], interpreted)
        if len(args) == 6:
            self._reset = _entry(*calls[1], interpreted)

    def interpret_until(self, pending, on_ready) -> None:
        """Step with the interpreter twins until ``pending`` (a
        :class:`rover_gym.compiling.Background`) is done, then with the compiled kernel
        (loaded from the cache it wrote) after calling ``on_ready()``."""
        self.pending, self.on_ready = pending, on_ready
        self._step = self._reset = None

    def _poll(self) -> None:
        if not self.pending.done():
            return
        if self.pending.returncode != 0:
            warnings.warn(
                "rover_gym: the background compile of the env kernel failed (exit status "
                f"{self.pending.returncode}); compiling it in this process. Its output: "
                f"{self.pending.stderr[-2000:]}",
                RuntimeWarning,
                stacklevel=4,
            )
        self.pending = None
        self._step = self._reset = None
        if self.on_ready is not None:
            self.on_ready()

    def prepare(self, args: tuple, warmup) -> None:
        with sigint_deferred():
            self._look_up(args)
            warmup()

    def __call__(self, args: tuple) -> int:
        if self.pending is not None:
            self._poll()
        if self._step is None or (len(args) == 6 and self._reset is None):
            with sigint_deferred():  # not prepared: compiled (or loaded) at the first call
                self._look_up(args)
        step = self._step
        if len(args) == 5 and (self.n < PARALLEL_MIN_ENVS or self.pending is not None):
            return step(*args, 0, self.blocks, True, self.exponential, self.soil)
        reset, action, rest = self._reset, args[0], args[1:5]
        resets = args[5] if len(args) == 6 else None

        def share(lo, hi):
            bad = step(action, *rest, lo, hi, True, self.exponential, self.soil)
            if bad < 0 and resets is not None:
                reset(*rest, resets, lo, hi)
            return bad

        # two compiled calls (and more shares on threads, which run_split holds Ctrl-C back
        # for): Ctrl-C held back until all are done, so that a batch is never left stepped
        # but not reset (a signal landing while numba unboxes the resets' typed list then
        # cannot turn into a TypeError either)
        if self.n >= PARALLEL_MIN_ENVS and self.pending is None:  # (twins hold the GIL)
            return max(run_split(share, self.blocks))
        with sigint_deferred():
            return share(0, self.blocks)

    def __getstate__(self):  # the entry points are looked up again after unpickling;
        # an unpickled kernel decides again whether to compile (RoverCore.__setstate__)
        return {"n": self.n, "exponential": self.exponential, "soil": self.soil}

    def __setstate__(self, state):
        self.__init__(state["n"], state["exponential"] is not None, state.get("soil"))


def reset_rows(rows: np.ndarray, *args) -> None:
    """:func:`kernels.reset_rows` for ``rows`` and the rest of its arguments, a large set of
    distinct rows split over :func:`thread_count` threads."""
    if rows.shape[0] < PARALLEL_MIN_ENVS or np.unique(rows).shape[0] < rows.shape[0]:
        kernels.reset_rows(rows, *args)
        return
    run_split(lambda lo, hi: kernels.reset_rows(rows[lo:hi], *args), rows.shape[0])


class CoreKernels:
    """The compiled functions a core calls from Python besides its step (the observation, the
    draws and starts of episodes, a batch's resets, the path errors), by name: the compiled
    ones, or their interpreter twins while a background compile of a cold kernel runs.

    :meth:`prepare` decides, for a core's step kernel and the compiled calls it makes: every
    call's signature is in numba's cache, or the background compile is off
    (:func:`rover_gym.compiling.background_enabled`): compile (or load) them all now, here;
    else a child process compiles the missing ones (:func:`rover_gym.compiling.background`)
    and, for a core of at most :data:`INTERPRETED_MAX_ENVS` rovers, runs the twins until
    it is done (the same results, at interpreter speed); a larger one waits for it."""

    def __init__(self):
        self.bind(False)

    def bind(self, interpreted: bool) -> None:
        """The compiled functions, or (``interpreted``) their twins."""
        pick = _jit.interpreted if interpreted else (lambda f: f)
        self.interpreted = interpreted
        self.observe_rows = pick(kernels.observe_rows)
        self.draw_row = pick(kernels.draw_row)
        self.start_episode = pick(kernels.start_episode)
        self.task_errors = pick(tasks.task_errors)
        if interpreted:
            self.reset_rows = pick(kernels.reset_rows)
        else:
            self.reset_rows = reset_rows

    def prepare(self, step_kernel: StepKernel, step_args: tuple, calls: list, warmup) -> None:
        """Compile now, in the background or not at all (see the class) the step kernel's
        entry points for ``step_args`` and ``calls``, the (function, arguments) pairs of the
        core's other compiled calls, which ``warmup()`` makes (compiling them in process)."""
        if not numba.config.DISABLE_JIT and compiling.background_enabled():
            cold = []
            for function, args in step_kernel.calls(step_args) + list(calls):
                signature = tuple(function.typeof_pyval(a) for a in args)
                if not _jit.is_cached(function, signature):
                    cold.append((function.py_func.__module__, function.__name__, signature))
            job = None
            if cold:
                try:
                    job = compiling.background(cold)
                except OSError:  # no child process to be had: compile here
                    pass
            if job is not None:
                if step_kernel.n <= INTERPRETED_MAX_ENVS:
                    self.bind(True)
                    step_kernel.interpret_until(job, lambda: self.bind(False))
                    return
                job.wait()
        step_kernel.prepare(step_args, warmup)

    def __getstate__(self):
        return {}

    def __setstate__(self, state):
        self.bind(False)
