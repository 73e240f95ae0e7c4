"""Experiment grids on Ray (``benchmarks.seeds``, ``benchmarks.steering --ray``) on a real
local cluster: a head and a second node started on this machine by ``ray start``.

Independent route: the same tasks run serially, one after another without Ray; the grid's
results must equal them (seeded training with torch on one thread, and seeded episodes)."""

from __future__ import annotations

import math
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

ray = pytest.importorskip("ray", reason="the ray extra: pip install -e '.[ray]'")

from benchmarks import seeds as grid  # noqa: E402
from benchmarks import steering as bench  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
ENV = "SlipSteerRover-v0"


def _ray_cli() -> str:
    return str(Path(sys.executable).parent / "ray")


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """A head node and a second node of one CPU each on this machine, its address; token
    authentication with a token of the test's own. Skipped where a Ray cluster already runs
    here (``ray stop`` at the end would stop it too)."""
    if subprocess.run(["pgrep", "-f", "raylet"], capture_output=True).returncode == 0:
        pytest.skip("a Ray cluster already runs on this machine")
    folder = tmp_path_factory.mktemp("ray")
    token = folder / "token"
    token.write_text(secrets.token_hex(32))
    saved = {k: os.environ.get(k) for k in ("RAY_AUTH_TOKEN_PATH", "RAY_USAGE_STATS_ENABLED")}
    os.environ["RAY_AUTH_TOKEN_PATH"] = str(token)
    os.environ["RAY_USAGE_STATS_ENABLED"] = "0"
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"127.0.0.1:{port}"
    head = [_ray_cli(), "start", "--head", "--port", str(port), "--num-cpus", "1",
            "--include-dashboard", "false", "--disable-usage-stats"]  # fmt: skip
    node = [_ray_cli(), "start", "--address", address, "--num-cpus", "1"]
    try:
        for cmd in (head, node):
            run = subprocess.run(cmd, capture_output=True, text=True, timeout=180, cwd=ROOT)
            assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
        yield address
    finally:
        subprocess.run([_ray_cli(), "stop", "--force"], capture_output=True, timeout=120)
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value


def test_cluster_has_two_nodes(cluster):
    ray.init(address=cluster, log_to_driver=False)
    try:
        alive = [n for n in ray.nodes() if n["Alive"]]
        assert len(alive) == 2 and ray.cluster_resources()["CPU"] == 2
    finally:
        ray.shutdown()


@pytest.mark.slow  # over 30 s: make test-slow
def test_seed_grid_on_the_cluster_equals_the_serial_run(cluster, tmp_path):
    """A 2-seed grid as Ray tasks on the two nodes gives the rows of the same runs made one
    after another without Ray, every metric of the agent and the controllers."""
    jobs = grid.jobs_of([ENV], ["ppo"], [0, 1], tmp_path / "ray", 64, 1, 1)
    results = grid.run_grid(jobs, address=cluster)
    assert [r["seed"] for r in results] == [0, 1] and not any(r["reused"] for r in results)
    assert len({r["node"] for r in results}) == 2  # one CPU per node: both nodes worked
    serial_jobs = grid.jobs_of([ENV], ["ppo"], [0, 1], tmp_path / "serial", 64, 1, 1)
    grid.run_grid(serial_jobs, serial=True)
    got, want = grid.collect(jobs), grid.collect(serial_jobs)
    assert len(got) == len(want) > 2
    assert got == want
    assert {r["policy"] for r in got} >= {"agent", "lqr"}


def test_a_task_whose_worker_is_killed_is_retried(cluster, tmp_path):
    """The worker running a task is killed (SIGKILL, its training with it); Ray runs the task
    again and the grid completes, from another worker."""
    jobs = grid.jobs_of([ENV], ["ppo"], [3], tmp_path / "grid", 20_000, 1, 1)
    pid_file = tmp_path / "pid"
    jobs[0]["pid_file"] = str(pid_file)
    out: dict = {}
    runner = threading.Thread(
        target=lambda: out.update(result=grid.run_grid(jobs, address=cluster, retries=2))
    )
    runner.start()
    deadline = time.monotonic() + 120
    while not pid_file.is_file():
        assert time.monotonic() < deadline and runner.is_alive(), "the task never started"
        time.sleep(0.2)
    first = int(pid_file.read_text())
    time.sleep(1.0)  # into the training
    os.kill(first, signal.SIGKILL)
    runner.join(timeout=600)
    assert not runner.is_alive() and "result" in out
    (result,) = out["result"]
    assert result["pid"] != first and not result["reused"]
    assert (Path(jobs[0]["out"]) / "eval.csv").is_file()


