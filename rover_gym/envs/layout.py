"""Array layouts of the compiled env step (no numba import here).

Every array the kernel reads or writes has its own :class:`enum.IntEnum` of rows or columns,
built from a list of names, so that two names of one array can never share an index and
a name of one array can never be read as a column of another (``Cfg.W_CONTROL_RATE`` and
``Work.SLIP_RATE`` live in different namespaces). numba compiles enum members to constants.

Where the names are also public keys (reward terms, info keys), the enum is built from the
public list, so the two cannot drift apart.
"""

from __future__ import annotations

import enum

from ..tasks import REWARD_TERMS

__all__ = [
    "Rover",
    "Geom",
    "Cfg",
    "ICfg",
    "Mode",
    "WheelOut",
    "ScalarOut",
    "Flag",
    "Work",
    "Lane",
    "ENUMS",
    "WHEEL_INFO",
    "SCALAR_INFO",
    "REWARD_COLUMNS",
    "N_ACC",
    "FLUSH_BELOW",
    "BLOCK",
    "SIMD_MIN",
]


def _layout(name: str, names) -> type[enum.IntEnum]:
    """An IntEnum of ``names`` numbered 0, 1, 2, ... (unique by construction)."""
    names = names.split() if isinstance(names, str) else list(names)
    return enum.unique(enum.IntEnum(name, names, start=0, module=__name__))


# per-rover parameters, columns of the rover table (N, len(Rover)); TARGET_SPEED: the
# episode's target speed
Rover = _layout(
    "Rover", "MASS YAW_INERTIA MU_Y MU_X STIFFNESS LAG_DAMPING GRAVITY SLOPE TARGET_SPEED"
)
# geometry rows (len(Geom), 2n): wheel position, side (-1 left, +1 right), front-axle mask
Geom = _layout("Geom", "WHEEL_X WHEEL_Y SIDE FRONT")
# configuration floats (len(Cfg),); the reward weights in REWARD_TERMS order
REWARD_WEIGHT_NAMES = tuple(f"W_{term.upper()}" for term in REWARD_TERMS)
Cfg = _layout(
    "Cfg",
    [
        "MAX_DRIVE",
        "MAX_DIFF",
        "MAX_STEER",
        "STEER_RATE_LIMIT",
        "MAX_POWER",
        "MAX_WHEEL_SPEED",
        "ROLLING",
        "SIGMA",
        "SUBSTEP",
        "CONTROL_DT",
        "MAX_CROSS_TRACK",
        "SPACING",
        "A_DIST",
        "B_DIST",
        "WHEELBASE",
        "M0",
        "C1",
        *REWARD_WEIGHT_NAMES,
        "R_REF",
        "GRAVITY_OBS_SCALE",
        "ROLLING_SPEED_SCALE",
    ],
)
REWARD_COLUMNS = tuple(Cfg[name] for name in REWARD_WEIGHT_NAMES)
# configuration integers (len(ICfg),); SPEED_OBS: 1 if the observation ends with the target
# speed
ICfg = _layout("ICfg", "MODE SUBSTEPS INTERACTION MAX_STEPS BACK AHEAD SPEED_OBS")
Mode = _layout("Mode", "SLIP ACKERMANN TWO_ANGLE FRONT")
# per-wheel outputs (len(WheelOut), N, 2n), one row per info key
WHEEL_INFO = (
    "wheel_slip_angle",
    "wheel_steer",
    "wheel_fx",
    "wheel_motor_force",
    "wheel_fy",
    "wheel_mz",
    "wheel_fz",
    "friction_utilisation",
)
WheelOut = _layout("WheelOut", [key.upper() for key in WHEEL_INFO])
# per-rover outputs (len(ScalarOut), N): the reward terms (REWARD_TERMS order), the scalar
# info keys, then the reward
SCALAR_INFO = (
    "drive_power",
    "rolling_power",
    "sliding_power",
    "drive_energy",
    "rolling_energy",
    "sliding_energy",
    "cross_track",
    "heading_error",
    "speed",
    "progress",
    "path_length",
    "slope",
)
ScalarOut = _layout(
    "ScalarOut",
    [f"TERM_{term.upper()}" for term in REWARD_TERMS]
    + [k.upper() for k in SCALAR_INFO]
    + ["REWARD"],
)
# flags (len(Flag), N)
Flag = _layout("Flag", "TERMINATED TRUNCATED SUCCESS SIM_UNSTABLE")
# per-wheel rows of a block in the kernel, (2n, len(Work), BLOCK): the inputs and loads,
# the forces and slip rate of the last evaluation, then the quantities held over a control
# period (one constant-size chunk per wheel, so that the SIMD loops see fixed offsets)
Work = _layout(
    "Work",
    "COMMAND STEER COS SIN FZ MOTOR DRIVE FY MZ SLIP_RATE VL VT BODY_X BODY_Y "
    "LIMIT MU_FZ EXP_RATE ROLL SLIP_LIMIT HALF_LIMIT",
)
# per-rover rows of a block, (len(Lane), BLOCK): the force and power sums over the wheels of
# one evaluation (the first N_ACC rows), then mass, yaw inertia, tire-lag damping and the
# downhill weight
Lane = _layout("Lane", "ACC_X ACC_Y ACC_YAW ACC_DRIVE ACC_ROLL ACC_SLIDE MASS INERTIA DAMPING DOWN")
N_ACC = Lane.ACC_SLIDE + 1

ENUMS = (Rover, Geom, Cfg, ICfg, Mode, WheelOut, ScalarOut, Flag, Work, Lane)

# after every control period the kernel sets state entries below this magnitude to zero: a
# coasting rover's speed decays exponentially and subnormal floats (below 2.2e-308) make x86
# arithmetic 5-10x slower; no physical quantity here is meaningful below 1e-100
FLUSH_BELOW = 1e-100
# rovers stepped together; a block of SIMD_MIN rovers or more runs its loops wheel by wheel
# over all lanes (SIMD code), a smaller one rover by rover (faster there, same bits)
BLOCK = 32
SIMD_MIN = 4


def fingerprint() -> list:
    """Every name and value of the layouts (the kernels' cache guard compiles it in)."""
    out = [(cls.__name__, m.name, int(m)) for cls in ENUMS for m in cls]
    return out + [("FLUSH_BELOW", FLUSH_BELOW), ("BLOCK", BLOCK), ("SIMD_MIN", SIMD_MIN)]
