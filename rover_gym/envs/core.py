"""The batched core shared by the single and the vector rover environments.

One :class:`RoverCore` holds N rovers. The single env is a core of one; the vector env and the
SB3 adapter are cores of N. A step is one call of the compiled env step
(:mod:`rover_gym.envs.kernels`: commands, RK4 of :func:`rover_gym.physics.dynamics.relaxed_rhs`,
path errors, reward, observation and info for all N rovers); this module holds the episode
state, draws the episodes (resets, from each rover's own seeded generator) and turns the
kernel's outputs into the info dicts.

Integrated state per rover: ``[X, Y, psi, u, v, r, s_1..s_2n, E_drive, E_roll, E_slide]``
with s the transient slip of each wheel and three energies integrated along with the motion
(:func:`rover_gym.physics.dynamics.relaxed_rhs`).

One module: one class, :class:`RoverCore`, whose methods share the rovers' arrays (state,
paths, configuration) and the compiled calls that read and write them.
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium.utils import seeding
from numba import typed

from .. import tasks
from ..physics import dynamics
from ..physics.drives import DriveLimits
from ..physics.soil_table import vehicle_table
from ..physics.vehicles import VehicleParams
from ..terrain.generate import terrain_pool
from . import kernels
from ._compiled import PARALLEL_MIN_ENVS, CoreKernels, StepKernel, interrupts_kept
from .config import EnvConfig
from .layout import (
    INTEGRATORS,
    OBS_LIMIT,
    REWARD_COLUMNS,
    SCALAR_INFO,
    WHEEL_INFO,
    ActionLayout,
    Cfg,
    Draw,
    Drawn,
    Flag,
    Geom,
    ICfg,
    Integrator,
    Mode,
    ObservationLayout,
    Rover,
    ScalarOut,
    WheelOut,
)
from .params import EnvParams
from .reward import REWARD_TERMS

__all__ = ["RoverCore"]

_STEER_MODES = {"ackermann": Mode.ACKERMANN, "two_angle": Mode.TWO_ANGLE, "front": Mode.FRONT}
_SCALAR_ROWS = tuple(ScalarOut[name.upper()] for name in SCALAR_INFO)
_NO_INITIAL = np.full(6, np.nan)  # start_episode's "no initial state" (read only there)
_ROW_KEYS = (
    "state",
    "reward_terms",
    *WHEEL_INFO,
    *SCALAR_INFO,
    "success",
    "sim_unstable",
    "immobilised",
    "off_map",
)


def _compiled_row(values: list, wheel, state, ends: list) -> dict:
    """One rover's info from the kernel's outputs: ``values`` its per-rover outputs as a list
    (rows laid out in the order of the keys), ``wheel`` its (len(WheelOut), 2n) per-wheel
    outputs, ``state`` its [X, Y, psi, u, v, r] and ``ends`` its [success, sim_unstable,
    immobilised, off_map].

    Unpacked into a dict display rather than built with zip, which is slower on the single
    env's hot path; the asserts below hold the names to the layout."""
    (p_term, c_term, h_term, s_term, e_term, r_term,
     drive_p, roll_p, slide_p, drive_e, roll_e, slide_e,
     cross, heading, speed, progress, length, slope, _reward) = values  # fmt: skip
    slip, steer, fx, motor, fy, mz, fz, util, slip_ratio, sinkage = wheel
    success, unstable, immobilised, off_map = ends
    return {
        "state": state,
        "reward_terms": {
            "progress": p_term,
            "cross_track": c_term,
            "heading": h_term,
            "speed": s_term,
            "control_effort": e_term,
            "control_rate": r_term,
        },
        "wheel_slip_angle": slip,
        "wheel_steer": steer,
        "wheel_fx": fx,
        "wheel_motor_force": motor,
        "wheel_fy": fy,
        "wheel_mz": mz,
        "wheel_fz": fz,
        "friction_utilisation": util,
        "wheel_slip_ratio": slip_ratio,
        "wheel_sinkage": sinkage,
        "drive_power": drive_p,
        "rolling_power": roll_p,
        "sliding_power": slide_p,
        "drive_energy": drive_e,
        "rolling_energy": roll_e,
        "sliding_energy": slide_e,
        "cross_track": cross,
        "heading_error": heading,
        "speed": speed,
        "progress": progress,
        "path_length": length,
        "slope": slope,
        "success": success,
        "sim_unstable": unstable,
        "immobilised": immobilised,
        "off_map": off_map,
    }


# the unpacking above follows the layout: the reward terms (REWARD_TERMS order), the
# scalars of SCALAR_INFO, the reward; the per-wheel rows in WHEEL_INFO order
_probe = _compiled_row(
    list(range(len(ScalarOut))), list(range(len(WheelOut))), "s", ["s", "u", "i", "o"]
)
assert list(_probe) == list(_ROW_KEYS) and ScalarOut.REWARD == len(ScalarOut) - 1
assert list(_probe["reward_terms"].items()) == [(n, k) for k, n in enumerate(REWARD_TERMS)]
assert [_probe[name] for name in SCALAR_INFO] == list(_SCALAR_ROWS)
assert [_probe[name] for name in WHEEL_INFO] == list(range(len(WheelOut)))
assert [_probe[k] for k in _ROW_KEYS[-4:]] == ["s", "u", "i", "o"]  # Flag.SUCCESS onwards
assert list(Flag)[Flag.SUCCESS :] == [Flag.SUCCESS, Flag.SIM_UNSTABLE, Flag.IMMOBILISED,
                                      Flag.OFF_MAP]  # fmt: skip
