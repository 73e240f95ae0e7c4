"""Compiled step kernel of :class:`~rover_gym.envs.core.RoverCore` (numba, cached on disk).

One call advances N rovers one control period and computes everything the environments
return: drive commands (eq. 44 or eq. 6), ``substeps`` RK4 steps of eq. 27 with the tire
lag and drive limits, the path errors, the reward terms, the observation and the info
quantities. It is the same arithmetic as the numpy reference path of ``RoverCore``
(``backend="numpy"``), written so that one rover costs microseconds instead of the ~80 us
per RK4 stage of numpy's small-array calls; the tests hold the two equal step by step. The
only reordering is the hoisting of quantities that are constant over a control period out
of the RK4 stages (cos/sin of the steering angles, the normal loads, the slip limit), which
gives identical values.

Rovers go through in blocks of up to BLOCK: the per-rover work (commands, path errors,
reward, observation, info) one by one, the RK4 stages for the whole block at once with the
rover index innermost, so that from SIMD_MIN rovers on LLVM compiles the wheel-force loops
to SIMD code. For that the elementary functions are :mod:`._vmath`'s (the C library's
cannot be vectorised), on every path, so a rover gets bitwise the same trajectory alone or
in any block, and N single environments equal a vector environment of N.

All functions use numpy's error model (a division by zero gives inf or NaN, as in the
numpy path, instead of raising; it also lets LLVM drop the zero checks: 1.7x faster).
Everything here is private to the core; numba is imported only when a core asks for this
backend, and compiled functions are cached in ``__pycache__`` so later imports are fast.
"""

from __future__ import annotations

import inspect
import math
import os
import zlib

import numba
import numpy as np
from numba import njit, prange

from ..dynamics import SLIP_SATURATION
from . import _vmath, layout
from .layout import (
    BLOCK,
    FLUSH_BELOW,
    N_ACC,
    REWARD_COLUMNS,
    SIMD_MIN,
    Cfg,
    Flag,
    Geom,
    ICfg,
    Lane,
    Mode,
    Rover,
    ScalarOut,
    WheelOut,
    Work,
)

N_LANE = len(Lane)
N_WORK = len(Work)
N_TERMS = len(REWARD_COLUMNS)  # the reward terms are the first rows of ScalarOut

_PI = math.pi

# Environments are forked by AsyncVectorEnv and SB3's SubprocVecEnv, and numba's GNU OpenMP
# layer (picked by default where torch ships libgomp) aborts a forked child: ask for a
# fork-safe layer (TBB if installed, else numba's own workqueue) unless the user chose one.
if "NUMBA_THREADING_LAYER" not in os.environ:
    numba.config.THREADING_LAYER = "forksafe"


@njit(cache=True, error_model="numpy", inline="always")
def _sign(x):
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return x  # 0 (or NaN) like np.sign


@njit(cache=True, error_model="numpy", inline="always")
def _clip(x, lo, hi):
    # np.minimum(np.maximum(x, lo), hi), NaN-propagating like numpy
    if x < lo:
        x = lo
    if x > hi:
        x = hi
    return x


@njit(cache=True, error_model="numpy", inline="always")
def _inputs(wheel, w, b):
    """The inputs of :func:`_wheel` from lane b of wheel w's chunk: cos and sin of its
    steering angle, drive command, friction limit, rolling force, slip limit and half of
    it, mu F_z and the exponential tire law's rate."""
    return (
        wheel[w, Work.COS, b],
        wheel[w, Work.SIN, b],
        wheel[w, Work.COMMAND, b],
        wheel[w, Work.LIMIT, b],
        wheel[w, Work.ROLL, b],
        wheel[w, Work.SLIP_LIMIT, b],
        wheel[w, Work.HALF_LIMIT, b],
        wheel[w, Work.MU_FZ, b],
        wheel[w, Work.EXP_RATE, b],
    )


