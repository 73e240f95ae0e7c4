"""The trained agents shipped in the package (agents.load_pretrained)."""

import gymnasium as gym
import pytest
import yaml

import rover_gym
from agents import load_pretrained
from agents.evaluation import run_episode
from agents.pretrained import PRETRAINED_VEHICLES, available, pretrained_path

CASES = [(env_id, vehicle) for env_id in rover_gym.ENV_IDS for vehicle in PRETRAINED_VEHICLES]


def test_an_agent_ships_for_every_id_and_preset():
    assert available() == CASES


@pytest.mark.parametrize("env_id, vehicle", CASES)
def test_each_shipped_agent_loads_and_completes_a_training_path(env_id, vehicle):
    policy = load_pretrained(env_id, vehicle=vehicle)
    folder = pretrained_path(env_id, vehicle)
    config = yaml.safe_load((folder / "config.yml").read_text())
    # trained on its own preset and id, with the command written beside it
    assert config["env"] == env_id and config["env_kwargs"]["vehicle"] == vehicle
    assert policy.env_kwargs["vehicle"] == vehicle
    assert policy.retrain_command.startswith(f"python train.py --env {env_id} ")
    assert f'"vehicle": "{vehicle}"' in policy.retrain_command
    # small files: an MLP of this size with its optimiser state is well under 1 MB
    assert sum(f.stat().st_size for f in folder.iterdir()) < 1_000_000
    # the first training path (train.py evaluates on seeds seed, seed + 1, ...; seed 0), at
    # 1 m/s where the agent was trained on a range of speeds (at the range's slowest a 60 m
    # path takes longer than the 1000 steps of an episode)
    env = gym.make(env_id, **policy.env_kwargs)
    options = {"target_speed": 1.0} if "target_speed_range" in policy.env_kwargs else None
    ep = run_episode(env, policy, seed=config["seed"], options=options)
    assert ep["success"], (env_id, vehicle, ep["rms_cross_track"])


def test_bad_requests_name_the_problem():
    with pytest.raises(ValueError, match="ids"):
        load_pretrained("CartPole-v1")
    with pytest.raises(ValueError, match="presets"):
        load_pretrained("SlipSteerRover-v0", vehicle="curiosity")


def test_the_benchmark_runs_the_shipped_agents_of_the_cases_preset():
    from benchmarks import steering as bench

    short = bench.Scenario("short", {"task": "straight", "path_length": 10.0}, 20.0)
    rows, _ = bench.run_benchmark(
        [("lrv", short, 1.0)], progress=lambda _: None, record=False, mppi=None,
        pretrained=True,
    )  # fmt: skip
    agents = [r for r in rows if r["controller"] == "pretrained"]
    assert {r["mode"] for r in agents} == {"slip", "conventional"}
    assert all(not r["privileged"] and r["completed"] == 1.0 for r in agents)
    none, _ = bench.run_benchmark(
        [("lrv", short, 1.0)], progress=lambda _: None, record=False, mppi=None
    )
    assert "pretrained" not in {r["controller"] for r in none}
