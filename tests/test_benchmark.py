"""The steering benchmark: metrics on a known answer, the kinematic-prediction headline, CLI."""

import json
import math
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import rover_gym  # noqa: F401
from agents import make_controller
from agents.evaluation import run_episode, summarise
from agents.sb3_agents import code_fingerprint
from benchmarks import steering as bench
from benchmarks.steering import reporting
from rover_gym.envs.layout import Rover
from rover_gym.physics.vehicles import MER

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize(
    "env_id, name",
    [
        ("SlipSteerRover-v0", "linear_feedforward"),
        ("ConventionalSteerRover-v0", "kinematic_ackermann"),
    ],
)
def test_metrics_on_a_straight_run_with_a_known_answer(env_id, name):
    # straight path, no slope, started on the path at the target speed: by symmetry no
    # lateral force arises (zero cross-track error and sliding work), and at constant speed
    # the drive energy per metre is the rolling resistance work f_r m g (KE is constant)
    env = gym.make(env_id, task="straight", path_length=20.0, rolling_resistance=0.05)
    ctrl = make_controller(name, env)
    ep = run_episode(env, ctrl, seed=0, options={"initial_state": [0, 0, 0, 1.0, 0, 0]})
    assert ep["completed"] == 1.0 and ep["success"]
    assert ep["rms_cross_track"] == 0.0 and ep["max_cross_track"] == 0.0
    assert ep["sliding_energy_per_m"] == pytest.approx(0.0, abs=1e-12)
    assert ep["peak_sideslip"] == 0.0
    assert ep["drive_energy_per_m"] == pytest.approx(0.05 * MER.mass * MER.gravity, rel=1e-6)
    assert ep["mean_speed_error"] == pytest.approx(0.0, abs=1e-9)
    summary = summarise([ep, ep])
    assert summary["rms_cross_track_std"] == 0.0 and summary["episodes"] == 2


def test_kinematic_model_cannot_predict_the_path_on_a_slope():
    # the paper's headline: on flat ground the dynamic path tends to the kinematic one as
    # V -> 0; on a side slope it does not, even at very low speed
    rows = bench.kinematic_prediction("mer", speeds=(0.01, 1.0), slopes_deg=(0.0, 10.0))
    dev = {(r["slope_deg"], r["speed"]): r["deviation_after_10m"] for r in rows}
    assert dev[(0.0, 0.01)] < 1e-3 < dev[(0.0, 1.0)]
    assert dev[(10.0, 0.01)] > 0.3
    assert dev[(10.0, 1.0)] > dev[(0.0, 1.0)]


def test_scenario_grid():
    quick = bench.scenarios(quick=True)
    assert 1 <= len(quick) <= 4
    full = bench.scenarios()
    names = {sc.name for _, sc, _ in full}
    assert names == {s.name for s in bench.SCENARIOS}
    assert {veh for veh, _, _ in full} == {"mer", "lrv"}
    speeds = {v for _, _, v in full}
    assert min(speeds) == 0.2 and max(speeds) > 1.0
    sloped = bench.scenarios(names={"turn_on_10deg"}, vehicles=("lrv",))
    assert {(veh, sc.name) for veh, sc, _ in sloped} == {("lrv", "turn_on_10deg")}
    # the uneven-terrain family runs only when named
    assert not names & {s.name for s in bench.TERRAIN_SCENARIOS}
    rough = bench.scenarios(names={"rough_flat"})
    assert {veh for veh, _, _ in rough} == {"mer", "lrv"}
    assert {sc.name for _, sc, _ in rough} == {"rough_flat"}
    assert all("terrain_profile" in sc.env_kwargs for _, sc, _ in rough)


def test_a_case_on_generated_terrain_is_certified_on_its_episode_s_map():
    # each seed's episode has its own map: the case's certificate is the worst of the
    # certificates on those maps (feasibility.certify given each map), with the slope
    # the map's, not the env's slope_deg; on another map the path certifies otherwise
    from rover_gym.analysis.feasibility import certify

    rough = {"size": (60.0, 60.0), "roughness": 0.08, "crater_density": 2.0}
    env = gym.make("SlipSteerRover-v0", task="random", path_length=20.0, target_speed=1.0,
                   terrain_profile=rough, terrain_maps=4)  # fmt: skip
    base, seeds = env.unwrapped, (10_000, 10_001)
    got = bench.certify_case(env, seeds)
    maps, margins = [], []
    for seed in seeds:
        env.reset(seed=seed)
        maps.append(int(base.core.table[0, Rover.MAP]))
        path = base.core.paths.path(0)
        own = certify(
            MER, "slip", path, 1.0, 0.0, height_field=base.core.terrain_pool.field(maps[-1])
        )
        margins.append(own.margin)
        other = base.core.terrain_pool.field((maps[-1] + 1) % 4)
        assert certify(MER, "slip", path, 1.0, 0.0, height_field=other).margin != own.margin
    assert len(set(maps)) == 2
    assert got["friction_margin"] == min(margins)


