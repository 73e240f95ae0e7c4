"""The Optuna tuning (``python -m benchmarks.tune --n-trials N``): workers sharing one study
count its trials exactly, a killed worker's trial is failed and run again, the named
candidates are queued with their own values, and bad input is refused before any training.

Independent routes: the study's own record (the journal file read back by a fresh Optuna
process) against the trials the workers were asked for; the legacy candidate definitions
(``benchmarks.tune.CANDIDATES``) against what the queued trials train with."""

from __future__ import annotations

import csv
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

optuna = pytest.importorskip("optuna", reason="the tune extra: pip install -e '.[tune]'")

from benchmarks import study as st  # noqa: E402
from benchmarks import tune  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
ENV = "SlipSteerRover-v0"


def _tune(out: Path, *extra, **popen):
    cmd = [sys.executable, "-m", "benchmarks.tune", "--env", ENV, "--algo", "ppo",
           "--out", str(out), "--eval-episodes", "1", *extra]  # fmt: skip
    return subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, **popen)  # fmt: skip


def _load(out: Path, name: str = f"{ENV}_ppo"):
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    return optuna.load_study(study_name=name, storage=st.make_storage(str(out / "study.log")))


def _states(study) -> dict:
    out = {}
    for t in study.get_trials(deepcopy=False):
        out[t.state.name] = out.get(t.state.name, 0) + 1
    return out


@pytest.mark.parametrize("algo", ["ppo", "sac", "td3"])
def test_queued_candidates_train_with_the_candidates_values(algo):
    """Each named candidate, mapped into the search space and back, gives the entry the
    candidate defines (the legacy table): learning rate, network, reward weights, PPO's or
    the off-policy algorithms' own values, the normalisation and the budget."""
    base = tune.tuning_base(algo, ENV)
    budgets = {o["n_timesteps"] for o in tune.CANDIDATES[algo].values() if "n_timesteps" in o}
    budgets = sorted(budgets | {base["n_timesteps"]})
    mapped = 0
    for name, overrides in tune.CANDIDATES[algo].items():
        entry = tune.candidate_params(base, overrides)
        values = st.params_of_entry(entry, algo, budgets)
        if values is None:  # outside the space: must really be outside
            net = entry["policy_kwargs"]["net_arch"]
            assert len(set(net)) > 1 or net[0] not in (64, 128, 256), name
            continue
        mapped += 1
        back = st.entry_from_params(base, values, algo, base["n_timesteps"])
        assert back["n_timesteps"] == entry["n_timesteps"], name
        assert st._learning_rate(back["learning_rate"]) == pytest.approx(
            st._learning_rate(entry["learning_rate"]))  # fmt: skip
        assert back["policy_kwargs"]["net_arch"] == entry["policy_kwargs"]["net_arch"]
        weights = {**st._DEFAULT_WEIGHTS, **entry["env_kwargs"].get("reward_weights", {})}
        for key, value in back["env_kwargs"]["reward_weights"].items():
            assert value == weights[key], (name, key)
        keys = ("n_steps", "batch_size", "n_epochs", "gamma", "gae_lambda", "ent_coef") if (
            algo == "ppo") else ("batch_size", "gamma", "tau")  # fmt: skip
        for key in keys:
            assert back[key] == entry.get(key, st.SB3_DEFAULTS.get(key)), (name, key)
        if algo != "ppo":
            assert back["normalize"] == entry["normalize"], name
        # the task settings of the id (e.g. a target-speed range) are kept
        for key, value in entry["env_kwargs"].items():
            if key != "reward_weights":
                assert back["env_kwargs"][key] == value
    assert mapped == len(tune.CANDIDATES[algo])


@pytest.mark.slow  # over 30 s: make test-slow
def test_two_workers_complete_exactly_n_trials(tmp_path):
    """Two workers started together on one journal file run the study's 4 trials between
    them: 4 complete, none more, each trained once (one run folder each); the same command
    again runs nothing, and with --n-trials 5 it runs the one more."""
    out = tmp_path / "tune"
    args = ("--n-trials", "4", "--n-timesteps", "64", "--no-candidates", "--heartbeat", "1")
    workers = [_tune(out, *args) for _ in range(2)]
    results = [w.communicate(timeout=300) for w in workers]
    for w, (_, stderr) in zip(workers, results, strict=True):
        assert w.returncode == 0, stderr[-2000:]
    study = _load(out)
    assert _states(study) == {"COMPLETE": 4}
    assert sorted(t.number for t in study.trials) == [0, 1, 2, 3]
    ran = [int(s.split("this worker ran ")[1].split(" ")[0]) for s, _ in results]
    assert sum(ran) == 4
    for n in range(4):
        runs = list((out / f"trial_{n:04d}").glob("seed_*/eval.csv"))
        assert len(runs) == 1, n
        # train.py --eval-agent-only: the trial's evaluation holds the agent alone
        assert {row["policy"] for row in csv.DictReader(runs[0].open())} == {"agent"}
    assert (out / "best.yml").is_file() and (out / "trials.csv").is_file()
    again = _tune(out, *args)
    stdout, stderr = again.communicate(timeout=300)
    assert again.returncode == 0 and "this worker ran 0 trial" in stdout, stderr[-2000:]
    more = _tune(out, "--n-trials", "5", *args[2:])
    stdout, stderr = more.communicate(timeout=300)
    assert more.returncode == 0 and "this worker ran 1 trial" in stdout, stderr[-2000:]
    assert _states(_load(out)) == {"COMPLETE": 5}