@njit(cache=True, error_model="numpy", inline="always")
def _wheel(u, v, r, slip, inp, wx, wy, damping, par, slip_mode, interaction):
    """Forces of one wheel at body speeds (u, v, r) and transient slip ``slip``, with its
    inputs ``inp`` (see :func:`_inputs`); returns (body x force, body y force, slip rate,
    motor force, drive force, lateral force, aligning moment, longitudinal and transverse
    wheel speeds). The elementary functions are :mod:`._vmath`'s on every path, so a rover
    gets bitwise the same forces alone or in a SIMD block. ``par`` holds the configuration
    (see :func:`_rhs`). Everything comes in as values: with the wheel's chunk passed in as
    an array instead, the loop over the rovers did not vectorise (measured 45 instead of 19
    ns per wheel evaluation)."""
    sigma, vmax, power, rolling, roll_scale, m0, c1 = par
    c, s, command, limit, c_roll, slip_limit, half_limit, mu_fz, exp_rate = inp
    vx = u - r * wy  # eq. 1
    vy = v + r * wx
    if slip_mode:
        l_speed, t_speed = vx, vy
    else:
        l_speed = vx * c + vy * s  # eq. 2
        t_speed = vy * c - vx * s
    # drive limits: friction, motor power, wheel-speed taper, rolling resistance
    force = _clip(command, -limit, limit)
    abs_vl = abs(l_speed)
    power_cap = power / max(abs_vl, 1e-9)
    taper = _clip((1.1 * vmax - abs_vl) / (0.1 * vmax), 0.0, 1.0)
    capped = _sign(force) * min(abs(force), power_cap) * taper
    m_force = capped if force * l_speed > 0.0 else force
    if rolling == 0.0:
        d_force = m_force
    else:
        x = l_speed / roll_scale
        roll = c_roll * _vmath.tanh(x)
        d_force = _clip(m_force - roll, -limit, limit)
    # tire lag: sigma ds/dt = v_t - |v_l| s, fading out past the slip limit
    rate = (t_speed - abs_vl * slip) / sigma
    x = _clip((abs(slip) - slip_limit) / half_limit, 0.0, 1.0)
    fade = 1.0 - x * x
    if slip * rate > 0.0:
        rate = rate * (fade * fade)
    damping_force = -damping * sigma * rate
    # exponential tire law (section 5.1.1) at alpha' = atan(s), friction ellipse (5.1.4)
    alpha = _vmath.atan(slip)
    abs_alpha = abs(alpha)
    x = abs_alpha * exp_rate
    nss = _sign(alpha) * _vmath.expm1(x)
    lat = _clip(mu_fz * nss + damping_force, -mu_fz, mu_fz)
    if interaction:
        ratio = d_force / limit
        lat = lat * math.sqrt(max(1.0 - ratio * ratio, 0.0))
    x = -c1 * abs_alpha
    moment = (-m0 * nss) * _vmath.exp(x)
    # body-frame forces (eq. 27)
    if slip_mode:
        body_x, body_y = d_force, lat
    else:
        body_x = d_force * c - lat * s
        body_y = d_force * s + lat * c
    return body_x, body_y, rate, m_force, d_force, lat, moment, l_speed, t_speed