@pytest.mark.parametrize(
    "args",
    [
        ["--model", "/nope.zip"],
        ["--scenarios", "moon"],
        ["--vehicles", "rover9"],
        ["--terrain", "mud"],
        ["--terrain", "firm,firm"],
        ["--terrain", "lunar_nominal", "--point-turns"],
        ["--terrain-plot", "x.png"],
        ["--mppi-samples", "0"],
        ["--mppi-horizon", "-2"],
        ["--mppi-min-speed", "nan"],
        ["--path", "/no/such/route.csv"],
        ["--path", "tests/test_benchmark.py"],
        ["--path", "ROUTE", "--scenarios", "circle_5m"],
        ["--path", "ROUTE", "--quick"],
        ["--path", "ROUTE", "--slope-deg", "50"],
        ["--slope-deg", "10"],
        ["--path", "TIGHT"],
        ["--point-turns", "--no-point-turns"],
        ["--point-turns", "--quick"],
    ],
)
def test_cli_rejects_bad_arguments(args, tmp_path):
    files = {"ROUTE": "x,y\n0,0\n5,1\n10,0\n", "TIGHT": "0,0\n1,0\n1,1\n0,1\n"}
    for name, text in files.items():
        (tmp_path / f"{name}.csv").write_text(text)
    args = [str(tmp_path / f"{a}.csv") if a in files else a for a in args]
    out = subprocess.run(
        [sys.executable, "-m", "benchmarks.steering", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert out.returncode == 2 and out.stderr.count("\n") == 1


def test_benchmark_runs_on_the_users_path(tmp_path):
    route = tmp_path / "route.csv"
    route.write_text("x,y\n0,0\n5,1\n10,0\n")
    out = subprocess.run(
        [sys.executable, "-m", "benchmarks.steering", "--path", str(route), "--vehicles", "mer",
         "--no-mppi", "--no-agents", "--no-plots", "--out", str(tmp_path / "out")],
        cwd=ROOT, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr[-2000:]
    rows = reporting.read_csv(tmp_path / "out" / "results.csv")
    assert {r["scenario"] for r in rows} == {"path_route"}
    assert {r["mode"] for r in rows} == {"slip", "conventional"}
    assert {float(r["speed"]) for r in rows} == {0.2, 1.0, 2.5}  # a 10 m bump: R > 10 m
    assert all(r["verdict"] in ("feasible", "marginal", "infeasible") for r in rows)
    # the case ran on the user's path: its 10 m (to a sample) of chord-length spline
    from rover_gym import tasks

    length = tasks.from_waypoints([[0, 0], [5, 1], [10, 0]]).length
    assert all(abs(float(r["distance"]) - length) < 1.0 for r in rows if float(r["completed"]))


def test_point_turns_run_alone_and_reach_the_report(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "benchmarks.steering", "--point-turns", "--vehicles", "lrv",
         "--out", str(tmp_path)],
        cwd=ROOT, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr[-2000:]
    turns = reporting.read_csv(tmp_path / "point_turns.csv")
    assert [(r["turn_deg"], r["slope_deg"]) for r in turns] == list(bench.POINT_TURNS)
    assert {r["controller"] for r in turns} == {"breakaway_turn"}
    flat = [r for r in turns if r["slope_deg"] == 0.0]
    assert all(r["completed"] == 1.0 for r in flat)  # finished on flat ground
    times = [r["time"] for r in flat]
    assert times == sorted(times)  # a larger turn takes longer
    assert not (tmp_path / "results.csv").exists()  # the turns alone
    assert (tmp_path / "point_turns.command.txt").read_text().startswith("python -m benchmarks")
    # a results CSV with the turns beside it: the report gains their section
    rows = [_row("lrv", "circle", 1.0, "slip", "lqr", 1.0, 0.02)]
    text = bench.report(rows, "cmd", turns=turns, turns_command="python -m x --point-turns")
    assert "## Turns on the spot" in text and "python -m x --point-turns" in text
    assert bench.point_turn_table(turns).count("\n") == len(turns) + 1


def test_a_recorded_trace_is_the_first_seed_s_episode_on_its_own_path_and_map():
    # the plots draw each controller's first episode over its reference path: with several
    # seeds the env has moved on to the last seed's path (the random task: another path
    # from the same origin) and, on generated terrain, map; the trace holds the first's
    from benchmarks.steering.run import run_benchmark

    small = {"size": (40.0, 40.0), "cell_size": 0.5}
    kwargs = {"task": "random", "path_length": 10.0, "terrain_profile": small}
    sc = bench.Scenario("rough", kwargs, 5.0, seeds=(10_000, 10_001))
    _, traces = run_benchmark([("mer", sc, 1.0)], None, progress=lambda m: None, mppi=None,
                              pretrained=False)  # fmt: skip
    lqr = [t for t in traces if t["controller"] == "lqr"]
    assert len(lqr) == 2
    for t in lqr:
        env = gym.make(bench.cases.ENV_IDS[t["mode"]], path_length=10.0, terrain_profile=small)
        env.reset(seed=10_000)
        path = env.unwrapped.core.paths.path(0)
        np.testing.assert_array_equal(t["path_x"], path.x)
        np.testing.assert_array_equal(
            t["ground"].heights, env.unwrapped.episode_height_field().heights
        )
        end = np.hypot(*(t["states"][-1, :2] - (path.x[-1], path.y[-1])))
        assert end < 0.5  # lqr drove to this path's end


def test_a_path_scenario_is_the_users_path_on_its_slope(tmp_path):
    route = tmp_path / "hill.csv"
    route.write_text("0,0\n20,0\n")
    sc = bench.path_scenario(route, slope_deg=10.0)
    assert sc.name == "path_hill" and sc.tightest_radius == float("inf")
    assert sc.env_kwargs["slope_deg"] == 10.0
    import gymnasium as gym

    env = gym.make("SlipSteerRover-v0", **sc.env_kwargs)
    assert env.unwrapped.cfg.task == "path" and env.unwrapped.cfg.slope_deg == 10.0
    with pytest.raises(ValueError, match="slope_deg"):
        bench.path_scenario(route, slope_deg=60.0)


@pytest.mark.slow
def test_quick_benchmark_runs(tmp_path):
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "benchmarks.steering",
            "--quick",
            "--out",
            str(tmp_path),
            "--mppi-samples",
            "32",
            "--mppi-horizon",
            "10",
        ],  # fmt: skip
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert "| vehicle | scenario |" in out.stdout
    assert (tmp_path / "results.csv").is_file() and (tmp_path / "energy.png").is_file()
    summary = (tmp_path / "summary.md").read_text()
    ran = (tmp_path / "results.command.txt").read_text()
    assert ran.startswith("python -m benchmarks.steering --quick --out")
    assert summary.strip() in out.stdout  # the file holds the printed summary
    rows = reporting.read_csv(tmp_path / "results.csv")
    assert {r["verdict"] for r in rows} <= {"feasible", "marginal", "infeasible"}
    assert any(r["controller"] == "mppi" and reporting.flag(r["privileged"]) for r in rows)


@pytest.mark.slow  # over 30 s: make test-slow
def test_throughput_measurements_are_positive_and_the_default_substep_is_accurate():
    from benchmarks import throughput

    single = throughput.single_step_times(repeats=1, number=20)
    assert set(single) >= {"Pendulum-v1", "SlipSteerRover-v0", "ConventionalSteerRover-v0"}
    assert all(0.0 < t < 1.0 for t in single.values())
    one = throughput.single_step_breakdown(repeats=1, number=300)
    # 8 substeps of one rover take longer than 4, and 4 are part of its compiled step
    assert 0.0 < one["four_substeps_s"] < one["kernel_s"] and one["unboxing_s"] > 0.0
    rates = throughput.vector_rates((1, 4), repeats=1, steps=3)
    assert all(r > 0.0 for r in rates.values())
    sweep = throughput.substep_sweep(repeats=1, number=10, counts=(4,))
    # the README's claim behind the default of 4 substeps: a 20 s drive within 1 cm of the
    # 80-substep solution (the same bound as the environment tests' halving test)
    assert sweep[4]["error_20s_m"] < 0.01 and sweep[4]["step_s"] > 0.0
    parts = throughput.vector_breakdown(repeats=1, n=64, counts=(3, 8))
    # 8 substeps take longer than 3 (the fit's slope), and random actions end some episodes
    assert parts["substep_s_per_rover"] > 0.0 and parts["resets_per_step"] > 0.0
    assert parts["reset_s"] > 0.0 and parts["parallel_s_per_rover"] > 0.0
    soil = throughput.soil_costs(repeats=1, number=10, steps=2, n=64)
    assert soil["soil"] == "lunar_nominal"
    for kind in ("firm", "soil"):
        assert 0.0 < soil["single_step_s"][kind] < 1.0
        assert soil["vector_4096_steps_per_s"][kind] > 0.0
    field = throughput.height_field_costs(repeats=1, number=10, steps=2, n=64)
    assert field["map_nodes"] == 1201 * 1201 and field["map_bytes"] == 8 * 1201 * 1201
    for kind in ("flat", "field"):
        assert 0.0 < field["single_step_s"][kind] < 1.0
        assert field["vector_4096_steps_per_s"][kind] > 0.0
    small = {"size": (40.0, 40.0), "cell_size": 0.5}  # 81 x 81 nodes
    terrain = throughput.generated_terrain_costs(repeats=1, number=10, steps=2, n=64,
                                                 profile=small)  # fmt: skip
    assert terrain["maps"] == 16 and terrain["pool_bytes"] == 16 * 81 * 81 * 8
    for kind in ("flat", "generated"):
        assert 0.0 < terrain["single_step_s"][kind] < 1.0
        assert terrain["vector_4096_steps_per_s"][kind] > 0.0
        assert 50 * 2**20 < terrain["peak_memory_bytes"][kind] < 2e9  # a Python with numba


def test_the_warm_comparison_runs_each_checkout_s_own_package(tmp_path):
    # --compare-with: this checkout against itself as the peer (the one other checkout a
    # test can count on): both processes import the package from their own folder (the
    # function checks it), and every row comes back positive
    from pathlib import Path

    from benchmarks import throughput

    root = Path(throughput.__file__).resolve().parents[1]
    out = throughput.warm_against(str(root), rounds=1)
    assert out["rounds"] == 1 and out["peer_dir"] == str(root)
    for name in ("this", "peer"):
        steps = out[name]["single_step_s"]
        assert set(steps) == {"SlipSteerRover-v0", "ConventionalSteerRover-v0"}
        assert all(0.0 < t < 1e-2 for t in steps.values())
        assert out[name]["vector_4096_steps_per_s"] > 0.0
    with pytest.raises(ValueError, match="not a checkout of rover_gym"):
        throughput.warm_against(str(tmp_path), rounds=1)


def test_the_integrator_benchmark_drives_the_environment_s_own_integration():
    # benchmarks.integrators integrates the physics library's right-hand side
    # (dynamics.relaxed_rhs) with its own RK4 loop: at the default 4 substeps that loop must
    # give the compiled environment's own trajectory (a second assembly of the same model)
    from benchmarks import integrators, throughput

    actions = throughput.drive_actions()[:50]
    env = integrators._env()
    env.reset(seed=0, options={"initial_state": [0, 0, 0, 0.5, 0, 0]})
    for action in actions:
        env.step(action)
    np.testing.assert_allclose(
        integrators.drive("rk4", 4, actions), env.core.y[0], rtol=1e-12, atol=1e-12
    )


def test_stiffness_at_straight_running_is_at_least_the_lag_relaxation_rate():
    # exact eigenvalue: in straight running without drive (r = 0, so |v_l| = u at every
    # wheel), opposite slip changes at the two wheels of an axle cancel in the body's forces
    # and moment, so that pair relaxes alone as sigma ds/dt = -u s (docs/model.md): -u / sigma is
    # an eigenvalue, and the largest modulus is at least u / sigma (finite differences: 1%)
    from benchmarks import integrators

    (row,) = integrators.stiffness(speeds=(2.0,), differentials=(0.0,))
    sigma = integrators._env().cfg.relaxation_length
    assert row["max_abs_lambda"] >= 0.99 * row["speed"] / sigma
    # with zero drive the tires only dissipate : no growing mode
    assert row["slowest_real_part"] <= 1e-6


def test_tuning_overrides_merge_into_the_yaml_entry():
    from benchmarks.tune import CANDIDATES, candidate_params, tuning_base

    base = tuning_base("ppo", "SlipSteerRover-v0")
    assert "reward_weights" not in base["env_kwargs"]  # the untuned start, not the choice
    sloped = tuning_base("ppo", "SlipSteerRoverSlope-v0")
    assert sloped["env_kwargs"]["slope_deg_range"] == [0.0, 15.0]  # the task is kept
    params = candidate_params(base, CANDIDATES["ppo"]["tight_3M"])
    assert params["n_timesteps"] == 3_000_000
    assert params["env_kwargs"]["reward_weights"] == {"cross_track": 4.0}
    assert params["policy_kwargs"] == base["policy_kwargs"]  # untouched entries kept
    wide = candidate_params(base, CANDIDATES["ppo"]["wide_tight_3M"])
    assert wide["policy_kwargs"]["net_arch"] == [128, 128]
    assert wide["policy_kwargs"]["activation_fn"] == base["policy_kwargs"]["activation_fn"]
    assert wide["env_kwargs"]["reward_weights"] == {"cross_track": 4.0}
    assert base["n_timesteps"] == 1_000_000  # the base entry is not modified


def test_tuning_over_several_seeds_ranks_on_means_and_reports_the_range():
    from benchmarks.tune import _combine

    runs = [
        {"candidate": "c", "overrides": "{}", "timesteps": 10, "wall_s": 4, "train_completed": 1.0,
         "train_rms_e": 0.04, "heldout_completed": 0.9, "heldout_rms_e": 0.05, "seeds": "0"},
        {"candidate": "c", "overrides": "{}", "timesteps": 10, "wall_s": 6, "train_completed": 0.8,
         "train_rms_e": 0.06, "heldout_completed": 1.0, "heldout_rms_e": 0.03, "seeds": "1"},
    ]  # fmt: skip
    row = _combine(runs)
    assert row["seeds"] == "0 1" and row["wall_s"] == 5
    assert row["train_completed"] == pytest.approx(0.9) and row["train_rms_e"] == pytest.approx(
        0.05
    )
    assert (row["heldout_rms_e_min"], row["heldout_rms_e_max"]) == (0.03, 0.05)


def test_tuning_reuses_evaluated_runs_and_adds_subsets_to_the_table(tmp_path, capsys, monkeypatch):
    # two candidates "trained" by hand (an eval.csv each, no training): the hyperparameter
    # files are written with their keys sorted, so reuse must compare them as data; tuning
    # one candidate, then the other, must leave both in tuning.csv, ranked by training RMS
    import csv

    import yaml

    from benchmarks import tune

    def no_training(*args, **kwargs):
        raise AssertionError(f"tune trained instead of reusing: {args}")

    monkeypatch.setattr(tune.subprocess, "run", no_training)
    env = "SlipSteerRover-v0"
    base = tune.tuning_base("ppo", env)
    rms = {"base_1M": 0.2, "tight_3M": 0.1}
    for name, e in rms.items():
        params = tune.candidate_params(base, tune.CANDIDATES["ppo"][name])
        (tmp_path / f"{name}.yml").write_text(yaml.safe_dump({env: params}, sort_keys=True))
        (tmp_path / name).mkdir()
        with open(tmp_path / name / "eval.csv", "w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(["group", "policy", "completed", "rms_cross_track",
                             "drive_energy_per_m", "sliding_energy_per_m"])  # fmt: skip
            for group in ("training paths", "held-out paths"):
                writer.writerow([group, "agent", 1.0, e, 20.0, 5.0])
        versions = {"code_fingerprint": code_fingerprint()}  # as train.py writes it
        (tmp_path / name / "versions.json").write_text(json.dumps(versions))
    for name in rms:
        assert tune.main(["--env", env, "--candidates", name, "--out", str(tmp_path)]) == 0
        assert f"[{name} seed 0] reusing" in capsys.readouterr().out
    with open(tmp_path / "tuning.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["candidate"] for r in rows] == ["tight_3M", "base_1M"]
    assert [float(r["train_rms_e"]) for r in rows] == [0.1, 0.2]
    assert not tune._same_params(tmp_path / "tight_3M.yml", {env: base})  # other values

    # the same hyperparameters trained with other code (or before the fingerprint existed)
    # are trained again: the guarded subprocess call is the training
    for versions in ({"code_fingerprint": "0" * 16}, None):
        path = tmp_path / "base_1M" / "versions.json"
        path.unlink(missing_ok=True)
        if versions is not None:
            path.write_text(json.dumps(versions))
        with pytest.raises(AssertionError, match="trained instead of reusing"):
            tune.main(["--env", env, "--candidates", "base_1M", "--out", str(tmp_path)])
        assert "training again: " in capsys.readouterr().out


def test_the_code_fingerprint_ignores_docstrings_and_comments_but_not_code():
    from agents.sb3_agents import _tree_digest, code_fingerprint

    plain = "def f(x):\n    return x + 1\n"
    documented = (
        '"""Module."""\n\n\ndef f(x):  # one more\n    """Add one."""\n\n    return (x + 1)\n'
    )
    assert _tree_digest(plain) == _tree_digest(documented)
    assert _tree_digest(plain) != _tree_digest(plain.replace("1", "2"))
    assert _tree_digest("def f():\n    'only a docstring'\n") == _tree_digest(
        "def f():\n    pass\n"
    )
    assert code_fingerprint() == code_fingerprint() and len(code_fingerprint()) == 16


def test_speed_observing_agents_are_recognised_from_their_run_config(tmp_path):
    # an agent trained with target_speed_range observes the target speed: the benchmark gives
    # it the scenario's env with a range of one speed (the same episodes, test_envs)
    from benchmarks.steering.run import agent_reads_target_speed

    for kwargs, expected in (({"target_speed_range": [0.2, 2.5]}, True), ({}, False)):
        run = tmp_path / str(expected)
        run.mkdir()
        (run / "config.yml").write_text(yaml.safe_dump({"env": "SlipSteerRover-v0",
                                                        "env_kwargs": kwargs}))  # fmt: skip
        assert agent_reads_target_speed(str(run / "model.zip")) is expected


@pytest.mark.slow
def test_the_cold_compile_time_is_measured_with_an_empty_cache():
    # (h) compiles into an empty cache folder: the first step then takes seconds (loading a
    # warm cache takes well under one), and the package's own cache is not touched
    from benchmarks import throughput
    from rover_gym import warmup

    cache = sorted((ROOT / "rover_gym").rglob("__pycache__/*.nbi"))
    assert len(cache) > 10  # the package's cache, warm (make setup's warm-up)
    stamps = [p.stat().st_mtime_ns for p in cache]
    out = throughput.compile_times(1)
    parts = out["parts_s"]
    assert list(parts) == [label for label, _ in warmup.PARTS]
    assert parts["single env step"] > 2.0 and parts["vector env step on threads"] > 0.5
    # the functions' own times are parts of the parts' total (nested compiles not counted
    # twice), and the kernel's step is among them
    assert 0 < sum(out["functions_s"].values()) <= sum(parts.values())
    assert "step_block" in out["functions_s"]
    assert [p.stat().st_mtime_ns for p in cache] == stamps


def _row(vehicle, scenario, speed, mode, controller, completed, rms, drive=10.0, slide=1.0,
         verdict="feasible", margin=0.5, privileged=False):  # fmt: skip
    return {
        "vehicle": vehicle,
        "scenario": scenario,
        "speed": speed,
        "mode": mode,
        "controller": controller,
        "privileged": privileged,
        "verdict": verdict,
        "friction_margin": margin,
        "completed": completed,
        "rms_cross_track": rms,
        "rms_cross_track_std": 0.01,
        "drive_energy_per_m": drive,
        "sliding_energy_per_m": slide,
    }


def _cells(block: str) -> list[tuple]:
    return [tuple(c.strip() for c in line.strip("|").split("|")) for line in block.splitlines()[2:]]


def test_summary_tables_on_synthetic_rows():
    # hand-made rows with known answers: medians over all cases, energies over the completed
    # ones, the best completed controller of each mode per case ("none completed"
    # otherwise), privileged controllers apart, certificates and the open problems
    rows = [
        _row("mer", "circle", 1.0, "slip", "pid", 1.0, 0.30, drive=12.0, slide=2.0),
        _row("mer", "circle", 1.0, "slip", "linear_feedforward", 1.0, 0.10, drive=11.0),
        _row("mer", "circle", 1.0, "slip", "mppi", 1.0, 0.02, privileged=True),
        _row("mer", "circle", 1.0, "conventional", "pid", 0.0, 0.05),  # best RMS, not done
        _row("mer", "circle", 1.0, "conventional", "mppi", 1.0, 0.04, privileged="True"),
        _row("mer", "slope", 2.0, "slip", "pid", 0.0, 0.90, verdict="infeasible", margin=""),
        _row(
            "mer",
            "slope",
            2.0,
            "slip",
            "linear_feedforward",
            0.0,
            0.80,
            verdict="infeasible",
            margin=float("nan"),
        ),  # fmt: skip
        _row("mer", "slope", 2.0, "conventional", "pid", 1.0, 0.20, drive=20.0, slide=4.0),
        _row(
            "mer",
            "slope",
            0.5,
            "slip",
            "pid",
            1.0,
            0.50,
            drive=16.0,
            slide=0.5,
            margin=0.1,
            verdict="marginal",
        ),  # fmt: skip
        _row("mer", "slope", 0.5, "conventional", "pid", 1.0, 0.06),
    ]
    text = bench.summary_tables(rows)
    per_controller, per_case, versus, counts, open_problems = text.split("\n\n")
    lines = set(_cells(per_controller))
    # slip pid: cases 0.30, 0.90, 0.50 -> median 0.500; completed 2 of 3; energies of the two
    assert ("mer", "slip", "pid", "3", "0.67", "0.500", "14.0", "1.25") in lines
    assert ("mer", "slip", "linear_feedforward", "2", "0.50", "0.450", "11.0", "1.00") in lines
    assert ("mer", "conventional", "pid", "3", "0.67", "0.060", "15.0", "2.50") in lines
    assert ("mer", "slip", "mppi (privileged)", "1", "1.00", "0.020", "10.0", "1.00") in lines
    cases = {(c[1], c[2]): c for c in _cells(per_case)}
    circle = cases[("circle", "1")]
    assert circle[3] == "feasible (0.50)"
    assert circle[4] == "linear_feedforward: 0.100 m, 11.0, 1.00"  # mppi's 0.02 kept apart
    assert circle[5] == "mppi: 0.020 m, 10.0, 1.00"
    assert circle[7] == "none completed" and circle[8] == "mppi: 0.040 m, 10.0, 1.00"
    assert cases[("slope", "2")][3] == "infeasible" and cases[("slope", "2")][4] == "none completed"
    assert cases[("slope", "2")][7] == "pid: 0.200 m, 20.0, 4.00"
    assert cases[("slope", "0.5")][3] == "marginal (0.10)"
    # best conventional vs best slip only where both modes are feasible: the circle
    assert _cells(versus) == [("mer", "circle", "1", "linear_feedforward: 0.100", "none", "-")]
    # verdict counts: followed = completed with RMS e <= 0.10 m
    assert set(_cells(counts)) == {
        ("mer", "conventional", "feasible", "3", "1", "1"),  # slope 0.5 by pid (0.06)
        ("mer", "slip", "feasible", "1", "1", "1"),  # circle: linear_feedforward at 0.100
        ("mer", "slip", "infeasible", "1", "0", "0"),
        ("mer", "slip", "marginal", "1", "0", "0"),
    }
    # the open problems: feasible cases no non-privileged controller follows: conventional
    # on the circle (pid did not complete; mppi's does not count) and on the slope at 2 m/s
    assert {(c[1], c[2], c[3]) for c in _cells(open_problems)} == {
        ("circle", "1", "conventional"),
        ("slope", "2", "conventional"),
    }
    table = reporting.results_table([dict(r) for r in rows[:2]])
    assert table.splitlines()[0].startswith("| vehicle | scenario | V (m/s) | steering |")
    assert "0.300 ± 0.010" in table and "0.100 ± 0.010" in table


def test_report_page_is_written_from_the_csv(tmp_path):
    # the results page is generated from results.csv: each summary section under its
    # heading, the command named; --report without --summary-from is refused
    from agents.evaluation import write_csv

    rows = [
        _row("mer", "circle", 1.0, "slip", "pid", 1.0, 0.30),
        _row("mer", "circle", 1.0, "conventional", "pid", 1.0, 0.05),
    ]
    write_csv(tmp_path / "results.csv", rows)
    (tmp_path / "results.command.txt").write_text("python -m benchmarks.steering --quick\n")
    page = tmp_path / "page.md"
    assert bench.main(["--summary-from", str(tmp_path / "results.csv"), "--report", str(page)]) == 0
    text = page.read_text()
    assert f"--summary-from {tmp_path / 'results.csv'} --report {page}" in text
    assert "(made by `python -m benchmarks.steering --quick`)" in text  # the run's command
    for block in bench.summary_tables(reporting.read_csv(tmp_path / "results.csv")).split("\n\n"):
        assert block in text
    assert text.count("\n## ") == len(reporting.SECTIONS) + 1
    out = subprocess.run(
        [sys.executable, "-m", "benchmarks.steering", "--report", str(page)],
        cwd=ROOT, capture_output=True, text=True,
    )  # fmt: skip
    assert out.returncode == 2 and "--summary-from" in out.stderr


def test_verdict_file_and_kinematic_section_come_from_the_saved_csvs(tmp_path):
    # --verdict writes the verdict section of the summary alone (the README's table), the
    # same block as the report's; a kinematic_prediction.csv beside the results adds its
    # table to the report, one row per experiment; --verdict alone needs --summary-from
    from agents.evaluation import write_csv

    rows = [
        _row("mer", "circle", 1.0, "slip", "pid", 1.0, 0.30),
        _row("mer", "circle", 1.0, "conventional", "pid", 1.0, 0.05),
    ]
    write_csv(tmp_path / "results.csv", rows)
    kinematic = [
        {"vehicle": "mer", "slope_deg": 0.0, "speed": v, "deviation_after_10m": 0.01 * v}
        for v in (0.5, 1.0, 2.0)
    ]
    write_csv(tmp_path / "kinematic_prediction.csv", kinematic)
    page, verdict = tmp_path / "page.md", tmp_path / "verdict.md"
    args = ["--summary-from", str(tmp_path / "results.csv"), "--report", str(page)]
    assert bench.main([*args, "--verdict", str(verdict)]) == 0
    blocks = bench.summary_tables(reporting.read_csv(tmp_path / "results.csv")).split("\n\n")
    assert verdict.read_text() == blocks[bench.VERDICT_SECTION] + "\n"
    assert blocks[bench.VERDICT_SECTION].startswith("| vehicle | steering | certificate |")
    text = page.read_text()
    assert "## The kinematic prediction" in text and "| mer | 0 | 2 | 0.02 |" in text
    assert f"--verdict {verdict}" in text
    missing = tmp_path / "missing" / "v.md"
    for bad, message in (
        (["--verdict", str(verdict)], "--verdict needs --summary-from CSV"),
        (["--summary-from", str(tmp_path / "results.csv"), "--verdict", str(missing)],
         f"--verdict {missing}: its folder does not exist"),
    ):  # fmt: skip
        out = subprocess.run(
            [sys.executable, "-m", "benchmarks.steering", *bad],
            cwd=ROOT, capture_output=True, text=True,
        )  # fmt: skip
        # one line naming the argument and what is wrong with it, before any work
        assert out.returncode == 2
        assert out.stderr.strip().splitlines() == [f"rover-bench: error: {message}"]
        assert not missing.parent.exists()


@pytest.mark.slow  # over 30 s: make test-slow
def test_mppi_step_time_is_measured_on_the_rollouts():
    from benchmarks import throughput

    out = throughput.mppi_step_time(1, samples=8, horizon=4)
    assert out["step_s"] > 0
    assert out["rover_steps_per_s"] == pytest.approx(8 * 4 / out["step_s"])


def test_cases_run_in_processes_give_the_serial_rows():
    short = bench.Scenario("short", {"task": "straight", "path_length": 6.0}, 20.0)
    turn = bench.Scenario("bend", {"task": "circle", "radius": 5.0}, 5.0)
    grid = [("mer", short, 1.0), ("lrv", turn, 1.0), ("mer", turn, 2.0)]
    mppi = {"samples": 8, "horizon": 4}
    serial, _ = bench.run_benchmark(grid, progress=lambda _: None, record=False, mppi=mppi)
    spread, _ = bench.run_benchmark(grid, progress=lambda _: None, record=False, mppi=mppi, jobs=2)
    assert len(spread) == len(serial) > 0

    def same(a, b):  # NaN (an energy per metre without progress) equals NaN here
        return a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b))

    for got, want in zip(spread, serial, strict=True):  # every metric, bit for bit, in order
        assert got.keys() == want.keys() and all(same(got[k], want[k]) for k in got), got
    with pytest.raises(ValueError, match="jobs"):
        bench.run_benchmark(grid, jobs=0)


