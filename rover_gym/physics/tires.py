"""Tire characteristics (Genta 2010, sections 5.1.1 and 5.1.4; docs/model.md "Tire law").

Pure functions of the wheel sideslip angle ``alpha`` (rad) and the normal load ``fz`` (N),
batched over any broadcastable shapes. Signs (docs/model.md): a positive alpha (the wheel slides
to its left) gives a negative lateral force (to its right), so ``dF_y/dalpha = -C`` at 0,
and a positive aligning moment.

    F_y0(alpha) = -s mu_y F_z (1 - exp(-C |alpha| / (mu_y F_z)))                (5.1.1)
    M_z(alpha)  = +s M_0 (1 - exp(-C |alpha| / (mu_y F_z))) exp(-C_1 |alpha|)  (5.1.1)
    F_y         = F_y0 sqrt(1 - (F_x / (mu_x F_z))^2)                          (5.1.4)

with s = sign(alpha). The ``*_slope`` functions are the analytic derivatives used by the
Newton solvers.

The law and its derivatives are written once, as the compiled scalar functions
:func:`exponential_law`, :func:`exponential_law_slopes`, :func:`ellipse_factor` and
:func:`ellipse_factor_slope`: the env step kernel and the steady-state solvers call them wheel
by wheel, and the batched functions below map them over their (broadcast) arguments.
"""

from __future__ import annotations

import functools
import inspect
import math

import numpy as np
from numba import njit

from .. import _jit
from .._jit import JIT_OPTIONS, flat_broadcast
from .._vmath import at, exp, expm1, sign

__all__ = [
    "exponential_law",
    "exponential_law_slopes",
    "ellipse_factor",
    "ellipse_factor_slope",
    "friction_utilisation",
    "lateral_force",
    "lateral_force_slope",
    "aligning_moment",
    "aligning_moment_slope",
    "aligning_stiffness",
    "linear_lateral_force",
    "linear_aligning_moment",
    "interaction_factor",
    "interaction_factor_slope",
    "saturate_longitudinal",
    "combined_lateral_force",
    "sideslip_for_lateral_force",
]


_POSITIVE = {"fz", "mu_y", "mu_x", "stiffness"}
_NON_NEGATIVE = {"m0", "c1", "margin"}


def _validated(fn):
    """Check a tire function's inputs (finite; loads, friction and stiffness positive) and
    raise ValueError naming the argument; ``fn.unchecked`` skips the checks (solver loops)."""

    names = list(inspect.signature(fn).parameters)

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        bound = dict(zip(names, args, strict=False), **kwargs)
        for name, value in bound.items():
            if name == "interaction":
                continue
            arr = np.asarray(value, dtype=float)
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"{name} must be finite")
            if name in _POSITIVE and np.any(arr <= 0.0):
                raise ValueError(f"{name} must be positive")
            if name in _NON_NEGATIVE and np.any(arr < 0.0):
                raise ValueError(f"{name} must be non-negative")
        return fn(*args, **kwargs)

    wrapper.unchecked = fn
    return wrapper


# ----------------------------------------------------------------------------- scalar law


@njit(**JIT_OPTIONS, inline="always")
def exponential_law(alpha, mu_fz, exp_rate, m0, c1):
    """``(F_y0, M_z)`` of one wheel at sideslip ``alpha`` (rad), compiled scalar form of the
    exponential law (section 5.1.1), with the load-dependent constants precomputed:
    ``mu_fz = mu_y F_z`` (N) and ``exp_rate = -C / (mu_y F_z)`` (1/rad); ``m0`` (N m) and
    ``c1`` (1/rad) of the aligning moment."""
    abs_alpha = abs(alpha)
    x = abs_alpha * exp_rate
    neg_signed_sat = sign(alpha) * expm1(x)  # -s (1 - exp(-C |alpha| / (mu_y F_z)))
    x = -c1 * abs_alpha
    return mu_fz * neg_signed_sat, (-m0 * neg_signed_sat) * exp(x)


