"""The right-hand side of a block of rovers: the wheel forces and body accelerations of eq.
27 with the tire lag, over SIMD lanes of rovers or of one rover's wheels."""

from __future__ import annotations

import math

from numba import njit
from numba.core import types
from numba.extending import overload

from ... import _jit
from ..._jit import JIT_OPTIONS
from ..._vmath import sincos
from ...physics.dynamics import (
    body_rates_on_ground,
    lagged_wheel,
    wheel_powers,
    yaw_moment,
)
from ...physics.soil_dynamics import soil_wheel, soil_wheel_forces, soil_wheel_inputs
from ...physics.soil_table import drive_lookup, load_coordinate
from ...physics.terramechanics import ENTRY_ANGLE_LIMIT
from ...terrain.ground import heading_on_ground, patch_push
from ..layout import (
    N_ACC,
    N_WORK,
    SIMD_MIN,
    SPREAD_LANES,
    Cfg,
    Geom,
    ICfg,
    Lane,
    Mode,
    Spread,
    Work,
)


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
def block_rhs(nb, src, out, wheel, lane, spread, geom, cfg, icfg, last, soil):
    """d/dt of the states of the nb rovers of a block, [X, Y, psi, u, v, r, s_1..s_2n,
    E_drive, E_roll, E_slide] x lanes (rover index last, so that the loops over the rovers
    compile to SIMD code from SIMD_MIN rovers on): :func:`rover_gym.physics.dynamics.relaxed_rhs`.

    ``wheel`` (2n, N_WORK, BLOCK) holds the per-wheel inputs (rows COMMAND, COS, SIN and
    the load constants LIMIT .. EXP_RATE of :data:`.layout.Work`) and receives the forces,
    speeds and slip rates of this evaluation (MOTOR .. BODY_Y; in a block of fewer than
    SIMD_MIN rovers only at the ``last`` evaluation of the period); ``lane`` (N_LANE, BLOCK)
    the per-rover parameters (MASS .. DOWN of :data:`.layout.Lane`), and its rows ACC_* are
    scratch; ``spread`` (nb, chunks, N_WORK + N_SPREAD, SPREAD_LANES) holds a block of
    fewer than SIMD_MIN rovers' inputs wheel-major (:func:`spread_inputs`). Every array the
    SIMD loops touch has constant inner dimensions, so LLVM sees fixed offsets between them
    and needs few aliasing checks.

    ``soil``: None on firm ground (numba then prunes the soil's code from the compilation),
    or the soil table of :func:`soil_rhs`, which then evaluates the wheels instead."""
    nw = geom.shape[1]
    simd = nb >= SIMD_MIN
    par = (cfg[Cfg.SIGMA], cfg[Cfg.MAX_WHEEL_SPEED], cfg[Cfg.MAX_POWER], cfg[Cfg.M0],
           cfg[Cfg.C1])  # fmt: skip
    steered = icfg[ICfg.MODE] != Mode.SLIP
    interaction = icfg[ICfg.INTERACTION] != 0
    tilt = icfg[ICfg.HEIGHT_FIELD] != 0  # the wheels' patches push on a height field
    if soil is not None:  # pruned from firm ground's compilation
        soil_wheels(nb, src, out, wheel, lane, geom, cfg, icfg, soil, last)
    elif simd:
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
            _body(b, src, out, lane, tilt)
    else:
        # rover by rover, its wheels as the SIMD lanes (``spread``, :func:`spread_inputs`;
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
            _body(b, src, out, lane, tilt)


