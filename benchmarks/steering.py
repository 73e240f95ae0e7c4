"""Conventional vs slip steering benchmark: ``python -m benchmarks.steering`` (or ``rover-bench``).

Runs every reference controller (and, with ``--model PATH``, a trained SB3 agent) on the
scenarios below for both presets and both steering modes, and reports per scenario the
metrics of :mod:`agents.evaluation` (mean and spread over seeds): RMS and max cross-track
error, RMS heading error, mean speed error, completion, drive and sliding energy per metre,
peak wheel sideslip and peak friction utilisation.

Every case (vehicle, scenario, speed, steering mode) first gets its feasibility certificate
(:mod:`rover_gym.analysis.feasibility`: a steady state at every point of the path, the friction
margin of the worst wheel, open-loop stability; the worst over a scenario's seeds), so that
the summary tells the cases the physics forbids (``infeasible``) or leaves without margin
(``marginal``, peak friction use above 0.8) from the cases a controller fails. The
privileged ``mppi`` controller (it reads the simulator's full state) is reported apart from
the others as the model-predictive bound.

Scenarios: circles of 5 m and 20 m, straight traverses of 10 and 15 degree side slopes, a
traverse-and-turn on a 10 degree slope, a figure-eight, a slalom and seeded random paths, at
0.2 m/s, 1 m/s and near the friction limit (V^2/R = 0.6 mu_y g on the scenario's tightest
radius, capped at 2.5 m/s).

Also the kinematic-prediction experiment: with the steering held, how far the path the
dynamic model produces lies from the path the kinematic model predicts after 10 m, on flat
ground and on a slope, at several speeds (the paper's headline).

Output: a Markdown table and the summary tables (see :func:`summary_tables`) on stdout,
``results.csv`` (with the command line in ``results.command.txt``), ``summary.md``,
``kinematic_prediction.csv`` and PNG plots in ``--out``
(default ``benchmarks/results``). ``--quick`` runs a subset in a few minutes. ``--path FILE``
runs the same on the user's own path (a CSV file of waypoints, :func:`path_scenario`) in
place of the scenarios, optionally on a side slope (``--slope-deg``).
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rover_gym._cli import ArgumentParser
from rover_gym._io import atomic_write

__all__ = [
    "Scenario",
    "SCENARIOS",
    "scenarios",
    "path_scenario",
    "certify_case",
    "run_benchmark",
    "summary_tables",
    "report",
    "kinematic_prediction",
    "POINT_TURNS",
    "PRETRAINED_IDS",
    "run_point_turns",
    "point_turn_table",
    "verdict_table",
    "kinematic_table",
    "main",
    "BAR",
]

_ENV_IDS = {"slip": "SlipSteerRover-v0", "conventional": "ConventionalSteerRover-v0"}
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


def speeds_for(scenario: Scenario, vehicle) -> list[float]:
    """0.2 m/s, 1 m/s and near the friction limit on the scenario's tightest radius."""
    near = math.sqrt(0.6 * vehicle.mu_y_max * vehicle.gravity * scenario.tightest_radius)
    return sorted({0.2, 1.0, round(min(near, 2.5), 2)})


def scenarios(quick: bool = False, names=None, vehicles=("mer", "lrv")):
    """(vehicle, scenario, speed) triples: the full grid (optionally only the scenarios
    ``names`` and the presets ``vehicles``) or the quick subset."""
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


def _path_length(env) -> float:
    return float(env.unwrapped.core.paths.length[0])


