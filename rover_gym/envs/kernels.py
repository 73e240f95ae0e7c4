"""The env step: one compiled (numba, cached on disk) call that advances N rovers one
control period and computes everything the environments return.

Per rover: the drive commands (eq. 44, or eq. 6 with the minimum-radius law or two control
angles, and the steering rate limit), ``substeps`` RK4 steps (more where the rover's wheels
are fast enough for the tire lag's stability to ask for them: :func:`substeps_of`) of
:func:`rover_gym.physics.dynamics.relaxed_rhs` (eq. 27 with the tire lag, the drive limits and the
energies), the path errors, the reward terms, the observation and the info quantities. It is
written once: every formula is a scalar function of the physics library
(:mod:`rover_gym.physics.dynamics`, :mod:`rover_gym.physics.tires`, :mod:`rover_gym.physics.drives`,
:mod:`rover_gym.physics.steering`, :mod:`rover_gym.tasks`) inlined here; this module only arranges
them. Quantities constant over a control period (cos/sin of the steering angles, the loads
and what they fix) are computed once per period, which gives the same values.

Rovers go through in blocks of up to BLOCK: the per-rover work (commands, path errors,
reward, observation, info) one by one, the RK4 stages for the whole block at once with the
rover index innermost, so that from SIMD_MIN rovers on LLVM compiles the wheel-force loops
to SIMD code; a smaller block (a single env's one rover) takes each rover's wheels as the
SIMD lanes instead, SPREAD_LANES at a time. For that the elementary functions are
:mod:`rover_gym._vmath`'s (the C library's cannot be vectorised), on every path, so a rover
gets bitwise the same trajectory alone or in any block, and N single environments equal a
vector environment of N.

All functions use numpy's error model (a division by zero gives inf or NaN instead of
raising; it also lets LLVM drop the zero checks from the loops). With
``NUMBA_DISABLE_JIT=1`` the same functions run as Python, for a debugger.
"""

from __future__ import annotations

import math
import os

import numba
import numpy as np
from numba import njit, prange

from .. import _jit
from .._jit import JIT_OPTIONS
from .._vmath import clip, sincos
from ..physics.dynamics import (
    body_rates,
    contact_velocity,
    lag_rate,
    lagged_wheel,
    wheel_constants,
    wheel_powers,
    yaw_moment,
)
from ..physics.integrators import (
    etd_stage,
    etd_third_stage,
    etd_update,
    etd_weights,
    rk4_stage,
    rk4_update,
)
from ..physics.steering import ackermann_angle, slip_wheel_force
from ..physics.tires import friction_utilisation
from ..tasks import (
    curvature_at,
    integrate_arcs,
    random_curvature,
    task_errors,
    turn_done,
)
from .layout import (
    BLOCK,
    FLUSH_BELOW,
    LAG_STEP,
    N_ACC,
    REWARD_COLUMNS,
    SIMD_MIN,
    SPREAD_LANES,
    Cfg,
    Draw,
    Drawn,
    Etd,
    Flag,
    Geom,
    ICfg,
    Integrator,
    Lane,
    Mode,
    ObsCode,
    ObsScale,
    ObsSource,
    Rover,
    ScalarOut,
    Spread,
    WheelOut,
    Work,
)
from .reward import reward_terms_one

N_LANE = len(Lane)
N_WORK = len(Work)
N_DRAWN = len(Drawn)
N_SPREAD = len(Spread)
N_ETD = len(Etd)
N_TERMS = len(REWARD_COLUMNS)  # the reward terms are the first rows of ScalarOut

# Environments are forked by AsyncVectorEnv and SB3's SubprocVecEnv, and numba's GNU OpenMP
# layer (picked by default where torch ships libgomp) aborts a forked child: ask for a
# fork-safe layer (TBB if installed, else numba's own workqueue) unless the user chose one.
if "NUMBA_THREADING_LAYER" not in os.environ:
    numba.config.THREADING_LAYER = "forksafe"


@njit(**JIT_OPTIONS, inline="always")
def _constants(wheel, w, b):
    """The load constants of wheel w from lane b of its chunk (LIMIT .. EXP_RATE rows, the
    order of :func:`~rover_gym.physics.dynamics.wheel_constants`). Everything goes into
    :func:`~rover_gym.physics.dynamics.lagged_wheel` as values: with the wheel's chunk passed in as
    an array instead, the loop over the rovers did not vectorise."""
    return (
        wheel[w, Work.LIMIT, b],
        wheel[w, Work.ROLL, b],
        wheel[w, Work.SLIP_LIMIT, b],
        wheel[w, Work.HALF_LIMIT, b],
        wheel[w, Work.MU_FZ, b],
        wheel[w, Work.EXP_RATE, b],
    )