@njit(**JIT_OPTIONS)
def soil_rhs(nb, src, out, wheel, lane, geom, cfg, icfg, soil, last):
    """:func:`block_rhs` on soft soil (:func:`~rover_gym.physics.soil_dynamics.soil_wheel`,
    with the table ``soil``, :meth:`~rover_gym.physics.soil_table.SoilTable.kernel_values`):
    the same sums and body rates, the drive power as torque times wheel speed and the soil's
    loss in the rolling row. Each wheel's place on the table's load axis is found at its
    first evaluation of the period (rows SOIL_LI, SOIL_LF), its search starts at its last
    slip ratio, and its sinkage is computed at the period's end (``last``) for the info.

    From SIMD_MIN rovers on, in three passes over the rovers, wheel by wheel: what comes
    before the table (:func:`~rover_gym.physics.soil_dynamics.soil_wheel_inputs`, SIMD
    lanes of rovers), the table's lookups (scalar: a search does not vectorise), what
    comes after (:func:`~rover_gym.physics.soil_dynamics.soil_wheel_forces`, SIMD), the
    intermediates in the wheel's SOIL_* rows; fewer rovers rover by rover. The same
    operations in the same order either way, so the same bits. The step reaches it through
    :func:`soil_wheels`, which writes it into the step's compilation."""
    nw = geom.shape[1]
    steered = icfg[ICfg.MODE] != Mode.SLIP
    tilt = icfg[ICfg.HEIGHT_FIELD] != 0
    sigma, top_speed, power = cfg[Cfg.SIGMA], cfg[Cfg.MAX_WHEEL_SPEED], cfg[Cfg.MAX_POWER]
    radius, static_load = cfg[Cfg.WHEEL_RADIUS], cfg[Cfg.SOIL_LOAD]
    cap = cfg[Cfg.SOIL_LATERAL_CAP]
    n_load = soil.shape[1] + 1
    if nb < SIMD_MIN:
        for b in range(nb):
            u, v, r = src[3, b], src[4, b], src[5, b]
            damping = lane[Lane.DAMPING, b]
            for q in range(N_ACC):
                lane[q, b] = 0.0
            for w in range(nw):
                fz = wheel[w, Work.FZ, b]
                _soil_load_place(wheel, w, b, fz, static_load, n_load)
                wx, wy = geom[Geom.WHEEL_X, w], geom[Geom.WHEEL_Y, w]
                f = soil_wheel(
                    u, v, r, src[6 + w, b], wx, wy, wheel[w, Work.COS, b], wheel[w, Work.SIN, b],
                    wheel[w, Work.COMMAND, b], fz, int(wheel[w, Work.SOIL_LI, b]),
                    wheel[w, Work.SOIL_LF, b], wheel[w, Work.SLIP_RATIO, b],
                    wheel[w, Work.SLIP_LIMIT, b], wheel[w, Work.HALF_LIMIT, b], damping, sigma,
                    top_speed, power, cap, steered, soil,
                )  # fmt: skip
                body_x, body_y, rate, motor, net, lat, l_speed, t_speed = f[:8]
                _store(wheel, w, b, (body_x, body_y, rate, motor, net, lat, 0.0, l_speed, t_speed))
                wheel[w, Work.SLIP_RATIO, b] = f[8]
                _soil_sinkage(wheel, w, b, f[9], radius, last)
                _soil_accumulate(lane, b, body_x, body_y, wx, wy, f[10], f[11], lat, t_speed)
                out[6 + w, b] = rate
            _body(b, src, out, lane, tilt)
        return
    for w in range(nw):  # before the table, SIMD over the rovers
        wx, wy = geom[Geom.WHEEL_X, w], geom[Geom.WHEEL_Y, w]
        for b in range(nb):
            l_speed, t_speed, _, q, abs_beta, rate = soil_wheel_inputs(
                src[3, b], src[4, b], src[5, b], src[6 + w, b], wx, wy, wheel[w, Work.COS, b],
                wheel[w, Work.SIN, b], wheel[w, Work.COMMAND, b], wheel[w, Work.FZ, b],
                wheel[w, Work.SLIP_LIMIT, b], wheel[w, Work.HALF_LIMIT, b], sigma, top_speed,
                power, steered,
            )  # fmt: skip
            wheel[w, Work.VL, b], wheel[w, Work.VT, b] = l_speed, t_speed
            wheel[w, Work.SOIL_Q, b], wheel[w, Work.SOIL_BETA, b] = q, abs_beta
            wheel[w, Work.SLIP_RATE, b] = rate
    for w in range(nw):  # the table, rover by rover
        for b in range(nb):
            _soil_load_place(wheel, w, b, wheel[w, Work.FZ, b], static_load, n_load)
            slip_ratio, pull, lateral, theta_f, q = drive_lookup(
                wheel[w, Work.SOIL_Q, b], wheel[w, Work.SOIL_BETA, b],
                int(wheel[w, Work.SOIL_LI, b]), wheel[w, Work.SOIL_LF, b], soil,
                wheel[w, Work.SLIP_RATIO, b],
            )  # fmt: skip
            wheel[w, Work.SLIP_RATIO, b], wheel[w, Work.SOIL_PULL, b] = slip_ratio, pull
            wheel[w, Work.SOIL_LAT, b], wheel[w, Work.SOIL_Q, b] = lateral, q
            _soil_sinkage(wheel, w, b, theta_f, radius, last)
    for w in range(nw):  # after the table, SIMD over the rovers
        for b in range(nb):
            l_speed = wheel[w, Work.VL, b]
            body_x, body_y, motor, net, lat, drive_power, loss = soil_wheel_forces(
                src[6 + w, b], wheel[w, Work.COS, b], wheel[w, Work.SIN, b],
                wheel[w, Work.FZ, b], l_speed, 1.0 if l_speed >= 0.0 else -1.0,
                wheel[w, Work.SLIP_RATE, b], wheel[w, Work.SLIP_RATIO, b],
                wheel[w, Work.SOIL_PULL, b], wheel[w, Work.SOIL_LAT, b],
                wheel[w, Work.SOIL_Q, b], lane[Lane.DAMPING, b], sigma, cap, steered,
            )  # fmt: skip
            wheel[w, Work.BODY_X, b], wheel[w, Work.BODY_Y, b] = body_x, body_y
            wheel[w, Work.MOTOR, b], wheel[w, Work.DRIVE, b] = motor, net
            wheel[w, Work.FY, b], wheel[w, Work.MZ, b] = lat, 0.0
            wheel[w, Work.SOIL_POWER, b], wheel[w, Work.SOIL_LOSS, b] = drive_power, loss
    for q in range(N_ACC):
        for b in range(nb):
            lane[q, b] = 0.0
    for w in range(nw):
        wx, wy = geom[Geom.WHEEL_X, w], geom[Geom.WHEEL_Y, w]
        for b in range(nb):
            _soil_accumulate(lane, b, wheel[w, Work.BODY_X, b], wheel[w, Work.BODY_Y, b], wx, wy,
                             wheel[w, Work.SOIL_POWER, b], wheel[w, Work.SOIL_LOSS, b],
                             wheel[w, Work.FY, b], wheel[w, Work.VT, b])  # fmt: skip
    for w in range(nw):
        for b in range(nb):
            out[6 + w, b] = wheel[w, Work.SLIP_RATE, b]
    for b in range(nb):
        _body(b, src, out, lane, tilt)