def certify_case(env, seeds) -> dict:
    """The feasibility certificate of an env's case (its vehicle, steering, path, target
    speed and slope), the worst over the episodes of ``seeds``: ``verdict``
    (``feasible`` / ``marginal`` / ``infeasible``), ``friction_margin`` (1 - peak friction
    use, NaN when infeasible) and ``open_loop_stable``."""
    from rover_gym.analysis.feasibility import certify

    base = env.unwrapped
    cfg = base.cfg
    order = {"feasible": 0, "marginal": 1, "infeasible": 2}
    worst = None
    for seed in seeds:
        env.reset(seed=seed)
        cert = certify(
            cfg.vehicle, cfg.steering, base.core.paths.path(0), float(base.core.target_speed[0]),
            float(base.core.slope[0]), cfg.steer_mode, cfg.max_steer_angle, cfg.interaction,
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
PRETRAINED_IDS = {
    "slip": "SlipSteerRoverSlope-v0",
    "conventional": "ConventionalSteerRoverSlope-v0",
}


def run_benchmark(
    grid, model_path=None, progress=print, record: bool = True, mppi=MPPI_DEFAULTS,
    mppi_min_speed: float = 0.0, pretrained: bool = False, jobs: int = 1,
    ray: bool = False, address: str | None = None,
):  # fmt: skip
    """Run every controller (and the agents) on every (vehicle, scenario, speed).

    ``model_path`` is a trained SB3 model, or a list of them (one slip-steering and one
    conventional agent compare the two steering modes with learned controllers too); each
    runs as ``agent`` in the steering mode of the env it was trained on. ``pretrained``:
    also the shipped agents (:func:`agents.load_pretrained` of :data:`PRETRAINED_IDS`, the
    case's preset), as ``pretrained``. ``mppi`` holds the keyword arguments of the ``mppi``
    controller (None: leave it out); it runs on the cases of at least ``mppi_min_speed``
    (m/s) only (its cost grows with the number of steps). ``jobs`` > 1 runs the cases in
    that many processes; ``ray`` runs them as Ray tasks (one CPU each, retried when their
    worker dies) on this machine or the cluster at ``address``; every case is seeded and
    independent of the others, so the rows are the serial run's, in the same order.

    Returns ``(rows, traces)``: one summary row per case and controller (with the case's
    certificate, :func:`certify_case`, and whether the controller is ``privileged``), and
    recorded trajectories of the first seed for plotting.
    """
    paths = (
        [] if model_path is None else [model_path] if isinstance(model_path, str) else model_path
    )
    modes = [("slip" if _agent_is_slip(path) else "conventional") for path in paths]
    if len(set(modes)) < len(modes):
        raise ValueError("two models of one steering mode given; pass one per steering mode")
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs must be a positive integer, got {jobs!r}")
    setup = (tuple(paths), record, mppi, mppi_min_speed, pretrained)
    cases = [(setup, case) for case in grid]
    rows, traces = [], []
    start = time.time()
    if ray:
        results = _ray_results(cases, address)
    elif jobs == 1:
        results = map(_run_case, cases)
    else:
        import multiprocessing

        pool = multiprocessing.get_context("spawn").Pool(jobs)
        results = pool.imap(_run_case, cases)  # in the grid's order
    try:
        for k, ((vehicle, scenario, speed), (case_rows, case_traces)) in enumerate(
            zip(grid, results, strict=True), start=1
        ):
            rows += case_rows
            traces += case_traces
            progress(
                f"[{k}/{len(grid)}] {vehicle} {scenario.name} {speed:g} m/s "
                f"({time.time() - start:.0f} s)"
            )
    finally:
        if jobs > 1 and not ray:
            pool.terminate()
    return rows, traces


def _ray_results(cases, address: str | None):
    """The cases' results from Ray tasks, in the grid's order (a generator: each is
    reported as soon as it and the ones before it are in)."""
    import ray

    from benchmarks.seeds import ray_session

    with ray_session(address):
        task = ray.remote(num_cpus=1, max_retries=2)(_run_case)
        refs = [task.remote(case) for case in cases]
        for ref in refs:
            yield ray.get(ref)


_LOADED: dict = {}  # a process's agents, loaded once: (kind, key) -> (policy, reads speed)


def _agent(kind: str, key):
    """An agent of this process: a trained model (``kind`` "agent", ``key`` its path) or a
    shipped one ("pretrained", (mode, vehicle)), with whether it observes the target speed."""
    if (kind, key) not in _LOADED:
        if kind == "agent":
            from agents.sb3_agents import load_agent

            _LOADED[kind, key] = (load_agent(key), _agent_reads_target_speed(key))
        else:
            from agents.pretrained import load_pretrained

            agent = load_pretrained(PRETRAINED_IDS[key[0]], key[1])
            _LOADED[kind, key] = (agent, "target_speed_range" in agent.env_kwargs)
    return _LOADED[kind, key]


def _run_case(job) -> tuple[list, list]:
    """The rows and traces of one (vehicle, scenario, speed) case, both steering modes."""
    import gymnasium as gym

    import rover_gym  # noqa: F401
    from agents import controllers_for, make_controller
    from agents.evaluation import run_episode, summarise

    (paths, record, mppi, mppi_min_speed, pretrained), (vehicle, scenario, speed) = job
    agents = {("slip" if _agent_is_slip(p) else "conventional"): p for p in paths}
    rows, traces = [], []
    for mode, env_id in _ENV_IDS.items():
        kwargs = dict(scenario.env_kwargs, vehicle=vehicle, target_speed=speed)
        env = gym.make(env_id, **kwargs)
        env.reset(seed=scenario.seeds[0])
        steps = int(1.5 * _path_length(env) / (speed * env.unwrapped.cfg.control_dt)) + 200
        env = gym.make(env_id, max_episode_steps=steps, **kwargs)
        certificate = certify_case(env, scenario.seeds)
        names = controllers_for(mode, privileged=False)
        policies = [(name, make_controller(name, env), env) for name in names]
        if mppi is not None and speed >= mppi_min_speed:
            policies.append(("mppi", make_controller("mppi", env, **mppi), env))
        learned = []
        if mode in agents:
            learned.append(("agent", *_agent("agent", agents[mode])))
        if pretrained:
            learned.append(("pretrained", *_agent("pretrained", (mode, vehicle))))
        for name, agent, reads_speed in learned:
            agent_env = env
            if reads_speed:  # its observation ends with the target speed: a range of one
                agent_env = gym.make(  # speed draws the same episodes as target_speed
                    env_id, max_episode_steps=steps, **kwargs, target_speed_range=(speed, speed)
                )  # fmt: skip
            policies.append((name, agent, agent_env))
        for name, policy, run_env in policies:
            episodes = [
                run_episode(run_env, policy, seed=s, record=record and i == 0)
                for i, s in enumerate(scenario.seeds)
            ]
            row = {
                "vehicle": vehicle,
                "scenario": scenario.name,
                "speed": speed,
                "mode": mode,
                "controller": name,
                "privileged": bool(getattr(policy, "privileged", False)),
                **certificate,
                **summarise(episodes),
            }
            rows.append(row)
            if record:
                ep = episodes[0]
                path = run_env.unwrapped.core.paths.path(0)
                traces.append(
                    {
                        **{
                            k: row[k]
                            for k in ("vehicle", "scenario", "speed", "mode", "controller")
                        },
                        "states": ep["states"],
                        "cross_track": ep["cross_track"],
                        "time": ep["time"],
                        "path_x": path.x,
                        "path_y": path.y,
                    }
                )
    return rows, traces


# turns on the spot (slip steering only): heading changes (deg), flat ground and a slope
POINT_TURNS = ((30.0, 0.0), (90.0, 0.0), (180.0, 0.0), (90.0, 10.0))


def run_point_turns(vehicles=("mer", "lrv"), turns=POINT_TURNS, progress=print) -> list[dict]:
    """The turn on the spot (``point_turn`` task) of each preset by each controller that
    drives it (:func:`agents.controllers_for` with ``point_turn=True``), from rest by each
    heading change of ``turns`` ((degrees, slope degrees) pairs). One row per case: whether
    it finished (``completed``: heading within the env's tolerance at standstill), the
    time to turn (s), the drive and sliding energy (J), the peak friction use of any wheel,
    the drift of G (m), the final heading error (rad) and the breakaway force the closed
    form gives (:func:`rover_gym.analysis.steady_state.point_turn_breakaway`, N per wheel)."""
    import gymnasium as gym

    import rover_gym  # noqa: F401
    from agents import controllers_for, make_controller
    from rover_gym.analysis.steady_state import point_turn_breakaway

    rows = []
    for vehicle in vehicles:
        for angle_deg, slope_deg in turns:
            env = gym.make(
                _ENV_IDS["slip"], task="point_turn", vehicle=vehicle,
                turn_angle=math.radians(angle_deg), slope_deg=slope_deg, max_episode_steps=1000,
            )  # fmt: skip
            base = env.unwrapped
            for name in controllers_for("slip", privileged=False, point_turn=True):
                policy = make_controller(name, env)
                policy.reset()
                obs, info = env.reset(seed=0)
                peak, drift, steps, done = 0.0, 0.0, 0, False
                while not done:
                    obs, _, term, trunc, info = env.step(policy.predict(obs)[0])
                    peak = max(peak, float(np.max(info["friction_utilisation"])))
                    drift = max(drift, float(info["cross_track"]))
                    steps += 1
                    done = term or trunc
                rows.append(
                    {
                        "vehicle": vehicle,
                        "turn_deg": angle_deg,
                        "slope_deg": slope_deg,
                        "controller": name,
                        "completed": float(bool(info["success"])),
                        "time": steps * base.cfg.control_dt,
                        "drive_energy": float(info["drive_energy"]),
                        "sliding_energy": float(info["sliding_energy"]),
                        "peak_friction": peak,
                        "drift": drift,
                        "final_heading_error": float(info["heading_error"]),
                        "breakaway_force": point_turn_breakaway(base.vehicle, base.cfg.interaction),
                    }
                )
            progress(f"point turn {vehicle} {angle_deg:g} deg on {slope_deg:g} deg")
    return rows


def point_turn_table(rows: list[dict]) -> str:
    """The Markdown table of :func:`run_point_turns`' rows (or those read from its CSV)."""
    from agents.evaluation import markdown_table

    rows = [
        {k: (float(v) if k not in ("vehicle", "controller") else v) for k, v in r.items()}
        for r in rows
    ]
    for r in rows:
        r["completed"] = "yes" if r["completed"] else "no"
    return markdown_table(
        rows,
        ["vehicle", "turn_deg", "slope_deg", "controller", "completed", "time",
         "drive_energy", "sliding_energy", "peak_friction", "drift", "final_heading_error",
         "breakaway_force"],
        ["vehicle", "turn (deg)", "slope (deg)", "controller", "finished", "time (s)",
         "drive (J)", "sliding (J)", "peak friction", "drift of G (m)", "final e_psi (rad)",
         "breakaway dF_x, flat (N)"],
    )  # fmt: skip


def _agent_reads_target_speed(model_path: str) -> bool:
    """Whether the model was trained with ``target_speed_range`` (the speed observed)."""
    from agents.sb3_agents import run_config

    env_kwargs = run_config(model_path).get("env_kwargs") or {}
    return env_kwargs.get("target_speed_range") is not None


def _agent_is_slip(model_path: str) -> bool:
    """Whether the model was trained on a slip-steering id (its run's config.yml; a model
    without one is taken for the default id, SlipSteerRover-v0)."""
    import rover_gym  # noqa: F401  (registers the ids)
    from agents.sb3_agents import run_config
    from rover_gym.envs.rover_env import steering_of

    return steering_of(run_config(model_path).get("env", "SlipSteerRover-v0")) == "slip"


def kinematic_prediction(
    vehicle: str,
    speeds=(0.1, 0.5, 1.0, 2.0),
    slopes_deg=(0.0, 10.0),
    radius: float = 10.0,
    distance: float = 10.0,
) -> list[dict]:
    """Deviation after ``distance`` metres between the kinematic and the dynamic path.

    Inputs held: minimum-radius steering for the kinematic radius ``radius`` (eq. 34) and the
    speed (a PI loop on the drive force). The kinematic model moves G on the circle of radius
    R_kin with the kinematic sideslip (eqs. 17-19), whatever the slope; the dynamic model is
    the paper's eq. 27 (quasi-static tires, :func:`rover_gym.physics.dynamics.derivatives`)
    integrated with ``scipy.integrate.solve_ivp``, started at the kinematic velocities.
    """
    from scipy.integrate import solve_ivp

    from rover_gym.physics import dynamics, kinematics, steering
    from rover_gym.physics.vehicles import get

    veh = get(vehicle)
    delta = float(steering.min_radius_angle(veh, radius))
    steer = steering.ackermann_angles(veh, delta, -delta)
    kp, ki = 0.5 * veh.mass / veh.n_wheels, 0.2 * veh.mass / veh.n_wheels  # speed loop (N s/m)
    rows = []
    for slope_deg in slopes_deg:
        slope = math.radians(slope_deg)
        for speed in speeds:
            kin = kinematics.kinematic_steady_state(veh, delta, -delta, speed)

            def rhs(t, y, speed=speed, slope=slope):
                error = speed - math.hypot(y[3], y[4])
                drive = y[7] + kp * error
                d = dynamics.derivatives(veh, y[:6], steer, drive, slope=slope)
                return np.concatenate([d, [math.hypot(y[3], y[4]), ki * error]])

            def reached(t, y):
                return y[6] - distance

            reached.terminal = True
            y0 = np.array([0.0, 0.0, 0.0, kin.u, kin.v, kin.r, 0.0, kin.fx])
            sol = solve_ivp(
                rhs,
                (0.0, 10 * distance / speed),
                y0,
                method="LSODA",
                rtol=1e-8,
                atol=1e-10,
                events=reached,
            )
            end = sol.y[:2, -1]
            # the kinematic point at the same distance: velocity direction beta + s / R
            beta, r_kin = kin.beta, kin.radius
            angle = distance / r_kin
            kx = r_kin * (math.sin(beta + angle) - math.sin(beta))
            ky = -r_kin * (math.cos(beta + angle) - math.cos(beta))
            rows.append(
                {
                    "vehicle": vehicle,
                    "slope_deg": slope_deg,
                    "speed": speed,
                    "kinematic_radius": radius,
                    "deviation_after_10m": float(np.hypot(end[0] - kx, end[1] - ky)),
                    "dynamic_end_x": float(end[0]),
                    "dynamic_end_y": float(end[1]),
                    "kinematic_end_x": kx,
                    "kinematic_end_y": ky,
                }
            )
    return rows


# one colour and line style per controller, the same in every panel and plot
_CONTROLLER_ORDER = (
    "kinematic_ackermann", "linear_feedforward_pure", "linear_feedforward",
    "steady_state_feedforward", "pid", "lqr", "mppi", "pretrained", "agent", "breakaway_turn",
)  # fmt: skip


def _plot_style(controller: str) -> dict:
    """The matplotlib colour and line style of ``controller`` in the benchmark's plots."""
    index = (
        _CONTROLLER_ORDER.index(controller)
        if controller in _CONTROLLER_ORDER
        else len(_CONTROLLER_ORDER)
    )
    return {"color": f"C{index % 10}", "linestyle": ("-", "--", "-.", ":")[index // 10 % 4]}


def _plots(out: Path, rows: list[dict], traces: list[dict]) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    cases = sorted({(t["vehicle"], t["scenario"], t["speed"]) for t in traces})
    for vehicle, scenario, speed in cases:
        sel = [
            t
            for t in traces
            if (t["vehicle"], t["scenario"], t["speed"]) == (vehicle, scenario, speed)
        ]
        modes = [m for m in _ENV_IDS if any(t["mode"] == m for t in sel)]
        fig, axes = plt.subplots(len(modes), 2, figsize=(12, 4.5 * len(modes)), squeeze=False)
        for (ax_path, ax_err), mode in zip(axes, modes, strict=True):
            of_mode = [t for t in sel if t["mode"] == mode]
            ax_path.plot(of_mode[0]["path_x"], of_mode[0]["path_y"], "k--", lw=1.5,
                         label="reference")  # fmt: skip
            for t in of_mode:
                style = _plot_style(t["controller"])
                ax_path.plot(t["states"][:, 0], t["states"][:, 1], lw=1.2, label=t["controller"],
                             **style)  # fmt: skip
                ax_err.plot(t["time"][1:], t["cross_track"], lw=1.2, label=t["controller"],
                            **style)  # fmt: skip
            ax_path.set_xlabel("X (m)")
            ax_path.set_ylabel("Y (m, up-slope)")
            ax_path.set_aspect("equal", adjustable="datalim")
            ax_path.set_title(f"{vehicle} {scenario} at {speed:g} m/s, {mode} steering: paths")
            ax_path.legend(fontsize=7)
            ax_err.set_xlabel("time (s)")
            ax_err.set_ylabel("cross-track error (m)")
            ax_err.set_title(f"{mode} steering: errors over time")
        fig.tight_layout()
        path = out / f"paths_{vehicle}_{scenario}_{speed:g}.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        written.append(path)
    # energy bars: mean drive and sliding energy per metre over all cases, per controller
    fig, ax = plt.subplots(figsize=(10, 4))
    keys = sorted({(r["mode"], r["controller"]) for r in rows})
    drive = [
        np.nanmean([r["drive_energy_per_m"] for r in rows if (r["mode"], r["controller"]) == k])
        for k in keys
    ]
    slide = [
        np.nanmean([r["sliding_energy_per_m"] for r in rows if (r["mode"], r["controller"]) == k])
        for k in keys
    ]
    x = np.arange(len(keys))
    ax.bar(x - 0.2, drive, 0.4, label="drive energy (J/m)")
    ax.bar(x + 0.2, slide, 0.4, label="sliding energy (J/m)")
    ax.set_xticks(x, [f"{m}\n{c}" for m, c in keys], fontsize=7)
    ax.set_ylabel("J/m, mean over cases")
    ax.legend()
    fig.tight_layout()
    path = out / "energy.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    written.append(path)
    return written


def _table(rows: list[dict]) -> str:
    from agents.evaluation import TABLE_METRICS, markdown_table

    for r in rows:
        r["rms_e"] = f"{r['rms_cross_track']:.3f} ± {r['rms_cross_track_std']:.3f}"
    metrics = [
        (("rms_e", header) if key == "rms_cross_track" else (key, header))
        for key, header in TABLE_METRICS
    ]
    for r in rows:
        r["margin"] = _margin(r)
        r["certificate"] = r.get("verdict", "-")
        if _flag(r.get("privileged", False)):
            r["controller"] = f"{r['controller']} (privileged)"
    return markdown_table(
        rows,
        ["vehicle", "scenario", "speed", "mode", "certificate", "margin", "controller"]
        + [k for k, _ in metrics],
        ["vehicle", "scenario", "V (m/s)", "steering", "feasible", "friction margin",
         "controller"] + [h for _, h in metrics],
    )  # fmt: skip


def _flag(value) -> bool:
    """A boolean column, as run_benchmark writes it or as it reads back from the CSV."""
    return value in (True, 1, 1.0, "True", "true", "1")


def _met(row) -> bool:
    """Completed, and within the benchmark's bar of RMS cross-track error."""
    return row["completed"] == 1.0 and row["rms_cross_track"] <= BAR


def _margin(row) -> str:
    margin = row.get("friction_margin", math.nan)
    margin = float(margin) if margin not in ("", None) else math.nan
    return f"{margin:.2f}" if math.isfinite(margin) else "-"


def summary_tables(rows: list[dict]) -> str:
    """The summary of the per-case rows, as Markdown, sections separated by blank lines:

    1. each controller over all cases: completion rate, median RMS cross-track error, mean
       energies of the completed cases (privileged controllers marked);
    2. per case and steering mode: the certificate (verdict, friction margin) and the most
       precise completed controller, non-privileged and privileged apart;
    3. best conventional against best slip (non-privileged) on the cases both modes'
       certificates mark feasible, with the ratio of their RMS errors;
    4. per vehicle and mode, the cases of each verdict and how many a non-privileged
       controller (and the bound) follows within the bar (completed, RMS e <= BAR);
    5. the open problems: feasible cases no non-privileged controller of a mode follows
       within the bar.
    """
    from collections import defaultdict

    groups = defaultdict(list)
    for r in rows:
        groups[(r["vehicle"], r["mode"], r["controller"])].append(r)
    lines = [
        "| vehicle | steering | controller | cases | completed | median RMS e (m) | "
        "drive J/m | sliding J/m |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for (vehicle, mode, name), cases in sorted(groups.items()):
        done = [c for c in cases if c["completed"] == 1.0]
        drive = f"{np.mean([c['drive_energy_per_m'] for c in done]):.1f}" if done else "-"
        slide = f"{np.mean([c['sliding_energy_per_m'] for c in done]):.2f}" if done else "-"
        rms = np.median([c["rms_cross_track"] for c in cases])
        label = f"{name} (privileged)" if _flag(cases[0].get("privileged", False)) else name
        lines.append(
            f"| {vehicle} | {mode} | {label} | {len(cases)} | "
            f"{np.mean([c['completed'] for c in cases]):.2f} | {rms:.3f} | {drive} | {slide} |"
        )
    # best completed of each (case, mode, privileged)
    best, verdicts = defaultdict(dict), {}
    for r in rows:
        key = (r["vehicle"], r["scenario"], float(r["speed"]))
        verdicts[key + (r["mode"],)] = (r.get("verdict", "-"), _margin(r))
        slot = (r["mode"], _flag(r.get("privileged", False)))
        held = best[key].get(slot)
        if r["completed"] == 1.0 and (
            held is None or r["rms_cross_track"] < held["rms_cross_track"]
        ):
            best[key][slot] = r
    keys = sorted({(r["vehicle"], r["scenario"], float(r["speed"])) for r in rows})

    def cell(key, mode, privileged=False):
        r = best[key].get((mode, privileged))
        if r is None:
            return "none completed"
        return (
            f"{r['controller']}: {r['rms_cross_track']:.3f} m, "
            f"{r['drive_energy_per_m']:.1f}, {r['sliding_energy_per_m']:.2f}"
        )

    def cert(key, mode):
        verdict, margin = verdicts.get(key + (mode,), ("-", "-"))
        return f"{verdict} ({margin})" if margin != "-" else verdict

    per_case = [
        "| vehicle | scenario | V (m/s) | slip certificate (margin) | best slip: RMS e, drive, "
        "sliding J/m | slip bound (mppi) | conventional certificate (margin) | best "
        "conventional: RMS e, drive, sliding J/m | conventional bound (mppi) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for key in keys:
        per_case.append(
            f"| {key[0]} | {key[1]} | {key[2]:g} | {cert(key, 'slip')} | {cell(key, 'slip')} | "
            f"{cell(key, 'slip', True)} | {cert(key, 'conventional')} | "
            f"{cell(key, 'conventional')} | {cell(key, 'conventional', True)} |"
        )
    versus = [
        "| vehicle | scenario | V (m/s) | best slip: RMS e (m) | best conventional: RMS e (m) "
        "| slip / conventional |",
        "|---|---|---|---|---|---|",
    ]
    for key in keys:
        if any(verdicts.get(key + (m,), ("-",))[0] != "feasible" for m in _ENV_IDS):
            continue
        slip, conv = best[key].get(("slip", False)), best[key].get(("conventional", False))
        s_rms = f"{slip['controller']}: {slip['rms_cross_track']:.3f}" if slip else "none"
        c_rms = f"{conv['controller']}: {conv['rms_cross_track']:.3f}" if conv else "none"
        ratio = (
            f"{slip['rms_cross_track'] / max(conv['rms_cross_track'], 1e-9):.2f}"
            if slip and conv
            else "-"
        )
        versus.append(f"| {key[0]} | {key[1]} | {key[2]:g} | {s_rms} | {c_rms} | {ratio} |")
    # verdict counts and the open problems
    followed = defaultdict(set)
    for r in rows:
        if _met(r):
            key = (r["vehicle"], r["scenario"], float(r["speed"]), r["mode"])
            followed[key].add(_flag(r.get("privileged", False)))
    counts = defaultdict(lambda: [0, 0, 0])
    for key, (verdict, _) in verdicts.items():
        c = counts[(key[0], key[3], verdict)]
        c[0] += 1
        c[1] += False in followed[key]
        c[2] += True in followed[key]
    count_lines = [
        f"| vehicle | steering | certificate | cases | followed (RMS e <= {BAR:g} m) | "
        "followed by the bound (mppi) |",
        "|---|---|---|---|---|---|",
    ]
    for (vehicle, mode, verdict), (n, fair, bound) in sorted(counts.items()):
        count_lines.append(f"| {vehicle} | {mode} | {verdict} | {n} | {fair} | {bound} |")
    open_lines = [
        "| vehicle | scenario | V (m/s) | steering | friction margin | best non-privileged "
        "(RMS e, completed) |",
        "|---|---|---|---|---|---|",
    ]
    for key, (verdict, margin) in sorted(verdicts.items()):
        if verdict != "feasible" or False in followed[key]:
            continue
        candidates = [
            r for r in rows
            if (r["vehicle"], r["scenario"], float(r["speed"]), r["mode"]) == key
            and not _flag(r.get("privileged", False))
        ]  # fmt: skip
        top = min(candidates, key=lambda r: (-r["completed"], r["rms_cross_track"]))
        open_lines.append(
            f"| {key[0]} | {key[1]} | {key[2]:g} | {key[3]} | {margin} | {top['controller']}: "
            f"{top['rms_cross_track']:.3f} m, {top['completed']:.2f} |"
        )
    if len(open_lines) == 2:
        open_lines.append("| (none) | | | | | |")
    return "\n\n".join(
        "\n".join(block) for block in (lines, per_case, versus, count_lines, open_lines)
    )


_SECTIONS = (
    (
        "Each controller over all cases",
        "Completion rate, median RMS cross-track error over all cases, and the mean drive and "
        "sliding energy per metre of the completed cases. `(privileged)`: reads the simulator's "
        "full state (the `mppi` bound).",
    ),
    (
        "Per case: certificate and the most precise completed controller of each mode",
        "The certificate of each steering mode (`feasible`, `marginal`: a wheel above 80% of its "
        "friction in the path's steady states, `infeasible`: no steady state somewhere on the "
        "path; in brackets the friction margin 1 - peak utilisation), the most precise "
        "non-privileged controller that completed the case, and the bound.",
    ),
    (
        "Best conventional against best slip, where both modes are feasible",
        "RMS cross-track error of the most precise completed non-privileged controller of each "
        "mode on the cases both certificates mark feasible.",
    ),
    (
        "Cases by certificate",
        "How many cases of each verdict a non-privileged controller (and the bound) follows: "
        "completed with an RMS cross-track error of at most 0.10 m.",
    ),
    (
        "Open problems",
        "Feasible cases that no non-privileged controller of the mode follows within the bar: "
        "the physics allows them, today's controllers do not.",
    ),
)


def report(
    rows: list[dict], command: str, run_command: str | None = None,
    turns: list[dict] | None = None, turns_command: str | None = None,
    kinematic: list[dict] | None = None,
) -> str:  # fmt: skip
    """A Markdown page of the results: the commands that made them (``run_command``: the
    benchmark run behind the CSV, when known), the summary sections of
    :func:`summary_tables` with their headings, the turns on the spot (``turns``: rows of
    :func:`run_point_turns`, made by ``turns_command``) and the full per-case table."""
    blocks = summary_tables(rows).split("\n\n")
    made = f" (made by `{run_command}`)" if run_command else ""
    out = [
        "# Benchmark results: conventional vs slip steering",
        "",
        f"Generated by `{command}` from the benchmark's CSV{made}, which holds the metrics of "
        "every case and controller; do not edit by hand.",
    ]
    for (title, text), block in zip(_SECTIONS, blocks, strict=True):
        out += ["", f"## {title}", "", text, "", block]
    if turns:
        made = f" (made by `{turns_command}`)" if turns_command else ""
        out += [
            "", "## Turns on the spot", "",
            "Slip steering only (a conventionally steered rover cannot turn on the spot): "
            "from rest to a heading change, finished when the heading is within the env's "
            "tolerance at standstill. The breakaway force is the closed form of "
            "`rover_gym.analysis.steady_state.point_turn_breakaway`; the wheels slide sideways "
            f"through the turn (the peak friction column){made}.",
            "", point_turn_table(turns),
        ]  # fmt: skip
    out += ["", "## Every case and controller", "", _table([dict(r) for r in rows])]
    if kinematic:
        out += [
            "", "## The kinematic prediction", "",
            "Minimum-radius steering held for a 10 m kinematic radius and the speed held: the "
            "deviation after 10 m of travel between the dynamic model (eq. 27, integrated with "
            "`solve_ivp`) and the kinematic prediction (`kinematic_prediction.csv` of the "
            "same run).",
            "", kinematic_table(kinematic),
        ]  # fmt: skip
    return "\n".join(out) + "\n"


def kinematic_table(rows: list[dict]) -> str:
    """The kinematic-prediction rows (:func:`kinematic_prediction`) as a Markdown table."""
    lines = [
        "| vehicle | slope (deg) | V (m/s) | deviation after 10 m (m) |",
        "|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['vehicle']} | {float(r['slope_deg']):g} | {float(r['speed']):g} | "
            f"{float(r['deviation_after_10m']):.4g} |"
        )
    return "\n".join(lines)


VERDICT_SECTION = 3  # the summary section of the verdict: cases of each certificate followed


def verdict_table(rows: list[dict]) -> str:
    """The verdict of the benchmark as one Markdown table: per vehicle and steering mode, the
    cases of each certificate verdict, how many a non-privileged controller follows within
    :data:`BAR` and how many the bound does (section 4 of :func:`summary_tables`)."""
    return summary_tables(rows).split("\n\n")[VERDICT_SECTION]


def _command_beside(csv: Path) -> str | None:
    """The command that wrote a CSV (``<stem>.command.txt`` beside it), when known."""
    ran = csv.with_suffix(".command.txt")
    return ran.read_text().strip() if ran.is_file() else None


def _turns_beside(csv: Path) -> Path | None:
    """The turns-on-the-spot CSV that goes with a results CSV: ``<stem>_point_turns.csv``
    beside it, or ``point_turns.csv`` in its folder (a run's --out)."""
    for candidate in (csv.with_name(csv.stem + "_point_turns.csv"), csv.parent / "point_turns.csv"):
        if candidate.is_file():
            return candidate
    return None


def _read_csv(path: Path) -> list[dict]:
    import csv

    rows = []
    with open(path) as fh:
        for row in csv.DictReader(fh):
            for key, value in row.items():
                try:
                    row[key] = float(value)
                except ValueError:
                    pass
            rows.append(row)
    return rows


def main(argv=None) -> int:
    parser = ArgumentParser(prog="rover-bench", description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="a subset in under two minutes")
    parser.add_argument(
        "--model",
        action="append",
        default=None,
        help="a trained SB3 model (.zip) to include as 'agent'; give it twice for one slip and "
        "one conventional agent",
    )
    parser.add_argument(
        "--no-agents",
        action="store_true",
        help="leave the shipped agents (agents.load_pretrained) out",
    )
    parser.add_argument(
        "--jobs", type=int, default=1, help="cases run in this many processes (same results)"
    )
    parser.add_argument(
        "--ray", action="store_true", help="cases as Ray tasks (same results as the serial run)"
    )
    parser.add_argument("--address", default=None, help="with --ray: a cluster (auto, HOST:PORT)")
    parser.add_argument("--out", default="benchmarks/results", help="output folder")
    parser.add_argument("--no-plots", action="store_true")
    parser.add_argument(
        "--scenarios",
        default=None,
        help="comma-separated subset, e.g. traverse_10deg,turn_on_10deg",
    )
    parser.add_argument(
        "--path",
        default=None,
        metavar="FILE",
        help="your own path instead of the scenarios: a CSV file of waypoints x, y (m)",
    )
    parser.add_argument(
        "--slope-deg",
        type=float,
        default=0.0,
        metavar="S",
        help="with --path: the side slope (degrees, Y up-slope)",
    )
    parser.add_argument(
        "--point-turns",
        action="store_true",
        help="run only the turns on the spot (point_turns.csv in --out)",
    )
    parser.add_argument(
        "--no-point-turns", action="store_true", help="leave the turns on the spot out"
    )
    parser.add_argument("--vehicles", default="mer,lrv", help="comma-separated presets")
    parser.add_argument("--no-mppi", action="store_true", help="leave the mppi bound out")
    parser.add_argument(
        "--mppi-samples", type=int, default=MPPI_DEFAULTS["samples"], help="mppi's K"
    )
    parser.add_argument(
        "--mppi-horizon", type=int, default=MPPI_DEFAULTS["horizon"], help="mppi's H (steps)"
    )
    parser.add_argument(
        "--mppi-min-speed",
        type=float,
        default=0.0,
        metavar="V",
        help="run mppi only on the cases of at least V m/s (its cost grows with the steps)",
    )
    parser.add_argument(
        "--summary-from",
        default=None,
        metavar="CSV",
        help="print the summary tables of a saved results.csv and exit",
    )
    parser.add_argument(
        "--report",
        default=None,
        metavar="MD",
        help="with --summary-from: write the results page (summary and full table) to MD",
    )
    parser.add_argument(
        "--verdict",
        default=None,
        metavar="MD",
        help="with --summary-from: write the verdict table alone (the README's) to MD",
    )
    args = parser.parse_args(argv)
    for flag in ("report", "verdict"):
        if getattr(args, flag) is not None and args.summary_from is None:
            parser.error(f"--{flag} needs --summary-from CSV")
        target = getattr(args, flag)
        if target is not None and not Path(target).resolve().parent.is_dir():
            parser.error(f"--{flag} {target}: its folder does not exist")
    if args.summary_from is not None:
        if not Path(args.summary_from).is_file():
            parser.error(f"--summary-from {args.summary_from} does not exist")
        rows = _read_csv(Path(args.summary_from))
        if args.verdict is not None:
            text = verdict_table(rows) + "\n"
            atomic_write(args.verdict, lambda tmp: Path(tmp).write_text(text))
            print(f"wrote {args.verdict}")
        if args.report is not None:
            command = f"python -m benchmarks.steering --summary-from {args.summary_from}"
            command += f" --report {args.report}"
            if args.verdict is not None:
                command += f" --verdict {args.verdict}"
            run_command = _command_beside(Path(args.summary_from))
            turns, turns_command = None, None
            turns_csv = _turns_beside(Path(args.summary_from))
            if turns_csv is not None:
                turns, turns_command = _read_csv(turns_csv), _command_beside(turns_csv)
            kinematic_csv = Path(args.summary_from).with_name("kinematic_prediction.csv")
            kinematic = _read_csv(kinematic_csv) if kinematic_csv.is_file() else None
            text = report(rows, command, run_command, turns, turns_command, kinematic)
            atomic_write(args.report, lambda tmp: Path(tmp).write_text(text))
            print(f"wrote {args.report}")
        elif args.verdict is None:
            print(summary_tables(rows))
        return 0
    for model in args.model or []:
        if not Path(model).is_file():
            parser.error(f"--model {model} does not exist")
    if args.model and len({_agent_is_slip(m) for m in args.model}) < len(args.model):
        parser.error("--model: give at most one slip and one conventional model")
    if args.point_turns and args.no_point_turns:
        parser.error("--point-turns and --no-point-turns exclude each other")
    if args.point_turns and (args.path is not None or args.scenarios is not None or args.quick):
        parser.error("--point-turns runs the turns on the spot alone")
    if args.path is not None and (args.scenarios is not None or args.quick):
        parser.error("--path replaces the scenarios: leave --scenarios and --quick out")
    if args.slope_deg and args.path is None:
        parser.error("--slope-deg applies to --path only")
    user_path = None
    if args.path is not None:
        try:
            user_path = path_scenario(args.path, args.slope_deg)
        except ValueError as err:
            parser.error(f"--path {args.path}: {err}")
    known = {sc.name for sc in SCENARIOS}
    names = None if args.scenarios is None else set(args.scenarios.split(","))
    if names is not None and (not names or names - known):
        parser.error(f"--scenarios must be among {', '.join(sorted(known))}")
    vehicles = tuple(v for v in args.vehicles.split(",") if v)
    if not vehicles or set(vehicles) - {"mer", "lrv"}:
        parser.error("--vehicles must be among mer, lrv")
    if args.address is not None and not args.ray:
        parser.error("--address needs --ray")
    if args.ray and args.jobs != 1:
        parser.error("give --ray or --jobs, not both")
    if args.ray:
        from benchmarks.seeds import check_ray

        check_ray(args.address, parser.error)
    if args.jobs < 1:
        parser.error("--jobs must be at least 1")
    if args.mppi_samples < 1 or args.mppi_horizon < 1:
        parser.error("--mppi-samples and --mppi-horizon must be at least 1")
    if not (math.isfinite(args.mppi_min_speed) and args.mppi_min_speed >= 0):
        parser.error("--mppi-min-speed must be a speed of at least 0")
    mppi = None if args.no_mppi else {"samples": args.mppi_samples, "horizon": args.mppi_horizon}
    out = parser.make_output_folder("--out", args.out)
    ran = " ".join(["python -m benchmarks.steering", *(sys.argv[1:] if argv is None else argv)])

    def progress(msg):
        print(msg, file=sys.stderr, flush=True)

    from agents.evaluation import write_csv

    if args.point_turns or not (args.no_point_turns or args.path is not None):
        turns = run_point_turns(
            ("mer",) if args.quick else vehicles,
            POINT_TURNS[1:2] if args.quick else POINT_TURNS,
            progress,
        )  # fmt: skip
        write_csv(out / "point_turns.csv", turns)
        atomic_write(out / "point_turns.command.txt", lambda tmp: Path(tmp).write_text(ran + "\n"))
        print("\nTurns on the spot (slip steering):\n")
        print(point_turn_table(turns) + "\n")
        if args.point_turns:
            return 0
    if user_path is not None:
        from rover_gym.physics.vehicles import get

        grid = [(v, user_path, speed) for v in vehicles for speed in speeds_for(user_path, get(v))]
    else:
        grid = scenarios(args.quick, names, vehicles)

    rows, traces = run_benchmark(
        grid, args.model, progress=progress, record=not args.no_plots, mppi=mppi,
        mppi_min_speed=args.mppi_min_speed, pretrained=not args.no_agents, jobs=args.jobs,
        ray=args.ray, address=args.address,
    )  # fmt: skip
    write_csv(out / "results.csv", rows)
    atomic_write(out / "results.command.txt", lambda tmp: Path(tmp).write_text(ran + "\n"))
    summary = summary_tables(rows)
    atomic_write(out / "summary.md", lambda tmp: Path(tmp).write_text(summary + "\n"))
    print(_table([dict(r) for r in rows]))
    print("\nSummary:\n")
    print(summary)
    kin_rows = []
    for vehicle in ("mer",) if args.quick else vehicles:
        progress(f"kinematic prediction, {vehicle}")
        kin_rows += kinematic_prediction(
            vehicle, speeds=(0.1, 1.0) if args.quick else (0.1, 0.5, 1.0, 2.0)
        )
    write_csv(out / "kinematic_prediction.csv", kin_rows)
    from agents.evaluation import markdown_table

    print(
        "\nKinematic prediction: deviation of the dynamic path from the kinematic one after "
        "10 m (minimum-radius steering for R_kin = 10 m):\n"
    )
    print(
        markdown_table(
            kin_rows,
            ["vehicle", "slope_deg", "speed", "deviation_after_10m"],
            ["vehicle", "slope (deg)", "V (m/s)", "deviation after 10 m (m)"],
        )
    )
    if not args.no_plots:
        written = _plots(out, rows, traces)
        progress(f"wrote {len(written)} plots, results.csv and kinematic_prediction.csv to {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