@njit(cache=True, error_model="numpy", inline="always")
def _rhs(nb, src, out, wheel, lane, geom, cfg, icfg):
    """d/dt of the states of the nb rovers of a block, [X, Y, psi, u, v, r, s_1..s_2n,
    E_drive, E_roll, E_slide] x lanes (rover index last, so that the loops over the rovers
    compile to SIMD code from SIMD_MIN rovers on).

    ``wheel`` (2n, N_WORK, BLOCK) holds the per-wheel inputs (rows COMMAND, COS, SIN and
    the period constants LIMIT .. HALF_LIMIT of :data:`.layout.Work`) and receives the
    forces, speeds and slip rates of this evaluation (MOTOR .. BODY_Y); ``lane`` (N_LANE,
    BLOCK) the per-rover parameters (MASS .. DOWN of :data:`.layout.Lane`), and its rows
    ACC_* are scratch. Every array the SIMD loops touch has constant inner dimensions, so LLVM
    sees fixed offsets between them and needs few aliasing checks."""
    nw = geom.shape[1]
    simd = nb >= SIMD_MIN
    par = (cfg[Cfg.SIGMA], cfg[Cfg.MAX_WHEEL_SPEED], cfg[Cfg.MAX_POWER], cfg[Cfg.ROLLING],
           cfg[Cfg.ROLLING_SPEED_SCALE], cfg[Cfg.M0], cfg[Cfg.C1])  # fmt: skip
    slip_mode = icfg[ICfg.MODE] == Mode.SLIP
    interaction = icfg[ICfg.INTERACTION] != 0
    if simd:
        # wheel by wheel, all lanes at once; every result goes to the wheel's own chunk (a
        # second output array in these loops would make LLVM's aliasing checks fail and
        # the loop run scalar)
        for w in range(nw):
            wx, wy = geom[Geom.WHEEL_X, w], geom[Geom.WHEEL_Y, w]
            for b in range(nb):
                f = _wheel(src[3, b], src[4, b], src[5, b], src[6 + w, b], _inputs(wheel, w, b),
                           wx, wy, lane[Lane.DAMPING, b], par, slip_mode, interaction)  # fmt: skip
                _store(wheel, w, b, f)
        for q in range(N_ACC):
            for b in range(nb):
                lane[q, b] = 0.0
        for w in range(nw):
            wx, wy = geom[Geom.WHEEL_X, w], geom[Geom.WHEEL_Y, w]
            for b in range(nb):
                _accumulate(lane, b, wheel, w, wx, wy, src[5, b])
        for w in range(nw):
            for b in range(nb):
                out[6 + w, b] = wheel[w, Work.SLIP_RATE, b]
        for b in range(nb):
            sin_psi, cos_psi = _vmath.sincos(src[2, b])
            _body(b, sin_psi, cos_psi, src, out, lane)
    else:
        # rover by rover (the same operations in the same order as the SIMD path, so the
        # same bits)
        for b in range(nb):
            for q in range(N_ACC):
                lane[q, b] = 0.0
            for w in range(nw):
                wx, wy = geom[Geom.WHEEL_X, w], geom[Geom.WHEEL_Y, w]
                f = _wheel(src[3, b], src[4, b], src[5, b], src[6 + w, b], _inputs(wheel, w, b),
                           wx, wy, lane[Lane.DAMPING, b], par, slip_mode, interaction)  # fmt: skip
                _store(wheel, w, b, f)
                _accumulate(lane, b, wheel, w, wx, wy, src[5, b])
                out[6 + w, b] = f[2]
            sin_psi, cos_psi = _vmath.sincos(src[2, b])
            _body(b, sin_psi, cos_psi, src, out, lane)


@njit(cache=True, error_model="numpy", inline="always")
def _store(wheel, w, b, f):
    """The results ``f`` of :func:`_wheel` into lane b of wheel w's chunk."""
    wheel[w, Work.BODY_X, b], wheel[w, Work.BODY_Y, b], wheel[w, Work.SLIP_RATE, b] = (
        f[0],
        f[1],
        f[2],
    )
    wheel[w, Work.MOTOR, b], wheel[w, Work.DRIVE, b], wheel[w, Work.FY, b] = f[3], f[4], f[5]
    wheel[w, Work.MZ, b], wheel[w, Work.VL, b], wheel[w, Work.VT, b] = f[6], f[7], f[8]


