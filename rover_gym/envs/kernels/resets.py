"""Resets in compiled code: episodes drawn from the rovers' Generators, started, observed,
and the batch step that resets finished rovers in the same call."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ... import _jit
from ..._jit import JIT_OPTIONS
from ...physics.dynamics import (
    contact_velocity,
)
from ...tasks import (
    integrate_arcs,
    random_curvature,
)
from ..layout import (
    BLOCK,
    N_DRAWN,
    N_TERMS,
    Cfg,
    Draw,
    Drawn,
    Flag,
    Geom,
    ICfg,
    Rover,
    ScalarOut,
)
from .rover import ground_under, observe_one, rover_path_errors


@njit(**JIT_OPTIONS)
def _reset_block(i0, state, model, paths, out, resets):
    """After the step of rovers i0 .. i0 + BLOCK - 1: new episodes for those ``resets``
    names (see :func:`reset_blocks`), each drawn from its own Generator and started
    by :func:`draw_episode` and :func:`start_episode` (the functions of
    :func:`reset_rows`), and their first observation written over the step's."""
    before, at_end, rngs, draw, pending, terminal_obs, terminal_state = resets
    rover, cfg = model[0], model[3]
    obs, flags, _, scalar_out = out
    nb = min(BLOCK, state[0].shape[0] - i0)
    for b in range(nb):
        i = i0 + b
        ended = at_end and (flags[Flag.TERMINATED, i] or flags[Flag.TRUNCATED, i])
        if not (before[i] or ended):
            continue
        if ended:  # the episode's last observation, before the new one replaces it
            for j in range(obs.shape[1]):
                terminal_obs[i, j] = obs[i, j]
            for j in range(6):
                terminal_state[i, j] = state[0][i, j]
        drawn = np.empty(N_DRAWN)
        draw_episode(rngs[i], i, draw, rover, paths, cfg[Cfg.SPACING], drawn)
        start_episode(i, drawn, np.full(6, np.nan), state, pending, model, paths)
        _observe_start(i, state, model, paths, obs)
        if before[i]:  # the step of this row did not count: no reward, no end
            for t in range(N_TERMS):
                scalar_out[t, i] = 0.0
            scalar_out[ScalarOut.REWARD, i] = 0.0
            for f in range(flags.shape[0]):
                flags[f, i] = False


@njit(**JIT_OPTIONS, nogil=True)
def reset_blocks(state, model, paths, out, resets, lo, hi):
    """The resets after :func:`~.step.step_serial` of blocks ``lo .. hi - 1`` (the same
    range, in the same thread), by :func:`_reset_block` (the GIL is released). ``resets`` =
    (before (N,) bool, at_end (bool), rngs (typed list of the rovers' Generators), the draw
    configuration (:data:`.layout.Draw`), the pending actions (N, D, A), terminal_obs
    (N, obs_dim), terminal_state (N, 6)):

    - a row with ``before`` set (an episode that ended at the last step: the next-step
      autoreset of Gymnasium's vector envs) gets a new episode instead of its step: its
      observation is the new episode's first, its reward, reward terms and flags zero;
    - with ``at_end``, a row whose episode ends at this step (terminated or truncated: the
      same-step autoreset of SB3) gets a new episode after it: its last observation goes
      into ``terminal_obs``, its last [X, Y, psi, u, v, r] into ``terminal_state``, and the
      new episode's first observation into the observation; its reward and flags stay
      those of the step.

    A reset row's step is computed and then overwritten (the reset sets every state the
    step changes), so the rovers in a block stay together in SIMD lanes. The draws are
    those of :func:`reset_rows` for the same rows, in the same order."""
    for blk in range(lo, hi):
        _reset_block(blk * BLOCK, state, model, paths, out, resets)


@njit(**JIT_OPTIONS)
def observe_rows(rows, state, model, paths, obs):
    """Observation of the given rows (after a reset), from their path errors at the hint."""
    for i in rows:
        _observe_start(i, state, model, paths, obs)


