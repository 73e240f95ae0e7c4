"""train.py and the SB3 agents: smoke runs, save/load, resume, determinism, Ctrl-C, CLI."""

import json
import os
import pickle
import signal
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import rover_gym
from agents import sb3_agents

ROOT = Path(__file__).resolve().parents[1]

SMALL = {  # tiny hyperparameters so every algorithm trains within a few hundred steps
    "ppo": {
        "n_envs": 2,
        "policy": "MlpPolicy",
        "normalize": True,
        "n_steps": 64,
        "batch_size": 64,
        "n_epochs": 2,
        "learning_rate": "lin_3e-4",
        "policy_kwargs": {"net_arch": [16, 16], "activation_fn": "tanh"},
        "env_kwargs": {},
    },
    "sac": {
        "n_envs": 2,
        "policy": "MlpPolicy",
        "normalize": True,
        "learning_starts": 50,
        "buffer_size": 2000,
        "batch_size": 32,
        "policy_kwargs": {"net_arch": [16, 16]},
        "env_kwargs": {},
    },
    "td3": {
        "n_envs": 2,
        "policy": "MlpPolicy",
        "normalize": True,
        "learning_starts": 50,
        "buffer_size": 2000,
        "batch_size": 32,
        "noise_type": "normal",
        "noise_std": 0.1,
        "policy_kwargs": {"net_arch": [16, 16]},
        "env_kwargs": {},
    },
}


def _hyperparams(tmp_path, algo):
    path = tmp_path / f"{algo}.yml"
    path.write_text(yaml.safe_dump({env_id: SMALL[algo] for env_id in rover_gym.ENV_IDS}))
    return path


