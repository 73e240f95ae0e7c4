"""Plumbing of the compiled (numba) functions of the package (private).

The physics is written once, as scalar functions compiled by numba (``inline="always"``):
the env step kernel and the batched functions of the physics library call the same ones.
numba caches each compiled function on disk keyed on its own source file only, but a cached
function has the scalar physics of other files inlined into it: a change to ``tires.py``
leaves the cached env kernel stale. Every module with cached functions therefore compiles in
:data:`FINGERPRINT`, a digest of every compiled source file, and calls :func:`check_cache`
when it is imported: a mismatch flushes that module's cache so everything recompiles.
Importing this module (which every module with compiled functions does) installs the
compile notice (:func:`rover_gym.compiling.install_notice`).
"""

from __future__ import annotations

import types
import zlib
from pathlib import Path

import numpy as np
from numba.core.dispatcher import Dispatcher

from .compiling import install_notice

__all__ = [
    "COMPILED_SOURCES",
    "FINGERPRINT",
    "JIT_OPTIONS",
    "check_cache",
    "interpreted",
    "is_cached",
    "python_function",
]

COMPILED_SOURCES = (
    "_jit.py",
    "_vmath.py",
    "physics/tires.py",
    "physics/soil_table.py",
    "physics/soil_dynamics.py",
    "physics/drives.py",
    "physics/steering.py",
    "physics/dynamics.py",
    "physics/integrators.py",
    "analysis/steady_state/forces.py",
    "tasks.py",
    "terrain/heightfield.py",
    "terrain/ground.py",
    "envs/reward.py",
    "envs/layout.py",
    "envs/kernels/rhs.py",
    "envs/kernels/rover.py",
    "envs/kernels/step.py",
    "envs/kernels/rollouts.py",
    "envs/kernels/resets.py",
)
# numpy's error model: a division by zero gives inf or NaN instead of raising (as numpy
# does), which also lets LLVM drop the zero checks from the kernels' loops
JIT_OPTIONS = {"cache": True, "error_model": "numpy"}


def _fingerprint() -> int:
    root = Path(__file__).resolve().parent
    digest = 0
    for name in COMPILED_SOURCES:
        try:
            digest = zlib.crc32((root / name).read_bytes(), digest)
        except OSError:  # a source-less install: the cache keys alone decide
            digest = zlib.crc32(name.encode(), digest)
    return digest


FINGERPRINT = _fingerprint()
install_notice()


def check_cache(namespace: dict, compiled_fingerprint) -> None:
    """Flush the on-disk cache of every compiled function in ``namespace`` (a module's
    globals) when ``compiled_fingerprint()``, a cached function of that module returning
    :data:`FINGERPRINT`, was compiled from other sources than the current ones."""
    if compiled_fingerprint() == FINGERPRINT:
        return
    for value in list(namespace.values()):
        cache = getattr(value, "_cache", None)
        if cache is not None and hasattr(cache, "flush"):
            cache.flush()
    compiled_fingerprint.recompile()


def python_function(compiled):
    """The Python function of a compiled scalar function, to apply its formula to numpy
    arrays (its ``py_func``; with ``NUMBA_DISABLE_JIT=1`` it is one already)."""
    return getattr(compiled, "py_func", compiled)


# the interpreter's twins (:func:`interpreted`): id of a compiled function -> (it, its twin);
# a module's name -> the globals its twins run in
_TWINS: dict[int, tuple] = {}
_TWIN_GLOBALS: dict[str, dict] = {}


def interpreted(compiled):
    """The interpreter's twin of a compiled function of the package: its Python function,
    run with every compiled function it calls (directly or in turn) replaced by its own
    twin, as ``NUMBA_DISABLE_JIT=1`` would run them, but in this process and beside the
    compiled ones. It compiles nothing and gives the compiled function's results to the
    last bit (the same IEEE arithmetic in the same order and the same libm calls, as
    ``tests/test_equalities.py`` holds for the env step), at interpreter speed. A module
    names the Python stand-ins of its intrinsics in ``__python_twins__``."""
    if not isinstance(compiled, Dispatcher):
        return compiled
    entry = _TWINS.get(id(compiled))
    if entry is None:
        f = compiled.py_func
        twin = types.FunctionType(
            f.__code__, _twin_globals(f.__globals__), f.__name__, f.__defaults__, f.__closure__
        )
        twin.__kwdefaults__, twin.__doc__ = f.__kwdefaults__, f.__doc__
        twin.__qualname__, twin.__module__ = f.__qualname__, f.__module__
        entry = _TWINS[id(compiled)] = (compiled, twin)
    return entry[1]


def _twin_globals(namespace: dict) -> dict:
    """A copy of a module's globals with its compiled functions (and the package's modules
    they reach) as their twins; one per module, made before it is filled (cycles)."""
    name = namespace.get("__name__", "")
    out = _TWIN_GLOBALS.get(name)
    if out is not None:
        return out
    out = _TWIN_GLOBALS[name] = dict(namespace)
    stand_ins = namespace.get("__python_twins__", {})
    for key, value in namespace.items():
        if key in stand_ins:
            out[key] = stand_ins[key]
        elif isinstance(value, Dispatcher):
            out[key] = interpreted(value)
        elif isinstance(value, types.ModuleType) and value.__name__.startswith("rover_gym."):
            out[key] = types.SimpleNamespace(**_twin_globals(vars(value)))
    return out


def is_cached(compiled, signature: tuple) -> bool:
    """Whether ``compiled`` has ``signature`` (a tuple of numba types) compiled in this
    process or in numba's on-disk cache, which its next compile of it would load: read
    from the cache's index, loading nothing. True where numba's cache is not one this can
    read (then the caller compiles as usual)."""
    if signature in compiled.overloads:
        return True
    try:
        cache = compiled._cache
        key = cache._index_key(signature, compiled.targetctx.codegen())
        return key in cache._cache_file._load_index()
    except Exception:  # another numba's cache layout: say cached, compile as usual
        return True


def flat_broadcast(*values):
    """``(shape, flats)`` for the elementwise compiled loops of the batched functions: the
    values as float64 arrays, each raveled to a contiguous 1-D array of the broadcast size,
    or of size 1 where it is a scalar or of size 1 (the loops read it as ``a[i % a.size]``,
    without a broadcast copy). ``out.reshape(shape)[()]`` then gives an array, or a numpy
    scalar for scalar arguments, as a numpy ufunc would."""

    arrays = [np.asarray(v, dtype=np.float64) for v in values]
    shape = np.broadcast_shapes(*(a.shape for a in arrays))
    flats = []
    for a in arrays:
        if a.shape == shape or a.size == 1:
            flats.append(a.ravel())  # a view where a is contiguous
        else:
            flats.append(np.broadcast_to(a, shape).ravel())  # a copy
    return shape, flats