del _probe


def _sigmas(value, size: int, name: str):
    """Standard deviations (size,) of one number or one per element; None when all zero."""
    sigma = np.asarray(value, dtype=float)
    if sigma.ndim == 1 and sigma.size != size:
        raise ValueError(f"{name} must be one number or {size} (one per element), got {sigma.size}")
    sigma = np.broadcast_to(sigma, (size,)).copy()
    return sigma if np.any(sigma) else None


class _TypedGenerators:
    """The rovers' Generators as a numba typed list, for the compiled resets (passing a
    typed list costs far less than unboxing a Generator at every call). A copy or a pickle
    of it is empty (a typed list does neither), to be built again at its next use."""

    def __init__(self):
        self.listed = self.typed = None

    def of(self, rngs: list, rows) -> typed.List:
        """The typed list of ``rngs``, its items for ``rows`` set again where replaced."""
        if self.listed is None or len(self.listed) != len(rngs):
            self.listed = list(rngs)
            self.typed = typed.List(rngs)
        for i in rows:
            if self.listed[i] is not rngs[i]:
                self.listed[i] = self.typed[i] = rngs[i]
        return self.typed

    def replace(self, i: int, rng) -> None:
        """Row i's Generator is now ``rng`` (if the list exists)."""
        if self.typed is not None:
            self.listed[i] = self.typed[i] = rng

    def __getstate__(self) -> dict:
        return {}

    def __setstate__(self, state: dict) -> None:
        self.listed = self.typed = None