def test_path_plots_have_one_panel_row_per_steering_mode(tmp_path):
    """A case's plot gives each steering mode its own row of panels (paths, errors), so the
    controllers of one mode are not drawn over the other's: a case with both modes is twice
    as tall as a case with one; each controller keeps one colour in every panel."""
    import matplotlib.image as mpimg

    from benchmarks.steering.reporting import plot_style, plots

    def trace(mode, controller, scenario):
        t = np.linspace(0.0, 2.0, 21)
        states = np.zeros((21, 6))
        states[:, 0] = t
        return {"vehicle": "mer", "scenario": scenario, "speed": 1.0, "mode": mode,
                "controller": controller, "states": states, "cross_track": np.zeros(20),
                "time": t, "path_x": t, "path_y": 0.0 * t}  # fmt: skip

    traces = [trace("slip", "lqr", "both"), trace("conventional", "lqr", "both"),
              trace("slip", "pid", "one")]  # fmt: skip
    rows = [{"mode": "slip", "controller": "lqr", "drive_energy_per_m": 1.0,
             "sliding_energy_per_m": 0.1}]  # fmt: skip
    written = plots(tmp_path, rows, traces)
    both = mpimg.imread(tmp_path / "paths_mer_both_1.png")
    one = mpimg.imread(tmp_path / "paths_mer_one_1.png")
    assert both.shape[0] == 2 * one.shape[0] and both.shape[1] == one.shape[1]
    assert len(written) == 3
    assert plot_style("lqr") != plot_style("pid")
    assert plot_style("lqr") == plot_style("lqr")


