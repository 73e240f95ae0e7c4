"""The batched core shared by the single and the vector rover environments.

One :class:`RoverCore` holds N rovers. The single env is a core of one; the vector env and the
SB3 adapter are cores of N. Physics comes from :mod:`rover_gym.dynamics` (eq. 27 with the
tire lag of :func:`rover_gym.dynamics.relaxed_derivatives`), integrated with RK4 at a fixed
substep; no physics is written here beyond the drive limits (friction, motor power, wheel
speed) and the rolling resistance, which are properties of the drives, not of the paper's
model.

Integrated state per rover: ``[X, Y, psi, u, v, r, s_1..s_2n, E_drive, E_roll, E_slide]``
with s the transient slip of each wheel and three energies integrated along with the motion:
the drive energy (motor forces times wheel speeds), the rolling-resistance loss, and the work
of the tire forces against sliding, -sum(F_y v_t + M_z r). By the energy balance of eq. 27,
their difference is the change of kinetic plus potential energy.

Two backends compute the same step: ``numpy`` (the methods below: the reference
implementation, batched numpy over N rovers) and ``numba`` (:mod:`rover_gym.envs.kernels`:
the whole control step as one compiled call, about 150 times faster for one rover). The
default ``auto`` picks numba when it is installed; tests hold the two equal step by step.
"""

from __future__ import annotations

import contextlib
import math
import signal
import threading

import numpy as np
from gymnasium.utils import seeding

from .. import dynamics, tasks
from ..integrators import rk4_step
from ..steering import ackermann_angles
from ..vehicles import VehicleParams
from .config import EnvConfig
from .layout import (
    FLUSH_BELOW,
    REWARD_COLUMNS,
    SCALAR_INFO,
    WHEEL_INFO,
    Cfg,
    Flag,
    Geom,
    ICfg,
    Mode,
    Rover,
    ScalarOut,
    WheelOut,
)

__all__ = ["VehicleBatch", "RoverCore", "R_REF"]

R_REF = 5.0  # m: reference radius that scales yaw rate and curvature in the observation
ROLLING_SPEED_SCALE = 0.01  # m/s: rolling resistance ramps in over this wheel speed (tanh)
_GRAVITY_OBS_SCALE = 0.25  # the slope's gravity components are divided by g times this
PARALLEL_MIN_ENVS = 64  # batches from this size step on all of numba's threads (measured)
_STEER_MODES = {"ackermann": Mode.ACKERMANN, "two_angle": Mode.TWO_ANGLE, "front": Mode.FRONT}


def numba_available() -> bool:
    """Whether the compiled backend can be used (numba importable)."""
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


_KERNEL_MODULE = None


def _kernels():
    """rover_gym.envs.kernels, imported (with numba) on first use."""
    global _KERNEL_MODULE
    if _KERNEL_MODULE is None:
        from . import kernels

        _KERNEL_MODULE = kernels
    return _KERNEL_MODULE


def _compiled_entry(n: int, args: tuple):
    """The compiled step for these argument types, called without numba's per-call dispatch
    (type resolution of the 22 arrays, about 2 us of a 15 us step). Safe because the core
    always passes arrays of the same dtypes, dimensions and C layout (actions are made
    C-contiguous float64 first); compiled here, or loaded from numba's cache, if needed."""
    kernels = _kernels()
    step = kernels.step_parallel if n >= PARALLEL_MIN_ENVS else kernels.step_serial
    signature = tuple(step.typeof_pyval(a) for a in args)
    if signature not in step.overloads:
        step.compile(signature)
    return step.overloads[signature].entry_point


