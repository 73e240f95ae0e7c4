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
radius, capped at 2.5 m/s). The uneven-terrain family (:data:`TERRAIN_SCENARIOS`, run only
when ``--scenarios`` names it): seeded random paths over generated terrain, level or on a
10 degree mean slope, each seed on its own map, certified on that map.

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

from .cases import (
    BAR,
    MPPI_DEFAULTS,
    SCENARIOS,
    TERRAIN_SCENARIOS,
    Scenario,
    certify_case,
    path_scenario,
    scenarios,
)
from .cli import main
from .kinematic import kinematic_prediction
from .point_turns import POINT_TURNS, point_turn_table, run_point_turns
from .reporting import VERDICT_SECTION, kinematic_table, report, summary_tables, verdict_table
from .run import PRETRAINED_IDS, run_benchmark

__all__ = [
    "Scenario",
    "SCENARIOS",
    "TERRAIN_SCENARIOS",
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
    "MPPI_DEFAULTS",
    "VERDICT_SECTION",
]
