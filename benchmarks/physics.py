"""Physics timings (the Physics core issue): ``python -m benchmarks.physics [--json PATH]``.

Measures, median over repeats in one process:
- ``derivatives`` for one rover (MER, steered wheels, drive forces),
- ``derivatives`` for a batch of 4096 rovers,
- each steady-state solve over the paper's sweeps (both presets, dynamic steering on
  kinematic radii 2-1000 m, slip steering on radii 1000-2 m, speeds 0.01 m/s up to
  V^2/R = 0.9 mu_y g), solved point by point with continuation as ``sweep_speed`` does.
"""

from __future__ import annotations

import math
import platform
import statistics
import time

import numpy as np

from rover_gym.analysis import steady_state
from rover_gym.commands.cli import ArgumentParser
from rover_gym.files import write_json
from rover_gym.physics import dynamics, steering
from rover_gym.physics.vehicles import LRV, MER

TARGETS_US = {
    "derivatives_single_us": 20.0,
    "derivatives_batch4096_us": 2000.0,
    "steady_state_solve_median_us": 2000.0,
}


def _median_time(fn, number: int, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - start) / number)
    return statistics.median(times)


def solve_time_median() -> float:
    """Median time (s) of one steady-state solve, each point of the paper's sweeps solved on
    its own (both presets, dynamic and slip steering, small to large radii)."""
    times = []
    for vehicle in (MER, LRV):
        for mode, radii in (("dynamic", (2, 20, 1000)), ("slip", (1000, 20, 2))):
            solve = (
                steady_state.dynamic_steady_state
                if mode == "dynamic"
                else steady_state.slip_steady_state
            )
            for radius in radii:
                vmax = math.sqrt(0.9 * vehicle.mu_y_max * vehicle.gravity * radius)
                for speed in np.linspace(0.01, vmax, 30):
                    start = time.perf_counter()
                    solve(vehicle, radius, speed)
                    times.append(time.perf_counter() - start)
    return statistics.median(times)


def measure(repeats: int = 7) -> dict:
    state = np.array([0.0, 0.0, 0.1, 1.0, 0.02, 0.2])
    steer = steering.min_radius_steer(MER, 5.0)
    drive = np.full(6, 5.0)
    single = _median_time(lambda: dynamics.derivatives(MER, state, steer, drive), 2000, repeats)
    batch_state = np.tile(state, (4096, 1))
    batch_steer = np.tile(steer, (4096, 1))
    batch_drive = np.tile(drive, (4096, 1))
    batch = _median_time(
        lambda: dynamics.derivatives(MER, batch_state, batch_steer, batch_drive), 20, repeats
    )
    solve_times, failures, total = [], 0, 0
    for vehicle in (MER, LRV):
        for mode, radii in (
            ("dynamic", (2, 5, 10, 20, 50, 100, 1000)),
            ("slip", (1000, 100, 50, 20, 10, 5, 2)),
        ):
            for radius in radii:
                vmax = math.sqrt(0.9 * vehicle.mu_y_max * vehicle.gravity * radius)
                speeds = np.linspace(0.01, vmax, 30)
                start = time.perf_counter()
                sweep = steady_state.sweep_speed(vehicle, mode, radius, speeds)
                elapsed = time.perf_counter() - start
                solve_times.extend([elapsed / len(speeds)] * len(speeds))
                failures += sum(not r.converged for r in sweep.results)
                total += len(speeds)
    point_median = solve_time_median()
    return {
        "derivatives_single_us": single * 1e6,
        "derivatives_batch4096_us": batch * 1e6,
        "steady_state_solve_median_us": point_median * 1e6,
        "sweep_solve_mean_us": statistics.mean(solve_times) * 1e6,
        "sweep_points": total,
        "sweep_points_without_steady_state": failures,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "machine": platform.machine(),
    }


def main(argv=None) -> int:
    parser = ArgumentParser(prog="python -m benchmarks.physics", description=__doc__)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--json", default=None, help="also write the results to this file")
    args = parser.parse_args(argv)
    parser.check_output_file("--json", args.json)
    if args.repeats < 1:
        parser.error("--repeats must be >= 1")
    result = measure(args.repeats)
    print(f"{'measurement':<38} {'median':>12} {'target':>10}")
    for key, target in TARGETS_US.items():
        print(f"{key:<38} {result[key]:>10.1f}us {target:>8.0f}us")
    print(f"{'sweep_solve_mean_us':<38} {result['sweep_solve_mean_us']:>10.1f}us")
    print(
        f"sweep points {result['sweep_points']}, without a steady state (beyond a branch end) "
        f"{result['sweep_points_without_steady_state']}"
    )
    if args.json:
        write_json(args.json, result)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
