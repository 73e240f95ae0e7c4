"""The benchmark's tables, plots, report and verdict, and reading its CSV back."""

from __future__ import annotations

import csv
import math
from collections import defaultdict
from pathlib import Path

import numpy as np

from rover_gym.files import atomic_write

from .cases import BAR, ENV_IDS
from .point_turns import point_turn_table

# the compiled physics, the agents and matplotlib are imported in the functions that use
# them: rover-bench --help and a report from a saved CSV (--summary-from) need none of it

CONTROLLER_ORDER = (
    "kinematic_ackermann", "linear_feedforward_pure", "linear_feedforward",
    "steady_state_feedforward", "pid", "lqr", "mppi", "pretrained", "agent", "breakaway_turn",
)  # fmt: skip


def plot_style(controller: str) -> dict:
    """The matplotlib colour and line style of ``controller`` in the benchmark's plots."""
    index = (
        CONTROLLER_ORDER.index(controller)
        if controller in CONTROLLER_ORDER
        else len(CONTROLLER_ORDER)
    )
    return {"color": f"C{index % 10}", "linestyle": ("-", "--", "-.", ":")[index // 10 % 4]}


def _ground_under(ax, field, traces: list[dict], margin: float = 3.0) -> None:
    """The height field ``field`` under a path plot, hill-shaded as the env's frames draw
    it (:func:`rover_gym.envs.render.ground_shading`), over the square that holds the
    reference path and the ``traces``' trajectories with ``margin`` (m) around them."""
    from rover_gym.envs.render import ground_shading

    xs = np.concatenate([traces[0]["path_x"], *(t["states"][:, 0] for t in traces)])
    ys = np.concatenate([traces[0]["path_y"], *(t["states"][:, 1] for t in traces)])
    cx, cy = 0.5 * (xs.min() + xs.max()), 0.5 * (ys.min() + ys.max())
    width = max(np.ptp(xs), np.ptp(ys)) + 2 * margin
    rgb = ground_shading(field, cx, cy, width, 400)
    half = 0.5 * width
    ax.imshow(rgb, extent=(cx - half, cx + half, cy - half, cy + half), origin="upper",
              zorder=0)  # fmt: skip


def plots(out: Path, rows: list[dict], traces: list[dict]) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    cases = sorted({(vehicle_label(t), t["scenario"], t["speed"]) for t in traces})
    for vehicle, scenario, speed in cases:
        sel = [
            t
            for t in traces
            if (vehicle_label(t), t["scenario"], t["speed"]) == (vehicle, scenario, speed)
        ]
        modes = [m for m in ENV_IDS if any(t["mode"] == m for t in sel)]
        fig, axes = plt.subplots(len(modes), 2, figsize=(12, 4.5 * len(modes)), squeeze=False)
        for (ax_path, ax_err), mode in zip(axes, modes, strict=True):
            of_mode = [t for t in sel if t["mode"] == mode]
            ground = of_mode[0].get("ground")
            if ground is not None:
                _ground_under(ax_path, ground, of_mode)
            ax_path.plot(of_mode[0]["path_x"], of_mode[0]["path_y"], "k--", lw=1.5,
                         label="reference")  # fmt: skip
            for t in of_mode:
                style = plot_style(t["controller"])
                ax_path.plot(t["states"][:, 0], t["states"][:, 1], lw=1.2, label=t["controller"],
                             **style)  # fmt: skip
                ax_err.plot(t["time"][1:], t["cross_track"], lw=1.2, label=t["controller"],
                            **style)  # fmt: skip
            ax_path.set_xlabel("X (m)")
            ax_path.set_ylabel("Y (m)" if ground is not None else "Y (m, up-slope)")
            ax_path.set_aspect("equal", adjustable="datalim")
            ax_path.set_title(f"{vehicle} {scenario} at {speed:g} m/s, {mode} steering: paths")
            ax_path.legend(fontsize=7)
            ax_err.set_xlabel("time (s)")
            ax_err.set_ylabel("cross-track error (m)")
            ax_err.set_title(f"{mode} steering: errors over time")
        fig.tight_layout()
        path = out / f"paths_{vehicle.replace(' on ', '_')}_{scenario}_{speed:g}.png"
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
    if len({r.get("terrain") or "firm" for r in rows}) > 1:
        written.append(terrain_plot(out / "terrains.png", rows))
    return written


def best_per_case(rows: list[dict]) -> dict:
    """(terrain, vehicle, scenario, speed, mode) -> the most precise completed
    non-privileged row of that case and mode."""
    best = {}
    for r in rows:
        if r["completed"] != 1.0 or flag(r.get("privileged", False)):
            continue
        key = (r.get("terrain") or "firm", r["vehicle"], r["scenario"], float(r["speed"]),
               r["mode"])  # fmt: skip
        if key not in best or r["rms_cross_track"] < best[key]["rms_cross_track"]:
            best[key] = r
    return best


def terrain_plot(path: Path, rows: list[dict]) -> Path:
    """The PNG ``path``: for every case, slip steering against conventional (the most
    precise completed non-privileged controller of each), RMS cross-track error and drive
    energy per metre, one colour per terrain, the diagonal where the modes are equal."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    best = best_per_case(rows)
    terrains = sorted({k[0] for k in best}, key=lambda t: (t != "firm", t))
    fig, axes = plt.subplots(1, 2, figsize=(12, 5.2))
    for ax, metric, label, log in (
        (axes[0], "rms_cross_track", "RMS cross-track error (m)", True),
        (axes[1], "drive_energy_per_m", "drive energy (J/m)", False),
    ):
        values = []
        for terrain in terrains:
            pairs = [
                (best[k][metric], best[(*k[:4], "slip")][metric])
                for k in best
                if k[0] == terrain and k[4] == "conventional" and (*k[:4], "slip") in best
            ]
            if not pairs:
                continue
            conv, slip = np.array(pairs).T
            values += [conv, slip]
            ax.scatter(conv, slip, s=18, label=f"{terrain} ({len(pairs)} cases)", alpha=0.8)
        if values:
            both = np.concatenate(values)
            both = both[np.isfinite(both) & (both > 0)]
            lo, hi = float(both.min()) * 0.8, float(both.max()) * 1.25
            ax.plot([lo, hi], [lo, hi], "k:", lw=1)
        if log:
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.axhline(BAR, color="grey", lw=0.8, ls="--")
            ax.axvline(BAR, color="grey", lw=0.8, ls="--")
        ax.set_xlabel(f"conventional steering: {label}")
        ax.set_ylabel(f"slip steering: {label}")
        ax.set_title(f"{label.split(' (')[0]}: slip against conventional, each case")
        ax.legend(fontsize=8)
    fig.tight_layout()
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=90, format="png"))
    plt.close(fig)
    return path


def results_table(rows: list[dict]) -> str:
    from agents.evaluation import TABLE_METRICS, markdown_table

    for r in rows:
        r["rms_e"] = f"{r['rms_cross_track']:.3f} ± {r['rms_cross_track_std']:.3f}"
    metrics = [
        (("rms_e", header) if key == "rms_cross_track" else (key, header))
        for key, header in TABLE_METRICS
    ]
    for r in rows:
        r["margin"] = margin_text(r)
        r["certificate"] = r.get("verdict", "-")
        if flag(r.get("privileged", False)):
            r["controller"] = f"{r['controller']} (privileged)"
    return markdown_table(
        rows,
        ["vehicle", "scenario", "speed", "mode", "certificate", "margin", "controller"]
        + [k for k, _ in metrics],
        ["vehicle", "scenario", "V (m/s)", "steering", "feasible", "friction margin",
         "controller"] + [h for _, h in metrics],
    )  # fmt: skip


def vehicle_label(row) -> str:
    """A row's vehicle with its terrain where that is a soil: ``"mer"`` on firm ground (and
    in a CSV without a terrain column), ``"mer on lunar_nominal"`` on soil."""
    terrain = row.get("terrain") or "firm"
    return row["vehicle"] if terrain == "firm" else f"{row['vehicle']} on {terrain}"


def flag(value) -> bool:
    """A boolean column, as run_benchmark writes it or as it reads back from the CSV."""
    return value in (True, 1, 1.0, "True", "true", "1")


def met(row) -> bool:
    """Completed, and within the benchmark's bar of RMS cross-track error."""
    return row["completed"] == 1.0 and row["rms_cross_track"] <= BAR


def margin_text(row) -> str:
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

    groups = defaultdict(list)
    for r in rows:
        groups[(vehicle_label(r), r["mode"], r["controller"])].append(r)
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
        label = f"{name} (privileged)" if flag(cases[0].get("privileged", False)) else name
        lines.append(
            f"| {vehicle} | {mode} | {label} | {len(cases)} | "
            f"{np.mean([c['completed'] for c in cases]):.2f} | {rms:.3f} | {drive} | {slide} |"
        )
    # best completed of each (case, mode, privileged)
    best, verdicts = defaultdict(dict), {}
    for r in rows:
        key = (vehicle_label(r), r["scenario"], float(r["speed"]))
        verdicts[key + (r["mode"],)] = (r.get("verdict", "-"), margin_text(r))
        slot = (r["mode"], flag(r.get("privileged", False)))
        held = best[key].get(slot)
        if r["completed"] == 1.0 and (
            held is None or r["rms_cross_track"] < held["rms_cross_track"]
        ):
            best[key][slot] = r
    keys = sorted({(vehicle_label(r), r["scenario"], float(r["speed"])) for r in rows})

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
        if any(verdicts.get(key + (m,), ("-",))[0] != "feasible" for m in ENV_IDS):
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
        if met(r):
            key = (vehicle_label(r), r["scenario"], float(r["speed"]), r["mode"])
            followed[key].add(flag(r.get("privileged", False)))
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
            if (vehicle_label(r), r["scenario"], float(r["speed"]), r["mode"]) == key
            and not flag(r.get("privileged", False))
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


SECTIONS = (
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
    for (title, text), block in zip(SECTIONS, blocks, strict=True):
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
    out += ["", "## Every case and controller", "", results_table([dict(r) for r in rows])]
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


def command_beside(csv: Path) -> str | None:
    """The command that wrote a CSV (``<stem>.command.txt`` beside it), when known."""
    ran = csv.with_suffix(".command.txt")
    return ran.read_text().strip() if ran.is_file() else None


def turns_beside(csv: Path) -> Path | None:
    """The turns-on-the-spot CSV that goes with a results CSV: ``<stem>_point_turns.csv``
    beside it, or ``point_turns.csv`` in its folder (a run's --out)."""
    for candidate in (csv.with_name(csv.stem + "_point_turns.csv"), csv.parent / "point_turns.csv"):
        if candidate.is_file():
            return candidate
    return None


def read_csv(path: Path) -> list[dict]:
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