@njit(cache=True, error_model="numpy", inline="always")
def _accumulate(lane, b, wheel, w, wx, wy, r):
    """Add one wheel's forces w (lane b of its chunk, at (wx, wy)) to the sums of
    eq. 27 and of the three powers in ``lane``."""
    body_x, body_y, moment = (
        wheel[w, Work.BODY_X, b],
        wheel[w, Work.BODY_Y, b],
        wheel[w, Work.MZ, b],
    )
    m_force, l_speed = wheel[w, Work.MOTOR, b], wheel[w, Work.VL, b]
    lane[Lane.ACC_X, b] += body_x
    lane[Lane.ACC_Y, b] += body_y
    lane[Lane.ACC_YAW, b] += body_y * wx - body_x * wy + moment
    lane[Lane.ACC_DRIVE, b] += m_force * l_speed
    lane[Lane.ACC_ROLL, b] += (m_force - wheel[w, Work.DRIVE, b]) * l_speed
    lane[Lane.ACC_SLIDE, b] += wheel[w, Work.FY, b] * wheel[w, Work.VT, b] + moment * r


@njit(cache=True, error_model="numpy", inline="always")
def _body(b, sin_psi, cos_psi, src, out, lane):
    """Lane b of the body derivatives (eqs. 16 and 27) from the wheel sums in ``lane``."""
    u, v, r = src[3, b], src[4, b], src[5, b]
    mass, down = lane[Lane.MASS, b], lane[Lane.DOWN, b]
    out[0, b] = u * cos_psi - v * sin_psi  # eq. 16
    out[1, b] = u * sin_psi + v * cos_psi
    out[2, b] = r
    out[3, b] = (lane[Lane.ACC_X, b] - down * sin_psi) / mass + v * r  # eq. 27
    out[4, b] = (lane[Lane.ACC_Y, b] - down * cos_psi) / mass - u * r
    out[5, b] = lane[Lane.ACC_YAW, b] / lane[Lane.INERTIA, b]
    n = out.shape[0]
    out[n - 3, b] = lane[Lane.ACC_DRIVE, b]
    out[n - 2, b] = lane[Lane.ACC_ROLL, b]
    out[n - 1, b] = -lane[Lane.ACC_SLIDE, b]


@njit(cache=True, error_model="numpy")
def _path_errors(px, py, ph, n_points, spacing, x, y, psi, hint, back, ahead):
    """Closest point of one rover on its polyline near segment ``hint`` (tasks.path_errors):
    returns (segment, progress, cross_track, heading_error)."""
    last = n_points - 2
    best_d = np.inf
    seg = 0
    lam_b = 0.0
    ex_b = 0.0
    ey_b = 0.0
    len2_b = 1.0
    dx_b = 1.0
    dy_b = 0.0
    for j in range(-back, ahead + 1):
        k = hint + j
        if k < 0:
            k = 0
        if k > last:
            k = last
        x0, y0 = px[k], py[k]
        dx, dy = px[k + 1] - x0, py[k + 1] - y0
        len2 = max(dx * dx + dy * dy, 1e-18)
        qx, qy = x - x0, y - y0
        lam = _clip((qx * dx + qy * dy) / len2, 0.0, 1.0)
        ex, ey = qx - lam * dx, qy - lam * dy
        d2 = ex * ex + ey * ey
        if d2 < best_d:
            best_d = d2
            seg, lam_b, ex_b, ey_b, len2_b, dx_b, dy_b = k, lam, ex, ey, len2, dx, dy
    seg_len = math.sqrt(len2_b)
    tx, ty = dx_b / seg_len, dy_b / seg_len
    cross = ey_b * tx - ex_b * ty
    h0, h1 = ph[seg], ph[seg + 1]
    heading = h0 + lam_b * (h1 - h0)
    err = (psi - heading + _PI) % (2.0 * _PI) - _PI
    return seg, (seg + lam_b) * spacing, cross, err


@njit(cache=True, error_model="numpy", inline="always")
def _put(obs, i, j, x):
    """obs[i, j] = x as float32, NaN -> 0, clipped to [-10, 10]."""
    obs[i, j] = np.float32(_clip(0.0 if math.isnan(x) else x, -10.0, 10.0))