def _train(*args, check=True, timeout=600):
    proc = subprocess.run(
        [sys.executable, "train.py", "--no-progress", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    if check:
        assert proc.returncode == 0, proc.stderr[-3000:]
    return proc


@pytest.mark.parametrize(
    "algo",
    # PPO (the quick start's) in make test; the off-policy two, over 30 s each, in test-slow
    ["ppo", *(pytest.param(algo, marks=pytest.mark.slow) for algo in ("sac", "td3"))],
)
def test_smoke_every_algorithm_on_every_id_saves_and_loads(tmp_path, algo):
    hp = _hyperparams(tmp_path, algo)
    for env_id in rover_gym.ENV_IDS:
        out = tmp_path / f"{algo}_{env_id}"
        _train(
            "--algo",
            algo,
            "--env",
            env_id,
            "--timesteps",
            "256",
            "--hyperparams",
            str(hp),
            "--output",
            str(out),
            "--no-eval",
        )
        for name in (
            "model.zip",
            "model_vecnormalize.pkl",
            "checkpoint.zip",
            "config.yml",
            "command.txt",
            "versions.json",
        ):
            assert (out / name).is_file(), name
        versions = json.loads((out / "versions.json").read_text())
        assert versions["torch_threads"] >= 1 and "stable_baselines3" in versions
        assert versions["code_fingerprint"] == sb3_agents.code_fingerprint()
        agent = sb3_agents.load_agent(out / "model.zip")
        env = gym.make(env_id)
        obs, _ = env.reset(seed=0)
        action, _ = agent.predict(obs)
        assert env.action_space.contains(np.asarray(action, dtype=np.float32))


def test_save_load_round_trip_gives_identical_deterministic_actions(tmp_path):
    params = dict(SMALL["ppo"])
    env = sb3_agents.make_training_env("SlipSteerRover-v0", 2, 0, {}, True)
    model = sb3_agents.make_model("ppo", env, params, seed=0)
    model.learn(256)
    sb3_agents.save_run(model, tmp_path)
    loaded = sb3_agents.load_agent(tmp_path / "model.zip", "ppo")
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(20, env.observation_space.shape[0])).astype(np.float32)
    expected, _ = model.predict(env.normalize_obs(obs), deterministic=True)
    got, _ = loaded.predict(obs)
    np.testing.assert_array_equal(expected, got)
    for a, b in zip(model.policy.parameters(), loaded.model.policy.parameters(), strict=True):
        assert np.array_equal(a.detach().numpy(), b.detach().numpy())


def test_two_seeded_runs_are_identical(tmp_path):
    hp = _hyperparams(tmp_path, "ppo")
    for name in ("a", "b"):
        _train(
            "--timesteps",
            "256",
            "--seed",
            "4",
            "--hyperparams",
            str(hp),
            "--output",
            str(tmp_path / name),
            "--no-eval",
        )
    a = sb3_agents.load_agent(tmp_path / "a" / "model.zip").model
    b = sb3_agents.load_agent(tmp_path / "b" / "model.zip").model
    for pa, pb in zip(a.policy.parameters(), b.policy.parameters(), strict=True):
        assert np.array_equal(pa.detach().numpy(), pb.detach().numpy())


def test_resume_continues_the_step_counter_and_schedule(tmp_path):
    hp = _hyperparams(tmp_path, "ppo")
    out = tmp_path / "run"
    _train("--timesteps", "256", "--hyperparams", str(hp), "--output", str(out), "--no-eval")
    first = sb3_agents.load_agent(out / "checkpoint.zip").model
    assert first.num_timesteps == 256
    with open(out / "checkpoint_vecnormalize.pkl", "rb") as fh:
        count_before = pickle.load(fh).obs_rms.count
    proc = _train("--resume", str(out), "--timesteps", "512", "--no-eval")
    assert "resuming" in proc.stdout
    model = sb3_agents.load_agent(out / "model.zip").model
    assert model.num_timesteps == 512
    # the VecNormalize statistics were restored, not restarted: every one of the 256 new
    # observations adds one to the count the checkpoint saved (a fresh VecNormalize would
    # end near 256, below count_before + 256)
    with open(out / "model_vecnormalize.pkl", "rb") as fh:
        count_after = pickle.load(fh).obs_rms.count
    assert count_before > 256
    assert count_after >= count_before + 256
    # the linear schedule ran to its end over the whole 512 steps, not restarted
    assert model._current_progress_remaining == pytest.approx(1 - 448 / 512, abs=0.2)
    assert model._current_progress_remaining < 0.5
    assert len((out / "command.txt").read_text().splitlines()) == 2


def test_ctrl_c_saves_and_exits_cleanly(tmp_path):
    hp = _hyperparams(tmp_path, "ppo")
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [
            sys.executable,
            "train.py",
            "--no-progress",
            "--timesteps",
            "10000000",
            "--hyperparams",
            str(hp),
            "--output",
            str(out),
            "--no-eval",
            "--checkpoint-every",
            "512",
        ],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # a shell that started this test run in the background may have left SIGINT ignored,
        # which children inherit: give train.py the default disposition (Python's Ctrl-C)
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    # interrupt once training runs (a first checkpoint exists), whatever the start-up took
    # (a fresh clone compiles the env kernel first: tens of seconds on a loaded machine)
    deadline = time.time() + 300
    while not (out / "checkpoint.zip").is_file() and time.time() < deadline:
        time.sleep(0.5)
    time.sleep(2)  # let it train a little more
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr[-2000:]
    assert "interrupted" in stdout and "Traceback" not in stderr
    assert (out / "checkpoint.zip").is_file() and (out / "checkpoint_vecnormalize.pkl").is_file()
    assert not list(out.glob("*.tmp"))  # atomic: no half-written files left
    assert sb3_agents.load_agent(out / "checkpoint.zip").model.num_timesteps > 0


def test_a_first_ctrl_c_ends_training_at_a_step_and_a_second_interrupts_at_once():
    from agents.callbacks import CtrlCStops

    # Python's own handler, installed here: a shell starting this run in the background may
    # have left SIGINT ignored
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        stop = CtrlCStops()
        with stop:
            assert stop._on_step() and not stop.requested
            os.kill(os.getpid(), signal.SIGINT)  # handled before the next line: no exception
            assert stop.requested and not stop._on_step()  # training ends at this step
            with pytest.raises(KeyboardInterrupt):
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(1)  # not reached
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
        with stop:  # a new block starts without the old request
            assert not stop.requested and signal.getsignal(signal.SIGINT) == stop._handle
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored
        # an ignored SIGINT stays ignored (and a program's own handler stays in place)
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        with stop:
            assert signal.getsignal(signal.SIGINT) == signal.SIG_IGN
        assert signal.getsignal(signal.SIGINT) == signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, previous)