@pytest.mark.slow  # over 30 s: make test-slow
def test_a_killed_worker_trial_is_failed_and_run_again(tmp_path):
    """Worker A is killed (with its training) in the middle of a trial; worker B marks that
    trial failed once its heartbeat is stale, queues it again and finishes the study: 3
    trials complete, the killed one FAIL with ``stale``, its retry naming it."""
    out = tmp_path / "tune"
    args = ("--n-trials", "3", "--n-timesteps", "40000", "--no-candidates",
            "--heartbeat", "0.5")  # fmt: skip
    a = _tune(out, *args, start_new_session=True)
    deadline = time.monotonic() + 120
    victim = None
    while victim is None:
        assert time.monotonic() < deadline and a.poll() is None, "worker A never started a trial"
        time.sleep(0.5)
        if not (out / "study.log").is_file():
            continue
        try:
            running = _load(out).get_trials(states=(optuna.trial.TrialState.RUNNING,))
        except KeyError:  # the study is being created
            continue
        if running and "heartbeat" in running[0].user_attrs:
            victim = running[0].number
    os.killpg(a.pid, signal.SIGKILL)
    a.communicate()
    b = _tune(out, *args)
    stdout, stderr = b.communicate(timeout=600)
    assert b.returncode == 0, stderr[-2000:]
    study = _load(out)
    trials = study.get_trials()
    assert _states(study) == {"COMPLETE": 3, "FAIL": 1}
    failed = next(t for t in trials if t.state.name == "FAIL")
    assert failed.number == victim and failed.user_attrs.get("stale") is True
    retry = [t for t in trials if t.user_attrs.get("retry_of") == victim]
    assert len(retry) == 1 and retry[0].state.name == "COMPLETE"
    assert f"trial {victim}: no heartbeat" in stdout


def test_a_study_of_another_env_is_refused_before_training(tmp_path):
    out = tmp_path / "tune"
    out.mkdir()
    storage = st.make_storage(str(out / "study.log"))
    meta = {"env": "ConventionalSteerRover-v0", "algo": "ppo", "n_timesteps": 64, "seeds": [0]}
    st.open_study(storage, f"{ENV}_ppo", meta, 1, {}, log=lambda *a: None)
    w = _tune(out, "--n-trials", "1", "--n-timesteps", "64")
    stdout, stderr = w.communicate(timeout=120)
    assert w.returncode == 2 and len(stderr.strip().splitlines()) == 1
    assert "exists with env='ConventionalSteerRover-v0'" in stderr
    assert not list(out.glob("trial_*"))


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--n-trials", "2", "--seeds", "0,a"], "--seeds"),
        (["--n-trials", "2", "--seeds", "1,1"], "--seeds"),
        (["--n-trials", "0"], "--n-trials"),
        (
            ["--n-trials", "1", "--storage", "postgresql://nobody@127.0.0.1:9/none"],
            "cannot open storage",
        ),
        (["--n-trials", "1", "--storage", "/nonexistent/folder/study.log"], "does not exist"),
        (["--storage", "x.log"], "give --n-trials"),
        (["--n-trials", "1", "--candidates", "base_1M"], "--candidates"),
    ],
)
def test_bad_input_exits_2_with_one_line(extra, message, tmp_path):
    w = _tune(tmp_path / "tune", *extra)
    stdout, stderr = w.communicate(timeout=120)
    assert w.returncode == 2, stderr
    assert len(stderr.strip().splitlines()) == 1 and message in stderr, stderr
    assert not list((tmp_path / "tune").glob("trial_*"))