@njit(cache=True, error_model="numpy")
def _observe_one(
    i,
    y,
    rover,
    prev_action,
    control_angles,
    pk,
    length,
    cfg,
    icfg,
    lookahead,
    cross,
    err,
    progress,
    obs,
):
    """Observation row i (RoverCore.observe), float32, NaN -> 0, clipped to [-10, 10]."""
    v_ref = rover[i, Rover.TARGET_SPEED]
    u, v, r, psi = y[i, 3], y[i, 4], y[i, 5], y[i, 2]
    speed = math.hypot(u, v)
    sin_slope = math.sin(rover[i, Rover.SLOPE])
    scale = cfg[Cfg.GRAVITY_OBS_SCALE]
    spacing = cfg[Cfg.SPACING]
    m = pk.shape[1]
    _put(obs, i, 0, u / v_ref)
    _put(obs, i, 1, v / v_ref)
    _put(obs, i, 2, r * cfg[Cfg.R_REF] / v_ref)
    _put(obs, i, 3, cross / cfg[Cfg.MAX_CROSS_TRACK])
    _put(obs, i, 4, err)
    _put(obs, i, 5, (speed - v_ref) / v_ref)
    k = 6
    for d in lookahead:
        s_ahead = progress + d
        pos = s_ahead / spacing
        lo_f = math.floor(pos)
        lo = int(min(max(lo_f, 0.0), m - 1.0)) if math.isfinite(lo_f) else 0
        hi = min(lo + 1, m - 1)
        frac = _clip(pos - lo, 0.0, 1.0)
        if s_ahead <= length:
            _put(obs, i, k, ((1 - frac) * pk[i, lo] + frac * pk[i, hi]) * cfg[Cfg.R_REF])
        else:
            _put(obs, i, k, 0.0)
        k += 1
    _put(obs, i, k, -sin_slope * math.sin(psi) / scale)
    _put(obs, i, k + 1, -sin_slope * math.cos(psi) / scale)
    k += 2
    for a in range(prev_action.shape[1]):
        _put(obs, i, k, prev_action[i, a])
        k += 1
    if icfg[ICfg.MODE] != Mode.SLIP:
        _put(obs, i, k, control_angles[i, 0] / cfg[Cfg.MAX_STEER])
        _put(obs, i, k + 1, control_angles[i, 1] / cfg[Cfg.MAX_STEER])
        k += 2
    if icfg[ICfg.SPEED_OBS] != 0:
        _put(obs, i, k, v_ref)