def test_eval_only_prints_the_table(tmp_path):
    hp = _hyperparams(tmp_path, "ppo")
    out = tmp_path / "run"
    _train("--timesteps", "128", "--hyperparams", str(hp), "--output", str(out), "--no-eval")
    proc = _train(
        "--eval-only",
        "--model",
        str(out / "model.zip"),
        "--eval-episodes",
        "1",
        "--env-kwargs",
        '{"path_length": 8.0}',
    )
    assert "| paths | policy | completed" in proc.stdout
    assert "agent" in proc.stdout and "pid" in proc.stdout
    assert (out / "eval.csv").is_file() and (out / "eval.md").is_file()


def test_eval_only_evaluates_on_the_env_id_and_algorithm_of_the_model_s_run(tmp_path):
    # a SAC run of the conventional id: --eval-only without --env or --algo evaluates it
    # there, with SAC (it used to take SlipSteerRover-v0, and to treat --algo ppo as unset)
    hp = _hyperparams(tmp_path, "sac")
    out = tmp_path / "conventional"
    _train("--env", "ConventionalSteerRover-v0", "--algo", "sac", "--timesteps", "128",
           "--hyperparams", str(hp), "--output", str(out), "--no-eval")  # fmt: skip
    proc = _train("--eval-only", "--model", str(out / "model.zip"), "--eval-episodes", "1")
    assert "\nConventionalSteerRover-v0" in proc.stdout and "kinematic_ackermann" in proc.stdout
    # an explicit --algo is taken as given: a SAC model loaded as PPO fails to load
    proc = _train("--eval-only", "--model", str(out / "model.zip"), "--algo", "ppo", check=False)
    assert proc.returncode == 2 and "cannot load" in proc.stderr


@pytest.mark.parametrize(
    "args",
    [
        ["--env", "Nope-v0"],
        ["--algo", "dqn"],
        ["--timesteps", "0"],
        ["--n-envs", "-1"],
        ["--env-kwargs", "{not json"],
        ["--env-kwargs", '{"vehicle": "rover9"}'],
        ["--env-kwargs", '{"speed_target": 1}'],
        ["--eval-only"],
        ["--resume", "/nonexistent/run"],
        ["--hyperparams", "/nonexistent.yml"],
        ["--residual", "nope"],
        ["--residual", "kinematic_ackermann"],
        ["--residual", "mppi"],
        ["--residual", "lqr", "--residual-scale", "3"],
        ["--residual-scale", "0.5"],
        ["--residual", "lqr", "--resume", "/nonexistent/run"],
    ],
)
def test_bad_arguments_exit_2_with_one_line(args):
    proc = _train(*args, check=False, timeout=120)
    assert proc.returncode == 2
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("train.py: error:")


def test_hyperparameter_files_cover_every_id_and_parse_safely():
    for algo in sb3_agents.ALGOS:
        for env_id in rover_gym.ENV_IDS:
            params = sb3_agents.load_hyperparams(algo, env_id)
            assert params["n_envs"] >= 1 and isinstance(params["env_kwargs"], dict)
            kwargs = sb3_agents._policy_kwargs(params.get("policy_kwargs"))
            assert "net_arch" in kwargs
    with pytest.raises(ValueError, match="activation_fn"):
        sb3_agents._policy_kwargs({"activation_fn": "__import__('os')"})
    # the sloped ids' entries on generated terrain build their envs
    terrain = sb3_agents.HYPERPARAMS_DIR / "ppo_terrain.yml"
    for env_id in ("SlipSteerRoverSlope-v0", "ConventionalSteerRoverSlope-v0"):
        params = sb3_agents.load_hyperparams("ppo", env_id, terrain)
        env = gym.make(env_id, **params["env_kwargs"])
        cfg = env.unwrapped.cfg
        assert cfg.terrain_profile.mean_slope_range == (0.0, 0.2618)
        # as the benchmark's family: the ground under the rover, no preview
        assert cfg.slope_preview is None
        assert "gravity_x_ahead" not in env.unwrapped.observation_layout.names
    # the residual entry that prices the cross-track error alone builds its env
    tracking = sb3_agents.HYPERPARAMS_DIR / "ppo_residual_tracking.yml"
    params = sb3_agents.load_hyperparams("ppo", "SlipSteerRover-v0", tracking)
    assert params["residual"] == {"controller": "lqr", "scale": 0.25}
    cfg = gym.make("SlipSteerRover-v0", **params["env_kwargs"]).unwrapped.cfg
    zeroed = ("heading", "speed", "control_effort", "control_rate")
    assert all(cfg.reward_weights[t] == 0.0 for t in zeroed)
    assert cfg.reward_weights["cross_track"] == 4.0 and cfg.reward_weights["progress"] == 1.0