@njit(**JIT_OPTIONS, inline="always")
def exponential_law_slopes(alpha, mu_fz, exp_rate, m0, c1):
    """``(dF_y0/dalpha, dM_z/dalpha)`` of :func:`exponential_law` (compiled scalar form,
    the same arguments): -C exp(-C|alpha|/(mu_y F_z)) and
    M_0 exp(-C_1 |alpha|) (C/(mu_y F_z) exp(-C|alpha|/(mu_y F_z)) - C_1 (1 - exp(...)))."""
    x = abs(alpha) * exp_rate
    decay = exp(x)
    tail = exp(-c1 * abs(alpha))
    return mu_fz * exp_rate * decay, m0 * tail * (-exp_rate * decay + c1 * expm1(x))


@njit(**JIT_OPTIONS, inline="always")
def ellipse_factor(fx, limit):
    """sqrt(1 - (F_x / limit)^2), 0 beyond the limit: the elliptical interaction (5.1.4)
    with ``limit = mu_x F_z`` (compiled scalar form)."""
    ratio = fx / limit
    return math.sqrt(max(1.0 - ratio * ratio, 0.0))


@njit(**JIT_OPTIONS, inline="always")
def ellipse_factor_slope(fx, limit):
    """d(:func:`ellipse_factor`)/dF_x (1/N): -ratio / (limit root); 0 where the factor is 0
    (a saturated wheel)."""
    ratio = fx / limit
    root = math.sqrt(max(1.0 - ratio * ratio, 0.0))
    return -ratio / (limit * root) if root > 0.0 else 0.0


@njit(**JIT_OPTIONS, inline="always")
def friction_utilisation(fx, fy, limit_x, limit_y):
    """sqrt((F_x / (mu_x F_z))^2 + (F_y / (mu_y F_z))^2) (compiled scalar form): the share
    of the friction ellipse (5.1.4) a wheel uses, 1 at the limit; ``limit_x`` = mu_x F_z,
    ``limit_y`` = mu_y F_z (N)."""
    ux = fx / limit_x
    uy = fy / limit_y
    return math.sqrt(ux * ux + uy * uy)


@njit(**JIT_OPTIONS)
def _law_loop(alpha, fz, mu_y, stiffness, m0, c1, slopes, fy_out, mz_out):
    for i in range(fy_out.size):
        mu_fz = at(mu_y, i) * at(fz, i)
        a, rate, m0_i, c1_i = at(alpha, i), -at(stiffness, i) / mu_fz, at(m0, i), at(c1, i)
        if slopes:
            fy_out[i], mz_out[i] = exponential_law_slopes(a, mu_fz, rate, m0_i, c1_i)
        else:
            fy_out[i], mz_out[i] = exponential_law(a, mu_fz, rate, m0_i, c1_i)


@njit(**JIT_OPTIONS)
def _ellipse_loop(fx, fz, mu_x, slope, out):
    for i in range(out.size):
        limit = at(mu_x, i) * at(fz, i)
        if slope:
            out[i] = ellipse_factor_slope(at(fx, i), limit)
        else:
            out[i] = ellipse_factor(at(fx, i), limit)


def _law(alpha, fz, mu_y, stiffness, m0=0.0, c1=0.0, slopes=False):
    """(F_y0, M_z) arrays of :func:`exponential_law` (or their slopes) over broadcast
    arguments."""
    shape, flats = flat_broadcast(alpha, fz, mu_y, stiffness, m0, c1)
    size = math.prod(shape)
    fy, mz = np.empty(size), np.empty(size)
    _law_loop(*flats, slopes, fy, mz)
    return fy.reshape(shape)[()], mz.reshape(shape)[()]


def _ellipse(fx, fz, mu_x, slope=False):
    shape, flats = flat_broadcast(fx, fz, mu_x)
    out = np.empty(math.prod(shape))
    _ellipse_loop(*flats, slope, out)
    return out.reshape(shape)[()]


@_validated
def lateral_force(alpha, fz, mu_y, stiffness):
    """Exponential lateral force F_y0 (N) across the wheel mid-plane (section 5.1.1).

    Args:
        alpha: wheel sideslip angle (rad).
        fz: normal load (N), positive.
        mu_y: peak lateral force coefficient (-).
        stiffness: cornering stiffness C of the wheel (N/rad).
    """
    return _law(alpha, fz, mu_y, stiffness)[0]