@njit(cache=True, error_model="numpy")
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
        act[a, b] = _clip(action[i, a], -1.0, 1.0)
    drive_cmd = act[0, b] * cfg[Cfg.MAX_DRIVE]
    for w in range(nw):
        wheel[w, Work.STEER, b] = 0.0
        wheel[w, Work.COS, b] = 1.0
        wheel[w, Work.SIN, b] = 0.0
    if mode == Mode.SLIP:
        diff = act[1, b] * cfg[Cfg.MAX_DIFF]
        for w in range(nw):
            wheel[w, Work.COMMAND, b] = drive_cmd + geom[Geom.SIDE, w] * diff
    else:
        for w in range(nw):
            wheel[w, Work.COMMAND, b] = drive_cmd
        if mode == Mode.TWO_ANGLE:
            t0, t1 = act[1, b] * cfg[Cfg.MAX_STEER], act[2, b] * cfg[Cfg.MAX_STEER]
        elif mode == Mode.FRONT:
            t0, t1 = act[1, b] * cfg[Cfg.MAX_STEER], 0.0 * cfg[Cfg.MAX_STEER]
        else:
            t0, t1 = act[1, b] * cfg[Cfg.MAX_STEER], -act[1, b] * cfg[Cfg.MAX_STEER]
        limit = cfg[Cfg.STEER_RATE_LIMIT]
        if limit >= 0.0:
            t0 = control_angles[i, 0] + _clip(t0 - control_angles[i, 0], -limit, limit)
            t1 = control_angles[i, 1] + _clip(t1 - control_angles[i, 1], -limit, limit)
        control_angles[i, 0] = t0
        control_angles[i, 1] = t1
        tan1, tann = math.tan(t0), math.tan(t1)
        for w in range(nw):
            x = geom[Geom.WHEEL_X, w]
            num = (cfg[Cfg.B_DIST] + x) * tan1 + (cfg[Cfg.A_DIST] - x) * tann  # eq. 6
            den = cfg[Cfg.WHEELBASE] - geom[Geom.WHEEL_Y, w] * (tan1 - tann)
            angle = math.atan2(num, den)
            if angle > _PI / 2:
                angle -= _PI
            if angle <= -_PI / 2:
                angle += _PI
            if mode == Mode.FRONT:
                angle = angle * geom[Geom.FRONT, w]
            wheel[w, Work.STEER, b] = angle
            wheel[w, Work.COS, b] = math.cos(angle)
            wheel[w, Work.SIN, b] = math.sin(angle)
    # per-wheel quantities that only depend on the loads, computed as the numpy path
    # computes them at every stage (the same operations on the same operands)
    cos_slope = math.cos(rov[Rover.SLOPE])
    lane[Lane.MASS, b] = rov[Rover.MASS]
    lane[Lane.INERTIA, b] = rov[Rover.YAW_INERTIA]
    lane[Lane.DAMPING, b] = rov[Rover.LAG_DAMPING]
    lane[Lane.DOWN, b] = rov[Rover.MASS] * rov[Rover.GRAVITY] * math.sin(rov[Rover.SLOPE])
    for w in range(nw):
        fz = flat_loads[i, w] * cos_slope
        wheel[w, Work.FZ, b] = fz
        lim = math.tan(min(SLIP_SATURATION * rov[Rover.MU_Y] * fz / rov[Rover.STIFFNESS], 1.5))
        wheel[w, Work.SLIP_LIMIT, b] = lim
        wheel[w, Work.HALF_LIMIT, b] = 0.5 * lim
        wheel[w, Work.LIMIT, b] = rov[Rover.MU_X] * fz
        mu_fz = rov[Rover.MU_Y] * fz
        wheel[w, Work.MU_FZ, b] = mu_fz
        wheel[w, Work.EXP_RATE, b] = -rov[Rover.STIFFNESS] / mu_fz
        wheel[w, Work.ROLL, b] = cfg[Cfg.ROLLING] * fz
    for j in range(y.shape[1]):
        ys[0, j, b] = y[i, j]
        ys[1, j, b] = y[i, j]