def test_benchmark_cases_on_ray_give_the_serial_rows(cluster):
    short = bench.Scenario("short", {"task": "straight", "path_length": 6.0}, 20.0)
    turn = bench.Scenario("bend", {"task": "circle", "radius": 5.0}, 5.0)
    cases = [("mer", short, 1.0), ("lrv", turn, 1.0)]
    mppi = {"samples": 8, "horizon": 4}
    serial, _ = bench.run_benchmark(cases, progress=lambda _: None, record=False, mppi=mppi)
    spread, _ = bench.run_benchmark(cases, progress=lambda _: None, record=False, mppi=mppi,
                                    ray=True, address=cluster)  # fmt: skip

    def same(a, b):
        return a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b))

    assert len(spread) == len(serial) > 0
    for got, want in zip(spread, serial, strict=True):
        assert got.keys() == want.keys() and all(same(got[k], want[k]) for k in got), got


@pytest.mark.parametrize(
    "args, message",
    [
        (["--address", "127.0.0.1:1"], "cannot be reached"),
        (["--address", "nowhere"], "expected auto or HOST:PORT"),
        (["--seeds", "0,x"], "--seeds"),
        (["--env", "Nope-v0"], "--env"),
        (["--algo", "dqn"], "--algo"),
        (["--serial", "--address", "127.0.0.1:1"], "--serial"),
    ],
)
def test_seeds_bad_input_exits_2_with_one_line(args, message, tmp_path):
    run = subprocess.run(
        [sys.executable, "-m", "benchmarks.seeds", "--out", str(tmp_path / "g"), *args],
        cwd=ROOT, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert run.returncode == 2 and len(run.stderr.strip().splitlines()) == 1, run.stderr
    assert message in run.stderr
    assert not (tmp_path / "g").exists()


def test_ray_address_is_checked_by_the_benchmark_too(tmp_path):
    run = subprocess.run(
        [sys.executable, "-m", "benchmarks.steering", "--ray", "--address", "127.0.0.1:1",
         "--quick", "--out", str(tmp_path / "b")],
        cwd=ROOT, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert run.returncode == 2 and "cannot be reached" in run.stderr
    run = subprocess.run(
        [sys.executable, "-m", "benchmarks.steering", "--address", "auto", "--quick"],
        cwd=ROOT, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert run.returncode == 2 and "--address needs --ray" in run.stderr


def test_the_grid_reuses_finished_runs(tmp_path):
    """The same grid again reuses the runs it finds finished with the same command."""
    jobs = grid.jobs_of([ENV], ["ppo"], [0], tmp_path / "g", 64, 1, 1)
    first = grid.run_grid(jobs, serial=True)
    again = grid.run_grid(jobs, serial=True)
    assert not first[0]["reused"] and again[0]["reused"]
    shutil.rmtree(tmp_path / "g")


def test_missing_ray_names_the_extra(monkeypatch, capsys, tmp_path):
    monkeypatch.setitem(sys.modules, "ray", None)
    with pytest.raises(SystemExit) as exc:
        grid.main(["--seeds", "0", "--out", str(tmp_path / "g")])
    assert exc.value.code == 2
    assert "pip install -e '.[ray]'" in capsys.readouterr().err


def test_a_residual_grid_trains_residual_agents_under_their_own_name(tmp_path):
    # --residual: the task's train.py gets --residual, the run lands in <id>_<algo>+<name>
    # and its rows carry that name as their algo, the agent's and the controllers' alike
    import yaml

    jobs = grid.jobs_of([ENV], ["ppo"], [0], tmp_path / "grid", 64, 1, 1, ("lqr", 0.5))
    assert jobs[0]["out"].endswith(f"{ENV}_ppo+lqr@0.5/s0")
    grid.run_grid(jobs, serial=True)
    config = yaml.safe_load((Path(jobs[0]["out"]) / "config.yml").read_text())
    assert config["residual"] == {"controller": "lqr", "scale": 0.5, "controller_kwargs": {}}
    rows = grid.collect(jobs)
    assert {r["algo"] for r in rows} == {"ppo+lqr@0.5"} and {"agent", "lqr"} <= {
        r["policy"] for r in rows
    }
    with pytest.raises(SystemExit):
        grid.main(["--residual", "kinematic_ackermann", "--serial", "--out", str(tmp_path / "x")])


def test_a_grid_of_another_hyperparameter_file_runs_and_names_its_entries(tmp_path):
    hp = ROOT / "agents" / "hyperparams" / "ppo_terrain.yml"
    jobs = grid.jobs_of(["ConventionalSteerRoverSlope-v0"], ["ppo"], [2], tmp_path, 64, 1, 1,
                        hyperparams=hp)  # fmt: skip
    assert jobs[0]["variant"] == "ppo[ppo_terrain]"
    assert jobs[0]["out"].endswith("ConventionalSteerRoverSlope-v0_ppo[ppo_terrain]/s2")
    cmd = grid._command(*(jobs[0][k] for k in ("env", "algo", "seed", "out", "n_timesteps",
                                                "eval_episodes", "threads", "residual",
                                                "hyperparams")))  # fmt: skip
    assert cmd[cmd.index("--hyperparams") + 1] == str(hp.resolve())
    with pytest.raises(SystemExit):  # a file without the id's entry is refused before any task
        grid.main(["--env", "SlipSteerRover-v0", "--hyperparams", str(hp), "--serial",
                   "--out", str(tmp_path / "x")])  # fmt: skip
