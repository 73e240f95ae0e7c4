"""Compiled step kernel of :class:`~rover_gym.envs.core.RoverCore` (numba, cached on disk).

One call advances N rovers one control period and computes everything the environments
return: drive commands (eq. 44 or eq. 6), ``substeps`` RK4 steps of eq. 27 with the tire
lag and drive limits, the path errors, the reward terms, the observation and the info
quantities. It is the same arithmetic as the numpy reference path of ``RoverCore``
(``backend="numpy"``), written rover by rover and wheel by wheel so that one rover costs
microseconds instead of the ~80 us per RK4 stage of numpy's small-array calls; the tests
hold the two equal step by step. The only reordering is the hoisting of quantities that are
constant over a control period out of the RK4 stages (cos/sin of the steering angles, the
normal loads, the slip limit), which gives identical values.

All functions use numpy's error model (a division by zero gives inf or NaN, as in the
numpy path, instead of raising; it also lets LLVM drop the zero checks: 1.7x faster).
Everything here is private to the core; numba is imported only when a core asks for this
backend, and compiled functions are cached in ``__pycache__`` so later imports are fast.
"""

from __future__ import annotations

import math
import os
import zlib

import numba
import numpy as np
from numba import njit, prange

from ..dynamics import SLIP_SATURATION
from . import _layout
from ._layout import (  # index constants shared with core.py
    A_DIST,
    AHEAD,
    B_DIST,
    BACK,
    C1,
    C_EXP_RATE,
    C_HALF_LIMIT,
    C_LIMIT,
    C_MU_FZ,
    C_ROLL,
    C_SLIP_LIMIT,
    CONTROL_DT,
    FLAG_SUCCESS,
    FLAG_TERMINATED,
    FLAG_TRUNCATED,
    FLAG_UNSTABLE,
    FLUSH_BELOW,
    FRONT,
    GRAVITY,
    GRAVITY_OBS_SCALE,
    INTERACTION,
    LAG_DAMPING,
    M0,
    MASS,
    MAX_CROSS_TRACK,
    MAX_DIFF,
    MAX_DRIVE,
    MAX_POWER,
    MAX_STEER,
    MAX_STEPS,
    MAX_WHEEL_SPEED,
    MODE,
    MODE_FRONT,
    MODE_SLIP,
    MODE_TWO_ANGLE,
    MU_X,
    MU_Y,
    N_CONST,
    N_WHEEL_WORK,
    OUT_CROSS_TRACK,
    OUT_DRIVE_ENERGY,
    OUT_DRIVE_POWER,
    OUT_FX,
    OUT_FY,
    OUT_FZ,
    OUT_HEADING_ERROR,
    OUT_MOTOR,
    OUT_MZ,
    OUT_PATH_LENGTH,
    OUT_PROGRESS,
    OUT_REWARD,
    OUT_ROLLING_ENERGY,
    OUT_ROLLING_POWER,
    OUT_SLIDING_ENERGY,
    OUT_SLIDING_POWER,
    OUT_SLIP_ANGLE,
    OUT_SLOPE,
    OUT_SPEED,
    OUT_STEER,
    OUT_UTILISATION,
    R_REF,
    ROLLING,
    ROLLING_SPEED_SCALE,
    SIDE,
    SIGMA,
    SLOPE,
    SPACING,
    STEER_RATE_LIMIT,
    STIFFNESS,
    SUBSTEP,
    SUBSTEPS,
    TARGET_SPEED,
    W_COMMAND,
    W_COS,
    W_CROSS,
    W_DRIVE,
    W_EFFORT,
    W_FY,
    W_FZ,
    W_HEADING,
    W_MOTOR,
    W_MZ,
    W_PROGRESS,
    W_RATE,
    W_SIN,
    W_SPEED,
    W_STEER,
    W_VL,
    W_VT,
    WHEEL_X,
    WHEEL_Y,
    WHEELBASE,
    YAW_INERTIA,
)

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
def _rhs(y, out, wheel, const, geom, rov, weight_down, cfg, icfg):
    """d/dt of one rover's state [X, Y, psi, u, v, r, s_1..s_2n, E_drive, E_roll, E_slide].

    ``wheel`` holds the per-wheel inputs (rows W_COMMAND, W_COS, W_SIN) and receives the
    forces of this evaluation (rows W_MOTOR .. W_VT); ``const`` the per-wheel quantities held
    over the control period (rows C_*)."""
    command, c, s = wheel[W_COMMAND], wheel[W_COS], wheel[W_SIN]
    motor, drive, fy, mz, vl, vt = (
        wheel[W_MOTOR],
        wheel[W_DRIVE],
        wheel[W_FY],
        wheel[W_MZ],
        wheel[W_VL],
        wheel[W_VT],
    )
    nw = c.shape[0]
    psi, u, v, r = y[2], y[3], y[4], y[5]
    mass, jz = rov[MASS], rov[YAW_INERTIA]
    kd = rov[LAG_DAMPING]
    sigma = cfg[SIGMA]
    vmax = cfg[MAX_WHEEL_SPEED]
    power = cfg[MAX_POWER]
    rolling = cfg[ROLLING]
    slip_mode = icfg[MODE] == MODE_SLIP
    interaction = icfg[INTERACTION] != 0
    m0, c1 = cfg[M0], cfg[C1]
    sum_x = 0.0
    sum_y = 0.0
    yaw = 0.0
    e_drive = 0.0
    e_roll = 0.0
    e_slide = 0.0
    for w in range(nw):
        wx, wy = geom[WHEEL_X, w], geom[WHEEL_Y, w]
        vx = u - r * wy  # eq. 1
        vy = v + r * wx
        if slip_mode:
            l_speed, t_speed = vx, vy
        else:
            l_speed = vx * c[w] + vy * s[w]  # eq. 2
            t_speed = vy * c[w] - vx * s[w]
        # drive limits: friction, motor power, wheel-speed taper, rolling resistance
        limit = const[C_LIMIT, w]
        force = _clip(command[w], -limit, limit)
        abs_vl = abs(l_speed)
        if force * l_speed > 0.0:
            power_cap = power / max(abs_vl, 1e-9)
            taper = _clip((1.1 * vmax - abs_vl) / (0.1 * vmax), 0.0, 1.0)
            m_force = _sign(force) * min(abs(force), power_cap) * taper
        else:
            m_force = force
        if rolling == 0.0:
            d_force = m_force
        else:
            roll = const[C_ROLL, w] * math.tanh(l_speed / cfg[ROLLING_SPEED_SCALE])
            d_force = _clip(m_force - roll, -limit, limit)
        # tire lag: sigma ds/dt = v_t - |v_l| s, fading out past the slip limit
        slip = y[6 + w]
        rate = (t_speed - abs_vl * slip) / sigma
        x = _clip((abs(slip) - const[C_SLIP_LIMIT, w]) / const[C_HALF_LIMIT, w], 0.0, 1.0)
        fade = 1.0 - x * x
        if slip * rate > 0.0:
            rate = rate * (fade * fade)
        damping_force = -kd * sigma * rate
        # exponential tire law (section 5.1.1) at alpha' = atan(s), friction ellipse (5.1.4)
        alpha = math.atan(slip)
        abs_alpha = abs(alpha)
        mu_fz = const[C_MU_FZ, w]
        nss = _sign(alpha) * math.expm1(abs_alpha * const[C_EXP_RATE, w])
        lat = _clip(mu_fz * nss + damping_force, -mu_fz, mu_fz)
        if interaction:
            ratio = d_force / limit
            lat = lat * math.sqrt(max(1.0 - ratio * ratio, 0.0))
        moment = (-m0 * nss) * math.exp(-c1 * abs_alpha)
        # body-frame forces (eq. 27)
        if slip_mode:
            body_x, body_y = d_force, lat
        else:
            body_x = d_force * c[w] - lat * s[w]
            body_y = d_force * s[w] + lat * c[w]
        sum_x += body_x
        sum_y += body_y
        yaw += body_y * wx - body_x * wy + moment
        e_drive += m_force * l_speed
        e_roll += (m_force - d_force) * l_speed
        e_slide += lat * t_speed + moment * r
        out[6 + w] = rate
        motor[w] = m_force
        drive[w] = d_force
        fy[w] = lat
        mz[w] = moment
        vl[w] = l_speed
        vt[w] = t_speed
    cos_psi, sin_psi = math.cos(psi), math.sin(psi)
    out[0] = u * cos_psi - v * sin_psi  # eq. 16
    out[1] = u * sin_psi + v * cos_psi
    out[2] = r
    out[3] = (sum_x - weight_down * sin_psi) / mass + v * r  # eq. 27
    out[4] = (sum_y - weight_down * cos_psi) / mass - u * r
    out[5] = yaw / jz
    n = out.shape[0]
    out[n - 3] = e_drive
    out[n - 2] = e_roll
    out[n - 1] = -e_slide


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