@contextlib.contextmanager
def _sigint_deferred():
    """Hold Ctrl-C back until the block ends (then deliver it as usual). numba's compiler is
    not safe against a KeyboardInterrupt: one raised mid-compilation leaves its state
    inconsistent, and a later call fails or the interrupt is lost."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    received = []
    previous = signal.getsignal(signal.SIGINT)
    signal.signal(signal.SIGINT, lambda signum, frame: received.append(frame))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if received:
            if callable(previous):
                previous(signal.SIGINT, received[0])
            elif previous == signal.SIG_DFL:
                raise KeyboardInterrupt


def _resolve_backend(backend: str) -> str:
    """``auto`` -> numba when importable, else numpy; ``numba`` without numba raises."""
    if backend == "auto":
        return "numba" if numba_available() else "numpy"
    if backend == "numba" and not numba_available():
        raise ImportError("backend='numba' needs numba: pip install numba (or backend='numpy')")
    return backend


def _row_info(info: dict, i: int) -> dict:
    """One rover's info from the core's batched info (scalars as Python numbers)."""
    out = {}
    for key, value in info.items():
        if isinstance(value, dict):
            out[key] = {k: float(v[i]) for k, v in value.items()}
        else:
            item = value[i]
            if np.ndim(item) == 0:
                out[key] = bool(item) if isinstance(item, (bool, np.bool_)) else float(item)
            else:
                out[key] = np.array(item)
    return out


_WHEEL_INFO = WHEEL_INFO  # info keys of the kernel's per-wheel outputs, in their row order
_SCALAR_INFO = tuple((ScalarOut[name.upper()], name) for name in SCALAR_INFO)
_SCALAR_NAMES = tuple(name for _, name in _SCALAR_INFO)


_ROW_KEYS = ("state", "reward_terms", *_WHEEL_INFO, *_SCALAR_NAMES, "success", "sim_unstable")


def _compiled_row(values: list, wheel, state, ends: list) -> dict:
    """One rover's info from the kernel's outputs: ``values`` its per-rover outputs as a list
    (rows laid out in the order of the keys), ``wheel`` its (len(WheelOut), 2n) per-wheel outputs,
    ``state`` its [X, Y, psi, u, v, r] and ``ends`` its [success, sim_unstable].

    Unpacked into a dict display rather than built with zip (2.7 vs 4.4 us of a 20 us single
    step); the asserts below hold the names to the layout."""
    (p_term, c_term, h_term, s_term, e_term, r_term,
     drive_p, roll_p, slide_p, drive_e, roll_e, slide_e,
     cross, heading, speed, progress, length, slope, _reward) = values  # fmt: skip
    slip, steer, fx, motor, fy, mz, fz, util = wheel
    success, unstable = ends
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
    }


# the unpacking above follows the layout: the reward terms (REWARD_TERMS order), the
# scalars of _SCALAR_INFO, the reward; the per-wheel rows in _WHEEL_INFO order
_probe = _compiled_row(list(range(len(ScalarOut))), list(range(len(WheelOut))), "state", ["s", "u"])
assert list(_probe) == list(_ROW_KEYS) and ScalarOut.REWARD == len(ScalarOut) - 1
assert list(_probe["reward_terms"].items()) == [(n, k) for k, n in enumerate(tasks.REWARD_TERMS)]
assert all(_probe[name] == k for k, name in _SCALAR_INFO)
assert [_probe[name] for name in _WHEEL_INFO] == list(range(len(WheelOut)))
del _probe
assert [k for k, _ in _SCALAR_INFO] == list(range(ScalarOut.DRIVE_POWER, ScalarOut.SLOPE + 1))


class VehicleBatch:
    """Per-rover vehicle parameters as arrays, read by the dynamics helpers like a
    :class:`~rover_gym.vehicles.VehicleParams` (mass and inertia (N,), tire parameters
    (N, 1) so they broadcast against per-wheel arrays (N, 2n))."""

    def __init__(
        self, nominal: VehicleParams, n: int, relaxation_length: float, damping_ratio: float
    ):
        self.nominal = nominal
        self.n_wheels = nominal.n_wheels
        self.n_axles = nominal.n_axles
        self.wheel_x = nominal.wheel_x
        self.wheel_y = nominal.wheel_y
        self.gravity = nominal.gravity
        self.aligning_m0 = nominal.aligning_m0
        self.aligning_c1 = nominal.aligning_c1
        self.relaxation_length = relaxation_length
        self.damping_ratio = damping_ratio
        # one (N, 8) table (columns in layout.Rover) that the compiled kernel reads as is; the
        # attributes are views of its columns, (N,) or (N, 1) to broadcast against wheels
        self.table = np.zeros((n, len(Rover)))
        self.table[:, Rover.GRAVITY] = nominal.gravity
        self.mass = self.table[:, Rover.MASS]
        self.yaw_inertia = self.table[:, Rover.YAW_INERTIA]
        self.mu_y_max = self.table[:, Rover.MU_Y : Rover.MU_Y + 1]
        self.mu_x_max = self.table[:, Rover.MU_X : Rover.MU_X + 1]
        self.cornering_stiffness = self.table[:, Rover.STIFFNESS : Rover.STIFFNESS + 1]
        self.lag_damping = self.table[:, Rover.LAG_DAMPING : Rover.LAG_DAMPING + 1]
        self._flat_loads = np.empty((n, nominal.n_wheels))
        for i in range(n):
            self.set_row(i, nominal)

    @property
    def weight(self) -> np.ndarray:
        return self.mass * self.gravity

    def set_row(self, i: int, params: VehicleParams) -> None:
        self.mass[i] = params.mass
        self.yaw_inertia[i] = params.yaw_inertia
        self.mu_y_max[i] = params.mu_y_max
        self.mu_x_max[i] = params.mu_x_max
        self.cornering_stiffness[i] = params.cornering_stiffness
        self._flat_loads[i] = params.wheel_loads(0.0)
        self.lag_damping[i] = dynamics.critical_lag_damping(
            params, self.relaxation_length, self.damping_ratio
        )


class RoverCore:
    """N rovers following reference paths; all arrays have a leading dimension N."""

    def __init__(self, cfg: EnvConfig, num_envs: int):
        if not (isinstance(num_envs, int) and num_envs >= 1):
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        self.cfg = cfg
        self.n = num_envs
        veh = cfg.vehicle
        self.nominal = veh
        self.n_wheels = veh.n_wheels
        self.params = VehicleBatch(veh, num_envs, cfg.relaxation_length, cfg.lag_damping_ratio)
        self.state_dim = 6 + self.n_wheels + 3
        self.y = np.zeros((num_envs, self.state_dim))
        self.slope = self.params.table[:, Rover.SLOPE]  # a view: the kernel reads the table
        self.slope[:] = cfg.slope
        self.target_speed = self.params.table[:, Rover.TARGET_SPEED]  # the episodes' target speeds
        self.target_speed[:] = cfg.target_speed
        self.steps = np.zeros(num_envs, dtype=np.int64)
        self.rngs = [seeding.np_random(None)[0] for _ in range(num_envs)]
        # action layout and physical scales (per wheel, nominal flat-ground loads)
        fz = veh.wheel_loads(0.0)
        self.max_drive_force = float(veh.mu_x_max * fz.min())
        self.max_differential_force = float(veh.mu_x_max * fz.min())
        self.max_steer_angle = float(cfg.max_steer_angle)
        self.max_drive_power = (
            cfg.max_drive_power
            if cfg.max_drive_power is not None
            else float(veh.mu_x_max * fz.max() * 0.5 * cfg.max_wheel_speed)
        )
        if cfg.steering == "slip":
            self.action_dim = 2
        else:
            self.action_dim = 3 if cfg.steer_mode == "two_angle" else 2
        self.prev_action = np.zeros((num_envs, self.action_dim))
        self.control_angles = np.zeros((num_envs, 2))  # delta_1, delta_n (conventional)
        self._wheel_xy = list(zip(veh.wheel_x.tolist(), veh.wheel_y.tolist(), strict=True))
        self._side = np.tile([-1.0, 1.0], veh.n_axles)
        self._front_mask = np.zeros(self.n_wheels)
        self._front_mask[:2] = 1.0
        self.obs_dim = 6 + len(cfg.lookahead) + 2 + self.action_dim
        if cfg.steering == "conventional":
            self.obs_dim += 2
        if cfg.target_speed_range is not None:
            self.obs_dim += 1
        # task
        self._fixed_path = None
        if cfg.task != "random":
            self._fixed_path = tasks.make_path(cfg.task, **cfg.path_kwargs())
            self.paths = tasks.PathBatch.stack([self._fixed_path] * num_envs)
        else:
            self.paths = tasks.PathBatch.stack(
                [tasks.straight(1.0)] * num_envs,
                width=tasks._samples(cfg.path_length or 60.0),
            )
        self.path_index = np.zeros(num_envs, dtype=np.int64)
        self.progress = np.zeros(num_envs)
        self.backend = _resolve_backend(cfg.backend)
        if self.backend == "numba":
            self._setup_compiled()

    # ------------------------------------------------------------------ seeding, reset

    def seed(self, i: int, seed: int | None) -> None:
        self.rngs[i] = seeding.np_random(seed)[0]

    def reset_row(self, i: int, options: dict | None = None) -> None:
        """Draw a new episode for rover i from its own RNG (the same draws in any env)."""
        cfg, rng = self.cfg, self.rngs[i]
        options = dict(options or {})
        params = self.nominal
        rand = cfg.randomize
        if rand:
            changes = {}
            for key, field_name in (
                ("mass", "mass"),
                ("yaw_inertia", "yaw_inertia"),
                ("cornering_stiffness", "cornering_stiffness"),
            ):
                if key in rand:
                    changes[field_name] = getattr(params, field_name) * rng.uniform(
                        1 - rand[key], 1 + rand[key]
                    )
            if "mu" in rand:
                scale = rng.uniform(1 - rand["mu"], 1 + rand["mu"])
                changes["mu_x_max"] = params.mu_x_max * scale
                changes["mu_y_max"] = params.mu_y_max * scale
            params = params.replace(**changes)
        self.params.set_row(i, params)
        if cfg.slope_deg_range is not None:
            slope_deg = rng.uniform(*cfg.slope_deg_range)
        else:
            slope_deg = cfg.slope_deg
        if "slope" in rand:
            slope_deg *= rng.uniform(1 - rand["slope"], 1 + rand["slope"])
        if "slope_deg" in options:
            slope_deg = float(options.pop("slope_deg"))
        self.slope[i] = math.radians(slope_deg)
        if cfg.task == "random":
            self.paths.set(i, tasks.random_path(rng, **cfg.path_kwargs()))
        lateral, heading, speed_frac = cfg.initial_offset
        offset = rng.uniform(-lateral, lateral)
        dpsi = rng.uniform(-heading, heading)
        speed_draw = rng.uniform(0.0, speed_frac)
        # drawn last, so that a range of one speed gives the episode of a fixed target_speed
        target = cfg.target_speed
        if cfg.target_speed_range is not None:
            target = rng.uniform(*cfg.target_speed_range)
        if "target_speed" in options:
            target = options.pop("target_speed")
            if (
                isinstance(target, bool)
                or not isinstance(target, (int, float))
                or not (math.isfinite(target) and target > 0)
            ):
                raise ValueError(f"options['target_speed'] must be positive (m/s), got {target!r}")
        self.target_speed[i] = target
        speed = speed_draw * target
        state = np.array([0.0, offset, dpsi, speed, 0.0, 0.0])
        if "initial_state" in options:
            state = np.asarray(options.pop("initial_state"), dtype=float)
            if state.shape != (6,) or not np.all(np.isfinite(state)):
                raise ValueError(
                    "options['initial_state'] must be 6 finite numbers [X, Y, psi, u, v, r]"
                )
        if options:
            raise ValueError(f"unknown reset options {sorted(options)}")
        self.y[i] = 0.0
        self.y[i, :6] = state
        # transient slips start at their quasi-static values v_t / |v_l| of the unsteered
        # wheels (eqs. 1, 2; zero at rest), in scalar Python: one rover, 2n wheels
        _, _, _, u, v, r = self.y[i, :6].tolist()
        slips = []
        for x, y in self._wheel_xy:
            vl, vt = u - r * y, v + r * x
            slips.append(vt / max(abs(vl), 1e-9) if abs(vl) > 1e-9 else 0.0)
        self.y[i, 6 : 6 + self.n_wheels] = slips
        self.prev_action[i] = 0.0
        self.control_angles[i] = 0.0
        self.steps[i] = 0
        self.path_index[i] = 0
        if self.backend == "numba":  # the kernel's projection of one rover
            p = self.paths
            seg, progress, _, _ = _kernels()._path_errors(
                p.x[i], p.y[i], p.heading[i], int(p.n_points[i]), p.spacing,
                *self.y[i, :3].tolist(), 0, tasks.PATH_SEARCH_BACK, tasks.PATH_SEARCH_AHEAD,
            )  # fmt: skip
            self.path_index[i], self.progress[i] = seg, progress
            return
        hint = np.zeros(1, dtype=np.int64)
        err = tasks.path_errors(self._row_paths(i), self.y[i : i + 1], hint)
        self.path_index[i] = err.index[0]
        self.progress[i] = err.progress[0]

    def _row_paths(self, i: int) -> tasks.PathBatch:
        p = self.paths
        return tasks.PathBatch(
            p.x[i : i + 1],
            p.y[i : i + 1],
            p.heading[i : i + 1],
            p.curvature[i : i + 1],
            p.n_points[i : i + 1],
            p.spacing,
        )

    # ------------------------------------------------------------------ actions

    def check_action(self, action) -> np.ndarray:
        """(N, A) float64 actions, clipped to [-1, 1]; wrong shape or NaN raise ValueError."""
        action = np.asarray(action, dtype=np.float64)
        expected = (self.n, self.action_dim)
        if action.shape != expected:
            if self.n == 1 and action.shape == (self.action_dim,):
                action = action[None, :]
            else:
                raise ValueError(
                    f"action must have shape {expected[1:] if self.n == 1 else expected}, "
                    f"got {action.shape}"
                )
        bad = ~np.isfinite(action)
        if bad.any():
            index = tuple(int(k) for k in np.argwhere(bad)[0])
            if self.n == 1:
                index = index[1:]
            raise ValueError(f"action is not finite at index {index}: {action.tolist()}")
        return np.clip(action, -1.0, 1.0)

    def _commands(self, action: np.ndarray):
        """Per-wheel steering angles and drive-force commands (N, 2n) from scaled actions."""
        cfg = self.cfg
        drive = action[:, :1] * self.max_drive_force
        if cfg.steering == "slip":
            force = drive + self._side * (action[:, 1:2] * self.max_differential_force)  # eq. 44
            return 0.0, force
        if cfg.steer_mode == "two_angle":
            target = action[:, 1:3] * self.max_steer_angle
        elif cfg.steer_mode == "front":
            target = np.stack([action[:, 1], np.zeros(self.n)], 1) * self.max_steer_angle
        else:  # minimum-radius law, eq. 34: delta_n = -delta_1
            target = np.stack([action[:, 1], -action[:, 1]], 1) * self.max_steer_angle
        if cfg.max_steer_rate is not None:
            limit = cfg.max_steer_rate * cfg.control_dt
            target = self.control_angles + np.clip(target - self.control_angles, -limit, limit)
        self.control_angles = target
        steer = ackermann_angles(self.nominal, target[:, 0], target[:, 1])  # eq. 6
        if cfg.steer_mode == "front":
            steer = steer * self._front_mask
        return steer, np.broadcast_to(drive, (self.n, self.n_wheels))

    # ------------------------------------------------------------------ compiled backend

    def _setup_compiled(self) -> None:
        """Pack the configuration into the flat arrays of :mod:`rover_gym.envs.kernels`."""
        _kernels()  # import and load the compiled functions now, not at the first step
        cfg, veh = self.cfg, self.nominal
        geom = np.zeros((len(Geom), self.n_wheels))
        geom[Geom.WHEEL_X], geom[Geom.WHEEL_Y] = veh.wheel_x, veh.wheel_y
        geom[Geom.SIDE], geom[Geom.FRONT] = self._side, self._front_mask
        f = np.zeros(len(Cfg))
        f[Cfg.MAX_DRIVE] = self.max_drive_force
        f[Cfg.MAX_DIFF] = self.max_differential_force
        f[Cfg.MAX_STEER] = self.max_steer_angle
        f[Cfg.STEER_RATE_LIMIT] = (
            -1.0 if cfg.max_steer_rate is None else cfg.max_steer_rate * cfg.control_dt
        )
        f[Cfg.MAX_POWER] = self.max_drive_power
        f[Cfg.MAX_WHEEL_SPEED] = cfg.max_wheel_speed
        f[Cfg.ROLLING] = cfg.rolling_resistance
        f[Cfg.SIGMA] = cfg.relaxation_length
        f[Cfg.SUBSTEP] = cfg.substep
        f[Cfg.CONTROL_DT] = cfg.control_dt
        f[Cfg.MAX_CROSS_TRACK] = cfg.max_cross_track
        f[Cfg.SPACING] = self.paths.spacing
        f[Cfg.A_DIST], f[Cfg.B_DIST], f[Cfg.WHEELBASE] = veh.a, veh.b, veh.wheelbase
        f[Cfg.M0], f[Cfg.C1] = veh.aligning_m0, veh.aligning_c1
        weights = cfg.reward_weights
        for col, name in zip(REWARD_COLUMNS, tasks.REWARD_TERMS, strict=True):
            f[col] = weights[name]
        f[Cfg.R_REF] = R_REF
        f[Cfg.GRAVITY_OBS_SCALE] = _GRAVITY_OBS_SCALE
        f[Cfg.ROLLING_SPEED_SCALE] = ROLLING_SPEED_SCALE
        i = np.zeros(len(ICfg), dtype=np.int64)
        i[ICfg.MODE] = Mode.SLIP if cfg.steering == "slip" else _STEER_MODES[cfg.steer_mode]
        i[ICfg.SUBSTEPS] = cfg.substeps
        i[ICfg.INTERACTION] = int(cfg.interaction)
        i[ICfg.MAX_STEPS] = -1 if cfg.max_episode_steps is None else cfg.max_episode_steps
        i[ICfg.BACK], i[ICfg.AHEAD] = tasks.PATH_SEARCH_BACK, tasks.PATH_SEARCH_AHEAD
        i[ICfg.SPEED_OBS] = int(cfg.target_speed_range is not None)
        self._geom, self._cfg_f, self._cfg_i = geom, f, i
        self._lookahead = np.array(cfg.lookahead, dtype=float)
        self._out = None
        self._one = None  # step_one's reused outputs
        self._compile()

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_entry"] = None  # a compiled function: looked up again after unpickling
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        if self.backend == "numba":
            self._compile()

    def _compile(self) -> None:
        """Compile (or load from numba's cache) every kernel this core calls, now rather
        than inside a step, with Ctrl-C held back until it is done."""
        n, kernels = self.n, _kernels()
        out = self._new_outputs()
        action = np.zeros((n, self.action_dim))
        with _sigint_deferred():
            self._entry = _compiled_entry(
                n, (action, self._state(), self._model(), self._paths(), out)
            )
            rows = np.zeros(0, dtype=np.int64)
            kernels.observe_rows(rows, self._state(), self._model(), self._paths(), out[0])
            p = self.paths
            kernels._path_errors(
                p.x[0], p.y[0], p.heading[0], int(p.n_points[0]), p.spacing, 0.0, 0.0, 0.0,
                0, tasks.PATH_SEARCH_BACK, tasks.PATH_SEARCH_AHEAD,
            )  # fmt: skip

    def _new_outputs(self) -> tuple:
        """Fresh kernel outputs (obs, flags, per-wheel, per-rover): the info hands out views
        of them, so every step gets its own."""
        n = self.n
        return (
            np.empty((n, self.obs_dim), np.float32),
            np.empty((len(Flag), n), dtype=bool),
            np.empty((len(WheelOut), n, self.n_wheels)),
            np.empty((len(ScalarOut), n)),
        )

    def _state(self) -> tuple:
        return (self.y, self.prev_action, self.control_angles, self.steps, self.path_index,
                self.progress)  # fmt: skip

    def _model(self) -> tuple:
        p = self.params
        return (p.table, p._flat_loads, self._geom, self._cfg_f, self._cfg_i, self._lookahead)

    def _paths(self) -> tuple:
        p = self.paths  # rebuilt per call: set() may widen (replace) the arrays
        return (p.x, p.y, p.heading, p.curvature, p.n_points)

    def _shaped_action(self, action) -> np.ndarray:
        """(N, A) C-contiguous float64 actions; a wrong shape raises ValueError (the
        kernel checks for NaN and inf)."""
        action = np.asarray(action, dtype=np.float64)
        if not action.flags.c_contiguous:
            action = np.ascontiguousarray(action)
        if action.shape != (self.n, self.action_dim):
            if self.n == 1 and action.shape == (self.action_dim,):
                return action.reshape(1, self.action_dim)
            expected = (self.n, self.action_dim)
            raise ValueError(
                f"action must have shape {expected[1:] if self.n == 1 else expected}, "
                f"got {action.shape}"
            )
        return action

    def _step_compiled(self, action) -> tuple:
        """Run the kernel; returns (obs, reward, terminated, truncated), the info stays in
        ``self._out`` for :meth:`batch_info` / :meth:`row_info`."""
        action = self._shaped_action(action)
        obs, flags, wheel, scalar = out = self._new_outputs()
        args = (action, self._state(), self._model(), self._paths(), out)
        if self._entry is None:
            self._entry = _compiled_entry(self.n, args)
        bad = self._entry(*args)
        if bad >= 0:
            self.check_action(action)  # raises the numpy path's message
        self._out = (wheel, scalar, flags)
        return obs, scalar[ScalarOut.REWARD], flags[Flag.TERMINATED], flags[Flag.TRUNCATED]

    def step_one(self, action) -> tuple:
        """:meth:`_step_compiled` of a core of one rover, returned as the single env returns
        it: (observation (obs_dim,), reward, terminated, truncated, info) with Python numbers
        and :meth:`row_info`'s dict, from two ``tolist`` calls (the single env's step is
        dominated by such conversions: each numpy scalar costs about 0.1 us)."""
        action = np.array(action, dtype=np.float64, ndmin=2)  # C-contiguous, a copy
        if action.shape != (1, self.action_dim):
            self._shaped_action(action)  # raises its message
        if self._one is None:  # per-rover outputs and flags: read here, so reused
            self._one = (np.empty((len(Flag), 1), dtype=bool), np.empty((len(ScalarOut), 1)))
        flags, scalar = self._one
        obs = np.empty((1, self.obs_dim), np.float32)
        wheel = np.empty((len(WheelOut), 1, self.n_wheels))
        args = (action, self._state(), self._model(), self._paths(), (obs, flags, wheel, scalar))
        if self._entry is None:
            self._entry = _compiled_entry(1, args)
        if self._entry(*args) >= 0:
            self.check_action(action)  # raises the numpy path's message
        self._out = (wheel, scalar, flags)
        values = scalar[:, 0].tolist()
        terminated, truncated, success, unstable = flags[:, 0].tolist()
        info = _compiled_row(values, wheel[:, 0], self.y[0, :6].copy(), (success, unstable))
        return obs[0], values[ScalarOut.REWARD], terminated, truncated, info

    def batch_info(self) -> dict:
        """The info arrays of the last compiled step, (N, ...) each, as the numpy path's."""
        wheel, scalar, flags = self._out
        info = {"state": self.y[:, :6].copy()}
        info["reward_terms"] = {name: scalar[k] for k, name in enumerate(tasks.REWARD_TERMS)}
        info.update({name: wheel[k] for k, name in enumerate(_WHEEL_INFO)})
        info.update({name: scalar[k] for k, name in _SCALAR_INFO})
        info["success"] = flags[Flag.SUCCESS]
        info["sim_unstable"] = flags[Flag.SIM_UNSTABLE]
        return info

    def row_info(self, info: dict | None, i: int) -> dict:
        """Rover i's info from the last :meth:`step` (scalars as Python numbers, per-wheel
        arrays of their own); ``info`` is that step's batched info (numpy backend)."""
        if self.backend == "numpy":
            return _row_info(info, i)
        wheel, scalar, flags = self._out
        return _compiled_row(
            scalar[:, i].tolist(), wheel[:, i], self.y[i, :6].copy(),
            flags[Flag.SUCCESS :, i].tolist(),
        )  # fmt: skip

    def row_infos(self, info: dict | None, rows=None) -> list[dict]:
        """:meth:`row_info` of several rows (default all), sharing the conversions."""
        rows = range(self.n) if rows is None else rows
        if self.backend == "numpy":
            return [_row_info(info, i) for i in rows]
        wheel, scalar, flags = self._out
        values = scalar.T.tolist()  # the rows are laid out in the order of the keys
        ends = flags[Flag.SUCCESS :].T.tolist()
        states = self.y[:, :6].copy()
        per_wheel = wheel.transpose(1, 0, 2)
        return [_compiled_row(values[i], per_wheel[i], states[i], ends[i]) for i in rows]

    # ------------------------------------------------------------------ physics

    def _drive_limits(self, command, vl, fz):
        """Motor force (friction, power and wheel-speed limits) and the net longitudinal tire
        force (motor force less rolling resistance, within friction) of each wheel."""
        cfg = self.cfg
        limit = self.params.mu_x_max * fz
        # np.minimum/np.maximum: the same values as np.clip at a third of its call overhead
        force = np.minimum(np.maximum(command, -limit), limit)
        motoring = force * vl > 0.0
        abs_vl = np.abs(vl)
        power_cap = self.max_drive_power / np.maximum(abs_vl, 1e-9)
        taper = np.minimum(
            np.maximum((1.1 * cfg.max_wheel_speed - abs_vl) / (0.1 * cfg.max_wheel_speed), 0.0),
            1.0,
        )
        capped = np.sign(force) * np.minimum(np.abs(force), power_cap) * taper
        motor = np.where(motoring, capped, force)
        if cfg.rolling_resistance == 0.0:
            return motor, motor
        rolling = cfg.rolling_resistance * fz * np.tanh(vl / ROLLING_SPEED_SCALE)
        return motor, np.minimum(np.maximum(motor - rolling, -limit), limit)

    def _forces(self, y, steer, cs, command, fz, weight_down):
        nw = self.n_wheels
        state, slip = y[:, :6], y[:, 6 : 6 + nw]
        c, s = cs
        vl, vt, _, _ = dynamics._velocities(
            self.params, state[:, 3], state[:, 4], state[:, 5], steer
        )
        motor, drive = self._drive_limits(command, vl, fz)
        rates, slip_rate, fy, mz = dynamics._relaxed_rates(
            self.params,
            state,
            slip,
            vl,
            vt,
            c,
            s,
            drive,
            fz,
            weight_down,
            self.cfg.interaction,
            self.cfg.relaxation_length,
            self.params.lag_damping,
        )
        return rates, slip_rate, motor, drive, fy, mz, vl, vt

    def _rhs(self, y, u):
        rates, slip_rate, motor, drive, fy, mz, vl, vt = self._forces(y, *u)
        out = np.empty_like(y)
        out[:, :6] = rates
        out[:, 6 : 6 + self.n_wheels] = slip_rate
        out[:, -3] = np.add.reduce(motor * vl, axis=1)  # drive power
        out[:, -2] = np.add.reduce((motor - drive) * vl, axis=1)  # rolling-resistance loss
        # work of the tire forces against sliding (lateral force and aligning moment)
        out[:, -1] = -np.add.reduce(fy * vt + mz * rates[:, 2:3], axis=1)
        return out

    def period_inputs(self, action: np.ndarray) -> tuple:
        """The inputs held over one control period under ``action`` (N, A), already checked:
        ``u = (steer, (cos, sin), command, fz, weight_down)`` for :meth:`_rhs`, with the
        steering angles (eq. 6) or wheel forces (eq. 44) of :meth:`_commands` (which also
        advances the steering rate limit) and the normal loads on the slope."""
        steer, command = self._commands(action)
        steer = np.asarray(steer)
        cs = (1.0, 0.0) if steer.ndim == 0 else (np.cos(steer), np.sin(steer))
        fz = self.params._flat_loads * np.cos(self.slope)[:, None]
        weight_down = self.params.weight * np.sin(self.slope)
        return steer, cs, command, fz, weight_down

    def integrate(self, action: np.ndarray) -> dict:
        """Advance every rover one control period under ``action`` (N, A), already checked."""
        u = self.period_inputs(action)
        steer, _, _, fz, _ = u
        y0 = self.y.copy()
        y = y0
        h = self.cfg.substep
        with np.errstate(all="ignore"):
            for _ in range(self.cfg.substeps):
                y = rk4_step(self._rhs, y, u, h)
            y[np.abs(y) < FLUSH_BELOW] = 0.0  # no subnormal floats (see layout)
            state = y[:, :6]
            speed_bound = 10.0 * self.cfg.max_wheel_speed
            unstable = (
                ~np.isfinite(y).all(axis=1)
                | (np.abs(state[:, 3:5]) > speed_bound).any(1)
                | (np.abs(state[:, 5]) > 20.0)
            )
        if unstable.any():
            y[unstable] = y0[unstable]  # keep the last finite state for the observation
        self.y = y
        _, _, motor, drive, fy, mz, vl, vt = self._forces(y, *u)
        return {
            "unstable": unstable,
            "motor": motor,
            "drive": drive,
            "fy": fy,
            "mz": mz,
            "fz": np.broadcast_to(fz, drive.shape),
            "steer": np.broadcast_to(steer, drive.shape),
            "energy_step": y[:, -3:] - y0[:, -3:],
        }

    # ------------------------------------------------------------------ task signals

    def step(self, action) -> tuple:
        """Step all rovers; returns (obs, reward, terminated, truncated, info arrays)."""
        if self.backend == "numba":
            return (*self._step_compiled(action), self.batch_info())
        cfg = self.cfg
        action = self.check_action(action)
        physics = self.integrate(action)
        err = tasks.path_errors(self.paths, self.y, self.path_index)
        delta_progress = err.progress - self.progress
        self.path_index, self.progress = err.index, err.progress
        self.steps += 1
        state = self.y[:, :6]
        speed = np.hypot(state[:, 3], state[:, 4])
        terms = tasks.reward_terms(
            cfg.reward_weights,
            progress_rate=delta_progress / (self.target_speed * cfg.control_dt),
            cross_track=err.cross_track / cfg.max_cross_track,
            heading_error=err.heading_error,
            speed_error=(speed - self.target_speed) / self.target_speed,
            action=action,
            action_change=action - self.prev_action,
        )
        unstable = physics["unstable"]
        for value in terms.values():
            value[unstable] = 0.0
        reward = sum(terms.values())
        success = err.progress >= self.paths.length - 0.5 * self.paths.spacing
        off_track = np.abs(err.cross_track) > cfg.max_cross_track
        terminated = off_track | success | unstable
        truncated = np.zeros(self.n, dtype=bool)
        if cfg.max_episode_steps is not None:
            truncated = (self.steps >= cfg.max_episode_steps) & ~terminated
        self.prev_action = action
        info = self._info(physics, err, speed, terms, success, unstable)
        return self.observe(err=err), reward, terminated, truncated, info

    def _info(self, physics, err, speed, terms, success, unstable) -> dict:
        fz = physics["fz"]
        fx, fy = physics["drive"], physics["fy"]
        mu_x = self.params.mu_x_max
        mu_y = self.params.mu_y_max
        return {
            "state": self.y[:, :6].copy(),
            "reward_terms": terms,
            "wheel_slip_angle": np.arctan(self.y[:, 6 : 6 + self.n_wheels]),
            "wheel_steer": np.array(physics["steer"], dtype=float),
            "wheel_fx": fx.copy(),
            "wheel_motor_force": physics["motor"].copy(),
            "wheel_fy": fy.copy(),
            "wheel_mz": physics["mz"].copy(),
            "wheel_fz": np.array(fz),
            "friction_utilisation": np.sqrt((fx / (mu_x * fz)) ** 2 + (fy / (mu_y * fz)) ** 2),
            "drive_power": physics["energy_step"][:, 0] / self.cfg.control_dt,
            "rolling_power": physics["energy_step"][:, 1] / self.cfg.control_dt,
            "sliding_power": physics["energy_step"][:, 2] / self.cfg.control_dt,
            "drive_energy": self.y[:, -3].copy(),
            "rolling_energy": self.y[:, -2].copy(),
            "sliding_energy": self.y[:, -1].copy(),
            "cross_track": err.cross_track.copy(),
            "heading_error": err.heading_error.copy(),
            "speed": speed,
            "progress": err.progress.copy(),
            "path_length": self.paths.length.astype(float),
            "slope": self.slope.copy(),
            "success": success,
            "sim_unstable": unstable,
        }

    def observe(self, rows=None, err: tasks.PathErrors | None = None) -> np.ndarray:
        """The documented observation (len(rows) or N, obs_dim), float32, clipped to
        [-10, 10], of the given rows (default all)."""
        if self.backend == "numba" and err is None:
            rows = np.arange(self.n) if rows is None else np.asarray(rows, dtype=np.int64)
            out = np.empty((self.n, self.obs_dim), np.float32)
            _kernels().observe_rows(rows, self._state(), self._model(), self._paths(), out)
            return out[rows]
        if rows is not None:
            return self.observe(err=err)[rows]
        cfg = self.cfg
        if err is None:
            err = tasks.path_errors(self.paths, self.y, self.path_index)
        state = self.y[:, :6]
        v_ref = self.target_speed[:, None]
        speed = np.hypot(state[:, 3], state[:, 4])
        kappa = tasks.curvature_ahead(self.paths, err.progress, cfg.lookahead)
        sin_slope = np.sin(self.slope)
        gravity_body = (
            np.stack([-sin_slope * np.sin(state[:, 2]), -sin_slope * np.cos(state[:, 2])], 1)
            / _GRAVITY_OBS_SCALE
        )
        parts = [
            state[:, 3:4] / v_ref,
            state[:, 4:5] / v_ref,
            state[:, 5:6] * R_REF / v_ref,
            err.cross_track[:, None] / cfg.max_cross_track,
            err.heading_error[:, None],
            (speed[:, None] - v_ref) / v_ref,
            kappa * R_REF,
            gravity_body,
            self.prev_action,
        ]
        if cfg.steering == "conventional":
            parts.append(self.control_angles / self.max_steer_angle)
        if cfg.target_speed_range is not None:
            parts.append(v_ref)
        obs = np.concatenate(parts, axis=1)
        obs = np.nan_to_num(obs, nan=0.0, posinf=10.0, neginf=-10.0)
        return np.clip(obs, -10.0, 10.0).astype(np.float32)

    def observation_names(self) -> list[str]:
        names = ["u", "v", "r", "cross_track", "heading_error", "speed_error"]
        names += [f"curvature_{d:g}m" for d in self.cfg.lookahead]
        names += ["gravity_x", "gravity_y"]
        if self.cfg.steering == "slip":
            names += ["prev_drive", "prev_differential"]
        elif self.cfg.steer_mode == "two_angle":
            names += ["prev_drive", "prev_delta_front", "prev_delta_rear"]
        else:
            names += ["prev_drive", "prev_steer"]
        if self.cfg.steering == "conventional":
            names += ["delta_front", "delta_rear"]
        if self.cfg.target_speed_range is not None:
            names += ["target_speed"]
        return names