@njit(**JIT_OPTIONS)
def _observe_start(i, state, model, paths, obs):
    """Observation row i from rover i's path errors at its hint (an episode's start)."""
    y, prev_action, control_angles, steps, path_index, progress = state
    rover, flat_loads, geom, cfg, icfg, lookahead, codes, scales, heights = model
    pk, n_points = paths[3], paths[4]
    _, prog, cross, err, _ = rover_path_errors(i, y, path_index, paths, cfg, icfg)
    length = (n_points[i] - 1) * cfg[Cfg.SPACING]
    observe_one(
        i, y, rover, prev_action, control_angles, pk, length, cfg, codes, scales, lookahead,
        cross, err, prog, obs,
    )  # fmt: skip


@njit(**JIT_OPTIONS)
def reset_slips(y, geom):
    """The transient slips at which the unsteered wheels of a rover in state ``y`` start: their
    quasi-static values v_t / |v_l| (eqs. 1, 2), 0 for a wheel that does not roll."""
    out = np.empty(geom.shape[1])
    for w in range(geom.shape[1]):
        vl, vt = contact_velocity(y[3], y[4], y[5], geom[Geom.WHEEL_X, w], geom[Geom.WHEEL_Y, w],
                                  1.0, 0.0, False)  # fmt: skip
        out[w] = vt / max(abs(vl), 1e-9) if abs(vl) > 1e-9 else 0.0
    return out


@njit(**JIT_OPTIONS)
def _pad_path(i, n, paths):
    """Row i of the paths beyond its n samples: the last sample repeated, curvature 0 (the
    path goes straight on), as :meth:`rover_gym.tasks.PathBatch.set` pads."""
    px, py, ph, pk, n_points = paths
    for j in range(n, px.shape[1]):
        px[i, j], py[i, j], ph[i, j], pk[i, j] = px[i, n - 1], py[i, n - 1], ph[i, n - 1], 0.0
    n_points[i] = n


@njit(**JIT_OPTIONS)
def draw_episode(rng, i, draw, table, paths, spacing, out):
    """Rover i's draws of a new episode from its numpy Generator ``rng``, in the order of
    :meth:`rover_gym.envs.core.RoverCore.reset_row` after the vehicle's randomisation: the
    slope (range, then its randomisation), the random task's path (written into row i of
    ``paths``), the turn angle of the point_turn task, the lateral, heading and speed
    offsets, the target speed and, from a pool of generated terrain, the episode's map.
    Writes the slope and target speed into row i of ``table`` and the drawn values into
    ``out`` (:data:`.layout.Drawn`)."""
    slope_deg = draw[Draw.SLOPE_DEG]
    if draw[Draw.SLOPE_HI] >= draw[Draw.SLOPE_LO]:
        slope_deg = rng.uniform(draw[Draw.SLOPE_LO], draw[Draw.SLOPE_HI])
    share = draw[Draw.SLOPE_RAND]
    if share > 0.0:
        slope_deg *= rng.uniform(1.0 - share, 1.0 + share)
    out[Drawn.SLOPE] = math.radians(slope_deg)
    table[i, Rover.SLOPE] = out[Drawn.SLOPE]
    if draw[Draw.RANDOM_PATH] != 0.0:
        px, py, ph, pk, _ = paths
        n = int(draw[Draw.PATH_SAMPLES])
        kappa = pk[i]
        random_curvature(rng, n, spacing, draw[Draw.MIN_RADIUS], int(draw[Draw.MODES]), kappa)
        integrate_arcs(kappa, n, spacing, px[i], py[i], ph[i])
        _pad_path(i, n, paths)
    turn = math.nan
    if draw[Draw.POINT_TURN] != 0.0:
        turn = draw[Draw.TURN_ANGLE]
        if math.isnan(turn):  # |angle| in TURN_ANGLE_RANGE, either sign
            turn = rng.uniform(draw[Draw.TURN_LO], draw[Draw.TURN_HI])
            turn = turn * (1.0 if rng.uniform() < 0.5 else -1.0)
    out[Drawn.TURN_ANGLE] = turn
    out[Drawn.OFFSET] = rng.uniform(-draw[Draw.LATERAL], draw[Draw.LATERAL])
    out[Drawn.DPSI] = rng.uniform(-draw[Draw.HEADING], draw[Draw.HEADING])
    out[Drawn.SPEED_SHARE] = rng.uniform(0.0, draw[Draw.SPEED_FRAC])
    target = draw[Draw.TARGET]
    if draw[Draw.TARGET_HI] >= draw[Draw.TARGET_LO]:
        target = rng.uniform(draw[Draw.TARGET_LO], draw[Draw.TARGET_HI])
    out[Drawn.TARGET] = target
    table[i, Rover.TARGET_SPEED] = target
    maps = int(draw[Draw.MAPS])
    out[Drawn.MAP] = rng.integers(0, maps) if maps > 1 else 0.0


