"""The reward of the rover environments: a sum of named terms, each returned in
``info["reward_terms"]`` (the env docstrings' Rewards section).

The terms are written once, as the compiled scalar function :func:`reward_terms_one` that
the env kernel calls; :func:`reward_terms` maps it over a batch.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .. import _jit
from .._jit import JIT_OPTIONS

__all__ = ["REWARD_TERMS", "reward_terms", "reward_terms_one"]

REWARD_TERMS = ("progress", "cross_track", "heading", "speed", "control_effort", "control_rate")


@njit(**JIT_OPTIONS)
def reward_terms_one(w_progress, w_cross_track, w_heading, w_speed, w_effort, w_rate,
                     progress_rate, cross_track, heading_error, speed_error, effort,
                     change):  # fmt: skip
    """The six reward terms of one step in :data:`REWARD_TERMS` order (compiled scalar form
    of :func:`reward_terms`; ``effort`` and ``change`` are the means over the action of
    a^2 and (a - a_prev)^2)."""
    return (
        w_progress * min(progress_rate, 1.0),
        -w_cross_track * (cross_track * cross_track),
        -w_heading * (heading_error * heading_error),
        -w_speed * (speed_error * speed_error),
        -w_effort * effort,
        -w_rate * change,
    )


@njit(**JIT_OPTIONS)
def _reward_loop(weights, progress_rate, cross_track, heading_error, speed_error, action,
                 action_change, out):  # fmt: skip
    n_act = action.shape[1]
    for i in range(progress_rate.shape[0]):
        effort = 0.0
        change = 0.0
        for a in range(n_act):
            effort += action[i, a] * action[i, a]
            change += action_change[i, a] * action_change[i, a]
        terms = reward_terms_one(
            weights[0], weights[1], weights[2], weights[3], weights[4], weights[5],
            progress_rate[i], cross_track[i], heading_error[i], speed_error[i],
            effort / n_act, change / n_act,
        )  # fmt: skip
        for t in range(6):
            out[t, i] = terms[t]


def reward_terms(
    weights: dict,
    progress_rate: np.ndarray,
    cross_track: np.ndarray,
    heading_error: np.ndarray,
    speed_error: np.ndarray,
    action: np.ndarray,
    action_change: np.ndarray,
) -> dict:
    """Named reward terms, each (N,); the reward is their sum.

    - ``progress``: +w * min(path progress this step / (target speed * control period), 1):
      +w per step on the path at the target speed (so ending an episode early never pays),
      and no more for going faster;
    - ``cross_track``: -w * (cross-track error / max_cross_track)^2;
    - ``heading``: -w * heading_error^2 (rad^2);
    - ``speed``: -w * (speed error / target speed)^2;
    - ``control_effort``: -w * mean(action^2);
    - ``control_rate``: -w * mean((action - previous action)^2).

    The caller passes the errors already normalised as above; ``action`` and
    ``action_change`` are (N, A).
    """
    columns = [np.ascontiguousarray(a, dtype=float).reshape(-1) for a in
               (progress_rate, cross_track, heading_error, speed_error)]  # fmt: skip
    n = columns[0].shape[0]
    action = np.ascontiguousarray(np.broadcast_to(action, (n, np.shape(action)[-1])), dtype=float)
    change = np.ascontiguousarray(np.broadcast_to(action_change, action.shape), dtype=float)
    out = np.empty((len(REWARD_TERMS), n))
    _reward_loop(np.array([weights[t] for t in REWARD_TERMS], dtype=float), *columns, action,
                 change, out)  # fmt: skip
    return dict(zip(REWARD_TERMS, out, strict=True))


@njit(cache=True)
def _compiled_fingerprint():
    return _jit.FINGERPRINT


_jit.check_cache(globals(), _compiled_fingerprint)