@_validated
def lateral_force_slope(alpha, fz, mu_y, stiffness):
    """dF_y0/dalpha (N/rad) of :func:`lateral_force`: -C exp(-C|alpha|/(mu_y F_z))."""
    return _law(alpha, fz, mu_y, stiffness, slopes=True)[0]


@_validated
def aligning_moment(alpha, fz, mu_y, stiffness, m0, c1):
    """Exponential aligning moment M_z (N m) of the wheel (section 5.1.1).

    Args:
        m0: aligning-moment amplitude M_0 (N m).
        c1: decay C_1 (1/rad).
    """
    return _law(alpha, fz, mu_y, stiffness, m0, c1)[1]


@_validated
def aligning_moment_slope(alpha, fz, mu_y, stiffness, m0, c1):
    """dM_z/dalpha (N m/rad) of :func:`aligning_moment`."""
    return _law(alpha, fz, mu_y, stiffness, m0, c1, slopes=True)[1]


@_validated
def aligning_stiffness(fz, mu_y, stiffness, m0):
    """Aligning stiffness dM_z/dalpha at alpha = 0 (N m/rad): C M_0 / (mu_y F_z) (5.1.1)."""
    return stiffness * m0 / (mu_y * fz)


@_validated
def linear_lateral_force(alpha, stiffness):
    """Linear tire law F_y = -C alpha (N), the linearized model's (section 3.2)."""
    return -stiffness * np.asarray(alpha)


@_validated
def linear_aligning_moment(alpha, fz, mu_y, stiffness, m0):
    """Linear aligning moment M_z = C M_0 alpha / (mu_y F_z) (N m), section 3.2."""
    return aligning_stiffness(fz, mu_y, stiffness, m0) * np.asarray(alpha)


@_validated
def interaction_factor(fx, fz, mu_x):
    """Elliptical Fx-Fy interaction factor sqrt(1 - (F_x/(mu_x F_z))^2) (section 5.1.4).

    A drive force at or beyond the friction limit |F_x| >= mu_x F_z leaves no lateral
    force: the factor is 0 there (it never turns NaN). Saturate drive forces with
    :func:`saturate_longitudinal` to keep them realisable.
    """
    return _ellipse(fx, fz, mu_x)


@_validated
def interaction_factor_slope(fx, fz, mu_x):
    """d(interaction factor)/dF_x (1/N); 0 where the factor is 0 (saturated wheel)."""
    return _ellipse(fx, fz, mu_x, slope=True)


@_validated
def saturate_longitudinal(fx, fz, mu_x, margin: float = 0.0):
    """Clip drive forces to the friction limit ``(1 - margin) mu_x F_z`` (N)."""
    limit = (1.0 - margin) * mu_x * np.asarray(fz)
    return np.clip(fx, -limit, limit)


@_validated
def combined_lateral_force(alpha, fx, fz, mu_y, mu_x, stiffness, interaction: bool = True):
    """Lateral force with the elliptical interaction of the drive force (section 5.1.4)."""
    fy0 = lateral_force.unchecked(alpha, fz, mu_y, stiffness)
    if not interaction:
        return fy0
    return fy0 * interaction_factor.unchecked(fx, fz, mu_x)


def sideslip_for_lateral_force(fy, fz, mu_y, stiffness):
    """Inverse of :func:`lateral_force`: the sideslip angle (rad) giving lateral force ``fy``.

    ``|fy|`` must be below the saturation force ``mu_y F_z``; elsewhere ValueError.
    """
    fy = np.asarray(fy, dtype=float)
    limit = mu_y * np.asarray(fz, dtype=float)
    if np.any(~np.isfinite(fy)) or np.any(np.abs(fy) >= limit):
        raise ValueError("lateral force must be finite and below mu_y * F_z in magnitude")
    return np.sign(-fy) * (-(limit / stiffness) * np.log1p(-np.abs(fy) / limit))


@njit(cache=True)
def _compiled_fingerprint():
    return _jit.FINGERPRINT


_jit.check_cache(globals(), _compiled_fingerprint)