@njit(cache=True, error_model="numpy")
def _finish(i, b, state, model, paths, out, wheel, ys, act, unstable):
    """Rover i from lane b after its control period: path errors, reward, episode end and
    info; returns (path length, cross-track error, heading error, progress)."""
    y, prev_action, control_angles, steps, path_index, progress = state
    rover, cfg, icfg = model[0], model[3], model[4]
    px, py, ph, pk, n_points = paths
    obs, flags, wheel_out, scalar_out = out
    nw = wheel.shape[0]
    dim = y.shape[1]
    n_act = act.shape[0]
    rov = rover[i]
    cur = y[i]
    seg, prog, cross, err = _path_errors(
        px[i],
        py[i],
        ph[i],
        n_points[i],
        cfg[Cfg.SPACING],
        cur[0],
        cur[1],
        cur[2],
        path_index[i],
        icfg[ICfg.BACK],
        icfg[ICfg.AHEAD],
    )
    delta_progress = prog - progress[i]
    path_index[i] = seg
    progress[i] = prog
    steps[i] += 1
    speed = math.hypot(cur[3], cur[4])
    v_ref = rov[Rover.TARGET_SPEED]
    rate = delta_progress / (v_ref * cfg[Cfg.CONTROL_DT])
    ct = cross / cfg[Cfg.MAX_CROSS_TRACK]
    se = (speed - v_ref) / v_ref
    effort = 0.0
    change = 0.0
    for a in range(n_act):
        effort += act[a, b] * act[a, b]
        d = act[a, b] - prev_action[i, a]
        change += d * d
        prev_action[i, a] = act[a, b]
    terms = (
        cfg[Cfg.W_PROGRESS] * min(rate, 1.0),
        -cfg[Cfg.W_CROSS_TRACK] * (ct * ct),
        -cfg[Cfg.W_HEADING] * (err * err),
        -cfg[Cfg.W_SPEED] * (se * se),
        -cfg[Cfg.W_CONTROL_EFFORT] * (effort / n_act),
        -cfg[Cfg.W_CONTROL_RATE] * (change / n_act),
    )
    total = 0.0
    for t in range(N_TERMS):
        value = 0.0 if unstable else terms[t]
        scalar_out[t, i] = value
        total += value
    scalar_out[ScalarOut.REWARD, i] = total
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
    for w in range(nw):
        fz, drive, fy = wheel[w, Work.FZ, b], wheel[w, Work.DRIVE, b], wheel[w, Work.FY, b]
        wheel_out[WheelOut.WHEEL_SLIP_ANGLE, i, w] = math.atan(cur[6 + w])
        wheel_out[WheelOut.WHEEL_STEER, i, w] = wheel[w, Work.STEER, b]
        wheel_out[WheelOut.WHEEL_FX, i, w] = drive
        wheel_out[WheelOut.WHEEL_MOTOR_FORCE, i, w] = wheel[w, Work.MOTOR, b]
        wheel_out[WheelOut.WHEEL_FY, i, w] = fy
        wheel_out[WheelOut.WHEEL_MZ, i, w] = wheel[w, Work.MZ, b]
        wheel_out[WheelOut.WHEEL_FZ, i, w] = fz
        ux = drive / (rov[Rover.MU_X] * fz)
        uy = fy / (rov[Rover.MU_Y] * fz)
        wheel_out[WheelOut.FRICTION_UTILISATION, i, w] = math.sqrt(ux * ux + uy * uy)
    return length, cross, err, prog


@njit(cache=True, error_model="numpy")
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


@njit(cache=True, error_model="numpy")
def _step_block(i0, action, state, model, paths, out):
    """Advance rovers i0 .. i0 + BLOCK - 1 (those that exist) one control period and write
    their observations. The RK4 substeps run on all the block's rovers at once (SIMD lanes
    from SIMD_MIN rovers on)."""
    y = state[0]
    rover, flat_loads, geom, cfg, icfg, lookahead = model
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
    for b in range(nb):
        _prepare(i0 + b, b, action, state, model, wheel, lane, ys, act)
    # ---- RK4 substeps (integrators.rk4_step), all lanes at once
    h = cfg[Cfg.SUBSTEP]
    half = 0.5 * h
    sixth = h / 6.0
    # one evaluation site for the 4 stages of every substep and the forces at the end (each
    # inlined copy of _rhs costs seconds of compilation)
    n_stages = 4 * icfg[ICfg.SUBSTEPS]
    unstable = np.zeros(BLOCK, dtype=np.bool_)
    for e in range(n_stages + 1):
        stage = e % 4
        if e == n_stages:
            _end_of_period(nb, i0, y, cur, y0, unstable, cfg, dim)
        k = ks[stage]
        _rhs(nb, cur if stage == 0 else tmp, k, wheel, lane, geom, cfg, icfg)
        if e == n_stages:
            break
        if stage < 3:
            weight = h if stage == 2 else half
            for j in range(dim):
                for b in range(nb):
                    tmp[j, b] = cur[j, b] + weight * k[j, b]
        else:
            for j in range(dim):
                for b in range(nb):
                    cur[j, b] = cur[j, b] + sixth * (
                        ks[0, j, b] + 2.0 * (ks[1, j, b] + ks[2, j, b]) + ks[3, j, b]
                    )
    for b in range(nb):
        i = i0 + b
        length, cross, err, prog = _finish(
            i, b, state, model, paths, out, wheel, ys, act, unstable[b]
        )
        _observe_one(
            i, y, rover, state[1], state[2], paths[3], length, cfg, icfg,
            lookahead, cross, err, prog, out[0],
        )  # fmt: skip


