"""Steady states over a range of speeds along one branch, with where it ends."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ...physics.vehicles import VehicleParams
from ...physics.vehicles import get as get_vehicle
from .dynamic import dynamic_steady_state
from .results import SteadyState, Sweep
from .slip import slip_steady_state


def sweep_speed(
    vehicle: VehicleParams | str,
    mode: str,
    radius: float | None,
    speeds: Sequence[float],
    **kwargs,
) -> Sweep:
    """Steady states over increasing speeds with continuation from one to the next.

    Args:
        mode: ``"dynamic"`` (:func:`dynamic_steady_state`) or ``"slip"``
            (:func:`slip_steady_state`).
        radius: kinematic radius (dynamic) or path radius (slip), m.
        speeds: strictly increasing positive speeds (m/s).
        kwargs: passed to the solver (slope, heading, steer, interaction).

    Where the branch ends (no steady state beyond a speed: the friction limit, or an
    oversteering rover's critical speed), the later points carry ``converged=False`` and
    the reason, and :attr:`Sweep.branch_end` is the last speed reached.
    """
    vehicle = get_vehicle(vehicle)
    speeds = np.asarray(speeds, dtype=float)
    if speeds.ndim != 1 or speeds.size == 0 or not np.all(np.isfinite(speeds)):
        raise ValueError("speeds must be a non-empty 1-D sequence of finite numbers")
    if np.any(speeds <= 0.0) or np.any(np.diff(speeds) <= 0.0):
        raise ValueError("speeds must be positive and strictly increasing")
    if mode == "dynamic":

        def solve(v, guess, continuation=None):
            cont = guess is None if continuation is None else continuation
            return dynamic_steady_state(
                vehicle, radius, v, initial_guess=guess, continuation=cont, **kwargs
            )
    elif mode == "slip":

        def solve(v, guess, continuation=None):
            cont = guess is None if continuation is None else continuation
            return slip_steady_state(
                vehicle, radius, v, initial_guess=guess, continuation=cont, **kwargs
            )
    else:
        raise ValueError(f"mode must be 'dynamic' or 'slip', got {mode!r}")
    results: list[SteadyState] = []
    previous: SteadyState | None = None
    branch_end = None
    for speed in speeds:
        if branch_end is not None:
            res = solve(float(speed), None, continuation=False)
            res.converged, res.stable = False, None
            res.reason = f"beyond the end of the steady-state branch at V = {branch_end:.6g} m/s"
            results.append(res)
            continue
        res = solve(float(speed), previous)
        if not res.converged and previous is not None:
            # refine the continuation between the last good speed and this one
            current, v_now = previous, previous.speed
            dv = (speed - v_now) / 4.0
            while dv > 1e-4 * speed:
                trial = solve(v_now + dv, current)
                if trial.converged:
                    current, v_now = trial, v_now + dv
                    if v_now + dv >= speed:
                        res = solve(float(speed), current)
                        if res.converged:
                            break
                else:
                    dv *= 0.5
            if not res.converged:
                branch_end = v_now
                res.reason = f"{res.reason}; the steady-state branch ends at V = {v_now:.6g} m/s"
        if res.converged:
            previous = res
        elif previous is None and branch_end is None:
            pass  # not started yet; the next point tries again from its own guess
        results.append(res)
    return Sweep(results=results, branch_end=branch_end)