def soil_wheels(nb, src, out, wheel, lane, geom, cfg, icfg, soil, last):
    """:func:`soil_rhs`, written into the compilation of its caller wherever ``soil`` is a
    table, and nothing where it is None. Inlined, its passes see that the scratch arrays
    (allocated in :func:`~.step.step_block`) have constant inner dimensions, and LLVM
    vectorises them over the rovers; called out of line, they ran scalar. Inlined by type
    (an overload), not by numba's ``inline="always"``, which would first copy the soil's
    code into firm ground's compilation, then prune it there, and lengthen that
    compilation several times over. The interpreter's twin runs soil_rhs's."""
    _jit.interpreted(soil_rhs)(nb, src, out, wheel, lane, geom, cfg, icfg, soil, last)


@overload(soil_wheels, inline="always", jit_options=JIT_OPTIONS)
def _soil_wheels_compiled(nb, src, out, wheel, lane, geom, cfg, icfg, soil, last):
    """:func:`soil_wheels` when compiled: soil_rhs's body for a table, nothing for None."""
    if isinstance(soil, types.NoneType):
        return lambda nb, src, out, wheel, lane, geom, cfg, icfg, soil, last: None
    return soil_rhs.py_func


@njit(**JIT_OPTIONS, inline="always")
def _soil_load_place(wheel, w, b, fz, static_load, n_load):
    """Wheel w's place on the table's load axis (rows SOIL_LI, SOIL_LF), found at the
    period's first evaluation (its rows hold -1 until then)."""
    if wheel[w, Work.SOIL_LI, b] < 0.0:
        li, lf = load_coordinate(fz / static_load, n_load)
        wheel[w, Work.SOIL_LI, b], wheel[w, Work.SOIL_LF, b] = li, lf