class RoverCore:
    """N rovers following reference paths; all arrays have a leading dimension N.
    ``autoreset``: the core of a vector env, which steps with :meth:`step_autoreset` (its
    compiled step is then prepared at construction instead of :meth:`step_batch`'s)."""

    def __init__(self, cfg: EnvConfig, num_envs: int, autoreset: bool = False):
        if not (isinstance(num_envs, int) and num_envs >= 1):
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        self.cfg = cfg
        self.n = num_envs
        veh = cfg.vehicle
        self.nominal = veh
        self.n_wheels = veh.n_wheels
        self.state_dim = 6 + self.n_wheels + 3
        self.y = np.zeros((num_envs, self.state_dim))
        # per-rover parameters, one row each (columns of layout.Rover), set at every reset
        self.table = np.zeros((num_envs, len(Rover)))
        self.flat_loads = np.empty((num_envs, self.n_wheels))
        self.vehicles = [veh] * num_envs  # each episode's (randomised) parameters
        for i in range(num_envs):
            self._set_vehicle(i, veh)
        self.slope = self.table[:, Rover.SLOPE]  # views: the kernel reads the table
        self.slope[:] = cfg.slope
        self.target_speed = self.table[:, Rover.TARGET_SPEED]  # the episodes' target speeds
        self.target_speed[:] = cfg.target_speed
        self.steps = np.zeros(num_envs, dtype=np.int64)
        self.rngs = [seeding.np_random(None)[0] for _ in range(num_envs)]
        self.params = EnvParams.of(cfg)
        self.action_layout = ActionLayout.of(cfg, self.params)
        self.obs_layout = ObservationLayout.of(cfg, self.action_layout)
        self.action_dim = self.action_layout.size
        self.obs_dim = self.obs_layout.size
        self.prev_action = np.zeros((num_envs, self.action_dim))
        # noise and delay (off by default): standard deviations per element (None: off),
        # each rover's noise generator (seeded from its RNG at every reset) and the actions
        # given but not yet applied, oldest first
        self._obs_sigma = _sigmas(cfg.obs_noise, self.obs_dim, "obs_noise")
        self._act_sigma = _sigmas(cfg.action_noise, self.action_dim, "action_noise")
        self._actuated = self._act_sigma is not None or cfg.action_delay > 0  # see _actuate
        self.noise_rngs: list = [None] * num_envs
        self.noise_on = True  # off in model rollouts (rover_gym.envs.rollout)
        self.pending = np.zeros((num_envs, cfg.action_delay, self.action_dim))
        self.control_angles = np.zeros((num_envs, 2))  # delta_1, delta_n (conventional)
        # task
        # the path of a fixed task (None: drawn per episode), restored at a reset after an
        # episode on a path of reset(options={"path": ...})
        self._task_path = None
        if cfg.task == "path":
            self._task_path = cfg.path
        elif cfg.task == tasks.POINT_TURN:  # a new marker at every reset
            self.paths = tasks.PathBatch.stack([tasks.point_turn(math.pi)] * num_envs)
        elif cfg.task != "random":
            self._task_path = tasks.make_path(cfg.task, **cfg.path_kwargs())
        self._own_path = np.zeros(num_envs, dtype=bool)  # row i holds an options path
        if self._task_path is not None:
            self.paths = tasks.PathBatch.stack([self._task_path] * num_envs)
        else:
            self.paths = tasks.PathBatch.stack(
                [tasks.straight(1.0)] * num_envs,
                width=tasks.sample_count(cfg.path_length or 60.0),
            )
        self.path_index = np.zeros(num_envs, dtype=np.int64)
        self.progress = np.zeros(num_envs)
        # the soil's table (soft soil; None on firm ground), built once per process
        self.soil_table = self._soil_values = None
        if cfg.soil is not None:
            self.soil_table = vehicle_table(cfg.soil, self.nominal)
            self._soil_values = self.soil_table.kernel_values()
        # the height fields' heights (maps, ny, nx), shared by every rover: the user's one
        # map, or generated terrain's pool (each episode draws its map), or a placeholder
        self.terrain_pool = None
        if cfg.terrain_profile is not None:
            self.terrain_pool = terrain_pool(cfg.terrain_profile, cfg.terrain_maps,
                                             cfg.terrain_seed)  # fmt: skip
            self.heights = self.terrain_pool.heights
        elif cfg.height_field is not None:
            self.heights = cfg.height_field.heights[None]  # a view: never copied
        else:
            self.heights = np.zeros((1, 2, 2))
        self.geom, self.cfg_floats, self.cfg_ints = self._configuration()
        self._lookahead = np.array(cfg.lookahead, dtype=float)
        self._obs_codes, self._obs_scales = self.obs_layout.codes(), self.obs_layout.scales()
        self._out = None  # the outputs of the last step (the info hands out views of them)
        self._one = None  # step_one's reused per-rover outputs and flags
        self._draw = self._draw_config()
        # a randomised vehicle and the noise generators are drawn in Python at a reset, so
        # such a core resets row by row (reset_row) instead of in compiled code
        self._noisy_cfg = cfg.noisy
        self._python_draws = self._noisy_cfg or any(
            key in cfg.randomize for key in self._VEHICLE_DRAWS
        )
        self._typed_rngs = _TypedGenerators()  # see _rng_list
        # the compiled step, with the resets after it (step_autoreset) where this core needs
        # them (``autoreset``: a vector env's) compiled now, else at their first use
        exponential = cfg.integrator == INTEGRATORS[Integrator.ETDRK4]
        self.step_kernel = StepKernel(num_envs, exponential=exponential, soil=self._soil_values)
        self.kernels = CoreKernels()  # the other compiled calls (or their twins)
        self._autoreset = bool(autoreset)
        self._compile()

    # ------------------------------------------------------------------ action scales

    @property
    def max_drive_force(self) -> float:
        """Drive force per wheel (N) at a drive action of 1 (:class:`EnvParams`)."""
        return self.params.max_drive_force

    @property
    def max_differential_force(self) -> float:
        """dF_x per wheel (N) at a differential action of 1 (:class:`EnvParams`)."""
        return self.params.max_differential_force

    @property
    def max_steer_angle(self) -> float:
        """Control angle delta (rad) at a steering action of 1 (:class:`EnvParams`)."""
        return self.params.max_steer_angle

    @property
    def max_drive_power(self) -> float:
        """The motor power limit per wheel (W, :class:`EnvParams`)."""
        return self.params.max_drive_power

    # ------------------------------------------------------------------ configuration

    @property
    def drive_limits(self) -> DriveLimits:
        """The drive limits of every wheel (:mod:`rover_gym.physics.drives`)."""
        cfg = self.cfg
        return DriveLimits(self.max_drive_power, cfg.max_wheel_speed, cfg.rolling_resistance)

    def _set_vehicle(self, i: int, params: VehicleParams) -> None:
        self.vehicles[i] = params
        row = self.table[i]
        row[Rover.MASS] = params.mass
        row[Rover.YAW_INERTIA] = params.yaw_inertia
        row[Rover.MU_Y] = params.mu_y_max
        row[Rover.MU_X] = params.mu_x_max
        row[Rover.STIFFNESS] = params.cornering_stiffness
        row[Rover.GRAVITY] = params.gravity
        row[Rover.FALL_COS_AHEAD], row[Rover.FALL_SIN_AHEAD] = 1.0, 0.0
        row[Rover.FALL_COS], row[Rover.FALL_SIN] = 1.0, 0.0  # a plane's; a height field's
        # local ground sets them every period
        row[Rover.LAG_DAMPING] = dynamics.critical_lag_damping(
            params, self.cfg.relaxation_length, self.cfg.lag_damping_ratio
        )
        self.flat_loads[i] = params.wheel_loads()

    def _configuration(self) -> tuple:
        """The geometry, configuration floats and integers the kernel reads (layout enums)."""
        cfg, veh = self.cfg, self.nominal
        geom = np.zeros((len(Geom), self.n_wheels))
        geom[Geom.WHEEL_X], geom[Geom.WHEEL_Y] = veh.wheel_x, veh.wheel_y
        geom[Geom.SIDE] = veh.wheel_side
        geom[Geom.FRONT, :2] = 1.0  # the front axle's wheels
        f = np.zeros(len(Cfg))
        f[Cfg.MAX_DRIVE] = self.max_drive_force
        f[Cfg.MAX_DIFF] = self.max_differential_force
        f[Cfg.MAX_STEER] = self.max_steer_angle
        p = self.params
        f[Cfg.STEER_RATE_LIMIT] = -1.0 if p.max_steer_step is None else p.max_steer_step
        f[Cfg.MAX_POWER] = self.max_drive_power
        f[Cfg.MAX_WHEEL_SPEED] = cfg.max_wheel_speed
        f[Cfg.ROLLING] = cfg.rolling_resistance
        f[Cfg.SIGMA] = cfg.relaxation_length
        f[Cfg.SUBSTEP] = p.substep
        f[Cfg.CONTROL_DT] = cfg.control_dt
        f[Cfg.MAX_CROSS_TRACK] = cfg.max_cross_track
        f[Cfg.SPACING] = self.paths.spacing
        f[Cfg.A_DIST], f[Cfg.B_DIST], f[Cfg.WHEELBASE] = veh.a, veh.b, veh.wheelbase
        f[Cfg.M0], f[Cfg.C1] = veh.aligning_m0, veh.aligning_c1
        turn = cfg.task == tasks.POINT_TURN
        f[Cfg.SPEED_TARGET] = 0.0 if turn else 1.0
        f[Cfg.TURN_RATE] = 1.0 / float(np.max(np.hypot(veh.wheel_x, veh.wheel_y)))
        f[Cfg.TURN_TOLERANCE] = cfg.turn_tolerance
        if self.soil_table is not None:
            f[Cfg.WHEEL_RADIUS] = self.soil_table.radius
            f[Cfg.SOIL_LOAD] = self.soil_table.static_load
            f[Cfg.SOIL_LATERAL_CAP] = self.soil_table.lateral_capacity
            f[Cfg.SOIL_TORQUE_CAP] = self.soil_table.torque_capacity
        for col, name in zip(REWARD_COLUMNS, REWARD_TERMS, strict=True):
            f[col] = cfg.reward_weights[name]
        i = np.zeros(len(ICfg), dtype=np.int64)
        i[ICfg.MODE] = Mode.SLIP if cfg.steering == "slip" else _STEER_MODES[cfg.steer_mode]
        i[ICfg.SUBSTEPS] = cfg.substeps
        i[ICfg.MAX_SUBSTEPS] = p.max_substeps
        i[ICfg.INTERACTION] = int(cfg.interaction)
        i[ICfg.MAX_STEPS] = -1 if cfg.max_episode_steps is None else cfg.max_episode_steps
        i[ICfg.BACK], i[ICfg.AHEAD] = tasks.PATH_SEARCH_BACK, tasks.PATH_SEARCH_AHEAD
        i[ICfg.POINT_TURN] = int(turn)
        grid = cfg.height_field if self.terrain_pool is None else self.terrain_pool
        if grid is not None:
            f[Cfg.HF_X0], f[Cfg.HF_Y0] = grid.origin
            f[Cfg.HF_CELL] = grid.cell_size
            i[ICfg.HEIGHT_FIELD] = 1
            f[Cfg.SLOPE_PREVIEW] = cfg.slope_preview or 0.0
        return geom, f, i

    def _compile(self) -> None:
        """Compile (or load from numba's cache) every kernel this core calls, now rather
        than inside a step, with Ctrl-C held back until it is done; from a cold cache, a
        small core steps interpreted while they compile in the background instead
        (:class:`~rover_gym.envs._compiled.CoreKernels`)."""
        calls = self._compiled_calls()

        def warmup():
            for function, args in calls:
                function(*args)

        action = np.zeros((self.n, self.action_dim))
        args = (action, self.kernel_state(), self.kernel_model(), self.kernel_paths(),
                self.new_outputs())  # fmt: skip
        if self._autoreset:
            args = (*args, self.kernel_resets())
        self.kernels.prepare(self.step_kernel, args, calls, warmup)

    def _compiled_calls(self) -> list[tuple]:
        """(function, arguments) of each compiled call this core makes besides its step,
        the resets' on copies (making them changes nothing of this core)."""
        rows = np.zeros(0, dtype=np.int64)
        out = self.new_outputs()
        p = self.paths
        calls = [
            (kernels.observe_rows,
             (rows, self.kernel_state(), self.kernel_model(), self.kernel_paths(), out[0])),
            (tasks.task_errors, self._task_error_args(0)),
        ]  # fmt: skip
        state, model, paths = (
            tuple(np.copy(a) for a in arrays)
            for arrays in (self.kernel_state(), self.kernel_model(), self.kernel_paths())
        )
        spare = typed.List([np.random.default_rng(0)])
        drawn = np.empty(len(Drawn))
        pending = np.copy(self.pending)
        calls.append((kernels.draw_row, (spare, 0, self._draw, model[0], paths, p.spacing, drawn)))
        calls.append((kernels.start_episode,
                      (0, drawn, _NO_INITIAL, state, pending, model, paths)))  # fmt: skip
        if self._autoreset or self.n >= PARALLEL_MIN_ENVS:  # a batch's reset of its rows
            resets = (rows, spare, self._draw, state, np.copy(pending), model, paths)
            calls.append((kernels.reset_rows, resets))
        return calls

    def __getstate__(self):
        state = dict(self.__dict__)
        state["_one"] = None  # scratch with views of itself, which a pickle would part
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._compile()  # after unpickling (a SubprocVecEnv worker): now, not mid-step

    # ------------------------------------------------------------------ seeding, reset

    def seed(self, i: int, seed: int | None) -> None:
        self.rngs[i] = seeding.np_random(seed)[0]
        self._typed_rngs.replace(i, self.rngs[i])  # keep the compiled resets' list in step

    # the options of reset_row (and the env's reset)
    RESET_OPTIONS = ("path", "turn_angle", "slope_deg", "target_speed", "initial_state",
                     "terrain_map")  # fmt: skip
    _VEHICLE_DRAWS = ("mass", "yaw_inertia", "cornering_stiffness", "mu")

    def _draw_config(self) -> np.ndarray:
        """What :func:`kernels.draw_episode` needs of the configuration (layout.Draw)."""
        cfg = self.cfg
        d = np.zeros(len(Draw))
        d[Draw.SLOPE_DEG] = cfg.slope_deg
        d[Draw.SLOPE_LO], d[Draw.SLOPE_HI] = (
            cfg.slope_deg_range if cfg.slope_deg_range is not None else (1.0, -1.0)
        )
        d[Draw.SLOPE_RAND] = cfg.randomize.get("slope", 0.0)
        if cfg.task == "random":
            kwargs = cfg.path_kwargs()
            d[Draw.RANDOM_PATH] = 1.0
            d[Draw.PATH_SAMPLES] = tasks.sample_count(kwargs.get("length", 60.0))
            d[Draw.MIN_RADIUS] = kwargs["min_radius"]
            d[Draw.MODES] = tasks.RANDOM_PATH_MODES
        d[Draw.POINT_TURN] = float(cfg.task == tasks.POINT_TURN)
        d[Draw.TURN_ANGLE] = math.nan if cfg.turn_angle is None else cfg.turn_angle
        d[Draw.TURN_LO], d[Draw.TURN_HI] = tasks.TURN_ANGLE_RANGE
        d[Draw.LATERAL], d[Draw.HEADING], d[Draw.SPEED_FRAC] = cfg.initial_offset
        d[Draw.TARGET] = cfg.target_speed
        d[Draw.TARGET_LO], d[Draw.TARGET_HI] = (
            cfg.target_speed_range if cfg.target_speed_range is not None else (1.0, -1.0)
        )
        d[Draw.MAPS] = self.heights.shape[0]
        return d

    def _checked_options(self, options: dict | None) -> dict:
        """The reset options, checked before anything changes (ValueError naming the bad
        one); a path fitted and checked against the batch."""
        cfg = self.cfg
        options = dict(options or {})
        unknown = set(options) - set(self.RESET_OPTIONS)
        if unknown:
            raise ValueError(f"unknown reset options {sorted(unknown)}")
        if cfg.task == tasks.POINT_TURN and "path" in options:
            raise ValueError("options['path'] does not apply to the point_turn task")
        if "turn_angle" in options:
            if cfg.task != tasks.POINT_TURN:
                raise ValueError("options['turn_angle'] applies to the point_turn task only")
            options["turn_angle"] = tasks.check_turn_angle(
                "options['turn_angle']", options["turn_angle"]
            )
        if "path" in options:
            options["path"] = tasks.as_path(options["path"], cfg.min_path_radius)
            self.paths.check(options["path"])
        if "slope_deg" in options:
            slope = options["slope_deg"]
            if (
                isinstance(slope, bool)
                or not isinstance(slope, (int, float, np.floating, np.integer))
                or not (math.isfinite(slope) and abs(slope) < 90.0)
            ):
                raise ValueError(
                    f"options['slope_deg'] must be an angle in (-90, 90) degrees, got {slope!r}"
                )
            options["slope_deg"] = float(slope)
        if "target_speed" in options:
            target = options["target_speed"]
            if (
                isinstance(target, bool)
                or not isinstance(target, (int, float))
                or not (math.isfinite(target) and target > 0)
            ):
                raise ValueError(f"options['target_speed'] must be positive (m/s), got {target!r}")
        if "initial_state" in options:
            state = np.asarray(options["initial_state"], dtype=float)
            if state.shape != (6,) or not np.all(np.isfinite(state)):
                raise ValueError(
                    "options['initial_state'] must be 6 finite numbers [X, Y, psi, u, v, r]"
                )
            options["initial_state"] = state
        if "terrain_map" in options:
            k, maps = options["terrain_map"], self.heights.shape[0]
            if self.terrain_pool is None:
                raise ValueError("options['terrain_map'] applies to generated terrain only")
            if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 0 <= k < maps:
                raise ValueError(
                    f"options['terrain_map'] must be a map index in [0, {maps}), got {k!r}"
                )
            options["terrain_map"] = int(k)
        return options

    def height_field(self, i: int):
        """The :class:`~rover_gym.terrain.heightfield.HeightField` under rover i this
        episode (the user's, or its map of the generated terrain's pool), or None
        on the planar ground of ``slope_deg``."""
        if self.terrain_pool is not None:
            return self.terrain_pool.field(int(self.table[i, Rover.MAP]))
        return self.cfg.height_field

    def _restore_task_path(self, i: int) -> None:
        """After an episode on a path of the options: the task's own path back in row i."""
        if self._own_path[i]:
            if self._task_path is not None:
                self.paths.set(i, self._task_path)
            self._own_path[i] = False

    def reset_row(self, i: int, options: dict | None = None) -> None:
        """Draw a new episode for rover i from its own RNG (the same draws in any env): the
        vehicle's randomisation here, the rest by the compiled functions the vector env's
        resets run (:func:`kernels.draw_episode`, :func:`kernels.start_episode`); the
        options then replace what they name (the draws are made all the same)."""
        cfg, rng = self.cfg, self.rngs[i]
        options = self._checked_options(options)
        params = self.nominal
        rand = cfg.randomize
        if rand:
            changes = {}
            for key in ("mass", "yaw_inertia", "cornering_stiffness"):
                if key in rand:
                    changes[key] = getattr(params, key) * rng.uniform(1 - rand[key], 1 + rand[key])
            if "mu" in rand:
                scale = rng.uniform(1 - rand["mu"], 1 + rand["mu"])
                changes["mu_x_max"] = params.mu_x_max * scale
                changes["mu_y_max"] = params.mu_y_max * scale
            params = params.replace(**changes)
        if params is not self.vehicles[i]:  # the table row holds the vehicle's values
            self._set_vehicle(i, params)
        self._restore_task_path(i)
        drawn = np.empty(len(Drawn))
        with interrupts_kept():
            self.kernels.draw_row(self._rng_list((i,)), i, self._draw, self.table,
                                  self.kernel_paths(), self.paths.spacing, drawn)  # fmt: skip
        if "slope_deg" in options:
            self.slope[i] = math.radians(options["slope_deg"])
        if "path" in options:  # this episode's path (after the draws: they stay the same)
            self.paths.set(i, options["path"])
            self._own_path[i] = True
        if "turn_angle" in options:
            drawn[Drawn.TURN_ANGLE] = options["turn_angle"]
        if "target_speed" in options:
            drawn[Drawn.TARGET] = self.target_speed[i] = options["target_speed"]
        if "terrain_map" in options:
            drawn[Drawn.MAP] = options["terrain_map"]
        initial = options.get("initial_state", _NO_INITIAL)
        if self._noisy_cfg:  # drawn last
            self.noise_rngs[i] = np.random.default_rng(int(rng.integers(2**63)))
        self.kernels.start_episode(i, drawn, initial, self.kernel_state(), self.pending,
                                   self.kernel_model(), self.kernel_paths())  # fmt: skip

    def reset_rows(self, rows) -> None:
        """New episodes (no options) for ``rows``, the draws of :meth:`reset_row` for each:
        in one compiled call (:func:`kernels.reset_rows`; many rows split over threads)
        unless the vehicle is randomised or noise is on (their draws are made in Python),
        then row by row."""
        rows = np.asarray(rows, dtype=np.int64).reshape(-1)
        if rows.size == 0:
            return
        if self._python_draws:
            for i in rows:
                self.reset_row(int(i))
            return
        for i in rows[self._own_path[rows]]:
            self._restore_task_path(int(i))
        with interrupts_kept():
            self.kernels.reset_rows(
                rows, self._rng_list(rows), self._draw, self.kernel_state(), self.pending,
                self.kernel_model(), self.kernel_paths(),
            )  # fmt: skip

    def _rng_list(self, rows) -> typed.List:
        """The rovers' Generators as a numba typed list (the same objects: a draw in
        compiled code advances the Python Generator), rebuilt where a row's was replaced."""
        return self._typed_rngs.of(self.rngs, rows)

    def _task_errors(self, i: int) -> tuple:
        """Rover i's closest segment, progress, cross-track and heading errors on its path
        (searched from the hint)."""
        seg, progress, cross, heading, _ = self.kernels.task_errors(*self._task_error_args(i))
        return seg, progress, cross, heading

    def _task_error_args(self, i: int) -> tuple:
        p = self.paths
        return (
            self.cfg.task == tasks.POINT_TURN, p.x[i], p.y[i], p.heading[i],
            int(p.n_points[i]), p.spacing, *self.y[i, :3].tolist(), int(self.path_index[i]),
            tasks.PATH_SEARCH_BACK, tasks.PATH_SEARCH_AHEAD,
        )  # fmt: skip

    def path_errors(self, i: int) -> tuple[float, float]:
        """Rover i's cross-track and heading errors now (m, rad), noise-free: what the
        observation shows of them before its noise (a privileged controller's view)."""
        _, _, cross, heading = self._task_errors(i)
        return float(cross), float(heading)

    def path_length(self, i: int) -> float:
        """Rover i's path length (m; 0 for a turn on the spot)."""
        return 0.0 if self.cfg.task == tasks.POINT_TURN else float(self.paths.length[i])

    def turn_target(self, i: int) -> float:
        """Rover i's target heading (rad) on the point_turn task."""
        return float(self.paths.heading[i, 0])

    # ------------------------------------------------------------------ stepping

    def _shaped_action(self, action, shape: tuple) -> np.ndarray:
        """The actions as an (N, A) C-contiguous float64 array; an action of another shape
        than ``shape`` raises ValueError naming the expected one. NaN and inf are the
        kernel's to find (:meth:`_bad_action`)."""
        action = np.asarray(action, dtype=np.float64)
        if action.shape != shape:
            raise ValueError(f"action must have shape {shape}, got {action.shape}")
        return np.ascontiguousarray(action).reshape(self.n, self.action_dim)

    def _actuate(self, action: np.ndarray, single: bool) -> np.ndarray:
        """The actions (N, A) the rovers apply now: those given ``action_delay`` steps ago
        (zero in an episode's first steps) plus the actuator noise (``action_noise``)."""
        if self.pending.shape[1]:
            if not np.all(np.isfinite(action)):  # now, not when it would be applied
                raise self._bad_action(action, int(np.flatnonzero(~np.isfinite(action))[0]),
                                       single)  # fmt: skip
            given = action
            action = self.pending[:, 0].copy()
            self.pending[:, :-1] = self.pending[:, 1:]
            self.pending[:, -1] = given
        if self._act_sigma is not None and self.noise_on:
            draws = np.stack([g.standard_normal(self.action_dim) for g in self.noise_rngs])
            action = action + self._act_sigma * draws
        return action

    def _noisy(self, obs: np.ndarray, rows) -> np.ndarray:
        """``obs`` (len(rows), obs_dim) with the observation noise of ``rows`` added (in
        place), clipped to the observation space."""
        if self._obs_sigma is not None and self.noise_on:
            for k, i in enumerate(rows):
                obs[k] += self._obs_sigma * self.noise_rngs[i].standard_normal(self.obs_dim)
            np.clip(obs, -OBS_LIMIT, OBS_LIMIT, out=obs)
        return obs

    def _bad_action(self, action: np.ndarray, flat: int, single: bool) -> ValueError:
        """The error for a non-finite action at flat index ``flat`` of (N, A) ``action``
        (indexed without the row for a ``single`` env)."""
        index = tuple(int(k) for k in np.unravel_index(flat, action.shape))
        if single:
            index, action = index[1:], action[0]
        return ValueError(f"action is not finite at index {index}: {action.tolist()}")

    def step_batch(self, action) -> tuple:
        """Run the kernel; returns (obs, reward, terminated, truncated), the info stays in
        ``self._out`` for :meth:`batch_info` / :meth:`row_infos`."""
        action = self._actuate(self._shaped_action(action, (self.n, self.action_dim)), False)
        obs, flags, wheel, scalar = out = self.new_outputs()
        bad = self.step_kernel(
            (action, self.kernel_state(), self.kernel_model(), self.kernel_paths(), out)
        )
        if bad >= 0:
            raise self._bad_action(action, bad, single=False)
        self._out = (wheel, scalar, flags)
        self._noisy(obs, range(self.n))
        return obs, scalar[ScalarOut.REWARD], flags[Flag.TERMINATED], flags[Flag.TRUNCATED]

    def step_autoreset(self, action, before=None, at_end: bool = False) -> tuple:
        """:meth:`step_batch` with autoresets: ``before`` (N,) bool marks rows whose episode
        ended at the last step, which get a new episode instead of this step (its first
        observation, reward 0, not ended: Gymnasium's next-step autoreset); with
        ``at_end``, rows whose episode ends at this step get a new one after it (SB3's
        same-step autoreset). Returns (obs, reward, terminated, truncated, terminal_obs,
        terminal_state): ``terminal_obs`` (N, obs_dim) and ``terminal_state`` (N, 6) hold,
        in the rows reset at their end, the episode's last observation and [X, Y, psi, u,
        v, r]. The draws are :meth:`reset_rows`' for those rows.

        The resets run inside the compiled step (:func:`kernels.reset_blocks`, after the step)
        unless :meth:`reset_rows` would make them row by row in Python (a randomised
        vehicle, noise) or a row holds a path of the reset options: then after it."""
        n = self.n
        before = np.zeros(n, dtype=bool) if before is None else np.asarray(before, dtype=bool)
        if self._python_draws or self._own_path.any():
            terminal_obs, terminal_state = self._terminal()
            obs, reward, terminated, truncated = self.step_batch(action)
            rows = before.copy()
            if at_end:
                rows |= terminated | truncated
                ended = (terminated | truncated) & ~before
                terminal_obs[ended] = obs[ended]
                terminal_state[ended] = self.y[ended, :6]
            if rows.any():
                self.reset_rows(np.flatnonzero(rows))
                obs[rows] = self.observe(np.flatnonzero(rows))
                wheel, scalar, flags = self._out
                scalar[: len(REWARD_TERMS), before] = 0.0
                scalar[ScalarOut.REWARD, before] = 0.0
                flags[:, before] = False
            return obs, reward, terminated, truncated, terminal_obs, terminal_state
        action = self._actuate(self._shaped_action(action, (n, self.action_dim)), False)
        obs, flags, wheel, scalar = out = self.new_outputs()
        resets = self.kernel_resets(before, at_end)
        bad = self.step_kernel((action, self.kernel_state(), self.kernel_model(),
                                  self.kernel_paths(), out, resets))  # fmt: skip
        if bad >= 0:
            raise self._bad_action(action, bad, single=False)
        self._out = (wheel, scalar, flags)
        reward, terminated, truncated = (
            scalar[ScalarOut.REWARD], flags[Flag.TERMINATED], flags[Flag.TRUNCATED]
        )  # fmt: skip
        return obs, reward, terminated, truncated, resets[5], resets[6]

    def kernel_resets(self, before=None, at_end: bool = False) -> tuple:
        """The resets' argument of :func:`kernels.reset_blocks` (:attr:`step_kernel`'s sixth):
        ``before`` (N,) bool (default: none) and ``at_end`` as :meth:`step_autoreset` takes
        them, the rovers' Generators, the draw configuration, the pending actions, and fresh
        zero arrays for the terminal observations and states."""
        before = np.zeros(self.n, dtype=bool) if before is None else before
        return (before, bool(at_end), self._rng_list(()), self._draw, self.pending,
                *self._terminal())  # fmt: skip

    def _terminal(self) -> tuple:
        """Fresh (N, obs_dim) terminal observations and (N, 6) terminal states, zero."""
        return np.zeros((self.n, self.obs_dim), np.float32), np.zeros((self.n, 6))

    def step(self, action) -> tuple:
        """Step all rovers; returns (obs, reward, terminated, truncated, info arrays)."""
        return (*self.step_batch(action), self.batch_info())

    def step_one(self, action) -> tuple:
        """The step of a core of one rover under its action of shape (A,), returned as the
        single env returns it:
        (observation (obs_dim,), reward, terminated, truncated, info) with Python numbers and
        :meth:`row_infos`' dict, from two ``tolist`` calls (numpy scalars converted one by
        one would dominate the single env's step)."""
        action = self._shaped_action(action, (self.action_dim,))
        if self._actuated:
            action = self._actuate(action, True)
        if self._one is None:  # per-rover outputs and flags, reused (read here), and views
            flags, scalar = np.empty((len(Flag), 1), dtype=bool), np.empty((len(ScalarOut), 1))
            self._one = (flags, scalar, flags[:, 0], scalar[:, 0])
        flags, scalar, flags_row, scalar_row = self._one
        obs = np.empty((1, self.obs_dim), np.float32)
        wheel = np.empty((len(WheelOut), 1, self.n_wheels))
        out = (obs, flags, wheel, scalar)
        bad = self.step_kernel(
            (action, self.kernel_state(), self.kernel_model(), self.kernel_paths(), out)
        )
        if bad >= 0:
            raise self._bad_action(action, bad, single=True)
        self._out = (wheel, scalar, flags)
        if self._obs_sigma is not None:
            self._noisy(obs, (0,))
        values = scalar_row.tolist()
        terminated, truncated, *ends = flags_row.tolist()
        info = _compiled_row(values, wheel[:, 0], self.y[0, :6].copy(), ends)
        return obs[0], values[ScalarOut.REWARD], terminated, truncated, info

    def batch_info(self) -> dict:
        """The info arrays of the last step, (N, ...) each."""
        wheel, scalar, flags = self._out
        info = {"state": self.y[:, :6].copy()}
        info["reward_terms"] = {name: scalar[k] for k, name in enumerate(REWARD_TERMS)}
        info.update({name: wheel[k] for k, name in enumerate(WHEEL_INFO)})
        info.update({name: scalar[k] for k, name in zip(_SCALAR_ROWS, SCALAR_INFO, strict=True)})
        info["success"] = flags[Flag.SUCCESS]
        info["sim_unstable"] = flags[Flag.SIM_UNSTABLE]
        info["immobilised"] = flags[Flag.IMMOBILISED]
        info["off_map"] = flags[Flag.OFF_MAP]
        return info

    def row_infos(self, rows=None, states=None) -> list[dict]:
        """Each rover's info from the last step (scalars as Python numbers, per-wheel arrays
        of their own), of the given rows (default all), sharing the conversions; ``states``
        (N, 6) in place of the rovers' [X, Y, psi, u, v, r] now (those a reset replaced)."""
        rows = range(self.n) if rows is None else rows
        wheel, scalar, flags = self._out
        values = scalar.T.tolist()  # the rows are laid out in the order of the keys
        ends = flags[Flag.SUCCESS :].T.tolist()
        states = self.y[:, :6].copy() if states is None else states
        per_wheel = wheel.transpose(1, 0, 2)
        return [_compiled_row(values[i], per_wheel[i], states[i], ends[i]) for i in rows]

    def observe(self, rows=None) -> np.ndarray:
        """The documented observation (len(rows) or N, obs_dim), float32, clipped to
        [-10, 10], of the given rows (default all)."""
        rows = np.arange(self.n) if rows is None else np.asarray(rows, dtype=np.int64)
        out = np.empty((self.n, self.obs_dim), np.float32)
        self.kernels.observe_rows(
            rows, self.kernel_state(), self.kernel_model(), self.kernel_paths(), out
        )
        return self._noisy(out[rows], rows.tolist())

    def new_outputs(self) -> tuple:
        """Fresh kernel outputs (obs, flags, per-wheel, per-rover): the info hands out views
        of them, so every step gets its own."""
        n = self.n
        return (
            np.empty((n, self.obs_dim), np.float32),
            np.empty((len(Flag), n), dtype=bool),
            np.empty((len(WheelOut), n, self.n_wheels)),
            np.empty((len(ScalarOut), n)),
        )

    def kernel_state(self) -> tuple:
        """The rovers' mutable state as the compiled step and rollouts take it (in the
        order of their ``state`` argument; the arrays themselves, not copies)."""
        return (self.y, self.prev_action, self.control_angles, self.steps, self.path_index,
                self.progress)  # fmt: skip

    def kernel_model(self) -> tuple:
        """The constant inputs of the compiled step and rollouts: the per-rover table, the
        flat-ground loads, the wheel geometry, the configuration floats and integers (by
        :mod:`.layout`), the look-ahead distances and the observation's codes and scales."""
        return (self.table, self.flat_loads, self.geom, self.cfg_floats, self.cfg_ints,
                self._lookahead, self._obs_codes, self._obs_scales, self.heights)  # fmt: skip

    def kernel_paths(self) -> tuple:
        """The rovers' paths as the compiled step and rollouts take them (x, y, heading,
        curvature (N, width) and the sample counts)."""
        p = self.paths  # rebuilt per call: set() may widen (replace) the arrays
        return (p.x, p.y, p.heading, p.curvature, p.n_points)
