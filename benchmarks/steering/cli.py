"""Conventional vs slip steering benchmark: ``python -m benchmarks.steering`` (or ``rover-bench``).

The command line of the package; what it runs and writes: :mod:`benchmarks.steering`.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

from rover_gym.commands.cli import ArgumentParser
from rover_gym.files import atomic_write

from .cases import (
    MPPI_DEFAULTS,
    SCENARIOS,
    TERRAIN_SCENARIOS,
    path_scenario,
    scenarios,
    speeds_for,
    with_slope_preview,
)  # fmt: skip
from .kinematic import kinematic_prediction
from .point_turns import POINT_TURNS, point_turn_table, run_point_turns
from .reporting import (
    command_beside,
    plots,
    read_csv,
    report,
    results_table,
    summary_tables,
    terrain_plot,
    turns_beside,
    verdict_table,
)
from .run import agent_is_slip, run_benchmark

# the compiled physics, the agents and matplotlib are imported in the functions that use
# them: rover-bench --help and a report from a saved CSV (--summary-from) need none of it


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
        help="comma-separated subset, e.g. traverse_10deg,turn_on_10deg; the uneven-terrain "
        "family rough_flat,rough_10deg runs only when named",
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
    parser.add_argument(
        "--slope-preview",
        type=float,
        default=None,
        metavar="D",
        help="on uneven ground: the env's slope preview distance (m; default 0: none)",
    )
    parser.add_argument("--vehicles", default="mer,lrv", help="comma-separated presets")
    parser.add_argument(
        "--terrain",
        default="firm",
        metavar="NAMES",
        help="comma-separated: firm (default) and soil presets, e.g. "
        "firm,lunar_nominal,mars_meridiani: the grid on each, one results.csv",
    )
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
        help="print the summary tables of a saved results.csv and exit (several, comma-"
        "separated, are read as one for the tables, --verdict and --terrain-plot: firm "
        "ground's run beside a soil run's)",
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
    parser.add_argument(
        "--terrain-plot",
        default=None,
        metavar="PNG",
        help="with --summary-from: plot slip against conventional steering per case, one "
        "colour per terrain, to PNG",
    )
    args = parser.parse_args(argv)
    for flag in ("report", "verdict", "terrain_plot"):
        if getattr(args, flag) is not None and args.summary_from is None:
            parser.error(f"--{flag.replace('_', '-')} needs --summary-from CSV")
        target = getattr(args, flag)
        if target is not None and not Path(target).resolve().parent.is_dir():
            parser.error(f"--{flag.replace('_', '-')} {target}: its folder does not exist")
    if args.summary_from is not None:
        sources = [Path(p) for p in args.summary_from.split(",") if p]
        for source in sources:
            if not source.is_file():
                parser.error(f"--summary-from {source} does not exist")
        if len(sources) != 1 and args.report is not None:
            parser.error("--report takes one --summary-from CSV")
        rows = [row for source in sources for row in read_csv(source)]
        if args.terrain_plot is not None:
            print(f"wrote {terrain_plot(Path(args.terrain_plot), rows)}")
        if args.verdict is not None:
            text = verdict_table(rows) + "\n"
            atomic_write(args.verdict, lambda tmp: Path(tmp).write_text(text))
            print(f"wrote {args.verdict}")
        if args.report is not None:
            command = f"python -m benchmarks.steering --summary-from {args.summary_from}"
            command += f" --report {args.report}"
            if args.verdict is not None:
                command += f" --verdict {args.verdict}"
            run_command = command_beside(Path(args.summary_from))
            turns, turns_command = None, None
            turns_csv = turns_beside(Path(args.summary_from))
            if turns_csv is not None:
                turns, turns_command = read_csv(turns_csv), command_beside(turns_csv)
            kinematic_csv = Path(args.summary_from).with_name("kinematic_prediction.csv")
            kinematic = read_csv(kinematic_csv) if kinematic_csv.is_file() else None
            text = report(rows, command, run_command, turns, turns_command, kinematic)
            atomic_write(args.report, lambda tmp: Path(tmp).write_text(text))
            print(f"wrote {args.report}")
        elif args.verdict is None and args.terrain_plot is None:
            print(summary_tables(rows))
        return 0
    for model in args.model or []:
        if not Path(model).is_file():
            parser.error(f"--model {model} does not exist")
    if args.model and len({agent_is_slip(m) for m in args.model}) < len(args.model):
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
    known = {sc.name for sc in SCENARIOS + TERRAIN_SCENARIOS}
    names = None if args.scenarios is None else set(args.scenarios.split(","))
    if names is not None and (not names or names - known):
        parser.error(f"--scenarios must be among {', '.join(sorted(known))}")
    vehicles = tuple(v for v in args.vehicles.split(",") if v)
    if not vehicles or set(vehicles) - {"mer", "lrv"}:
        parser.error("--vehicles must be among mer, lrv")
    terrains = tuple(t for t in args.terrain.split(",") if t)
    from rover_gym.physics.soil import SOILS

    if not terrains or set(terrains) - {"firm", *SOILS}:
        parser.error(f"--terrain must be among firm, {', '.join(sorted(SOILS))}")
    if len(set(terrains)) < len(terrains):
        parser.error("--terrain names a terrain twice")
    if args.point_turns and "firm" not in terrains:
        parser.error("--point-turns runs on firm ground: leave --terrain out")
    if args.slope_preview is not None and not (
        math.isfinite(args.slope_preview) and args.slope_preview >= 0
    ):
        parser.error("--slope-preview must be a distance of at least 0 (m)")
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

    firm = "firm" in terrains  # the turns on the spot and the kinematic check: firm ground
    if args.point_turns or not (args.no_point_turns or args.path is not None or not firm):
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
    if args.slope_preview is not None:
        grid = [(v, with_slope_preview(sc, args.slope_preview), s) for v, sc, s in grid]

    rows, traces = [], []
    for terrain in terrains:
        got, seen = run_benchmark(
            grid, args.model, progress=progress, record=not args.no_plots, mppi=mppi,
            mppi_min_speed=args.mppi_min_speed, pretrained=not args.no_agents, jobs=args.jobs,
            ray=args.ray, address=args.address, terrain=terrain,
        )  # fmt: skip
        rows += got
        traces += seen
    write_csv(out / "results.csv", rows)
    atomic_write(out / "results.command.txt", lambda tmp: Path(tmp).write_text(ran + "\n"))
    summary = summary_tables(rows)
    atomic_write(out / "summary.md", lambda tmp: Path(tmp).write_text(summary + "\n"))
    print(results_table([dict(r) for r in rows]))
    print("\nSummary:\n")
    print(summary)
    kin_rows = []
    for vehicle in (("mer",) if args.quick else vehicles) if firm else ():
        progress(f"kinematic prediction, {vehicle}")
        kin_rows += kinematic_prediction(
            vehicle, speeds=(0.1, 1.0) if args.quick else (0.1, 0.5, 1.0, 2.0)
        )
    if kin_rows:
        write_csv(out / "kinematic_prediction.csv", kin_rows)
        from agents.evaluation import markdown_table

        print(
            "\nKinematic prediction: deviation of the dynamic path from the kinematic one "
            "after 10 m (minimum-radius steering for R_kin = 10 m):\n"
        )
        print(
            markdown_table(
                kin_rows,
                ["vehicle", "slope_deg", "speed", "deviation_after_10m"],
                ["vehicle", "slope (deg)", "V (m/s)", "deviation after 10 m (m)"],
            )
        )
    if not args.no_plots:
        written = plots(out, rows, traces)
        progress(f"wrote {len(written)} plots, results.csv and kinematic_prediction.csv to {out}")
    return 0