def test_benchmark_runs_one_learned_agent_per_steering_mode(tmp_path):
    from benchmarks import steering as bench

    hp = _hyperparams(tmp_path, "ppo")
    models = {}
    for env_id in ("SlipSteerRover-v0", "ConventionalSteerRover-v0"):
        out = tmp_path / env_id
        _train("--env", env_id, "--timesteps", "128", "--hyperparams", str(hp), "--output",
               str(out), "--no-eval")  # fmt: skip
        models[env_id] = str(out / "model.zip")
    grid = [t for t in bench.scenarios(names={"traverse_10deg"}, vehicles=("mer",)) if t[2] == 1.0]
    rows, _ = bench.run_benchmark(
        grid, list(models.values()), progress=lambda m: None, record=False
    )
    agent_modes = {r["mode"] for r in rows if r["controller"] == "agent"}
    assert agent_modes == {"slip", "conventional"}
    with pytest.raises(ValueError, match="one per steering mode"):
        bench.run_benchmark(grid, [models["SlipSteerRover-v0"]] * 2, progress=lambda m: None)
    proc = subprocess.run(
        [sys.executable, "-m", "benchmarks.steering", "--model", models["SlipSteerRover-v0"],
         "--model", models["SlipSteerRover-v0"]],
        cwd=ROOT, capture_output=True, text=True,
    )  # fmt: skip
    assert proc.returncode == 2 and "at most one slip" in proc.stderr


def test_normalize_entry_true_false_or_a_zoo_style_mapping(tmp_path):
    # the mapping form of rl-baselines3-zoo; anything else is refused with the file named
    opts = sb3_agents.normalize_options
    assert opts(True) == {"norm_obs": True, "norm_reward": True} and opts(False) is None
    assert opts({"norm_reward": False}) == {"norm_obs": True, "norm_reward": False}
    assert opts({"norm_obs": False, "norm_reward": False}) is None
    env = sb3_agents.make_training_env("SlipSteerRover-v0", 2, 0, {}, {"norm_reward": False})
    assert env.norm_obs and not env.norm_reward
    env.close()
    for bad in ("{'norm_obs': True}", {"norm_obs": 1}, {"clip_obs": True}):
        with pytest.raises(ValueError, match="normalize"):
            opts(bad)
    hp = tmp_path / "bad.yml"
    hp.write_text(yaml.safe_dump({"SlipSteerRover-v0": {**SMALL["sac"], "normalize": "yes"}}))
    with pytest.raises(ValueError, match="bad.yml: SlipSteerRover-v0: normalize"):
        sb3_agents.load_hyperparams("sac", "SlipSteerRover-v0", hp)
    proc = _train("--algo", "sac", "--hyperparams", str(hp), check=False, timeout=120)
    assert proc.returncode == 2 and proc.stderr.strip().startswith("train.py: error:")


