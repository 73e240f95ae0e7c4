"""The benchmark's cases: scenarios, their speeds, and each case's feasibility certificate."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

# the compiled physics, the agents and matplotlib are imported in the functions that use
# them: rover-bench --help and a report from a saved CSV (--summary-from) need none of it

ENV_IDS = {"slip": "SlipSteerRover-v0", "conventional": "ConventionalSteerRover-v0"}
BAR = 0.10  # m: the RMS cross-track error a completed case must meet to count as followed
MPPI_DEFAULTS = {"samples": 256, "horizon": 30}


@dataclass(frozen=True)
class Scenario:
    """A path task with its env keyword arguments and the tightest radius (for speeds)."""

    name: str
    env_kwargs: dict = field(default_factory=dict)
    tightest_radius: float = 5.0
    seeds: tuple[int, ...] = (0,)


SCENARIOS = (
    Scenario("circle_5m", {"task": "circle", "radius": 5.0}, 5.0),
    Scenario("circle_20m", {"task": "circle", "radius": 20.0}, 20.0),
    Scenario("traverse_10deg", {"task": "straight", "path_length": 20.0, "slope_deg": 10.0}, 20.0),
    Scenario("traverse_15deg", {"task": "straight", "path_length": 20.0, "slope_deg": 15.0}, 20.0),
    Scenario("turn_on_10deg", {"task": "traverse_turn", "slope_deg": 10.0, "radius": 5.0}, 5.0),
    Scenario("figure_eight", {"task": "figure_eight", "radius": 10.0}, 10.0),
    Scenario("slalom", {"task": "slalom"}, 5.0),
    Scenario(
        "random", {"task": "random", "path_length": 40.0}, 5.0, seeds=(10_000, 10_001, 10_002)
    ),
)


# the uneven-terrain family (``--scenarios rough_flat,rough_10deg``, apart from the default
# grid): seeded random paths over generated terrain (the default TerrainProfile: fractal
# roughness and craters), level on average or on a 10 degree mean slope, the ground not
# previewed (``--slope-preview D`` adds it: with the wheels' patches pushing, a preview of
# 0.25 or 0.5 m followed as many cases as none and 1 m fewer, docs/benchmark.md); every
# seed's episode draws its own map of the env's pool, and its certificate is taken on that
# map
_SEEDS = (10_000, 10_001, 10_002)
_ROUGH = {"task": "random", "path_length": 40.0}
_TILTED = {"mean_slope": math.radians(10.0)}
TERRAIN_SCENARIOS = (
    Scenario("rough_flat", {**_ROUGH, "terrain_profile": {}}, 5.0, _SEEDS),
    Scenario("rough_10deg", {**_ROUGH, "terrain_profile": _TILTED}, 5.0, _SEEDS),
)


def speeds_for(scenario: Scenario, vehicle) -> list[float]:
    """0.2 m/s, 1 m/s and near the friction limit on the scenario's tightest radius."""
    near = math.sqrt(0.6 * vehicle.mu_y_max * vehicle.gravity * scenario.tightest_radius)
    return sorted({0.2, 1.0, round(min(near, 2.5), 2)})


def scenarios(quick: bool = False, names=None, vehicles=("mer", "lrv")):
    """(vehicle, scenario, speed) triples: the full grid (optionally only the scenarios
    ``names``, of :data:`SCENARIOS` and :data:`TERRAIN_SCENARIOS`, and the presets
    ``vehicles``) or the quick subset."""
    from rover_gym.physics.vehicles import get

    if quick:
        picks = {"circle_20m", "traverse_10deg", "random"}
        out = []
        for sc in SCENARIOS:
            if sc.name in picks:
                sc = Scenario(sc.name, sc.env_kwargs, sc.tightest_radius, sc.seeds[:1])
                out.append(("mer", sc, 1.0))
        return out
    chosen = [sc for sc in SCENARIOS if names is None or sc.name in names]
    chosen += [sc for sc in TERRAIN_SCENARIOS if names is not None and sc.name in names]
    return [(veh, sc, v) for veh in vehicles for sc in chosen for v in speeds_for(sc, get(veh))]


def path_scenario(file, slope_deg: float = 0.0, min_radius: float = 5.0) -> Scenario:
    """The scenario of the user's own path: a CSV file of waypoints (x, y in metres, fitted
    by :func:`rover_gym.tasks.from_waypoints`), on a side slope of ``slope_deg`` (the world's
    Y axis up-slope). Named ``path_<file stem>``; its speeds come from the fitted path's
    tightest radius. Raises ValueError naming the problem of a bad file or path."""
    from rover_gym import tasks

    if not (math.isfinite(slope_deg) and abs(slope_deg) < 45.0):
        raise ValueError(f"slope_deg must lie in (-45, 45) degrees, got {slope_deg}")
    path = tasks.as_path(file, min_radius=min_radius)
    peak = float(np.max(np.abs(path.curvature)))
    tightest = 1.0 / peak if peak > 1e-9 else math.inf
    kwargs = {"path": str(file), "min_path_radius": min_radius}
    if slope_deg:
        kwargs["slope_deg"] = float(slope_deg)
    return Scenario(f"path_{Path(file).stem}", kwargs, tightest)


def path_length(env) -> float:
    return float(env.unwrapped.core.paths.length[0])


def certify_case(env, seeds) -> dict:
    """The feasibility certificate of an env's case (its vehicle, steering, path, target
    speed, slope or height field, terrain and, on soil, the motors' limits), the worst over
    the episodes of
    ``seeds``: ``verdict``
    (``feasible`` / ``marginal`` / ``infeasible``), ``friction_margin`` (1 - peak friction
    use, NaN when infeasible) and ``open_loop_stable``."""
    from rover_gym.analysis.feasibility import certify

    base = env.unwrapped
    cfg = base.cfg
    order = {"feasible": 0, "marginal": 1, "infeasible": 2}
    # the motors' limits on soil, where the towing command bounds the speed; on firm ground
    # the certificate stays the steady states alone, as the firm run's results were made
    limits = base.core.drive_limits if cfg.soil is not None else None
    worst = None
    for seed in seeds:
        env.reset(seed=seed)
        field = base.episode_height_field()  # uneven ground: the episode's map sets the slope
        slope = float(base.core.slope[0]) if field is None else 0.0
        cert = certify(
            cfg.vehicle, cfg.steering, base.core.paths.path(0), float(base.core.target_speed[0]),
            slope, cfg.steer_mode, cfg.max_steer_angle, cfg.interaction, terrain=cfg.terrain,
            drive_limits=limits, height_field=field,
        )  # fmt: skip
        if (
            worst is None
            or order[cert.verdict] > order[worst.verdict]
            or (cert.verdict == worst.verdict and cert.margin < worst.margin)
        ):
            worst = cert
    return {
        "verdict": worst.verdict,
        "friction_margin": worst.margin,
        "open_loop_stable": worst.stable,
    }


# the shipped agents the benchmark runs (agents.load_pretrained): those of the sloped ids,
# trained on slopes of 0-15 degrees


def with_slope_preview(scenario: Scenario, distance: float) -> Scenario:
    """``scenario`` with the env's ``slope_preview`` at ``distance`` (m; 0: none) if it
    drives on uneven ground, else unchanged."""
    if "terrain_profile" not in scenario.env_kwargs and "height_field" not in scenario.env_kwargs:
        return scenario
    kwargs = {k: v for k, v in scenario.env_kwargs.items() if k != "slope_preview"}
    if distance > 0:
        kwargs["slope_preview"] = float(distance)
    return replace(scenario, env_kwargs=kwargs)