@njit(**JIT_OPTIONS)
def draw_row(rngs, i, draw, table, paths, spacing, out):
    """:func:`draw_episode` from rover i's Generator in the typed list ``rngs`` (the Python
    reset's entry: a Generator passed from Python itself is unboxed at every call, about 10
    us, a typed list's items once, when they are set)."""
    draw_episode(rngs[i], i, draw, table, paths, spacing, out)


@njit(**JIT_OPTIONS)
def start_episode(i, drawn, initial, state, pending, model, paths):
    """Rover i at the start of its episode from its draws ``drawn`` (:data:`.layout.Drawn`):
    at the path's start pose offset along its left normal, or at rest at the origin for a
    turn on the spot (whose target marker goes into row i of ``paths``, as
    :func:`rover_gym.tasks.point_turn` builds it), unless ``initial`` ([X, Y, psi, u, v, r])
    is finite; the transient slips at their quasi-static values, the previous action,
    control angles, steps and pending actions zero, the closest path segment and the
    progress on it, and on a height field the episode's map and the ground under it."""
    y, prev_action, control_angles, steps, path_index, progress = state
    rover, flat_loads, geom, cfg, icfg, lookahead, codes, scales, heights = model
    px, py, ph, pk, n_points = paths
    turn = drawn[Drawn.TURN_ANGLE]
    start = np.zeros(6)
    if not math.isnan(turn):
        spacing = cfg[Cfg.SPACING]
        target = 0.0 + turn
        px[i, 0], py[i, 0], ph[i, 0], pk[i, 0] = 0.0, 0.0, target, 0.0
        px[i, 1] = 0.0 + spacing * math.cos(target)
        py[i, 1] = 0.0 + spacing * math.sin(target)
        ph[i, 1], pk[i, 1] = target, 0.0
        _pad_path(i, 2, paths)
        start[2] = drawn[Drawn.DPSI]
    else:
        x0, y0, h0 = px[i, 0], py[i, 0], ph[i, 0]
        offset = drawn[Drawn.OFFSET]
        start[0] = x0 - offset * math.sin(h0)
        start[1] = y0 + offset * math.cos(h0)
        start[2] = h0 + drawn[Drawn.DPSI]
        start[3] = drawn[Drawn.SPEED_SHARE] * drawn[Drawn.TARGET]
    if math.isfinite(initial[0]):
        start[:] = initial
    pending[i] = 0.0
    y[i] = 0.0
    y[i, :6] = start
    y[i, 6 : 6 + geom.shape[1]] = reset_slips(y[i], geom)
    prev_action[i] = 0.0
    control_angles[i] = 0.0
    steps[i] = 0
    path_index[i] = 0
    seg, prog, _, _, _ = rover_path_errors(i, y, path_index, paths, cfg, icfg)
    path_index[i], progress[i] = seg, prog
    rover[i, Rover.MAP] = drawn[Drawn.MAP]
    if icfg[ICfg.HEIGHT_FIELD] != 0:  # the ground under the start, for the observation
        ground_under(i, y, rover, geom, cfg, heights, flat_loads[i])


@njit(**JIT_OPTIONS, nogil=True)
def reset_rows(rows, rngs, draw, state, pending, model, paths):
    """New episodes for the given rows, each from its own Generator ``rngs[i]`` (a typed
    list): :func:`draw_episode` then :func:`start_episode`, the same functions the Python
    reset of one rover calls, so a vector env and N single envs draw the same episodes.
    Each row touches only its own rows of the arrays and its own Generator: the threads of
    a large reset each take a share of distinct rows (the GIL is released)."""
    table, cfg = model[0], model[3]
    for k in range(rows.shape[0]):
        i = rows[k]
        drawn = np.empty(N_DRAWN)
        draw_episode(rngs[i], i, draw, table, paths, cfg[Cfg.SPACING], drawn)
        start_episode(i, drawn, np.full(6, np.nan), state, pending, model, paths)


@njit(cache=True)
def _compiled_fingerprint():
    return _jit.FINGERPRINT


_jit.check_cache(globals(), _compiled_fingerprint)
