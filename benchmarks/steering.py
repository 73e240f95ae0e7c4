"""Conventional vs slip steering benchmark: ``python -m benchmarks.steering`` (or ``rover-bench``).

Runs every reference controller (and, with ``--model PATH``, a trained SB3 agent) on the
scenarios below for both presets and both steering modes, and reports per scenario the
metrics of :mod:`agents.evaluation` (mean and spread over seeds): RMS and max cross-track
error, RMS heading error, mean speed error, completion, drive and sliding energy per metre,
peak wheel sideslip and peak friction utilisation.

Scenarios: circles of 5 m and 20 m, straight traverses of 10 and 15 degree side slopes, a
traverse-and-turn on a 10 degree slope, a figure-eight, a slalom and seeded random paths, at
0.2 m/s, 1 m/s and near the friction limit (V^2/R = 0.6 mu_y g on the scenario's tightest
radius, capped at 2.5 m/s).

Also the kinematic-prediction experiment: with the steering held, how far the path the
dynamic model produces lies from the path the kinematic model predicts after 10 m, on flat
ground and on a slope, at several speeds (the paper's headline).

Output: a Markdown table on stdout, ``results.csv``, ``kinematic_prediction.csv`` and PNG plots
in ``--out`` (default ``benchmarks/results``). ``--quick`` runs a subset in under two minutes.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rover_gym._cli import ArgumentParser

__all__ = ["Scenario", "SCENARIOS", "scenarios", "run_benchmark", "kinematic_prediction", "main"]

_ENV_IDS = {"slip": "SlipSteerRover-v0", "conventional": "ConventionalSteerRover-v0"}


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
    from rover_gym.vehicles import get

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


def _path_length(env) -> float:
    return float(env.unwrapped.core.paths.length[0])


def run_benchmark(grid, model_path=None, progress=print, record: bool = True):
    """Run every controller (and the agents) on every (vehicle, scenario, speed).

    ``model_path`` is a trained SB3 model, or a list of them (one slip-steering and one
    conventional agent compare the two steering modes with learned controllers too); each
    runs as ``agent`` in the steering mode of the env it was trained on.

    Returns ``(rows, traces)``: one summary row per case and controller, and recorded
    trajectories of the first seed for plotting.
    """
    import gymnasium as gym

    import rover_gym  # noqa: F401
    from agents import controllers_for, make_controller
    from agents.evaluation import run_episode, summarise

    agents = {}
    paths = (
        [] if model_path is None else [model_path] if isinstance(model_path, str) else model_path
    )
    if paths:
        from agents.sb3_agents import load_agent

        for path in paths:
            mode = "slip" if _agent_is_slip(path) else "conventional"
            if mode in agents:
                raise ValueError(f"two {mode}-steering models given; pass one per steering mode")
            agents[mode] = (load_agent(path), _agent_reads_target_speed(path))
    rows, traces = [], []
    total = len(grid)
    start = time.time()
    for k, (vehicle, scenario, speed) in enumerate(grid, start=1):
        for mode, env_id in _ENV_IDS.items():
            kwargs = dict(scenario.env_kwargs, vehicle=vehicle, target_speed=speed)
            env = gym.make(env_id, **kwargs)
            env.reset(seed=scenario.seeds[0])
            steps = int(1.5 * _path_length(env) / (speed * env.unwrapped.cfg.control_dt)) + 200
            env = gym.make(env_id, max_episode_steps=steps, **kwargs)
            policies = [(name, make_controller(name, env), env) for name in controllers_for(mode)]
            if mode in agents:
                agent, reads_speed = agents[mode]
                agent_env = env
                if reads_speed:  # its observation ends with the target speed: a range of one
                    agent_env = gym.make(  # speed draws the same episodes as target_speed
                        env_id, max_episode_steps=steps, **kwargs, target_speed_range=(speed, speed)
                    )  # fmt: skip
                policies.append(("agent", agent, agent_env))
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
                    **summarise(episodes),
                }
                rows.append(row)
                if record:
                    ep = episodes[0]
                    path = run_env.unwrapped.core.paths.path(0)
                    traces.append(
                        {
                            **{
                                k_: row[k_]
                                for k_ in ("vehicle", "scenario", "speed", "mode", "controller")
                            },
                            "states": ep["states"],
                            "cross_track": ep["cross_track"],
                            "time": ep["time"],
                            "path_x": path.x,
                            "path_y": path.y,
                        }
                    )
        progress(
            f"[{k}/{total}] {vehicle} {scenario.name} {speed:g} m/s ({time.time() - start:.0f} s)"
        )
    return rows, traces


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
    the paper's eq. 27 (quasi-static tires, :func:`rover_gym.dynamics.derivatives`) integrated
    with ``scipy.integrate.solve_ivp``, started at the kinematic velocities.
    """
    from scipy.integrate import solve_ivp

    from rover_gym import dynamics, kinematics, steering
    from rover_gym.vehicles import get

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
        fig, axes = plt.subplots(1, 2, figsize=(12, 5))
        ax = axes[0]
        ax.plot(sel[0]["path_x"], sel[0]["path_y"], "k--", lw=1.5, label="reference")
        for t in sel:
            ax.plot(
                t["states"][:, 0], t["states"][:, 1], lw=1, label=f"{t['mode']}: {t['controller']}"
            )
        ax.set_xlabel("X (m)")
        ax.set_ylabel("Y (m, up-slope)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(f"{vehicle} {scenario} at {speed:g} m/s: paths")
        ax.legend(fontsize=7)
        ax = axes[1]
        for t in sel:
            ax.plot(t["time"][1:], t["cross_track"], lw=1, label=f"{t['mode']}: {t['controller']}")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("cross-track error (m)")
        ax.set_title("errors over time")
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
    return markdown_table(
        rows,
        ["vehicle", "scenario", "speed", "mode", "controller"] + [k for k, _ in metrics],
        ["vehicle", "scenario", "V (m/s)", "steering", "controller"] + [h for _, h in metrics],
    )


def summary_tables(rows: list[dict]) -> str:
    """Two Markdown tables from the per-case rows: each controller over all cases (completion
    rate, median RMS cross-track error, mean energies of the completed cases), and the best
    completed controller of each steering mode per case."""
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
        lines.append(
            f"| {vehicle} | {mode} | {name} | {len(cases)} | "
            f"{np.mean([c['completed'] for c in cases]):.2f} | {rms:.3f} | {drive} | {slide} |"
        )
    best = defaultdict(dict)
    for r in rows:
        key = (r["vehicle"], r["scenario"], float(r["speed"]))
        held = best[key].get(r["mode"])
        if r["completed"] == 1.0 and (
            held is None or r["rms_cross_track"] < held["rms_cross_track"]
        ):
            best[key][r["mode"]] = r
    lines += [
        "",
        "| vehicle | scenario | V (m/s) | best slip: RMS e, drive, sliding J/m | "
        "best conventional: RMS e, drive, sliding J/m |",
        "|---|---|---|---|---|",
    ]
    for key in sorted(best):

        def cell(mode, key=key):
            r = best[key].get(mode)
            if r is None:
                return "none completed"
            return (
                f"{r['controller']}: {r['rms_cross_track']:.3f} m, "
                f"{r['drive_energy_per_m']:.1f}, {r['sliding_energy_per_m']:.2f}"
            )

        lines.append(
            f"| {key[0]} | {key[1]} | {key[2]:g} | {cell('slip')} | {cell('conventional')} |"
        )
    return "\n".join(lines)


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
    parser.add_argument("--out", default="benchmarks/results", help="output folder")
    parser.add_argument("--no-plots", action="store_true")
    parser.add_argument(
        "--scenarios",
        default=None,
        help="comma-separated subset, e.g. traverse_10deg,turn_on_10deg",
    )
    parser.add_argument("--vehicles", default="mer,lrv", help="comma-separated presets")
    parser.add_argument(
        "--summary-from",
        default=None,
        metavar="CSV",
        help="print the summary tables of a saved results.csv and exit",
    )
    args = parser.parse_args(argv)
    if args.summary_from is not None:
        if not Path(args.summary_from).is_file():
            parser.error(f"--summary-from {args.summary_from} does not exist")
        print(summary_tables(_read_csv(Path(args.summary_from))))
        return 0
    for model in args.model or []:
        if not Path(model).is_file():
            parser.error(f"--model {model} does not exist")
    if args.model and len({_agent_is_slip(m) for m in args.model}) < len(args.model):
        parser.error("--model: give at most one slip and one conventional model")
    known = {sc.name for sc in SCENARIOS}
    names = None if args.scenarios is None else set(args.scenarios.split(","))
    if names is not None and (not names or names - known):
        parser.error(f"--scenarios must be among {', '.join(sorted(known))}")
    vehicles = tuple(v for v in args.vehicles.split(",") if v)
    if not vehicles or set(vehicles) - {"mer", "lrv"}:
        parser.error("--vehicles must be among mer, lrv")
    out = parser.make_output_folder("--out", args.out)
    grid = scenarios(args.quick, names, vehicles)

    def progress(msg):
        print(msg, file=sys.stderr, flush=True)

    from agents.evaluation import write_csv

    rows, traces = run_benchmark(grid, args.model, progress=progress, record=not args.no_plots)
    print(_table(rows))
    print("\nSummary:\n")
    print(summary_tables(rows))
    write_csv(out / "results.csv", rows)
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