def test_missing_optuna_names_the_extra(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "optuna", None)
    with pytest.raises(SystemExit) as exc:
        tune.main(["--env", ENV, "--n-trials", "1"])
    assert exc.value.code == 2
    assert "pip install -e '.[tune]'" in capsys.readouterr().err


def test_optuna_dashboard_reads_the_journal_file(tmp_path):
    """``optuna-dashboard <storage>`` (the dashboard extra) serves a study of the journal
    file format the tuning writes."""
    pytest.importorskip("optuna_dashboard", reason="the dashboard extra")
    import json
    import urllib.request

    storage = st.make_storage(str(tmp_path / "study.log"))
    meta = {"env": ENV, "algo": "ppo", "n_timesteps": 64, "seeds": [0]}
    st.open_study(storage, "shown", meta, 2, {}, log=lambda *a: None)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    server = subprocess.Popen(
        [str(Path(sys.executable).parent / "optuna-dashboard"), str(tmp_path / "study.log"),
         "--host", "127.0.0.1", "--port", str(port)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/studies") as r:
                    data = json.load(r)
                break
            except OSError:
                assert time.monotonic() < deadline and server.poll() is None
                time.sleep(0.5)
        assert [x["study_name"] for x in data["study_summaries"]] == ["shown"]
    finally:
        server.terminate()
        server.wait(timeout=30)


def _pg_bin() -> Path | None:
    """The server's programs: Debian's versioned folder first, else initdb on the PATH."""
    versions = sorted(Path("/usr/lib/postgresql").glob("*/bin/pg_ctl"))
    if versions:
        return versions[-1].parent
    found = shutil.which("initdb")
    return Path(found).parent if found else None


@pytest.fixture
def postgres(tmp_path):
    """A PostgreSQL server of the test's own: a temporary data directory, localhost only,
    trust authentication, started and stopped here (as the ``postgres`` user when the tests
    run as root, which the server refuses)."""
    pytest.importorskip("psycopg", reason="the postgres extra: pip install -e '.[postgres]'")
    bindir = _pg_bin()
    if bindir is None:
        pytest.skip("no PostgreSQL server: apt-get install postgresql (make setup tries it)")
    import tempfile

    # its own folder under the system's temporary folder: pytest's is private to this user
    data = Path(tempfile.mkdtemp(prefix="rover_gym_pg_")) / "pgdata"
    data.mkdir()
    as_user: list[str] = []
    if os.geteuid() == 0:
        import pwd

        try:
            user = pwd.getpwnam("postgres")
        except KeyError:
            pytest.skip("running as root and there is no postgres user to run the server")
        for path in (data.parent, data):
            os.chown(path, user.pw_uid, user.pw_gid)
        as_user = ["runuser", "-u", "postgres", "--"]
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]

    def run(*cmd):
        done = subprocess.run([*as_user, *cmd], capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]

    run(str(bindir / "initdb"), "-D", str(data), "-U", "postgres", "--auth=trust")
    options = f"-p {port} -c listen_addresses=127.0.0.1 -k {data}"
    run(str(bindir / "pg_ctl"), "-D", str(data), "-o", options, "-l", str(data / "log"),
        "-w", "start")  # fmt: skip
    try:
        run(str(bindir / "createdb"), "-h", "127.0.0.1", "-p", str(port), "-U", "postgres",
            "tuning")  # fmt: skip
        yield f"postgresql://postgres@127.0.0.1:{port}/tuning"
    finally:
        subprocess.run([*as_user, str(bindir / "pg_ctl"), "-D", str(data), "-m", "fast",
                        "-w", "stop"], capture_output=True, timeout=120)  # fmt: skip
        shutil.rmtree(data.parent, ignore_errors=True)


@pytest.mark.slow  # over 30 s: make test-slow
def test_two_workers_on_postgresql(postgres, tmp_path):
    """Two workers on a PostgreSQL storage (the many-machines setup) complete exactly the
    study's 3 trials between them."""
    args = ("--n-trials", "3", "--n-timesteps", "64", "--no-candidates", "--heartbeat", "1",
            "--storage", postgres, "--study-name", "pg")  # fmt: skip
    workers = [_tune(tmp_path / f"w{i}", *args) for i in range(2)]
    for w in workers:
        _, stderr = w.communicate(timeout=300)
        assert w.returncode == 0, stderr[-2000:]
    storage = optuna.storages.RDBStorage(postgres)
    try:
        study = optuna.load_study(study_name="pg", storage=storage)
        assert _states(study) == {"COMPLETE": 3}
        assert sorted(t.number for t in study.trials) == [0, 1, 2]
    finally:  # close its connections: left open they warn in whichever test runs next
        storage.remove_session()
        storage.engine.dispose()
