"""The per-rover work of a control period: path errors, commands from the action, and at
the period's end the reward terms, the observation and the info quantities."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ... import _jit
from ..._jit import JIT_OPTIONS
from ..._vmath import clip, sincos
from ...physics.dynamics import (
    wheel_constants,
)
from ...physics.steering import ackermann_angle, slip_wheel_force
from ...physics.tires import friction_utilisation
from ...tasks import (
    curvature_at,
    task_errors,
    turn_done,
)
from ...terrain.ground import ground_and_tilt, heading_on_ground, local_ground
from ..layout import (
    N_TERMS,
    Cfg,
    Flag,
    Geom,
    ICfg,
    Lane,
    Mode,
    ObsCode,
    ObsScale,
    ObsSource,
    Rover,
    ScalarOut,
    WheelOut,
    Work,
)
from ..reward import reward_terms_one


@njit(**JIT_OPTIONS)
def rover_path_errors(i, y, path_index, paths, cfg, icfg):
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


@njit(**JIT_OPTIONS, inline="always")
def _gravity_components(sin_psi, cos_psi, slope, fall_cos, fall_sin):
    """The weight's components along body x and y over m g, -sin(slope) times the sine and
    cosine of the heading measured from the ground's contour line (what an IMU sees), on
    ground of ``slope`` (rad) rising the way ``fall_cos``, ``fall_sin`` say
    (:func:`~rover_gym.terrain.ground.local_ground`)."""
    sin_h, cos_h = heading_on_ground(sin_psi, cos_psi, fall_cos, fall_sin)
    sin_slope = math.sin(slope)
    return -sin_slope * sin_h, -sin_slope * cos_h


@njit(**JIT_OPTIONS)
def observe_one(i, y, rover, prev_action, control_angles, pk, length, cfg, codes, scales,
                 lookahead, cross, err, progress, obs):  # fmt: skip
    """Observation row i, element by element as the observation layout's tables say
    (:class:`.layout.ObservationLayout`: the source of each element, its argument, factor
    and divisor), float32, NaN -> 0, clipped to [-10, 10]."""
    v_ref = rover[i, Rover.TARGET_SPEED]
    u, v, r, psi = y[i, 3], y[i, 4], y[i, 5], y[i, 2]
    sin_psi, cos_psi = math.sin(psi), math.cos(psi)
    gx, gy = _gravity_components(sin_psi, cos_psi, rover[i, Rover.SLOPE],
                                 rover[i, Rover.FALL_COS], rover[i, Rover.FALL_SIN])  # fmt: skip
    gx_ahead = gy_ahead = 0.0
    if cfg[Cfg.SLOPE_PREVIEW] > 0.0:  # the ground ahead (ground_under)
        gx_ahead, gy_ahead = _gravity_components(
            sin_psi, cos_psi, rover[i, Rover.SLOPE_AHEAD], rover[i, Rover.FALL_COS_AHEAD],
            rover[i, Rover.FALL_SIN_AHEAD],
        )  # fmt: skip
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
            x = gx
        elif source == ObsSource.GRAVITY_Y:
            x = gy
        elif source == ObsSource.GRAVITY_X_AHEAD:
            x = gx_ahead
        elif source == ObsSource.GRAVITY_Y_AHEAD:
            x = gy_ahead
        elif source == ObsSource.PREV_ACTION:
            x = prev_action[i, arg]
        elif source == ObsSource.CONTROL_ANGLE:
            x = control_angles[i, arg]
        else:  # ObsSource.TARGET_SPEED
            x = v_ref
        divisor = v_ref if codes[ObsCode.BY_SPEED, k] != 0 else scales[ObsScale.DIVISOR, k]
        _put(obs, i, k, x * scales[ObsScale.FACTOR, k] / divisor)


@njit(**JIT_OPTIONS)
def ground_under(i, y, rover, geom, cfg, heights, loads) -> bool:
    """Rover i's slope and the direction its ground rises towards (rover table columns
    SLOPE, FALL_COS, FALL_SIN) from its height field under its wheels now: map
    ``rover[i, MAP]`` of ``heights`` (maps, ny, nx), and the push of its wheels' patches
    with their flat-ground ``loads`` (TILT_*;
    :func:`~rover_gym.terrain.ground.ground_and_tilt`), and with a slope preview the
    same of the ground under the rover moved SLOPE_PREVIEW ahead along its heading (the
    *_AHEAD columns); returns whether a wheel is off the map (now: the preview's point may
    lie off it, its heights then the edge's)."""
    field = heights[int(rover[i, Rover.MAP])]
    x0, y0, cell = cfg[Cfg.HF_X0], cfg[Cfg.HF_Y0], cfg[Cfg.HF_CELL]
    X, Y, psi = y[i, 0], y[i, 1], y[i, 2]
    slope, fall_cos, fall_sin, off_map, t_c, t_r, m_s, m_c = ground_and_tilt(
        field, x0, y0, cell, X, Y, psi, geom[Geom.WHEEL_X], geom[Geom.WHEEL_Y], loads
    )
    rover[i, Rover.SLOPE] = slope
    rover[i, Rover.FALL_COS] = fall_cos
    rover[i, Rover.FALL_SIN] = fall_sin
    rover[i, Rover.TILT_C], rover[i, Rover.TILT_R] = t_c, t_r
    rover[i, Rover.TILT_MS], rover[i, Rover.TILT_MC] = m_s, m_c
    ahead = cfg[Cfg.SLOPE_PREVIEW]
    if ahead > 0.0:
        s, c = sincos(psi)
        slope, fall_cos, fall_sin, _ = local_ground(
            field, x0, y0, cell, X + ahead * c, Y + ahead * s, psi, geom[Geom.WHEEL_X],
            geom[Geom.WHEEL_Y],
        )  # fmt: skip
        rover[i, Rover.SLOPE_AHEAD] = slope
        rover[i, Rover.FALL_COS_AHEAD] = fall_cos
        rover[i, Rover.FALL_SIN_AHEAD] = fall_sin
    return off_map


@njit(**JIT_OPTIONS)
def prepare_rover(i, b, action, state, model, wheel, lane, ys, act):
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
    # on a height field the ground under the rover now is in its table already: found at
    # the last period's end (finish_rover) or at the episode's start (start_episode)
    # what the loads fix over the period (hoisted out of the RK4 stages: the same values)
    cos_slope = math.cos(rov[Rover.SLOPE])
    lane[Lane.MASS, b] = rov[Rover.MASS]
    lane[Lane.INERTIA, b] = rov[Rover.YAW_INERTIA]
    lane[Lane.DAMPING, b] = rov[Rover.LAG_DAMPING]
    lane[Lane.DOWN, b] = rov[Rover.MASS] * rov[Rover.GRAVITY] * math.sin(rov[Rover.SLOPE])
    lane[Lane.FALL_COS, b] = rov[Rover.FALL_COS]
    lane[Lane.FALL_SIN, b] = rov[Rover.FALL_SIN]
    lane[Lane.TILT_C, b], lane[Lane.TILT_R, b] = rov[Rover.TILT_C], rov[Rover.TILT_R]
    lane[Lane.TILT_MS, b], lane[Lane.TILT_MC, b] = rov[Rover.TILT_MS], rov[Rover.TILT_MC]
    for w in range(nw):
        fz = flat_loads[i, w] * cos_slope
        wheel[w, Work.FZ, b] = fz
        wheel[w, Work.SLIP_RATIO, b] = 0.0  # set by the soil's wheels; 0 on firm ground
        wheel[w, Work.SINKAGE, b] = 0.0
        wheel[w, Work.IMMOBILISED, b] = 0.0
        wheel[w, Work.SOIL_LI, b] = -1.0  # the load's place in the soil's table: not yet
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
def finish_rover(i, b, state, model, paths, out, wheel, ys, act, unstable, wheel_info):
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
    seg, prog, cross, err, _ = rover_path_errors(i, y, path_index, paths, cfg, icfg)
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
    immobilised = False  # a wheel sunk to its axle (soft soil)
    for w in range(nw):
        immobilised = immobilised or wheel[w, Work.IMMOBILISED, b] != 0.0
    off_map = False  # a wheel past the height field's edge
    if icfg[ICfg.HEIGHT_FIELD] != 0:
        off_map = ground_under(i, y, rover, model[2], cfg, model[8], model[1][i])
    terminated = (abs(cross) > cfg[Cfg.MAX_CROSS_TRACK] or success or unstable or immobilised
                  or off_map)  # fmt: skip
    flags[Flag.TERMINATED, i] = terminated
    flags[Flag.TRUNCATED, i] = (
        icfg[ICfg.MAX_STEPS] >= 0 and steps[i] >= icfg[ICfg.MAX_STEPS] and not terminated
    )
    flags[Flag.SUCCESS, i] = success
    flags[Flag.SIM_UNSTABLE, i] = unstable
    flags[Flag.IMMOBILISED, i] = immobilised
    flags[Flag.OFF_MAP, i] = off_map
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
    soil_load = cfg[Cfg.SOIL_LOAD]  # > 0 on soil
    for w in range(nw if wheel_info else 0):
        fz, drive, fy = wheel[w, Work.FZ, b], wheel[w, Work.DRIVE, b], wheel[w, Work.FY, b]
        wheel_out[WheelOut.WHEEL_SLIP_ANGLE, i, w] = math.atan(cur[6 + w])
        wheel_out[WheelOut.WHEEL_STEER, i, w] = wheel[w, Work.STEER, b]
        wheel_out[WheelOut.WHEEL_FX, i, w] = drive
        wheel_out[WheelOut.WHEEL_MOTOR_FORCE, i, w] = wheel[w, Work.MOTOR, b]
        wheel_out[WheelOut.WHEEL_FY, i, w] = fy
        wheel_out[WheelOut.WHEEL_MZ, i, w] = wheel[w, Work.MZ, b]
        wheel_out[WheelOut.WHEEL_FZ, i, w] = fz
        if soil_load > 0.0:  # the share of the soil's capacities: command and lateral force
            wheel_out[WheelOut.FRICTION_UTILISATION, i, w] = friction_utilisation(
                wheel[w, Work.MOTOR, b], fy, cfg[Cfg.SOIL_TORQUE_CAP] * fz,
                cfg[Cfg.SOIL_LATERAL_CAP] * fz,
            )  # fmt: skip
        else:  # the friction ellipse of the tire law
            wheel_out[WheelOut.FRICTION_UTILISATION, i, w] = friction_utilisation(
                drive, fy, wheel[w, Work.LIMIT, b], wheel[w, Work.MU_FZ, b]
            )
        wheel_out[WheelOut.WHEEL_SLIP_RATIO, i, w] = wheel[w, Work.SLIP_RATIO, b]
        wheel_out[WheelOut.WHEEL_SINKAGE, i, w] = wheel[w, Work.SINKAGE, b]
    return length, cross, err, prog


@njit(cache=True)
def _compiled_fingerprint():
    return _jit.FINGERPRINT


_jit.check_cache(globals(), _compiled_fingerprint)
