"""Tire characteristics (Genta 2010, sections 5.1.1 and 5.1.4; MODEL.md "Tire characteristics").

Pure functions of the wheel sideslip angle ``alpha`` (rad) and the normal load ``fz`` (N),
batched over any broadcastable shapes. Signs (MODEL.md): a positive alpha (the wheel slides
to its left) gives a negative lateral force (to its right), so ``dF_y/dalpha = -C`` at 0,
and a positive aligning moment.

    F_y0(alpha) = -s mu_y F_z (1 - exp(-C |alpha| / (mu_y F_z)))                (5.1.1)
    M_z(alpha)  = +s M_0 (1 - exp(-C |alpha| / (mu_y F_z))) exp(-C_1 |alpha|)  (5.1.1)
    F_y         = F_y0 sqrt(1 - (F_x / (mu_x F_z))^2)                          (5.1.4)

with s = sign(alpha). The ``*_slope`` functions are the analytic derivatives used by the
Newton solvers.
"""

from __future__ import annotations

import numpy as np

__all__ = [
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
    import functools
    import inspect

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


def _saturation(alpha, fz, mu_y, stiffness):
    """1 - exp(-C|alpha|/(mu_y F_z)) and exp(-C|alpha|/(mu_y F_z))."""
    decay = np.exp(-stiffness * np.abs(alpha) / (mu_y * fz))
    return 1.0 - decay, decay


@_validated
def lateral_force(alpha, fz, mu_y, stiffness):
    """Exponential lateral force F_y0 (N) across the wheel mid-plane (section 5.1.1).

    Args:
        alpha: wheel sideslip angle (rad).
        fz: normal load (N), positive.
        mu_y: peak lateral force coefficient (-).
        stiffness: cornering stiffness C of the wheel (N/rad).
    """
    sat, _ = _saturation(alpha, fz, mu_y, stiffness)
    return -np.sign(alpha) * mu_y * fz * sat


@_validated
def lateral_force_slope(alpha, fz, mu_y, stiffness):
    """dF_y0/dalpha (N/rad) of :func:`lateral_force`: -C exp(-C|alpha|/(mu_y F_z))."""
    _, decay = _saturation(alpha, fz, mu_y, stiffness)
    return -stiffness * decay


@_validated
def aligning_moment(alpha, fz, mu_y, stiffness, m0, c1):
    """Exponential aligning moment M_z (N m) of the wheel (section 5.1.1).

    Args:
        m0: aligning-moment amplitude M_0 (N m).
        c1: decay C_1 (1/rad).
    """
    sat, _ = _saturation(alpha, fz, mu_y, stiffness)
    return np.sign(alpha) * m0 * sat * np.exp(-c1 * np.abs(alpha))


@_validated
def aligning_moment_slope(alpha, fz, mu_y, stiffness, m0, c1):
    """dM_z/dalpha (N m/rad) of :func:`aligning_moment`."""
    sat, decay = _saturation(alpha, fz, mu_y, stiffness)
    tail = np.exp(-c1 * np.abs(alpha))
    return m0 * tail * (stiffness / (mu_y * fz) * decay - c1 * sat)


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
    ratio = np.asarray(fx) / (mu_x * np.asarray(fz))
    return np.sqrt(np.maximum(1.0 - ratio * ratio, 0.0))


@_validated
def interaction_factor_slope(fx, fz, mu_x):
    """d(interaction factor)/dF_x (1/N); 0 where the factor is 0 (saturated wheel)."""
    limit = mu_x * np.asarray(fz)
    ratio = np.asarray(fx) / limit
    root = np.sqrt(np.maximum(1.0 - ratio * ratio, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = -ratio / (limit * root)
    return np.where(root > 0.0, slope, 0.0)


@_validated
def saturate_longitudinal(fx, fz, mu_x, margin: float = 0.0):
    """Clip drive forces to the friction limit ``(1 - margin) mu_x F_z`` (N)."""
    limit = (1.0 - margin) * mu_x * np.asarray(fz)
    return np.clip(fx, -limit, limit)


@_validated
def combined_lateral_force(alpha, fx, fz, mu_y, mu_x, stiffness, interaction: bool = True):
    """Lateral force with the elliptical interaction of the drive force (section 5.1.4)."""
    fy0 = lateral_force(alpha, fz, mu_y, stiffness)
    if not interaction:
        return fy0
    return fy0 * interaction_factor(fx, fz, mu_x)


def sideslip_for_lateral_force(fy, fz, mu_y, stiffness):
    """Inverse of :func:`lateral_force`: the sideslip angle (rad) giving lateral force ``fy``.

    ``|fy|`` must be below the saturation force ``mu_y F_z``; elsewhere ValueError.
    """
    fy = np.asarray(fy, dtype=float)
    limit = mu_y * np.asarray(fz, dtype=float)
    if np.any(~np.isfinite(fy)) or np.any(np.abs(fy) >= limit):
        raise ValueError("lateral force must be finite and below mu_y * F_z in magnitude")
    return np.sign(-fy) * (-(limit / stiffness) * np.log1p(-np.abs(fy) / limit))