@njit(**JIT_OPTIONS, inline="always")
def _rhs(nb, src, out, wheel, lane, spread, geom, cfg, icfg, last):
    """d/dt of the states of the nb rovers of a block, [X, Y, psi, u, v, r, s_1..s_2n,
    E_drive, E_roll, E_slide] x lanes (rover index last, so that the loops over the rovers
    compile to SIMD code from SIMD_MIN rovers on): :func:`rover_gym.physics.dynamics.relaxed_rhs`.

    ``wheel`` (2n, N_WORK, BLOCK) holds the per-wheel inputs (rows COMMAND, COS, SIN and
    the load constants LIMIT .. EXP_RATE of :data:`.layout.Work`) and receives the forces,
    speeds and slip rates of this evaluation (MOTOR .. BODY_Y; in a block of fewer than
    SIMD_MIN rovers only at the ``last`` evaluation of the period); ``lane`` (N_LANE, BLOCK)
    the per-rover parameters (MASS .. DOWN of :data:`.layout.Lane`), and its rows ACC_* are
    scratch; ``spread`` (nb, chunks, N_WORK + N_SPREAD, SPREAD_LANES) holds a block of
    fewer than SIMD_MIN rovers' inputs wheel-major (:func:`_spread_inputs`). Every array the
    SIMD loops touch has constant inner dimensions, so LLVM sees fixed offsets between them
    and needs few aliasing checks."""
    nw = geom.shape[1]
    simd = nb >= SIMD_MIN
    par = (cfg[Cfg.SIGMA], cfg[Cfg.MAX_WHEEL_SPEED], cfg[Cfg.MAX_POWER], cfg[Cfg.M0],
           cfg[Cfg.C1])  # fmt: skip
    steered = icfg[ICfg.MODE] != Mode.SLIP
    interaction = icfg[ICfg.INTERACTION] != 0
    if simd:
        # wheel by wheel, all lanes at once; every result goes to the wheel's own chunk (a
        # second output array in these loops would make LLVM's aliasing checks fail and
        # the loop run scalar)
        for w in range(nw):
            wx, wy = geom[Geom.WHEEL_X, w], geom[Geom.WHEEL_Y, w]
            for b in range(nb):
                f = lagged_wheel(
                    src[3, b], src[4, b], src[5, b], src[6 + w, b], wx, wy,
                    wheel[w, Work.COS, b], wheel[w, Work.SIN, b], wheel[w, Work.COMMAND, b],
                    _constants(wheel, w, b), lane[Lane.DAMPING, b], par, steered,
                    interaction, True,
                )  # fmt: skip
                _store(wheel, w, b, f)
        for q in range(N_ACC):
            for b in range(nb):
                lane[q, b] = 0.0
        for w in range(nw):
            wx, wy = geom[Geom.WHEEL_X, w], geom[Geom.WHEEL_Y, w]
            for b in range(nb):
                _accumulate(lane, b, wheel[w, Work.BODY_X, b], wheel[w, Work.BODY_Y, b],
                            wheel[w, Work.MZ, b], wheel[w, Work.MOTOR, b],
                            wheel[w, Work.DRIVE, b], wheel[w, Work.FY, b],
                            wheel[w, Work.VL, b], wheel[w, Work.VT, b], wx, wy,
                            src[5, b])  # fmt: skip
        for w in range(nw):
            for b in range(nb):
                out[6 + w, b] = wheel[w, Work.SLIP_RATE, b]
        for b in range(nb):
            _body(b, src, out, lane)
    else:
        # rover by rover, its wheels as the SIMD lanes (``spread``, :func:`_spread_inputs`;
        # the same operations in the same order as the path above, so the same bits); the
        # call of lagged_wheel is written out in both paths because a shared wrapper would
        # add a level to numba's inlining, which copies every level's code again and
        # lengthens the compile
        for b in range(nb):
            u, v, r = src[3, b], src[4, b], src[5, b]
            damping = lane[Lane.DAMPING, b]
            for c in range(spread.shape[1]):
                sp = spread[b, c]
                for k in range(SPREAD_LANES):
                    sp[N_WORK + Spread.SLIP, k] = src[6 + min(c * SPREAD_LANES + k, nw - 1), b]
                for k in range(SPREAD_LANES):
                    f = lagged_wheel(
                        u, v, r, sp[N_WORK + Spread.SLIP, k], sp[N_WORK + Spread.WHEEL_X, k],
                        sp[N_WORK + Spread.WHEEL_Y, k], sp[Work.COS, k], sp[Work.SIN, k],
                        sp[Work.COMMAND, k], _spread_constants(sp, k), damping, par, steered,
                        interaction, True,
                    )  # fmt: skip
                    _store_spread(sp, k, f)
            for q in range(N_ACC):
                lane[q, b] = 0.0
            for w in range(nw):
                sp, k = spread[b, w // SPREAD_LANES], w % SPREAD_LANES
                _accumulate(lane, b, sp[Work.BODY_X, k], sp[Work.BODY_Y, k], sp[Work.MZ, k],
                            sp[Work.MOTOR, k], sp[Work.DRIVE, k], sp[Work.FY, k],
                            sp[Work.VL, k], sp[Work.VT, k], geom[Geom.WHEEL_X, w],
                            geom[Geom.WHEEL_Y, w], r)  # fmt: skip
                out[6 + w, b] = sp[Work.SLIP_RATE, k]
                if last:  # the forces at the period's end, for the info
                    _store(wheel, w, b, (
                        sp[Work.BODY_X, k], sp[Work.BODY_Y, k], sp[Work.SLIP_RATE, k],
                        sp[Work.MOTOR, k], sp[Work.DRIVE, k], sp[Work.FY, k], sp[Work.MZ, k],
                        sp[Work.VL, k], sp[Work.VT, k],
                    ))  # fmt: skip
            _body(b, src, out, lane)


@njit(**JIT_OPTIONS, inline="always")
def _spread_constants(sp, w):
    """:func:`_constants` from lane w of one rover's ``spread`` rows."""
    return (
        sp[Work.LIMIT, w],
        sp[Work.ROLL, w],
        sp[Work.SLIP_LIMIT, w],
        sp[Work.HALF_LIMIT, w],
        sp[Work.MU_FZ, w],
        sp[Work.EXP_RATE, w],
    )


@njit(**JIT_OPTIONS, inline="always")
def _store_spread(sp, w, f):
    """:func:`_store` into lane w of one rover's ``spread`` rows."""
    sp[Work.BODY_X, w], sp[Work.BODY_Y, w] = f[0], f[1]
    sp[Work.SLIP_RATE, w], sp[Work.MOTOR, w] = f[2], f[3]
    sp[Work.DRIVE, w], sp[Work.FY, w], sp[Work.MZ, w] = f[4], f[5], f[6]
    sp[Work.VL, w], sp[Work.VT, w] = f[7], f[8]


_SPREAD_INPUTS = tuple(int(q) for q in (Work.COMMAND, Work.COS, Work.SIN, Work.LIMIT, Work.ROLL,
                                        Work.SLIP_LIMIT, Work.HALF_LIMIT, Work.MU_FZ,
                                        Work.EXP_RATE))  # fmt: skip


@njit(**JIT_OPTIONS)
def _spread_inputs(nb, wheel, geom, spread):
    """For a block of fewer than SIMD_MIN rovers: each rover's per-wheel inputs of the
    control period (its commands, steering cosines and sines, load constants and wheel
    positions) wheel-major into its ``spread`` rows, SPREAD_LANES wheels a chunk; the lanes
    past its last wheel are copies of that wheel (their results are not read)."""
    nw = geom.shape[1]
    for b in range(nb):
        for c in range(spread.shape[1]):
            sp = spread[b, c]
            for k in range(SPREAD_LANES):
                src = min(c * SPREAD_LANES + k, nw - 1)
                for q in _SPREAD_INPUTS:
                    sp[q, k] = wheel[src, q, b]
                sp[N_WORK + Spread.WHEEL_X, k] = geom[Geom.WHEEL_X, src]
                sp[N_WORK + Spread.WHEEL_Y, k] = geom[Geom.WHEEL_Y, src]


@njit(**JIT_OPTIONS, inline="always")
def _store(wheel, w, b, f):
    """The results ``f`` of :func:`~rover_gym.physics.dynamics.lagged_wheel` into lane b of wheel
    w's chunk."""
    wheel[w, Work.BODY_X, b], wheel[w, Work.BODY_Y, b] = f[0], f[1]
    wheel[w, Work.SLIP_RATE, b], wheel[w, Work.MOTOR, b] = f[2], f[3]
    wheel[w, Work.DRIVE, b], wheel[w, Work.FY, b], wheel[w, Work.MZ, b] = f[4], f[5], f[6]
    wheel[w, Work.VL, b], wheel[w, Work.VT, b] = f[7], f[8]


@njit(**JIT_OPTIONS, inline="always")
def _accumulate(lane, b, body_x, body_y, moment, motor, drive, lat, l_speed, t_speed, wx, wy, r):
    """Add one wheel's forces (at (wx, wy); :func:`~rover_gym.physics.dynamics.lagged_wheel`'s
    results) to the sums of eq. 27 and of the three powers in lane b of ``lane``."""
    powers = wheel_powers(motor, drive, lat, moment, l_speed, t_speed, r)
    lane[Lane.ACC_X, b] += body_x
    lane[Lane.ACC_Y, b] += body_y
    lane[Lane.ACC_YAW, b] += yaw_moment(body_x, body_y, moment, wx, wy)
    lane[Lane.ACC_DRIVE, b] += powers[0]
    lane[Lane.ACC_ROLL, b] += powers[1]
    lane[Lane.ACC_SLIDE, b] += powers[2]


@njit(**JIT_OPTIONS, inline="always")
def _body(b, src, out, lane):
    """Lane b of the body derivatives (eqs. 16 and 27) and the powers, from the wheel sums
    in ``lane``."""
    sin_psi, cos_psi = sincos(src[2, b])
    rates = body_rates(
        sin_psi, cos_psi, src[3, b], src[4, b], src[5, b], lane[Lane.ACC_X, b],
        lane[Lane.ACC_Y, b], lane[Lane.ACC_YAW, b], lane[Lane.MASS, b], lane[Lane.INERTIA, b],
        lane[Lane.DOWN, b],
    )  # fmt: skip
    out[0, b], out[1, b], out[2, b], out[3, b], out[4, b], out[5, b] = rates
    n = out.shape[0]
    out[n - 3, b] = lane[Lane.ACC_DRIVE, b]
    out[n - 2, b] = lane[Lane.ACC_ROLL, b]
    out[n - 1, b] = -lane[Lane.ACC_SLIDE, b]


@njit(**JIT_OPTIONS)
def _path_errors(i, y, path_index, paths, cfg, icfg):
    """:func:`rover_gym.tasks.task_errors` of rover i (on a path: near its last segment)."""
    px, py, ph, _, n_points = paths
    return task_errors(
        icfg[ICfg.POINT_TURN] != 0, px[i], py[i], ph[i], n_points[i], cfg[Cfg.SPACING],
        y[i, 0], y[i, 1], y[i, 2], path_index[i], icfg[ICfg.BACK], icfg[ICfg.AHEAD],
    )  # fmt: skip


@njit(**JIT_OPTIONS, inline="always")
def _put(obs, i, j, x):
    """obs[i, j] = x as float32, NaN -> 0, clipped to [-10, 10]."""
    obs[i, j] = np.float32(clip(0.0 if math.isnan(x) else x, -10.0, 10.0))


@njit(**JIT_OPTIONS)
def _observe_one(i, y, rover, prev_action, control_angles, pk, length, cfg, codes, scales,
                 lookahead, cross, err, progress, obs):  # fmt: skip
    """Observation row i, element by element as the observation layout's tables say
    (:class:`.layout.ObservationLayout`: the source of each element, its argument, factor
    and divisor), float32, NaN -> 0, clipped to [-10, 10]."""
    v_ref = rover[i, Rover.TARGET_SPEED]
    u, v, r, psi = y[i, 3], y[i, 4], y[i, 5], y[i, 2]
    sin_slope = math.sin(rover[i, Rover.SLOPE])
    for k in range(codes.shape[1]):
        source, arg = codes[ObsCode.SOURCE, k], codes[ObsCode.ARG, k]
        if source == ObsSource.U:
            x = u
        elif source == ObsSource.V:
            x = v
        elif source == ObsSource.R:
            x = r
        elif source == ObsSource.CROSS_TRACK:
            x = cross
        elif source == ObsSource.HEADING_ERROR:
            x = err
        elif source == ObsSource.SPEED_ERROR:
            x = math.hypot(u, v) - v_ref * cfg[Cfg.SPEED_TARGET]
        elif source == ObsSource.CURVATURE:
            x = curvature_at(pk[i], cfg[Cfg.SPACING], length, progress + lookahead[arg])
        elif source == ObsSource.GRAVITY_X:
            x = -sin_slope * math.sin(psi)
        elif source == ObsSource.GRAVITY_Y:
            x = -sin_slope * math.cos(psi)
        elif source == ObsSource.PREV_ACTION:
            x = prev_action[i, arg]
        elif source == ObsSource.CONTROL_ANGLE:
            x = control_angles[i, arg]
        else:  # ObsSource.TARGET_SPEED
            x = v_ref
        divisor = v_ref if codes[ObsCode.BY_SPEED, k] != 0 else scales[ObsScale.DIVISOR, k]
        _put(obs, i, k, x * scales[ObsScale.FACTOR, k] / divisor)


@njit(**JIT_OPTIONS)
def _prepare(i, b, action, state, model, wheel, lane, ys, act):
    """Lane b of a block <- rover i: its commands (eq. 44 for slip, eq. 6 for Ackermann,
    with the steering rate limit), the per-wheel quantities held over the control period
    and its state."""
    y, control_angles = state[0], state[2]
    rover, flat_loads, geom, cfg, icfg = model[0], model[1], model[2], model[3], model[4]
    nw = flat_loads.shape[1]
    n_act = action.shape[1]
    mode = icfg[ICfg.MODE]
    rov = rover[i]
    for a in range(n_act):
        act[a, b] = clip(action[i, a], -1.0, 1.0)
    drive_cmd = act[0, b] * cfg[Cfg.MAX_DRIVE]
    for w in range(nw):
        wheel[w, Work.STEER, b] = 0.0
        wheel[w, Work.COS, b] = 1.0
        wheel[w, Work.SIN, b] = 0.0
    if mode == Mode.SLIP:
        diff = act[1, b] * cfg[Cfg.MAX_DIFF]
        for w in range(nw):
            wheel[w, Work.COMMAND, b] = slip_wheel_force(drive_cmd, diff, geom[Geom.SIDE, w])
    else:
        for w in range(nw):
            wheel[w, Work.COMMAND, b] = drive_cmd
        if mode == Mode.TWO_ANGLE:
            t0, t1 = act[1, b] * cfg[Cfg.MAX_STEER], act[2, b] * cfg[Cfg.MAX_STEER]
        elif mode == Mode.FRONT:
            t0, t1 = act[1, b] * cfg[Cfg.MAX_STEER], 0.0 * cfg[Cfg.MAX_STEER]
        else:  # minimum-radius law, eq. 34: delta_n = -delta_1
            t0, t1 = act[1, b] * cfg[Cfg.MAX_STEER], -act[1, b] * cfg[Cfg.MAX_STEER]
        limit = cfg[Cfg.STEER_RATE_LIMIT]
        if limit >= 0.0:
            t0 = control_angles[i, 0] + clip(t0 - control_angles[i, 0], -limit, limit)
            t1 = control_angles[i, 1] + clip(t1 - control_angles[i, 1], -limit, limit)
        control_angles[i, 0] = t0
        control_angles[i, 1] = t1
        tan1, tann = math.tan(t0), math.tan(t1)
        for w in range(nw):
            angle = ackermann_angle(geom[Geom.WHEEL_X, w], geom[Geom.WHEEL_Y, w],
                                    cfg[Cfg.A_DIST], cfg[Cfg.B_DIST], cfg[Cfg.WHEELBASE],
                                    tan1, tann)  # fmt: skip
            if mode == Mode.FRONT:
                angle = angle * geom[Geom.FRONT, w]
            wheel[w, Work.STEER, b] = angle
            wheel[w, Work.COS, b] = math.cos(angle)
            wheel[w, Work.SIN, b] = math.sin(angle)
    # what the loads fix over the period (hoisted out of the RK4 stages: the same values)
    cos_slope = math.cos(rov[Rover.SLOPE])
    lane[Lane.MASS, b] = rov[Rover.MASS]
    lane[Lane.INERTIA, b] = rov[Rover.YAW_INERTIA]
    lane[Lane.DAMPING, b] = rov[Rover.LAG_DAMPING]
    lane[Lane.DOWN, b] = rov[Rover.MASS] * rov[Rover.GRAVITY] * math.sin(rov[Rover.SLOPE])
    for w in range(nw):
        fz = flat_loads[i, w] * cos_slope
        wheel[w, Work.FZ, b] = fz
        (
            wheel[w, Work.LIMIT, b],
            wheel[w, Work.ROLL, b],
            wheel[w, Work.SLIP_LIMIT, b],
            wheel[w, Work.HALF_LIMIT, b],
            wheel[w, Work.MU_FZ, b],
            wheel[w, Work.EXP_RATE, b],
        ) = wheel_constants(fz, rov[Rover.MU_Y], rov[Rover.MU_X], rov[Rover.STIFFNESS],
                            cfg[Cfg.ROLLING])  # fmt: skip
    for j in range(y.shape[1]):
        ys[0, j, b] = y[i, j]
        ys[1, j, b] = y[i, j]


@njit(**JIT_OPTIONS)
def _finish(i, b, state, model, paths, out, wheel, ys, act, unstable, wheel_info):
    """Rover i from lane b after its control period: path errors, reward, episode end and
    info (the per-wheel outputs only with ``wheel_info``); returns (path length, cross-track
    error, heading error, progress)."""
    y, prev_action, control_angles, steps, path_index, progress = state
    rover, cfg, icfg = model[0], model[3], model[4]
    n_points = paths[4]
    obs, flags, wheel_out, scalar_out = out
    nw = wheel.shape[0]
    dim = y.shape[1]
    n_act = act.shape[0]
    rov = rover[i]
    cur = y[i]
    seg, prog, cross, err, _ = _path_errors(i, y, path_index, paths, cfg, icfg)
    delta_progress = prog - progress[i]
    path_index[i] = seg
    progress[i] = prog
    steps[i] += 1
    speed = math.hypot(cur[3], cur[4])
    v_ref = rov[Rover.TARGET_SPEED]
    turn = icfg[ICfg.POINT_TURN] != 0
    if turn:  # progress in rad at the reference yaw rate: the farthest wheel at v_ref
        progress_rate = delta_progress / (v_ref * cfg[Cfg.TURN_RATE] * cfg[Cfg.CONTROL_DT])
    else:
        progress_rate = delta_progress / (v_ref * cfg[Cfg.CONTROL_DT])
    speed_error = (speed - v_ref * cfg[Cfg.SPEED_TARGET]) / v_ref
    effort = 0.0
    change = 0.0
    for a in range(n_act):
        effort += act[a, b] * act[a, b]
        d = act[a, b] - prev_action[i, a]
        change += d * d
        prev_action[i, a] = act[a, b]
    terms = reward_terms_one(
        cfg[Cfg.W_PROGRESS], cfg[Cfg.W_CROSS_TRACK], cfg[Cfg.W_HEADING], cfg[Cfg.W_SPEED],
        cfg[Cfg.W_CONTROL_EFFORT], cfg[Cfg.W_CONTROL_RATE],
        progress_rate, cross / cfg[Cfg.MAX_CROSS_TRACK], err, speed_error, effort / n_act,
        change / n_act,
    )  # fmt: skip
    total = 0.0
    for t in range(N_TERMS):
        value = 0.0 if unstable else terms[t]
        scalar_out[t, i] = value
        total += value
    scalar_out[ScalarOut.REWARD, i] = total
    if turn:
        length = 0.0
        success = turn_done(err, speed, cur[5], cfg[Cfg.TURN_TOLERANCE])
    else:
        length = (n_points[i] - 1) * cfg[Cfg.SPACING]
        success = prog >= length - 0.5 * cfg[Cfg.SPACING]
    terminated = abs(cross) > cfg[Cfg.MAX_CROSS_TRACK] or success or unstable
    flags[Flag.TERMINATED, i] = terminated
    flags[Flag.TRUNCATED, i] = (
        icfg[ICfg.MAX_STEPS] >= 0 and steps[i] >= icfg[ICfg.MAX_STEPS] and not terminated
    )
    flags[Flag.SUCCESS, i] = success
    flags[Flag.SIM_UNSTABLE, i] = unstable
    # ---- info quantities
    dt = cfg[Cfg.CONTROL_DT]
    y0 = ys[0]
    scalar_out[ScalarOut.DRIVE_POWER, i] = (cur[dim - 3] - y0[dim - 3, b]) / dt
    scalar_out[ScalarOut.ROLLING_POWER, i] = (cur[dim - 2] - y0[dim - 2, b]) / dt
    scalar_out[ScalarOut.SLIDING_POWER, i] = (cur[dim - 1] - y0[dim - 1, b]) / dt
    scalar_out[ScalarOut.CROSS_TRACK, i] = cross
    scalar_out[ScalarOut.HEADING_ERROR, i] = err
    scalar_out[ScalarOut.SPEED, i] = speed
    scalar_out[ScalarOut.PROGRESS, i] = prog
    scalar_out[ScalarOut.DRIVE_ENERGY, i] = cur[dim - 3]
    scalar_out[ScalarOut.ROLLING_ENERGY, i] = cur[dim - 2]
    scalar_out[ScalarOut.SLIDING_ENERGY, i] = cur[dim - 1]
    scalar_out[ScalarOut.PATH_LENGTH, i] = length
    scalar_out[ScalarOut.SLOPE, i] = rov[Rover.SLOPE]
    for w in range(nw if wheel_info else 0):
        fz, drive, fy = wheel[w, Work.FZ, b], wheel[w, Work.DRIVE, b], wheel[w, Work.FY, b]
        wheel_out[WheelOut.WHEEL_SLIP_ANGLE, i, w] = math.atan(cur[6 + w])
        wheel_out[WheelOut.WHEEL_STEER, i, w] = wheel[w, Work.STEER, b]
        wheel_out[WheelOut.WHEEL_FX, i, w] = drive
        wheel_out[WheelOut.WHEEL_MOTOR_FORCE, i, w] = wheel[w, Work.MOTOR, b]
        wheel_out[WheelOut.WHEEL_FY, i, w] = fy
        wheel_out[WheelOut.WHEEL_MZ, i, w] = wheel[w, Work.MZ, b]
        wheel_out[WheelOut.WHEEL_FZ, i, w] = fz
        wheel_out[WheelOut.FRICTION_UTILISATION, i, w] = friction_utilisation(
            drive, fy, wheel[w, Work.LIMIT, b], wheel[w, Work.MU_FZ, b]
        )
    return length, cross, err, prog


@njit(**JIT_OPTIONS)
def substeps_of(u, v, r, geom, cfg, icfg):
    """The RK4 substeps of a rover's control period from its body velocities at the start:
    ``substeps``, or more where the tire lag's stability asks for them, the fewest n with
    w (control_dt / n) / sigma <= :data:`.layout.LAG_STEP` for w the contact speed
    |(u - r y, v + r x)| of its fastest wheel (at most ``max_substeps``)."""
    fastest = 0.0
    for w in range(geom.shape[1]):
        speed = math.hypot(u - r * geom[Geom.WHEEL_Y, w], v + r * geom[Geom.WHEEL_X, w])
        fastest = max(fastest, speed)
    needed = fastest * cfg[Cfg.CONTROL_DT] / (LAG_STEP * cfg[Cfg.SIGMA])
    base, most = icfg[ICfg.SUBSTEPS], icfg[ICfg.MAX_SUBSTEPS]
    if not needed <= base:  # NaN too
        return most if not needed < most else max(base, int(math.ceil(needed)))
    return base


@njit(**JIT_OPTIONS)
def _lag_weights(nb, cur, wheel, etd, geom, cfg, icfg, h):
    """``etd`` (N_ETD, 2n, BLOCK) <- the exponential RK4's linear part of each slip at the
    substep's start ``cur`` (:func:`~rover_gym.physics.dynamics.lag_rate` of the wheel's
    speed) and its weights for the lane's substep ``h``
    (:func:`~rover_gym.physics.integrators.etd_weights`)."""
    sigma = cfg[Cfg.SIGMA]
    steered = icfg[ICfg.MODE] != Mode.SLIP
    for w in range(etd.shape[1]):
        wx, wy = geom[Geom.WHEEL_X, w], geom[Geom.WHEEL_Y, w]
        for b in range(nb):
            l_speed = contact_velocity(cur[3, b], cur[4, b], cur[5, b], wx, wy,
                                       wheel[w, Work.COS, b], wheel[w, Work.SIN, b],
                                       steered)[0]  # fmt: skip
            lam = lag_rate(l_speed, sigma)
            half, full, p, b1, b2, b4 = etd_weights(lam * h[b], h[b])
            etd[Etd.LAM, w, b], etd[Etd.HALF, w, b], etd[Etd.FULL, w, b] = lam, half, full
            etd[Etd.P, w, b], etd[Etd.B1, w, b] = p, b1
            etd[Etd.B2, w, b], etd[Etd.B4, w, b] = b2, b4


@njit(**JIT_OPTIONS)
def _etd_stage(stage, after, nb, cur, tmp, ks, etd, first, counts, substep):
    """The exponential RK4 (:func:`~rover_gym.physics.integrators.etdrk4_step`) on the slips, rows
    6 .. 6 + 2n - 1, around RK4's combination of ``stage`` of a substep. Before it
    (``after`` False): the stage's derivatives become N = k - lam y of the stage's input,
    and at stage 3 tmp <- the slips at the substep's end. After it: tmp <- the next stage's
    input in place of RK4's (a, b, c; a is kept in ``first``), or at stage 3 cur <- the
    slips at the substep's end for the lanes still stepping. A slip whose rate lam is 0 (a
    wheel at rest) keeps RK4's values, as ``etdrk4_step`` does. Called out of line, so that
    the RK4 loops of :func:`_step_block` compile as they do without it."""
    ne = etd.shape[1]
    k = ks[stage]
    if not after:
        src = cur if stage == 0 else tmp
        for w in range(ne):
            for b in range(nb):
                k[6 + w, b] = k[6 + w, b] - etd[Etd.LAM, w, b] * src[6 + w, b]
        if stage == 3:
            for w in range(ne):
                j = 6 + w
                for b in range(nb):
                    tmp[j, b] = etd_update(
                        etd[Etd.FULL, w, b], cur[j, b], etd[Etd.B1, w, b], etd[Etd.B2, w, b],
                        etd[Etd.B4, w, b], ks[0, j, b], ks[1, j, b], ks[2, j, b], ks[3, j, b],
                    )  # fmt: skip
        return
    for w in range(ne):
        j = 6 + w
        for b in range(nb):
            if etd[Etd.LAM, w, b] == 0.0:
                continue
            if stage == 3:
                if substep < counts[b]:
                    cur[j, b] = tmp[j, b]
            elif stage == 2:
                tmp[j, b] = etd_third_stage(etd[Etd.HALF, w, b], first[w, b], etd[Etd.P, w, b],
                                            k[j, b], ks[0, j, b])  # fmt: skip
            else:
                tmp[j, b] = etd_stage(etd[Etd.HALF, w, b], cur[j, b], etd[Etd.P, w, b], k[j, b])
                if stage == 0:
                    first[w, b] = tmp[j, b]


@njit(**JIT_OPTIONS)
def _end_of_period(nb, i0, y, cur, y0, unstable, cfg, dim):
    """After the last substep: flush tiny state entries to 0, flag unstable rovers (speeds
    past 10 x the wheel-speed limit, yaw rate past 20 rad/s, or non-finite) and give them
    back their state at the start of the period, and store the states in ``y``."""
    bound = 10.0 * cfg[Cfg.MAX_WHEEL_SPEED]
    for b in range(nb):
        for j in range(dim):
            if abs(cur[j, b]) < FLUSH_BELOW:
                cur[j, b] = 0.0
        bad = abs(cur[3, b]) > bound or abs(cur[4, b]) > bound or abs(cur[5, b]) > 20.0
        for j in range(dim):
            if not math.isfinite(cur[j, b]):
                bad = True
        if bad:
            cur[:, b] = y0[:, b]  # keep the last finite state for the observation
        unstable[b] = bad
        y[i0 + b] = cur[:, b]


@njit(**JIT_OPTIONS)
def _step_block(i0, action, state, model, paths, out, env_outputs):
    """Advance rovers i0 .. i0 + BLOCK - 1 (those that exist) one control period. The RK4
    substeps run on all the block's rovers at once (SIMD lanes from SIMD_MIN rovers on).
    ``env_outputs``: also evaluate the forces at the period's end, write the per-wheel
    outputs and the observations (the rollouts, which return none of them, skip all
    three)."""
    y = state[0]
    rover, flat_loads, geom, cfg, icfg, lookahead, codes, scales = model
    nw = flat_loads.shape[1]
    dim = y.shape[1]
    n_act = action.shape[1]
    nb = min(BLOCK, y.shape[0] - i0)
    # scratch with the rover index last; allocated here, not carved out of one buffer with
    # reshape (an opaque call): LLVM must see the constant inner dimensions to vectorise
    wheel = np.empty((nw, N_WORK, BLOCK))
    ys = np.empty((7, dim, BLOCK))
    lane = np.empty((N_LANE, BLOCK))
    act = np.empty((n_act, BLOCK))
    y0, cur, ks, tmp = ys[0], ys[1], ys[2:6], ys[6]
    # ---- RK4 substeps (integrators.rk4_step; with integrator="etdrk4" the slips by
    # integrators.etdrk4_step, below), all lanes at once; each lane its own
    # number of substeps (substeps_of) and their length h: (h / 2, h, h / 6) in ``weights``
    weights = np.empty((3, BLOCK))
    counts = np.empty(BLOCK, dtype=np.int64)
    most = 0
    for b in range(nb):
        _prepare(i0 + b, b, action, state, model, wheel, lane, ys, act)
        n = substeps_of(cur[3, b], cur[4, b], cur[5, b], geom, cfg, icfg)
        h = cfg[Cfg.SUBSTEP] if n == icfg[ICfg.SUBSTEPS] else cfg[Cfg.CONTROL_DT] / n
        weights[0, b], weights[1, b], weights[2, b] = 0.5 * h, h, h / 6.0
        counts[b] = n
        most = max(most, n)
    # a block too small for SIMD lanes over its rovers takes each rover's wheels as lanes
    # (chunks of SPREAD_LANES wheels, constant inner dimensions: LLVM vectorises the loop
    # over a chunk's lanes only when it sees them)
    chunks = (nw + SPREAD_LANES - 1) // SPREAD_LANES
    spread = np.empty((nb if nb < SIMD_MIN else 0, chunks, N_WORK + N_SPREAD, SPREAD_LANES))
    _spread_inputs(spread.shape[0], wheel, geom, spread)
    # one evaluation site for the 4 stages of every substep and the forces at the end (each
    # inlined copy of _rhs costs seconds of compilation); a lane with fewer substeps than
    # the block's most keeps its state through the block's last ones
    n_stages = 4 * most
    # the exponential RK4 (integrators.etdrk4_step) on the slips, rows 6 .. 6 + ne - 1 (none
    # with RK4): their linear part and weights per substep, and its first stage; the stage
    # derivatives k of those rows hold N = k - lam y from their evaluation on
    ne = nw if icfg[ICfg.INTEGRATOR] == Integrator.ETDRK4 else 0
    etd = np.empty((N_ETD, ne, BLOCK))
    first = np.empty((ne, BLOCK))
    unstable = np.zeros(BLOCK, dtype=np.bool_)
    for e in range(n_stages + 1):
        stage = e % 4
        if e == n_stages:
            _end_of_period(nb, i0, y, cur, y0, unstable, cfg, dim)
            if not env_outputs:
                break
        if ne and stage == 0 and e < n_stages:
            _lag_weights(nb, cur, wheel, etd, geom, cfg, icfg, weights[1])
        k = ks[stage]
        _rhs(nb, cur if stage == 0 else tmp, k, wheel, lane, spread, geom, cfg, icfg, e == n_stages)
        if e == n_stages:
            break
        if ne:  # the slips' N = k - lam y (at stage 3 also their step, into tmp)
            _etd_stage(stage, False, nb, cur, tmp, ks, etd, first, counts, e // 4)
        if stage < 3:
            weight = weights[1] if stage == 2 else weights[0]
            for j in range(dim):
                for b in range(nb):
                    tmp[j, b] = rk4_stage(cur[j, b], weight[b], k[j, b])
        else:
            sixth = weights[2]
            substep = e // 4
            for j in range(dim):
                for b in range(nb):
                    new = rk4_update(cur[j, b], sixth[b], ks[0, j, b], ks[1, j, b],
                                     ks[2, j, b], ks[3, j, b])  # fmt: skip
                    cur[j, b] = new if substep < counts[b] else cur[j, b]
        if ne:  # the slips' next stage input in place of RK4's (at stage 3 their step)
            _etd_stage(stage, True, nb, cur, tmp, ks, etd, first, counts, e // 4)
    for b in range(nb):
        i = i0 + b
        length, cross, err, prog = _finish(
            i, b, state, model, paths, out, wheel, ys, act, unstable[b], env_outputs
        )
        if not env_outputs:
            continue
        _observe_one(
            i, y, rover, state[1], state[2], paths[3], length, cfg, codes, scales,
            lookahead, cross, err, prog, out[0],
        )  # fmt: skip


@njit(**JIT_OPTIONS)
def first_nonfinite(action):
    """Flat index of the first non-finite action, or -1."""
    flat = action.ravel()
    for j in range(flat.shape[0]):
        if not math.isfinite(flat[j]):
            return j
    return -1


@njit(**JIT_OPTIONS)
def step_serial(action, state, model, paths, out):
    """Step N rovers one after the other (see the module docstring). Returns -1, or the
    flat index of the first non-finite action, in which case nothing was changed.

    ``state`` = (y, prev_action, control_angles, steps, path_index, progress), updated in
    place; ``model`` = (rover table, flat loads, geometry, cfg floats, cfg ints, look-ahead
    distances, observation codes and scales); ``paths`` = (x, y, heading, curvature,
    n_points); ``out`` = (obs, flags, per-wheel outputs, per-rover outputs), written
    (layouts in :mod:`.layout`)."""
    bad = first_nonfinite(action)
    if bad >= 0:
        return bad
    for blk in range((state[0].shape[0] + BLOCK - 1) // BLOCK):
        _step_block(blk * BLOCK, action, state, model, paths, out, True)
    return -1


@njit(**JIT_OPTIONS, parallel=True)
def step_parallel(action, state, model, paths, out):
    """:func:`step_serial` with the rovers spread over numba's threads (batches of
    ``PARALLEL_MIN_ENVS`` rovers or more: a parallel launch has a fixed cost that smaller
    batches do not repay)."""
    bad = first_nonfinite(action)
    if bad >= 0:
        return bad
    for blk in prange((state[0].shape[0] + BLOCK - 1) // BLOCK):
        _step_block(blk * BLOCK, action, state, model, paths, out, True)
    return -1


@njit(**JIT_OPTIONS, parallel=True)
def rollout(actions, gains, errors, pending, state, model, paths, out, applied, values, ends,
            states):  # fmt: skip
    """Step K rovers through K action sequences ``actions`` (K, H, A), the whole horizon in
    one compiled call: the blocks of rovers run in parallel threads, each through all H
    steps (:func:`_step_block`, the env's own step), so a block's scratch stays in cache
    and there is one parallel launch per call instead of one per step.

    With ``gains`` (A, 2) (an empty (0, 2) array: no feedback) the action given at step t is
    ``clip(actions[:, t] - (gains[:, 0] e + gains[:, 1] e_psi), -1, 1)`` with each rover's
    cross-track and heading errors before the step (``errors`` (2,) before the first, then
    those the step returned). The action given goes through the delay queue ``pending``
    (K, D, A) as :meth:`~rover_gym.envs.core.RoverCore.step_batch` puts it (the one given D
    steps ago is applied); no noise. Writes the actions given into ``applied`` (K, H, A),
    per step the reward, cross-track and heading errors, speed and progress into ``values``
    (5, K, H), "ended at or before this step" and "succeeded at or before it" into ``ends``
    (2, K, H), and, unless ``states`` has length 0 along its second axis, ``[X, Y, psi, u,
    v, r]`` after each step into ``states`` (K, H, 6). ``out`` are the step's outputs for K
    rovers (scratch here; the observations and per-wheel outputs are not written, nor the
    forces at each period's end evaluated). Actions, gains and errors must be finite."""
    y = state[0]
    k, h, n_act = actions.shape
    delay = pending.shape[1]
    closed = gains.shape[0] > 0
    record = states.shape[1] > 0
    step_action = np.empty((k, n_act))
    flags, scalar = out[1], out[3]
    for blk in prange((k + BLOCK - 1) // BLOCK):
        i0 = blk * BLOCK
        nb = min(BLOCK, k - i0)
        err = np.empty((BLOCK, 2))
        ended = np.zeros(BLOCK, dtype=np.bool_)
        won = np.zeros(BLOCK, dtype=np.bool_)
        for b in range(nb):
            err[b, 0], err[b, 1] = errors[0], errors[1]
        for t in range(h):
            for b in range(nb):
                i = i0 + b
                for a in range(n_act):
                    given = actions[i, t, a]
                    if closed:
                        given = clip(given - (gains[a, 0] * err[b, 0] + gains[a, 1] * err[b, 1]),
                                     -1.0, 1.0)  # fmt: skip
                    applied[i, t, a] = given
                    if delay > 0:
                        step_action[i, a] = pending[i, 0, a]
                        for d in range(delay - 1):
                            pending[i, d, a] = pending[i, d + 1, a]
                        pending[i, delay - 1, a] = given
                    else:
                        step_action[i, a] = given
            _step_block(i0, step_action, state, model, paths, out, False)
            for b in range(nb):
                i = i0 + b
                err[b, 0] = scalar[ScalarOut.CROSS_TRACK, i]
                err[b, 1] = scalar[ScalarOut.HEADING_ERROR, i]
                values[0, i, t] = scalar[ScalarOut.REWARD, i]
                values[1, i, t] = err[b, 0]
                values[2, i, t] = err[b, 1]
                values[3, i, t] = scalar[ScalarOut.SPEED, i]
                values[4, i, t] = scalar[ScalarOut.PROGRESS, i]
                won[b] = won[b] or (flags[Flag.SUCCESS, i] and not ended[b])
                ended[b] = ended[b] or flags[Flag.TERMINATED, i]
                ends[0, i, t] = ended[b]
                ends[1, i, t] = won[b]
                if record:
                    for j in range(6):
                        states[i, t, j] = y[i, j]


@njit(**JIT_OPTIONS)
def _reset_block(i0, state, model, paths, out, resets):
    """After the step of rovers i0 .. i0 + BLOCK - 1: new episodes for those ``resets``
    names (see :func:`step_reset_serial`), each drawn from its own Generator and started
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


@njit(**JIT_OPTIONS)
def step_reset_serial(action, state, model, paths, out, resets):
    """:func:`step_serial` with the resets in the same call, rovers one block after the
    other. ``resets`` = (before (N,) bool, at_end (bool), rngs (typed list of the rovers'
    Generators), the draw configuration (:data:`.layout.Draw`), the pending actions
    (N, D, A), terminal_obs (N, obs_dim), terminal_state (N, 6)):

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
    bad = first_nonfinite(action)
    if bad >= 0:
        return bad
    for blk in range((state[0].shape[0] + BLOCK - 1) // BLOCK):
        _step_block(blk * BLOCK, action, state, model, paths, out, True)
        _reset_block(blk * BLOCK, state, model, paths, out, resets)
    return -1


@njit(**JIT_OPTIONS, parallel=True)
def step_reset_parallel(action, state, model, paths, out, resets):
    """:func:`step_reset_serial` with the blocks spread over numba's threads."""
    bad = first_nonfinite(action)
    if bad >= 0:
        return bad
    for blk in prange((state[0].shape[0] + BLOCK - 1) // BLOCK):
        _step_block(blk * BLOCK, action, state, model, paths, out, True)
        _reset_block(blk * BLOCK, state, model, paths, out, resets)
    return -1


@njit(**JIT_OPTIONS)
def observe_rows(rows, state, model, paths, obs):
    """Observation of the given rows (after a reset), from their path errors at the hint."""
    for i in rows:
        _observe_start(i, state, model, paths, obs)


@njit(**JIT_OPTIONS)
def _observe_start(i, state, model, paths, obs):
    """Observation row i from rover i's path errors at its hint (an episode's start)."""
    y, prev_action, control_angles, steps, path_index, progress = state
    rover, flat_loads, geom, cfg, icfg, lookahead, codes, scales = model
    pk, n_points = paths[3], paths[4]
    _, prog, cross, err, _ = _path_errors(i, y, path_index, paths, cfg, icfg)
    length = (n_points[i] - 1) * cfg[Cfg.SPACING]
    _observe_one(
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
    offsets, the target speed. Writes the slope and target speed into row i of ``table``
    and the drawn values into ``out`` (:data:`.layout.Drawn`)."""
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
    progress on it."""
    y, prev_action, control_angles, steps, path_index, progress = state
    rover, flat_loads, geom, cfg, icfg, lookahead, codes, scales = model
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
    seg, prog, _, _, _ = _path_errors(i, y, path_index, paths, cfg, icfg)
    path_index[i], progress[i] = seg, prog


@njit(**JIT_OPTIONS, parallel=True)
def reset_rows(rows, rngs, draw, state, pending, model, paths):
    """New episodes for the given rows, each from its own Generator ``rngs[i]`` (a typed
    list): :func:`draw_episode` then :func:`start_episode`, the same functions the Python
    reset of one rover calls, so a vector env and N single envs draw the same episodes.
    The rows run in parallel threads: each touches only its own rows of the arrays and its
    own Generator."""
    table, cfg = model[0], model[3]
    for k in prange(rows.shape[0]):
        i = rows[k]
        drawn = np.empty(N_DRAWN)
        draw_episode(rngs[i], i, draw, table, paths, cfg[Cfg.SPACING], drawn)
        start_episode(i, drawn, np.full(6, np.nan), state, pending, model, paths)


@njit(cache=True)
def _compiled_fingerprint():
    return _jit.FINGERPRINT


_jit.check_cache(globals(), _compiled_fingerprint)