def test_terrains_get_their_own_rows_in_the_summary_and_a_plot(tmp_path):
    # the same case on two terrains: the summary keeps them apart by the vehicle's label,
    # a row without a terrain column is firm ground, and the plot pairs the modes per case
    firm = [
        _row("mer", "circle", 1.0, "slip", "lqr", 1.0, 0.02, drive=10.0),
        _row("mer", "circle", 1.0, "conventional", "lqr", 1.0, 0.01, drive=8.0),
    ]
    firm = [{k: v for k, v in r.items() if k != "terrain"} for r in firm]
    soft = [dict(r, terrain="lunar_nominal", rms_cross_track=r["rms_cross_track"] * 3,
                 drive_energy_per_m=r["drive_energy_per_m"] * 4) for r in firm]  # fmt: skip
    text = bench.summary_tables(firm + soft)
    per_controller = set(_cells(text.split("\n\n")[0]))
    assert ("mer", "slip", "lqr", "1", "1.00", "0.020", "10.0", "1.00") in per_controller
    assert ("mer on lunar_nominal", "slip", "lqr", "1", "1.00", "0.060", "40.0", "1.00") in (
        per_controller
    )
    best = reporting.best_per_case(firm + soft)
    assert best[("lunar_nominal", "mer", "circle", 1.0, "conventional")]["rms_cross_track"] == (
        pytest.approx(0.03)
    )
    assert best[("firm", "mer", "circle", 1.0, "slip")]["drive_energy_per_m"] == 10.0
    path = reporting.terrain_plot(tmp_path / "terrains.png", firm + soft)
    assert path.is_file() and path.stat().st_size > 10_000
    from agents.evaluation import write_csv

    write_csv(tmp_path / "firm.csv", firm)  # a firm run's CSV (no terrain column) and a soil run's
    write_csv(tmp_path / "soft.csv", soft)
    both = f"{tmp_path / 'firm.csv'},{tmp_path / 'soft.csv'}"
    out = subprocess.run(
        [sys.executable, "-m", "benchmarks.steering", "--summary-from", both],
        cwd=ROOT, capture_output=True, text=True,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert (
        "| mer on lunar_nominal | slip | lqr |" in out.stdout
        and "| mer | slip | lqr |" in out.stdout
    )
    out = subprocess.run(
        [sys.executable, "-m", "benchmarks.steering", "--summary-from", both,
         "--terrain-plot", str(tmp_path / "again.png"), "--verdict", str(tmp_path / "v.md")],
        cwd=ROOT, capture_output=True, text=True,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "again.png").is_file()
    verdicts = set(_cells((tmp_path / "v.md").read_text()))
    assert ("mer", "slip", "feasible", "1", "1", "0") in verdicts
    assert ("mer on lunar_nominal", "slip", "feasible", "1", "1", "0") in verdicts


def test_a_case_on_soil_names_its_terrain_and_certifies_on_it():
    short = bench.Scenario("short", {"task": "straight", "path_length": 6.0}, 20.0)
    rows, _ = bench.run_benchmark([("mer", short, 1.0)], progress=lambda _: None, record=False,
                                  mppi=None, terrain="mars_meridiani")  # fmt: skip
    assert rows and all(r["terrain"] == "mars_meridiani" for r in rows)
    assert all(r["peak_sinkage"] > 0.0 for r in rows)
    firm, _ = bench.run_benchmark([("mer", short, 1.0)], progress=lambda _: None, record=False,
                                  mppi=None)  # fmt: skip
    assert all(r["terrain"] == "firm" and r["peak_sinkage"] == 0.0 for r in firm)
    # the soil's straight run needs its towing command: more drive energy per metre
    by = {(r["mode"], r["controller"]): r for r in firm}
    for r in rows:
        assert r["drive_energy_per_m"] > by[(r["mode"], r["controller"])]["drive_energy_per_m"]


def test_the_peak_memory_is_the_child_s_own_not_its_parent_s():
    # ru_maxrss keeps the forking parent's peak across the exec: a parent holding 600 MB
    # made every child read at least that; the child's own high-water mark does not
    from benchmarks import throughput

    held = np.ones(75_000_000)  # 600 MB, touched
    assert held.sum() == 75_000_000
    assert throughput.peak_memory({}, n=64) < 500 * 2**20
