"""The steady state that travels along a course on a slope: the body yaw whose direction
of travel, yaw plus sideslip, is the course (the feasibility certificate's points, with
``course=True`` in :func:`rover_gym.analysis.feasibility.curve_steady_state`)."""

from __future__ import annotations

import math
from dataclasses import replace

from scipy.optimize import brentq

__all__ = ["COURSE_SCAN_RANGE", "COURSE_SCAN_STEP", "solve_at_course"]

COURSE_SCAN_STEP = 0.05  # rad: the yaw step of the search for a bracket of the course
COURSE_SCAN_RANGE = 1.5  # rad: how far from the course the search looks


def solve_at_course(at_yaw, course: float, tolerance: float = 1e-9, iterations: int = 20):
    """The steady state whose direction of travel yaw + beta is ``course`` (rad), with
    ``at_yaw(yaw)`` the steady state at a body yaw: the root of
    g(yaw) = yaw + beta(yaw) - course. First Steffensen's method on the fixed point
    yaw = course - beta(yaw), from yaw = course (two steps of it, then Aitken's
    extrapolation), quadratic however slowly the steps contract: beta changes with the yaw
    only through the slope's pull, mostly a little. Where beta changes faster than the yaw
    (near a fold of the steady states, where the sideslip turns over within a few
    hundredths of a radian) no fixed-point scheme settles; then g is bracketed by yaws
    ``COURSE_SCAN_STEP`` apart, up to ``COURSE_SCAN_RANGE`` from the course, and its root
    found by Brent's method. Settled when the yaw is known to ``tolerance``. A solve that
    fails is returned as it is; a course that neither finds is returned unconverged with
    the reason."""
    yaw, change, res = course, math.inf, None
    for _ in range(iterations):
        res = at_yaw(yaw)
        if not res.converged:
            return res
        first = course - res.beta
        change = abs(first - yaw)
        if change <= tolerance:
            return res
        res = at_yaw(first)
        if not res.converged:
            break
        second = course - res.beta
        change = abs(second - first)
        if change <= tolerance:
            return res
        curvature = second - 2.0 * first + yaw
        yaw = second if curvature == 0.0 else yaw - (first - yaw) ** 2 / curvature
    found = _bracketed_course(at_yaw, course, tolerance)
    if found is not None:
        return found
    return replace(
        res, converged=False, stable=None,
        reason=f"no yaw within {COURSE_SCAN_RANGE:g} rad of the course {course:.4g} rad sets "
        f"the direction of travel to it (last change of the iteration {change:.3g} rad)",
    )  # fmt: skip


def _bracketed_course(at_yaw, course: float, tolerance: float):
    """The steady state at the root of yaw + beta(yaw) - course in the first bracket found
    stepping away from the course (towards where the sign says the root lies, then the
    other way), or None: no sign change before a solve fails or the range ends, or a root
    at a jump of beta (where g does not vanish)."""

    solved = {}  # each yaw solved once: Brent's root is a yaw it has evaluated

    def g(yaw):
        res = solved[yaw] = at_yaw(yaw)
        return (yaw + res.beta - course) if res.converged else math.nan

    here = g(course)
    if not math.isfinite(here):
        return None
    steps = int(COURSE_SCAN_RANGE / COURSE_SCAN_STEP)
    for direction in (-math.copysign(1.0, here), math.copysign(1.0, here)):
        lo, g_lo = course, here
        for j in range(1, steps + 1):
            hi = course + direction * j * COURSE_SCAN_STEP
            g_hi = g(hi)
            if not math.isfinite(g_hi):
                break
            if g_hi == 0.0 or (g_hi > 0.0) != (g_lo > 0.0):
                root = hi if g_hi == 0.0 else brentq(g, lo, hi, xtol=tolerance, rtol=1e-15)
                res = solved[root] if root in solved else at_yaw(root)
                if res.converged and abs(root + res.beta - course) <= 1e3 * tolerance:
                    return res
                return None
            lo, g_lo = hi, g_hi
    return None