@njit(**JIT_OPTIONS, inline="always")
def _soil_sinkage(wheel, w, b, theta_f, radius, last):
    """Whether wheel w has sunk to its axle, and (``last``) its sinkage for the info."""
    wheel[w, Work.IMMOBILISED, b] = 1.0 if theta_f >= ENTRY_ANGLE_LIMIT else 0.0
    if last:
        entry = min(theta_f, ENTRY_ANGLE_LIMIT)
        wheel[w, Work.SINKAGE, b] = radius * (1.0 - math.cos(entry))


@njit(**JIT_OPTIONS, inline="always")
def _soil_accumulate(lane, b, body_x, body_y, wx, wy, drive_power, loss, lat, t_speed):
    """Add one wheel on soil to the sums of eq. 27 (no aligning moment) and the powers."""
    lane[Lane.ACC_X, b] += body_x
    lane[Lane.ACC_Y, b] += body_y
    lane[Lane.ACC_YAW, b] += yaw_moment(body_x, body_y, 0.0, wx, wy)
    lane[Lane.ACC_DRIVE, b] += drive_power
    lane[Lane.ACC_ROLL, b] += loss
    lane[Lane.ACC_SLIDE, b] += lat * t_speed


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
def spread_inputs(nb, wheel, geom, spread):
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
def _body(b, src, out, lane, tilt):
    """Lane b of the body derivatives (eqs. 16 and 27) and the powers, from the wheel sums
    in ``lane``; ``tilt``: on a height field, with the push of the wheels' patches
    (:func:`~rover_gym.terrain.ground.ground_and_tilt`)."""
    sin_psi, cos_psi = sincos(src[2, b])
    sin_h, cos_h = heading_on_ground(sin_psi, cos_psi, lane[Lane.FALL_COS, b],
                                     lane[Lane.FALL_SIN, b])  # fmt: skip
    sum_x, sum_y, sum_n = lane[Lane.ACC_X, b], lane[Lane.ACC_Y, b], lane[Lane.ACC_YAW, b]
    if tilt:
        sum_x, sum_y, sum_n = patch_push(
            sum_x, sum_y, sum_n, lane[Lane.TILT_C, b], lane[Lane.TILT_R, b],
            lane[Lane.TILT_MS, b], lane[Lane.TILT_MC, b], sin_h, cos_h,
        )  # fmt: skip
    rates = body_rates_on_ground(
        sin_psi, cos_psi, src[3, b], src[4, b], src[5, b], sum_x, sum_y, sum_n,
        lane[Lane.MASS, b], lane[Lane.INERTIA, b], lane[Lane.DOWN, b], sin_h, cos_h,
    )  # fmt: skip
    out[0, b], out[1, b], out[2, b], out[3, b], out[4, b], out[5, b] = rates
    n = out.shape[0]
    out[n - 3, b] = lane[Lane.ACC_DRIVE, b]
    out[n - 2, b] = lane[Lane.ACC_ROLL, b]
    out[n - 1, b] = -lane[Lane.ACC_SLIDE, b]


@njit(cache=True)
def _compiled_fingerprint():
    return _jit.FINGERPRINT


_jit.check_cache(globals(), _compiled_fingerprint)
