"""Validated configuration of the rover environments (every ``gym.make`` keyword argument)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from .. import tasks
from ..physics.soil import Soil, resolve_terrain
from ..physics.steering import STEER_MODES, STEERINGS
from ..physics.vehicles import VehicleParams
from ..physics.vehicles import get as get_vehicle
from ..terrain.generate import TerrainProfile
from ..terrain.heightfield import HeightField, height_field_or_none, whole_number
from .layout import INTEGRATORS

__all__ = [
    "EnvConfig",
    "ENV_KWARGS",
    "build_config",
    "DEFAULT_REWARD_WEIGHTS",
    "DEFAULT_RANDOMIZE",
    "STEER_MODES",
]

DEFAULT_REWARD_WEIGHTS = {
    "progress": 1.0,
    "cross_track": 1.0,
    "heading": 0.5,
    "speed": 0.5,
    "control_effort": 0.01,
    "control_rate": 0.1,
}
# relative half-ranges used by randomize=True
DEFAULT_RANDOMIZE = {
    "mass": 0.2,
    "yaw_inertia": 0.2,
    "mu": 0.2,
    "cornering_stiffness": 0.2,
    "slope": 0.3,
}


def _terrain(value, vehicle: VehicleParams):
    """``"firm"`` or the :class:`Soil` of the ``terrain`` keyword
    (:func:`~rover_gym.physics.soil.resolve_terrain`)."""
    soil = resolve_terrain(value, vehicle)
    return "firm" if soil is None else soil


def _generated_terrain(kwargs: dict) -> None:
    """Check the generated terrain's keywords in place: ``terrain_profile`` a
    :class:`~rover_gym.terrain.generate.TerrainProfile`, a dict of its fields or None (not
    beside ``height_field``), ``terrain_maps`` and ``terrain_seed`` integers that apply to
    it only."""
    profile = kwargs.get("terrain_profile")
    if isinstance(profile, dict):
        names = [f.name for f in fields(TerrainProfile)]
        unknown = sorted(set(profile) - set(names))
        if unknown:
            raise ValueError(f"terrain_profile keys must be among {names}, got {unknown}")
        profile = kwargs["terrain_profile"] = TerrainProfile(**profile)
    if profile is not None and not isinstance(profile, TerrainProfile):
        raise ValueError(
            "terrain_profile must be a rover_gym.terrain.TerrainProfile, a dict of its fields "
            f"or None, got {type(profile).__name__}"
        )
    if profile is not None and kwargs.get("height_field") is not None:
        raise ValueError(
            "height_field and terrain_profile are two grounds: give one (a height field of "
            "your own, or terrain generated per episode)"
        )
    for name, low in (("terrain_maps", 1), ("terrain_seed", 0)):
        if name not in kwargs:
            continue
        if profile is None:
            raise ValueError(f"{name} applies to generated terrain only (terrain_profile=)")
        kwargs[name] = whole_number(name, kwargs[name], low)


def _positive(name: str, value, allow_none: bool = False):
    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name} must be a number, got {value!r}")
    value = float(value)
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} must be positive and finite, got {value}")
    return value


@dataclass(frozen=True)
class EnvConfig:
    """All tunables of a rover environment; see the env docstring for their meaning."""

    steering: str
    vehicle: VehicleParams
    task: str = "random"
    path: tasks.Path | None = None
    turn_angle: float | None = None
    turn_tolerance: float = tasks.TURN_TOLERANCE
    target_speed: float = 1.0
    target_speed_range: tuple[float, float] | None = None
    control_dt: float = 0.1
    substeps: int = 4
    integrator: str = "rk4"
    interaction: bool = True
    rolling_resistance: float = 0.02
    max_episode_steps: int | None = None
    randomize: dict = field(default_factory=dict)
    render_mode: str | None = None
    steer_mode: str = "ackermann"
    max_steer_angle: float = math.radians(30.0)
    max_steer_rate: float | None = None
    slope_deg: float = 0.0
    slope_deg_range: tuple[float, float] | None = None
    radius: float | None = None
    path_length: float | None = None
    min_path_radius: float = 5.0
    max_cross_track: float = 2.0
    max_wheel_speed: float = 3.0
    max_drive_power: float | None = None
    relaxation_length: float = 0.1
    lag_damping_ratio: float = 1.0
    lookahead: tuple[float, ...] = (0.0, 1.0, 2.0, 4.0, 8.0)
    reward_weights: dict = field(default_factory=lambda: dict(DEFAULT_REWARD_WEIGHTS))
    initial_offset: tuple[float, float, float] = (0.25, 0.1, 1.0)
    obs_noise: float | tuple[float, ...] = 0.0
    action_noise: float | tuple[float, ...] = 0.0
    action_delay: int = 0
    backend: str = "auto"
    terrain: str | Soil = "firm"
    height_field: HeightField | None = None
    terrain_profile: TerrainProfile | None = None
    terrain_maps: int = 16
    terrain_seed: int = 0
    slope_preview: float | None = None

    @classmethod
    def build(cls, steering: str, **kwargs) -> EnvConfig:
        """Validate the keyword arguments of an env; bad values raise ValueError."""
        kwargs["vehicle"] = get_vehicle(kwargs.get("vehicle", "mer"))
        kwargs["terrain"] = _terrain(kwargs.get("terrain", "firm"), kwargs["vehicle"])
        height_field_or_none(kwargs.get("height_field"))
        _generated_terrain(kwargs)
        if kwargs.get("randomize") in (None, False):
            kwargs["randomize"] = {}
        elif kwargs["randomize"] is True:
            kwargs["randomize"] = dict(DEFAULT_RANDOMIZE)
        elif isinstance(kwargs["randomize"], dict):
            unknown = set(kwargs["randomize"]) - set(DEFAULT_RANDOMIZE)
            if unknown:
                raise ValueError(
                    f"randomize keys must be among {sorted(DEFAULT_RANDOMIZE)}, "
                    f"got {sorted(unknown)}"
                )
            for key, value in kwargs["randomize"].items():
                if not (isinstance(value, (int, float)) and 0.0 <= value < 1.0):
                    raise ValueError(f"randomize[{key!r}] must be a relative range in [0, 1)")
            kwargs["randomize"] = {k: float(v) for k, v in kwargs["randomize"].items()}
        else:
            raise ValueError("randomize must be a bool or a dict of relative ranges")
        weights = dict(DEFAULT_REWARD_WEIGHTS)
        user_weights = kwargs.get("reward_weights") or {}
        unknown = set(user_weights) - set(weights)
        if unknown:
            raise ValueError(
                f"reward_weights keys must be among {sorted(weights)}, got {sorted(unknown)}"
            )
        weights.update({k: float(v) for k, v in user_weights.items()})
        if not all(math.isfinite(w) and w >= 0 for w in weights.values()):
            raise ValueError("reward weights must be finite and non-negative")
        kwargs["reward_weights"] = weights
        if kwargs.get("path") is not None:
            task = kwargs.get("task")
            if task not in (None, "path"):
                raise ValueError(f"path= is the episode's path: leave task out (got task={task!r})")
            kwargs["task"] = "path"
            kwargs["path"] = tasks.as_path(kwargs["path"], kwargs.get("min_path_radius", 5.0))
        if "lookahead" in kwargs:
            kwargs["lookahead"] = tuple(float(d) for d in kwargs["lookahead"])
        if "initial_offset" in kwargs:
            kwargs["initial_offset"] = tuple(float(d) for d in kwargs["initial_offset"])
        for name in ("obs_noise", "action_noise"):
            if name in kwargs:
                value = kwargs[name]
                if isinstance(value, (bool, str, bytes, dict)) or value is None:
                    raise ValueError(f"{name} must be a standard deviation or one per element")
                try:
                    arr = np.asarray(value, dtype=float)
                except (TypeError, ValueError):
                    raise ValueError(
                        f"{name} must be a standard deviation or one per element, got {value!r}"
                    ) from None
                if arr.ndim > 1 or not np.all(np.isfinite(arr) & (arr >= 0)):
                    raise ValueError(f"{name} must be finite and non-negative, got {value!r}")
                kwargs[name] = float(arr) if arr.ndim == 0 else tuple(arr.tolist())
        for name in ("slope_deg_range", "target_speed_range"):
            if kwargs.get(name) is not None:
                value = kwargs[name]
                if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
                    raise ValueError(f"{name} must be (low, high), got {value!r}")
                kwargs[name] = tuple(float(d) for d in value)
        cfg = cls(steering=steering, **kwargs)
        cfg._validate()
        return cfg

    def _validate(self) -> None:
        if self.steering not in STEERINGS:
            raise ValueError(f"steering must be 'slip' or 'conventional', got {self.steering!r}")
        if self.task in ("path", tasks.POINT_TURN):  # no path of a named task to size
            for name in ("radius", "path_length"):
                if getattr(self, name) is not None:
                    what = (
                        "a path given with path=" if self.task == "path" else "the point_turn task"
                    )
                    raise ValueError(f"{name} does not apply to {what}")
        if self.task == "path":
            if not isinstance(self.path, tasks.Path):
                raise ValueError("task='path' needs path= (waypoints, a CSV file or a Path)")
        elif self.task == tasks.POINT_TURN:
            if self.steering != "slip":
                raise ValueError(
                    "the point_turn task needs slip steering: a conventionally steered rover "
                    "cannot turn on the spot (use SlipSteerRover-v0 or SlipSteerRoverSlope-v0)"
                )
            if self.turn_angle is not None:
                tasks.check_turn_angle("turn_angle", self.turn_angle)
        elif self.task not in tasks.TASKS:
            raise ValueError(
                f"task must be one of {tasks.TASKS + (tasks.POINT_TURN,)}, got {self.task!r}"
            )
        if self.turn_angle is not None and self.task != tasks.POINT_TURN:
            raise ValueError("turn_angle applies to the point_turn task only")
        if not (isinstance(self.turn_tolerance, (int, float)) and 0.0 < self.turn_tolerance < 0.5):
            raise ValueError(
                f"turn_tolerance must lie in (0, 0.5) rad, got {self.turn_tolerance!r}"
            )
        for name in (
            "target_speed",
            "control_dt",
            "max_cross_track",
            "max_wheel_speed",
            "relaxation_length",
            "lag_damping_ratio",
            "max_steer_angle",
            "min_path_radius",
        ):
            _positive(name, getattr(self, name))
        for name in ("max_steer_rate", "max_drive_power", "radius", "path_length", "slope_preview"):
            _positive(name, getattr(self, name), allow_none=True)
        uneven = self.height_field is not None or self.terrain_profile is not None
        if self.slope_preview is not None and not uneven:
            raise ValueError(
                "slope_preview previews uneven ground: it needs height_field or terrain_profile"
            )
        if not (
            isinstance(self.substeps, int)
            and not isinstance(self.substeps, bool)
            and self.substeps >= 1
        ):
            raise ValueError(f"substeps must be a positive integer, got {self.substeps!r}")
        if self.integrator not in INTEGRATORS:
            raise ValueError(f"integrator must be one of {INTEGRATORS}, got {self.integrator!r}")
        if self.max_episode_steps is not None and not (
            isinstance(self.max_episode_steps, int) and self.max_episode_steps >= 1
        ):
            raise ValueError("max_episode_steps must be a positive integer or None")
        if not (
            isinstance(self.rolling_resistance, (int, float))
            and 0.0 <= self.rolling_resistance < self.vehicle.mu_x_max
        ):
            raise ValueError("rolling_resistance must lie in [0, mu_x)")
        if self.backend in ("numpy", "python"):
            raise ValueError(
                f"backend={self.backend!r}: the env step has one implementation, compiled by "
                "numba ('auto' or 'numba'); to run it as Python (in a debugger), set "
                "NUMBA_DISABLE_JIT=1 before importing rover_gym"
            )
        if self.backend not in ("auto", "numba"):
            raise ValueError(f"backend must be 'auto' or 'numba', got {self.backend!r}")
        if self.render_mode not in (None, "human", "rgb_array"):
            raise ValueError(
                f"render_mode must be None, 'human' or 'rgb_array', got {self.render_mode!r}"
            )
        if self.steer_mode not in STEER_MODES:
            raise ValueError(f"steer_mode must be one of {STEER_MODES}, got {self.steer_mode!r}")
        if self.steering == "slip" and self.steer_mode != "ackermann":
            raise ValueError("steer_mode applies to ConventionalSteerRover only")
        if self.max_steer_angle >= math.radians(80.0):
            raise ValueError("max_steer_angle must be below 80 degrees")
        if not (math.isfinite(self.slope_deg) and abs(self.slope_deg) < 45.0):
            raise ValueError(f"slope_deg must lie in (-45, 45) degrees, got {self.slope_deg}")
        slopes, speeds = self.slope_deg_range, self.target_speed_range
        if slopes is not None and not (len(slopes) == 2 and -45.0 < slopes[0] <= slopes[1] < 45.0):
            raise ValueError("slope_deg_range must be (low, high) within (-45, 45) degrees")
        if speeds is not None and not (
            len(speeds) == 2 and 0.0 < speeds[0] <= speeds[1] and math.isfinite(speeds[1])
        ):
            raise ValueError(
                f"target_speed_range must be (low, high) with 0 < low <= high (m/s), got {speeds}"
            )
        if isinstance(self.action_delay, bool) or not (
            isinstance(self.action_delay, int) and self.action_delay >= 0
        ):
            raise ValueError(
                f"action_delay must be a whole number of control periods >= 0, "
                f"got {self.action_delay!r}"
            )
        if not all(math.isfinite(d) and d >= 0.0 for d in self.lookahead) or not self.lookahead:
            raise ValueError("lookahead must be non-negative distances (m)")
        if len(self.initial_offset) != 3 or not all(d >= 0 for d in self.initial_offset):
            raise ValueError("initial_offset must be (lateral m, heading rad, speed fraction) >= 0")

    @property
    def noisy(self) -> bool:
        """Whether observation or actuator noise is on."""
        return bool(np.any(np.asarray(self.obs_noise)) or np.any(np.asarray(self.action_noise)))

    @property
    def soil(self) -> Soil | None:
        """The soil of ``terrain``, or None on firm ground."""
        return None if self.terrain == "firm" else self.terrain

    @property
    def slope(self) -> float:
        """Nominal slope (rad)."""
        return math.radians(self.slope_deg)

    def path_kwargs(self) -> dict:
        """The keyword arguments of the task's path builder (:func:`tasks.make_path`)."""
        out = {}
        if self.task in ("path", tasks.POINT_TURN):
            return out
        if self.task in ("circle", "figure_eight", "traverse_turn") and self.radius is not None:
            out["radius"] = self.radius
        if self.task == "random":
            out["min_radius"] = self.min_path_radius
        if self.path_length is not None:
            if self.task in ("straight", "slalom", "random"):
                out["length"] = self.path_length
            elif self.task == "traverse_turn":
                out["leg"] = self.path_length
            else:
                raise ValueError(f"path_length does not apply to the {self.task} task")
        return out


ENV_KWARGS = tuple(f.name for f in fields(EnvConfig) if f.name != "steering")


def build_config(steering: str, kwargs: dict) -> EnvConfig:
    """The configuration of a ``steering`` env from ``gym.make``'s keyword arguments, which
    must be of :data:`ENV_KWARGS` (an unknown one raises ``TypeError`` naming the valid ones)."""
    unknown = sorted(set(kwargs) - set(ENV_KWARGS))
    if unknown:
        raise TypeError(
            f"unexpected keyword argument(s) {unknown}; "
            f"valid keyword arguments are {list(ENV_KWARGS)}"
        )
    return EnvConfig.build(steering, **kwargs)