@pytest.mark.skipif(not hasattr(os, "sched_setaffinity"), reason="affinity masks are Linux's")
def test_available_cores_follows_the_affinity_mask():
    # a child pinned to one core (as `taskset -c 0` pins it) must see one core, whatever the
    # machine has: train.py gives torch that many threads
    code = (
        "import os; os.sched_setaffinity(0, {min(os.sched_getaffinity(0))}); "
        "from agents.sb3_agents import available_cores; print(available_cores())"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == "1"


def test_evaluation_uses_the_saved_statistics_and_never_updates_them(tmp_path):
    # the agent rows of --eval-only and of the benchmark are run_episode with the model and
    # the VecNormalize statistics saved beside it, frozen: normalising by hand with the
    # pickled statistics gives the same actions, and evaluating leaves them unchanged
    import csv

    from agents.evaluation import run_episode, summarise
    from agents.training import EVAL_SEED
    from benchmarks import steering as bench

    hp = _hyperparams(tmp_path, "ppo")
    out = tmp_path / "run"
    _train("--timesteps", "256", "--hyperparams", str(hp), "--output", str(out), "--no-eval")
    with open(out / "model_vecnormalize.pkl", "rb") as fh:
        saved = pickle.load(fh)
    agent = sb3_agents.load_agent(out / "model.zip")
    env = gym.make("SlipSteerRover-v0")
    obs, _ = env.reset(seed=EVAL_SEED)
    by_hand = np.clip(
        (obs - saved.obs_rms.mean) / np.sqrt(saved.obs_rms.var + saved.epsilon),
        -saved.clip_obs,
        saved.clip_obs,
    ).astype(np.float32)
    np.testing.assert_array_equal(
        agent.predict(obs)[0], agent.model.predict(by_hand, deterministic=True)[0]
    )
    count = agent.vecnormalize.obs_rms.count
    episodes = [run_episode(env, agent, seed=EVAL_SEED + k) for k in range(2)]
    assert agent.vecnormalize.obs_rms.count == count  # frozen during evaluation
    np.testing.assert_array_equal(agent.vecnormalize.obs_rms.mean, saved.obs_rms.mean)
    expected = summarise(episodes)
    # --eval-only's agent row on the held-out paths
    _train("--eval-only", "--model", str(out / "model.zip"), "--eval-episodes", "2")
    with open(out / "eval.csv", newline="") as fh:
        row = next(
            r
            for r in csv.DictReader(fh)
            if r["policy"] == "agent" and r["group"] == "held-out paths"
        )
    for key in ("rms_cross_track", "max_cross_track", "peak_friction", "completed"):
        assert float(row[key]) == pytest.approx(expected[key], rel=1e-12), key
    # the benchmark's agent row of one case: the same policy over the scenario's seeds, in
    # the env the benchmark builds (its episode length: 1.5 path lengths at the speed + 200)
    grid = [t for t in bench.scenarios(names={"traverse_10deg"}, vehicles=("mer",)) if t[2] == 1.0]
    rows, _ = bench.run_benchmark(
        grid, str(out / "model.zip"), progress=lambda m: None, record=False
    )
    (got,) = [r for r in rows if r["controller"] == "agent"]
    vehicle, scenario, speed = grid[0]
    kwargs = dict(scenario.env_kwargs, vehicle=vehicle, target_speed=speed)
    steps = int(1.5 * scenario.env_kwargs["path_length"] / (speed * 0.1)) + 200
    case_env = gym.make("SlipSteerRover-v0", max_episode_steps=steps, **kwargs)
    case = summarise([run_episode(case_env, agent, seed=s) for s in scenario.seeds])
    for key in ("rms_cross_track", "max_cross_track", "peak_friction", "completed"):
        assert got[key] == pytest.approx(case[key], rel=1e-12), key
    assert agent.vecnormalize.obs_rms.count == count


def test_a_residual_run_saves_its_controller_and_loads_as_a_policy_of_the_plain_env(tmp_path):
    # train.py --residual lqr: the run's config keeps the settings, and load_agent rebuilds
    # the controller: its action on the plain env's observation is the controller's plus
    # the scaled correction the model gives for the observation followed by that action
    from agents import make_controller
    from agents.residual import ResidualPolicy, residual_action

    hp, out = _hyperparams(tmp_path, "ppo"), tmp_path / "residual"
    residual = ("--residual", "lqr", "--residual-scale", "0.4")
    _train("--env", "SlipSteerRover-v0", "--timesteps", "256", "--hyperparams", str(hp),
           "--output", str(out), "--no-eval", *residual)  # fmt: skip
    config = yaml.safe_load((out / "config.yml").read_text())
    assert config["residual"] == {"controller": "lqr", "scale": 0.4, "controller_kwargs": {}}
    agent = sb3_agents.load_agent(out / "model.zip")
    assert isinstance(agent, ResidualPolicy) and agent.settings == config["residual"]
    env = agent.make_env()
    ctrl = make_controller("lqr", env)
    obs, _ = env.reset(seed=4)
    assert agent.observation_size == obs.size == agent.model.observation_space.shape[0] - 2
    agent.reset()
    state, start = None, np.array([True])
    for _ in range(20):
        action, _ = agent.predict(obs, episode_start=start)
        command, state = ctrl.predict(obs, state=state, episode_start=start)
        augmented = agent.vecnormalize.normalize_obs(np.concatenate([obs, command]))
        correction, _ = agent.model.predict(augmented, deterministic=True)
        np.testing.assert_array_equal(action, residual_action(command, correction, 0.4))
        start = np.array([False])
        obs, *_ = env.step(action)
    with pytest.raises(ValueError, match="make_env"):
        agent.predict(np.zeros(obs.size + 1, np.float32))