@njit(cache=True, error_model="numpy")
def first_nonfinite(action):
    """Flat index of the first non-finite action, or -1."""
    flat = action.ravel()
    for j in range(flat.shape[0]):
        if not math.isfinite(flat[j]):
            return j
    return -1


@njit(cache=True, error_model="numpy")
def step_serial(action, state, model, paths, out):
    """Step N rovers one after the other (see the module docstring). Returns -1, or the
    flat index of the first non-finite action, in which case nothing was changed.

    ``state`` = (y, prev_action, control_angles, steps, path_index, progress), updated in
    place; ``model`` = (rover table, flat loads, geometry, cfg floats, cfg ints, look-ahead
    distances); ``paths`` = (x, y, heading, curvature, n_points); ``out`` = (obs, flags,
    per-wheel outputs, per-rover outputs), written (layouts in :mod:`.layout`)."""
    bad = first_nonfinite(action)
    if bad >= 0:
        return bad
    for blk in range((state[0].shape[0] + BLOCK - 1) // BLOCK):
        _step_block(blk * BLOCK, action, state, model, paths, out)
    return -1


@njit(cache=True, error_model="numpy", parallel=True)
def step_parallel(action, state, model, paths, out):
    """:func:`step_serial` with the rovers spread over numba's threads (large batches:
    a parallel launch costs about 100 us with numba's workqueue layer)."""
    bad = first_nonfinite(action)
    if bad >= 0:
        return bad
    for blk in prange((state[0].shape[0] + BLOCK - 1) // BLOCK):
        _step_block(blk * BLOCK, action, state, model, paths, out)
    return -1


@njit(cache=True, error_model="numpy")
def observe_rows(rows, state, model, paths, obs):
    """Observation of the given rows (after a reset), from their path errors at the hint."""
    y, prev_action, control_angles, steps, path_index, progress = state
    rover, flat_loads, geom, cfg, icfg, lookahead = model
    px, py, ph, pk, n_points = paths
    for i in rows:
        seg, prog, cross, err = _path_errors(
            px[i], py[i], ph[i], n_points[i], cfg[Cfg.SPACING], y[i, 0], y[i, 1], y[i, 2],
            path_index[i], icfg[ICfg.BACK], icfg[ICfg.AHEAD],
        )  # fmt: skip
        length = (n_points[i] - 1) * cfg[Cfg.SPACING]
        _observe_one(
            i, y, rover, prev_action, control_angles, pk, length, cfg, icfg,
            lookahead, cross, err, prog, obs,
        )  # fmt: skip


# ----------------------------------------------------------------------------- cache guard
# numba's on-disk cache is keyed on this file only, but the compiled code has the constants
# of layout.py and dynamics.py and the functions of _vmath.py frozen in. If those change
# while this file does not (a developer's edit), the cache would hold stale code: their
# fingerprint is compiled in too, and a mismatch at import clears the cache so everything
# recompiles.
_FINGERPRINT = zlib.crc32(
    repr(layout.fingerprint() + [("SLIP_SATURATION", SLIP_SATURATION)]).encode()
    + inspect.getsource(_vmath).encode()  # inlined into the kernels, cached with them
)


@njit(cache=True, error_model="numpy")
def _compiled_fingerprint():
    return _FINGERPRINT


def _check_cache() -> None:
    if _compiled_fingerprint() == _FINGERPRINT:
        return
    for value in list(globals().values()):
        cache = getattr(value, "_cache", None)
        if cache is not None and hasattr(cache, "flush"):
            cache.flush()
    _compiled_fingerprint.recompile()


_check_cache()
