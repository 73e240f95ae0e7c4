"""Array layouts of the compiled env step (no numba import here).

Every array the kernel reads or writes has its own :class:`enum.IntEnum` of rows or columns,
built from a list of names, so that two names of one array can never share an index and
a name of one array can never be read as a column of another (``Cfg.W_CONTROL_RATE`` and
``Work.SLIP_RATE`` live in different namespaces). numba compiles enum members to constants.

Where the names are also public keys (reward terms, info keys), the enum is built from the
public list, so the two cannot drift apart.

One module: every layout the kernel indexes, with the observation and action layouts
whose tables the kernel reads, so that a new row, column or element is added in one place
beside all the others it must not collide with.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from gymnasium import spaces

from .reward import REWARD_TERMS

__all__ = [
    "Rover",
    "Geom",
    "Cfg",
    "Draw",
    "Drawn",
    "ICfg",
    "Mode",
    "Integrator",
    "INTEGRATORS",
    "Etd",
    "WheelOut",
    "ScalarOut",
    "Flag",
    "Work",
    "Lane",
    "Spread",
    "ENUMS",
    "WHEEL_INFO",
    "SCALAR_INFO",
    "REWARD_COLUMNS",
    "N_ACC",
    "FLUSH_BELOW",
    "BLOCK",
    "SIMD_MIN",
    "SPREAD_LANES",
    "LAG_STEP",
    "R_REF",
    "GRAVITY_OBS_SCALE",
    "ObsSource",
    "ObsCode",
    "ObsScale",
    "ObsElement",
    "ObservationLayout",
    "ActionElement",
    "ActionLayout",
]


def _layout(name: str, names) -> type[enum.IntEnum]:
    """An IntEnum of ``names`` numbered 0, 1, 2, ... (unique by construction)."""
    names = names.split() if isinstance(names, str) else list(names)
    return enum.unique(enum.IntEnum(name, names, start=0, module=__name__))


# per-rover parameters, columns of the rover table (N, len(Rover)); TARGET_SPEED: the
# episode's target speed; on a height field SLOPE is the local ground's, set every control
# period, and FALL_COS, FALL_SIN the cosine and sine of the angle that turns the heading into
# the heading measured from the contour line of that ground (1 and 0 on a plane, whose
# contour line is the x axis); MAP: the episode's map among the model's height fields; the
# *_AHEAD columns: the same of the ground slope_preview ahead along the heading; TILT_*: the
# push of the wheels' own contact patches where they tilt from that ground (t_c, t_r, m_s,
# m_c of rover_gym.terrain.ground.ground_and_tilt; 0 on a plane)
Rover = _layout(
    "Rover",
    "MASS YAW_INERTIA MU_Y MU_X STIFFNESS LAG_DAMPING GRAVITY SLOPE TARGET_SPEED FALL_COS "
    "FALL_SIN MAP SLOPE_AHEAD FALL_COS_AHEAD FALL_SIN_AHEAD TILT_C TILT_R TILT_MS TILT_MC",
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
        "SPEED_TARGET",  # 1: the target speed is the speed's; 0: a turn on the spot, at rest
        "TURN_RATE",  # 1 / (the farthest wheel's distance from G) (1/m): turn's reference
        "TURN_TOLERANCE",
        "WHEEL_RADIUS",  # on soil: the wheel radius (m), the load its table is scaled by (N)
        "SOIL_LOAD",
        "SOIL_LATERAL_CAP",  # and the soil's largest lateral force over the load (-)
        "SOIL_TORQUE_CAP",  # and the largest command over the load it takes straight (-)
        "HF_X0",  # a height field's first node (m) and cell size (m)
        "HF_Y0",
        "HF_CELL",
        "SLOPE_PREVIEW",  # the distance ahead of the ground the observation previews (m)
        *REWARD_WEIGHT_NAMES,
    ],
)
REWARD_COLUMNS = tuple(Cfg[name] for name in REWARD_WEIGHT_NAMES)
# what an episode's draws need (len(Draw),), set from the configuration: the slope (deg, a
# range lo..hi when HI >= LO, else SLOPE_DEG; its randomisation share, 0 for none), the
# random task's path (PATH_SAMPLES samples, MIN_RADIUS, MODES; RANDOM_PATH 1), the turn on
# the spot (POINT_TURN 1; TURN_ANGLE, NaN: drawn, |angle| in TURN_LO..TURN_HI), the initial
# offsets, the target speed (a range when TARGET_HI >= TARGET_LO), the maps (MAPS, drawn if > 1)
Draw = _layout(
    "Draw",
    "SLOPE_DEG SLOPE_LO SLOPE_HI SLOPE_RAND RANDOM_PATH PATH_SAMPLES MIN_RADIUS MODES POINT_TURN "
    "TURN_ANGLE TURN_LO TURN_HI LATERAL HEADING SPEED_FRAC TARGET TARGET_LO TARGET_HI MAPS",
)
# an episode's drawn values (len(Drawn),): slope (rad), turn angle (rad, NaN: no turn),
# lateral offset (m), heading offset (rad), initial speed share, target speed (m/s), map
Drawn = _layout("Drawn", "SLOPE TURN_ANGLE OFFSET DPSI SPEED_SHARE TARGET MAP")
# configuration integers (len(ICfg),)
# (HEIGHT_FIELD: 1 on a height field, whose heights are the model's last array, one map
# or a pool of them stacked (maps, ny, nx))
ICfg = _layout(
    "ICfg", "MODE SUBSTEPS MAX_SUBSTEPS INTERACTION MAX_STEPS BACK AHEAD POINT_TURN HEIGHT_FIELD"
)
Mode = _layout("Mode", "SLIP ACKERMANN TWO_ANGLE FRONT")
# the substep's method (the env's ``integrator``): classical RK4, or the exponential RK4
# that takes the tire lag's relaxation of the slips exactly (rover_gym.physics.integrators)
Integrator = _layout("Integrator", "RK4 ETDRK4")
INTEGRATORS = tuple(m.name.lower() for m in Integrator)
# per slip and lane, the exponential RK4's linear part (the lag rate, 1/s) and its weights
# (rover_gym.physics.integrators.etd_weights), set at the start of each substep
Etd = _layout("Etd", "LAM HALF FULL P B1 B2 B4")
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
    "wheel_slip_ratio",
    "wheel_sinkage",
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
Flag = _layout("Flag", "TERMINATED TRUNCATED SUCCESS SIM_UNSTABLE IMMOBILISED OFF_MAP")
# per-wheel rows of a block in the kernel, (2n, len(Work), BLOCK): the inputs and loads,
# the forces and slip rate of the last evaluation, then the quantities held over a control
# period, then a soil evaluation's intermediates between its passes (one constant-size
# chunk per wheel, so that the SIMD loops see fixed offsets)
Work = _layout(
    "Work",
    "COMMAND STEER COS SIN FZ MOTOR DRIVE FY MZ SLIP_RATE VL VT BODY_X BODY_Y "
    "LIMIT MU_FZ EXP_RATE ROLL SLIP_LIMIT HALF_LIMIT SLIP_RATIO SINKAGE IMMOBILISED "
    "SOIL_LI SOIL_LF SOIL_Q SOIL_BETA SOIL_PULL SOIL_LAT SOIL_POWER SOIL_LOSS",
)
# per-rover rows of a block, (len(Lane), BLOCK): the force and power sums over the wheels of
# one evaluation (the first N_ACC rows), then mass, yaw inertia, tire-lag damping, the
# downhill weight, the ground's direction and the patches' push (the rover table's TILT_*)
Lane = _layout(
    "Lane",
    "ACC_X ACC_Y ACC_YAW ACC_DRIVE ACC_ROLL ACC_SLIDE MASS INERTIA DAMPING DOWN FALL_COS FALL_SIN "
    "TILT_C TILT_R TILT_MS TILT_MC",
)
# a block of fewer than SIMD_MIN rovers takes each rover's wheels as the SIMD lanes instead:
# its per-wheel inputs are copied, wheel-major, into rows of a (rovers, N_WORK + len(Spread),
# lanes) scratch (the Work rows, then these), the lanes padded to a multiple of SPREAD_LANES
# with copies of the last wheel (for one rover, its wheels as lanes beat scalar code)
Spread = _layout("Spread", "WHEEL_X WHEEL_Y SLIP")
SPREAD_LANES = 4
N_ACC = Lane.ACC_SLIDE + 1
# the sizes of the kernel's scratch layouts
N_LANE = len(Lane)
N_WORK = len(Work)
N_DRAWN = len(Drawn)
N_SPREAD = len(Spread)
N_ETD = len(Etd)
N_TERMS = len(REWARD_COLUMNS)  # the reward terms are the first rows of ScalarOut

# what an observation element is: its source (ObsSource), an argument (the look-ahead index,
# the action index or the control angle's index) and whether it is divided by the episode's
# target speed (then the divisor is not used)
ObsSource = _layout(
    "ObsSource",
    "U V R CROSS_TRACK HEADING_ERROR SPEED_ERROR CURVATURE GRAVITY_X GRAVITY_Y PREV_ACTION "
    "CONTROL_ANGLE TARGET_SPEED GRAVITY_X_AHEAD GRAVITY_Y_AHEAD",
)
ObsCode = _layout("ObsCode", "SOURCE ARG BY_SPEED")  # rows of the (3, D) integer table
ObsScale = _layout("ObsScale", "FACTOR DIVISOR")  # rows of the (2, D) float table

ENUMS = (
    Rover,
    Geom,
    Cfg,
    Draw,
    Drawn,
    ICfg,
    Mode,
    Integrator,
    Etd,
    WheelOut,
    ScalarOut,
    Flag,
    Work,
    Lane,
    Spread,
    ObsSource,
    ObsCode,
    ObsScale,
)

# after every control period the kernel sets state entries below this magnitude to zero: a
# coasting rover's speed decays exponentially and subnormal floats (below 2.2e-308) make x86
# arithmetic several times slower; no physical quantity here is meaningful below 1e-100
FLUSH_BELOW = 1e-100
# the tire lag's stability bound on a substep h: w h / sigma <= LAG_STEP, w the contact
# speed of the rover's fastest wheel at the start of the control period (RK4 measured stable
# to 2.0 on a turn at a 10 m/s wheel-speed limit, unstable at 2.5); a rover whose wheels are
# that fast gets more substeps than ``substeps`` in that period
LAG_STEP = 1.25
# rovers stepped together; a block of SIMD_MIN rovers or more runs its loops wheel by wheel
# over all lanes (SIMD code), a smaller one rover by rover (faster there, same bits)
BLOCK = 32
SIMD_MIN = 4


def fingerprint() -> list:
    """Every name and value of the layouts (the kernels' cache guard compiles it in)."""
    out = [(cls.__name__, m.name, int(m)) for cls in ENUMS for m in cls]
    return out + [("FLUSH_BELOW", FLUSH_BELOW), ("BLOCK", BLOCK), ("SIMD_MIN", SIMD_MIN),
                  ("LAG_STEP", LAG_STEP), ("SPREAD_LANES", SPREAD_LANES)]  # fmt: skip


# ----------------------------------------------------------------------------- spaces
# The observation and the action, defined once from the configuration: names, what each
# element is and how it is scaled. The env's spaces, the kernel's observation (it reads the
# codes and scales below), the controllers' decoding and the documentation all use these.

R_REF = 5.0  # m: reference radius that scales yaw rate and curvature in the observation
GRAVITY_OBS_SCALE = 0.25  # the slope's gravity components are divided by g times this
OBS_LIMIT = 10.0  # observations are clipped to +-10 (NaN -> 0)


@dataclass(frozen=True)
class ObsElement:
    """One observation element: ``value * factor / divisor`` (the divisor is the episode's
    target speed where ``by_speed``) of the physical quantity ``source``."""

    name: str
    source: int
    arg: int
    factor: float
    divisor: float
    by_speed: bool
    unit: str
    meaning: str

    @property
    def scaling(self) -> str:
        """The scaling in words, for the documentation."""
        parts = []
        if self.factor != 1.0:
            parts.append(f"* {self.factor:g}")
        if self.by_speed:
            parts.append("/ target speed")
        elif self.divisor != 1.0:
            parts.append(f"/ {self.divisor:g}")
        return " ".join(parts) or "as is"


@dataclass(frozen=True)
class ActionElement:
    """One action element: ``action * scale`` in ``unit`` after clipping to [-1, 1]."""

    name: str
    scale: float
    unit: str
    meaning: str


@dataclass(frozen=True)
class _Elements:
    """A layout: its elements in order, each with a ``name``."""

    elements: tuple

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(e.name for e in self.elements)

    @property
    def size(self) -> int:
        return len(self.elements)


@dataclass(frozen=True)
class ActionLayout(_Elements):
    """The action of an env: its elements (:class:`ActionElement`) in order, a [-1, 1] Box."""

    elements: tuple[ActionElement, ...]

    @classmethod
    def of(cls, cfg, params) -> ActionLayout:
        """The action layout of an :class:`~rover_gym.envs.config.EnvConfig`, scaled by its
        :class:`~rover_gym.envs.params.EnvParams`."""
        force = params.max_drive_force  # every wheel can deliver it
        drive = ActionElement(
            "drive", force, "N", "drive force of every wheel (mu_x F_z of the least loaded)"
        )
        if cfg.steering == "slip":
            diff = ActionElement(
                "differential",
                params.max_differential_force,
                "N",
                "dF_x: left wheels F_x - dF_x, right F_x + dF_x",
            )
            return cls((drive, diff))
        angle = params.max_steer_angle
        if cfg.steer_mode == "two_angle":
            return cls(
                (
                    drive,
                    ActionElement("delta_front", angle, "rad", "front control angle delta_1"),
                    ActionElement("delta_rear", angle, "rad", "rear control angle delta_n"),
                )
            )
        rear = "0 (front axle only)" if cfg.steer_mode == "front" else "-delta_1 (eq. 34)"
        steer = ActionElement("steer", angle, "rad", f"control angle delta_1, delta_n = {rear}")
        return cls((drive, steer))

    def scale(self, name: str) -> float:
        """The physical value of an action of 1 for element ``name``."""
        return self.elements[self.names.index(name)].scale

    def space(self):
        return spaces.Box(-1.0, 1.0, (self.size,), np.float32)


def _element(name, source, unit, meaning, arg=0, factor=1.0, divisor=1.0, by_speed=False):
    return ObsElement(
        name, int(source), arg, float(factor), float(divisor), by_speed, unit, meaning
    )


@dataclass(frozen=True)
class ObservationLayout(_Elements):
    """The observation of an env: its elements (:class:`ObsElement`) in order, a float32 Box
    of +-10."""

    elements: tuple[ObsElement, ...]

    @classmethod
    def of(cls, cfg, actions: ActionLayout) -> ObservationLayout:
        """The observation layout of an :class:`~rover_gym.envs.config.EnvConfig` whose
        action layout is ``actions``."""
        src = ObsSource
        elements = [
            _element("u", src.U, "m/s", "body velocity along x", by_speed=True),
            _element("v", src.V, "m/s", "body velocity along y", by_speed=True),
            _element("r", src.R, "rad/s", "yaw rate", factor=R_REF, by_speed=True),
            _element(
                "cross_track",
                src.CROSS_TRACK,
                "m",
                "cross-track error, positive with G left of the path",
                divisor=cfg.max_cross_track,
            ),
            _element("heading_error", src.HEADING_ERROR, "rad", "psi minus the path heading"),
            _element(
                "speed_error",
                src.SPEED_ERROR,
                "m/s",
                "speed V minus the target speed",
                by_speed=True,
            ),
        ]
        for k, distance in enumerate(cfg.lookahead):
            meaning = f"path curvature {distance:g} m ahead of the closest point"
            elements.append(
                _element(
                    f"curvature_{distance:g}m", src.CURVATURE, "1/m", meaning, arg=k, factor=R_REF
                )
            )
        gravity = [("gravity_x", src.GRAVITY_X, "x", ""), ("gravity_y", src.GRAVITY_Y, "y", "")]
        if cfg.slope_preview is not None:  # the ground ahead, at the present heading
            ahead = f" of the ground {cfg.slope_preview:g} m ahead along the heading"
            gravity += [("gravity_x_ahead", src.GRAVITY_X_AHEAD, "x", ahead),
                        ("gravity_y_ahead", src.GRAVITY_Y_AHEAD, "y", ahead)]  # fmt: skip
        for name, source, axis, where in gravity:
            where = where or " (what an IMU sees)"
            meaning = f"the slope's gravity component along body {axis}{where}"
            elements.append(_element(name, source, "g", meaning, divisor=GRAVITY_OBS_SCALE))
        for k, action in enumerate(actions.elements):
            meaning = f"the previous action's {action.name} (as applied: clipped)"
            elements.append(
                _element(f"prev_{action.name}", src.PREV_ACTION, "action", meaning, arg=k)
            )
        if cfg.steering == "conventional":
            for k, name in enumerate(("delta_front", "delta_rear")):
                meaning = f"the current control angle delta_{'1' if k == 0 else 'n'}"
                elements.append(
                    _element(
                        name, src.CONTROL_ANGLE, "rad", meaning, arg=k, divisor=cfg.max_steer_angle
                    )
                )
        if cfg.target_speed_range is not None:
            elements.append(
                _element("target_speed", src.TARGET_SPEED, "m/s", "the episode's target speed")
            )
        return cls(tuple(elements))

    def index(self, name: str) -> int:
        """The position of element ``name``; ValueError naming the known ones otherwise."""
        try:
            return self.names.index(name)
        except ValueError:
            raise ValueError(
                f"no observation element {name!r}; elements are {self.names}"
            ) from None

    def indices(self, source: int) -> np.ndarray:
        """The positions of the elements of one source (e.g. every curvature), in order."""
        return np.array([k for k, e in enumerate(self.elements) if e.source == source], dtype=int)

    def space(self):
        return spaces.Box(-OBS_LIMIT, OBS_LIMIT, (self.size,), np.float32)

    def codes(self) -> np.ndarray:
        """The kernel's (len(ObsCode), D) integer table: source, argument, by speed."""
        out = np.zeros((len(ObsCode), self.size), dtype=np.int64)
        for k, e in enumerate(self.elements):
            out[ObsCode.SOURCE, k], out[ObsCode.ARG, k] = e.source, e.arg
            out[ObsCode.BY_SPEED, k] = int(e.by_speed)
        return out

    def scales(self) -> np.ndarray:
        """The kernel's (len(ObsScale), D) float table: factor and divisor."""
        return self._scales.copy()

    @cached_property
    def _scales(self) -> np.ndarray:
        out = np.zeros((len(ObsScale), self.size))
        for k, e in enumerate(self.elements):
            out[ObsScale.FACTOR, k], out[ObsScale.DIVISOR, k] = e.factor, e.divisor
        return out

    @cached_property
    def _by_speed(self) -> np.ndarray:
        return np.array([e.by_speed for e in self.elements])

    @cached_property
    def _target_index(self) -> int | None:
        held = self.indices(ObsSource.TARGET_SPEED)
        return int(held[0]) if held.size else None

    def decode_target_speed(self, obs, target_speed: float):
        """The episode's target speed (m/s): the observation's element where it holds one
        (``target_speed_range``), else ``target_speed``."""
        obs = np.asarray(obs, dtype=np.float64)
        if self._target_index is None:
            return np.full(obs.shape[:-1], float(target_speed))
        return obs[..., self._target_index]

    def decode(self, obs, target_speed: float) -> np.ndarray:
        """The physical values (units of each element) of observations (..., D): the
        scaling undone (to float32 resolution, and not beyond the clipping at +-10).
        ``target_speed`` (m/s) is the episode's where the observation does not hold it."""
        obs = np.asarray(obs, dtype=np.float64)
        speed = self.decode_target_speed(obs, target_speed)
        scales = self._scales
        divisor = np.where(self._by_speed, speed[..., None], scales[ObsScale.DIVISOR])
        return obs * divisor / scales[ObsScale.FACTOR]