@njit(cache=True, error_model="numpy")
def _observe_one(
    i,
    y,
    slope,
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
    v_ref = cfg[TARGET_SPEED]
    u, v, r, psi = y[i, 3], y[i, 4], y[i, 5], y[i, 2]
    speed = math.hypot(u, v)
    sin_slope = math.sin(slope[i])
    scale = cfg[GRAVITY_OBS_SCALE]
    spacing = cfg[SPACING]
    m = pk.shape[1]
    vals = np.empty(obs.shape[1])
    vals[0] = u / v_ref
    vals[1] = v / v_ref
    vals[2] = r * cfg[R_REF] / v_ref
    vals[3] = cross / cfg[MAX_CROSS_TRACK]
    vals[4] = err
    vals[5] = (speed - v_ref) / v_ref
    k = 6
    for d in lookahead:
        s_ahead = progress + d
        pos = s_ahead / spacing
        lo_f = math.floor(pos)
        lo = int(min(max(lo_f, 0.0), m - 1.0)) if math.isfinite(lo_f) else 0
        hi = min(lo + 1, m - 1)
        frac = _clip(pos - lo, 0.0, 1.0)
        if s_ahead <= length:
            vals[k] = ((1 - frac) * pk[i, lo] + frac * pk[i, hi]) * cfg[R_REF]
        else:
            vals[k] = 0.0
        k += 1
    vals[k] = -sin_slope * math.sin(psi) / scale
    vals[k + 1] = -sin_slope * math.cos(psi) / scale
    k += 2
    for a in range(prev_action.shape[1]):
        vals[k] = prev_action[i, a]
        k += 1
    if icfg[MODE] != MODE_SLIP:
        vals[k] = control_angles[i, 0] / cfg[MAX_STEER]
        vals[k + 1] = control_angles[i, 1] / cfg[MAX_STEER]
    for j in range(obs.shape[1]):
        x = vals[j]
        if math.isnan(x):
            x = 0.0
        obs[i, j] = np.float32(_clip(x, -10.0, 10.0))


@njit(cache=True, error_model="numpy")
def _step_one(i, action, state, model, paths, out):
    """Advance rover i one control period; returns (path length, cross-track error,
    heading error, progress) for its observation."""
    y, prev_action, control_angles, steps, path_index, progress = state
    rover, flat_loads, geom, cfg, icfg, lookahead = model
    px, py, ph, pk, n_points = paths
    obs, flags, wheel_out, scalar_out = out
    nw = flat_loads.shape[1]
    dim = y.shape[1]
    n_act = action.shape[1]
    mode = icfg[MODE]
    rov = rover[i]
    # ---- commands: eq. 44 (slip) or eq. 6 (Ackermann) with the steering rate limit
    # one scratch allocation per rover, carved into the working arrays
    n_wheel = N_WHEEL_WORK * nw
    work = np.empty(n_act + n_wheel + N_CONST * nw + 7 * dim)
    act = work[:n_act]
    wheel = work[n_act : n_act + n_wheel].reshape((N_WHEEL_WORK, nw))
    const = work[n_act + n_wheel : n_act + n_wheel + N_CONST * nw].reshape((N_CONST, nw))
    states = work[n_act + n_wheel + N_CONST * nw :].reshape((7, dim))
    y0, cur, ks, tmp = states[0], states[1], states[2:6], states[6]
    for a in range(n_act):
        act[a] = _clip(action[i, a], -1.0, 1.0)
    drive_cmd = act[0] * cfg[MAX_DRIVE]
    command, steer, c, s = wheel[W_COMMAND], wheel[W_STEER], wheel[W_COS], wheel[W_SIN]
    steer[:] = 0.0
    c[:] = 1.0
    s[:] = 0.0
    if mode == MODE_SLIP:
        diff = act[1] * cfg[MAX_DIFF]
        for w in range(nw):
            command[w] = drive_cmd + geom[SIDE, w] * diff
    else:
        for w in range(nw):
            command[w] = drive_cmd
        if mode == MODE_TWO_ANGLE:
            t0, t1 = act[1] * cfg[MAX_STEER], act[2] * cfg[MAX_STEER]
        elif mode == MODE_FRONT:
            t0, t1 = act[1] * cfg[MAX_STEER], 0.0 * cfg[MAX_STEER]
        else:
            t0, t1 = act[1] * cfg[MAX_STEER], -act[1] * cfg[MAX_STEER]
        limit = cfg[STEER_RATE_LIMIT]
        if limit >= 0.0:
            t0 = control_angles[i, 0] + _clip(t0 - control_angles[i, 0], -limit, limit)
            t1 = control_angles[i, 1] + _clip(t1 - control_angles[i, 1], -limit, limit)
        control_angles[i, 0] = t0
        control_angles[i, 1] = t1
        tan1, tann = math.tan(t0), math.tan(t1)
        for w in range(nw):
            x = geom[WHEEL_X, w]
            num = (cfg[B_DIST] + x) * tan1 + (cfg[A_DIST] - x) * tann  # eq. 6
            den = cfg[WHEELBASE] - geom[WHEEL_Y, w] * (tan1 - tann)
            angle = math.atan2(num, den)
            if angle > _PI / 2:
                angle -= _PI
            if angle <= -_PI / 2:
                angle += _PI
            if mode == MODE_FRONT:
                angle = angle * geom[FRONT, w]
            steer[w] = angle
            c[w] = math.cos(angle)
            s[w] = math.sin(angle)
    # ---- inputs held over the control period
    cos_slope = math.cos(rov[SLOPE])
    weight_down = rov[MASS] * rov[GRAVITY] * math.sin(rov[SLOPE])
    # per-wheel quantities that only depend on the loads, computed as the numpy path
    # computes them at every stage (the same operations on the same operands)
    fz = wheel[W_FZ]
    for w in range(nw):
        fz[w] = flat_loads[i, w] * cos_slope
        lim = math.tan(min(SLIP_SATURATION * rov[MU_Y] * fz[w] / rov[STIFFNESS], 1.5))
        const[C_SLIP_LIMIT, w] = lim
        const[C_HALF_LIMIT, w] = 0.5 * lim
        const[C_LIMIT, w] = rov[MU_X] * fz[w]
        const[C_MU_FZ, w] = rov[MU_Y] * fz[w]
        const[C_EXP_RATE, w] = -rov[STIFFNESS] / const[C_MU_FZ, w]
        const[C_ROLL, w] = cfg[ROLLING] * fz[w]
    # ---- RK4 substeps
    y0[:] = y[i]
    cur[:] = y0
    h = cfg[SUBSTEP]
    half = 0.5 * h
    sixth = h / 6.0
    for _ in range(icfg[SUBSTEPS]):
        for stage in range(4):  # classical RK4 (integrators.rk4_step)
            src = cur if stage == 0 else tmp
            k = ks[stage]
            _rhs(src, k, wheel, const, geom, rov, weight_down, cfg, icfg)
            if stage < 3:
                weight = h if stage == 2 else half
                for j in range(dim):
                    tmp[j] = cur[j] + weight * k[j]
        for j in range(dim):
            cur[j] = cur[j] + sixth * (ks[0, j] + 2.0 * (ks[1, j] + ks[2, j]) + ks[3, j])
    for j in range(dim):
        if abs(cur[j]) < FLUSH_BELOW:
            cur[j] = 0.0
    bound = 10.0 * cfg[MAX_WHEEL_SPEED]
    unstable = abs(cur[3]) > bound or abs(cur[4]) > bound or abs(cur[5]) > 20.0
    for j in range(dim):
        if not math.isfinite(cur[j]):
            unstable = True
    if unstable:
        cur[:] = y0  # keep the last finite state for the observation
    y[i] = cur
    _rhs(cur, ks[0], wheel, const, geom, rov, weight_down, cfg, icfg)  # forces at the end
    motor, drive, fy, mz = wheel[W_MOTOR], wheel[W_DRIVE], wheel[W_FY], wheel[W_MZ]
    # ---- path errors, reward, episode end
    seg, prog, cross, err = _path_errors(
        px[i],
        py[i],
        ph[i],
        n_points[i],
        cfg[SPACING],
        cur[0],
        cur[1],
        cur[2],
        path_index[i],
        icfg[BACK],
        icfg[AHEAD],
    )
    delta_progress = prog - progress[i]
    path_index[i] = seg
    progress[i] = prog
    steps[i] += 1
    speed = math.hypot(cur[3], cur[4])
    v_ref = cfg[TARGET_SPEED]
    rate = delta_progress / (v_ref * cfg[CONTROL_DT])
    ct = cross / cfg[MAX_CROSS_TRACK]
    se = (speed - v_ref) / v_ref
    effort = 0.0
    change = 0.0
    for a in range(n_act):
        effort += act[a] * act[a]
        d = act[a] - prev_action[i, a]
        change += d * d
        prev_action[i, a] = act[a]
    terms = (
        cfg[W_PROGRESS] * min(rate, 1.0),
        -cfg[W_CROSS] * (ct * ct),
        -cfg[W_HEADING] * (err * err),
        -cfg[W_SPEED] * (se * se),
        -cfg[W_EFFORT] * (effort / n_act),
        -cfg[W_RATE] * (change / n_act),
    )
    total = 0.0
    for t in range(6):
        value = 0.0 if unstable else terms[t]
        scalar_out[t, i] = value
        total += value
    scalar_out[OUT_REWARD, i] = total
    length = (n_points[i] - 1) * cfg[SPACING]
    success = prog >= length - 0.5 * cfg[SPACING]
    terminated = abs(cross) > cfg[MAX_CROSS_TRACK] or success or unstable
    flags[FLAG_TERMINATED, i] = terminated
    flags[FLAG_TRUNCATED, i] = (
        icfg[MAX_STEPS] >= 0 and steps[i] >= icfg[MAX_STEPS] and not terminated
    )
    flags[FLAG_SUCCESS, i] = success
    flags[FLAG_UNSTABLE, i] = unstable
    # ---- info quantities
    dt = cfg[CONTROL_DT]
    scalar_out[OUT_DRIVE_POWER, i] = (cur[dim - 3] - y0[dim - 3]) / dt
    scalar_out[OUT_ROLLING_POWER, i] = (cur[dim - 2] - y0[dim - 2]) / dt
    scalar_out[OUT_SLIDING_POWER, i] = (cur[dim - 1] - y0[dim - 1]) / dt
    scalar_out[OUT_CROSS_TRACK, i] = cross
    scalar_out[OUT_HEADING_ERROR, i] = err
    scalar_out[OUT_SPEED, i] = speed
    scalar_out[OUT_PROGRESS, i] = prog
    scalar_out[OUT_DRIVE_ENERGY, i] = cur[dim - 3]
    scalar_out[OUT_ROLLING_ENERGY, i] = cur[dim - 2]
    scalar_out[OUT_SLIDING_ENERGY, i] = cur[dim - 1]
    scalar_out[OUT_PATH_LENGTH, i] = length
    scalar_out[OUT_SLOPE, i] = rov[SLOPE]
    for w in range(nw):
        wheel_out[OUT_SLIP_ANGLE, i, w] = math.atan(cur[6 + w])
        wheel_out[OUT_STEER, i, w] = steer[w]
        wheel_out[OUT_FX, i, w] = drive[w]
        wheel_out[OUT_MOTOR, i, w] = motor[w]
        wheel_out[OUT_FY, i, w] = fy[w]
        wheel_out[OUT_MZ, i, w] = mz[w]
        wheel_out[OUT_FZ, i, w] = fz[w]
        ux = drive[w] / (rov[MU_X] * fz[w])
        uy = fy[w] / (rov[MU_Y] * fz[w])
        wheel_out[OUT_UTILISATION, i, w] = math.sqrt(ux * ux + uy * uy)
    return length, cross, err, prog


@njit(cache=True, error_model="numpy")
def _step_row(i, action, state, model, paths, out):
    length, cross, err, prog = _step_one(i, action, state, model, paths, out)
    y, prev_action, control_angles = state[0], state[1], state[2]
    rover, cfg, icfg, lookahead = model[0], model[3], model[4], model[5]
    _observe_one(
        i, y, rover[:, SLOPE], prev_action, control_angles, paths[3], length, cfg, icfg,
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
    per-wheel outputs, per-rover outputs), written (layouts in ``_layout``)."""
    bad = first_nonfinite(action)
    if bad >= 0:
        return bad
    for i in range(state[0].shape[0]):
        _step_row(i, action, state, model, paths, out)
    return -1


@njit(cache=True, error_model="numpy", parallel=True)
def step_parallel(action, state, model, paths, out):
    """:func:`step_serial` with the rovers spread over numba's threads (large batches:
    a parallel launch costs about 100 us with numba's workqueue layer)."""
    bad = first_nonfinite(action)
    if bad >= 0:
        return bad
    for i in prange(state[0].shape[0]):
        _step_row(i, action, state, model, paths, out)
    return -1


@njit(cache=True, error_model="numpy")
def observe_rows(rows, state, model, paths, obs):
    """Observation of the given rows (after a reset), from their path errors at the hint."""
    y, prev_action, control_angles, steps, path_index, progress = state
    rover, flat_loads, geom, cfg, icfg, lookahead = model
    px, py, ph, pk, n_points = paths
    for i in rows:
        seg, prog, cross, err = _path_errors(
            px[i], py[i], ph[i], n_points[i], cfg[SPACING], y[i, 0], y[i, 1], y[i, 2],
            path_index[i], icfg[BACK], icfg[AHEAD],
        )  # fmt: skip
        length = (n_points[i] - 1) * cfg[SPACING]
        _observe_one(
            i, y, rover[:, SLOPE], prev_action, control_angles, pk, length, cfg, icfg,
            lookahead, cross, err, prog, obs,
        )  # fmt: skip


# ----------------------------------------------------------------------------- cache guard
# numba's on-disk cache is keyed on this file only, but the compiled code has the constants
# of _layout.py and dynamics.py frozen in. If those change while this file does not (a
# developer's edit), the cache would hold stale constants: their fingerprint is compiled in
# too, and a mismatch at import clears the cache so everything recompiles.
_FINGERPRINT = zlib.crc32(
    repr(
        sorted(
            (name, value)
            for name, value in vars(_layout).items()
            if name.isupper() and isinstance(value, (int, float, tuple))
        )
        + [("SLIP_SATURATION", SLIP_SATURATION)]
    ).encode()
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
