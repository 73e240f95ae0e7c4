"""The user's own paths: ``gym.make(id, path=P)`` and ``reset(options={"path": P})``."""

import math

import gymnasium as gym
import numpy as np
import pytest
from routes import hold_state

import rover_gym
from agents import make_controller
from rover_gym import tasks
from rover_gym.envs.rollout import Rollouts


def _rotate(points, angle, shift):
    c, s = math.cos(angle), math.sin(angle)
    return points @ np.array([[c, s], [-s, c]]) + np.asarray(shift)


def _drive(env, seed, steps=150, controller="lqr"):
    """(cross-track, heading error, states) of an episode under a reference controller."""
    ctrl = make_controller(controller, env)
    obs, info = env.reset(seed=seed)
    rows = [(info["state"].copy(), np.nan, np.nan)]
    for _ in range(steps):
        obs, _, term, trunc, info = env.step(ctrl.predict(obs)[0])
        rows.append((info["state"].copy(), info["cross_track"], info["heading_error"]))
        if term or trunc:
            break
    states = np.array([r[0] for r in rows])
    return np.array([r[1] for r in rows[1:]]), np.array([r[2] for r in rows[1:]]), states


@pytest.mark.parametrize("env_id", ["SlipSteerRover-v0", "ConventionalSteerRover-v0"])
def test_a_moved_path_drives_like_the_named_task(env_id):
    # flat ground has no preferred place or direction: the straight task's path moved to
    # (5, -3) and turned by 2 rad (given as its two end points) must give the same episode
    # (the same seeded start offsets, now along the moved path's normal), with the rover's
    # states moved the same way, to rounding
    angle, shift = 2.0, (5.0, -3.0)
    named = gym.make(env_id, task="straight", path_length=30.0)
    moved = gym.make(env_id, path=_rotate(np.array([[0.0, 0.0], [30.0, 0.0]]), angle, shift))
    e0, p0, s0 = _drive(named, seed=4)
    e1, p1, s1 = _drive(moved, seed=4)
    assert len(e0) == len(e1) > 100
    np.testing.assert_allclose(e1, e0, atol=1e-7)
    np.testing.assert_allclose(p1, p0, atol=1e-7)
    np.testing.assert_allclose(s1[:, :2], _rotate(s0[:, :2], angle, shift), atol=1e-6)
    np.testing.assert_allclose(s1[:, 2], s0[:, 2] + angle, atol=1e-7)
    np.testing.assert_allclose(s1[:, 3:], s0[:, 3:], atol=1e-7)  # body-frame velocities


def test_the_rover_starts_at_the_paths_start_pose():
    waypoints = np.array([[10.0, 5.0], [20.0, 8.0], [30.0, 5.0], [40.0, 0.0]])
    env = gym.make("SlipSteerRover-v0", path=waypoints, initial_offset=(0.0, 0.0, 0.0))
    _, info = env.reset(seed=0)
    path = env.unwrapped.core.paths.path(0)
    np.testing.assert_allclose(info["state"][:2], waypoints[0], atol=1e-12)
    assert info["state"][2] == pytest.approx(path.heading[0])
    # the spline's start heading points at the second waypoint roughly (natural end)
    assert abs(path.heading[0] - math.atan2(3.0, 10.0)) < 0.2
    # with the default offsets: on the left normal of the start, as on the named tasks
    env = gym.make("SlipSteerRover-v0", path=waypoints)
    obs, info = env.reset(seed=0)
    offset = info["state"][:2] - waypoints[0]
    normal = np.array([-math.sin(path.heading[0]), math.cos(path.heading[0])])
    lateral = float(offset @ normal)
    np.testing.assert_allclose(offset, lateral * normal, atol=1e-12)
    assert obs[3] * env.unwrapped.cfg.max_cross_track == pytest.approx(lateral, abs=1e-6)


def test_a_csv_file_an_array_and_a_path_give_the_same_env(tmp_path):
    waypoints = np.array([[0.0, 0.0], [10.0, 2.0], [20.0, 0.0], [30.0, -3.0]])
    csv = tmp_path / "route.csv"
    csv.write_text("x,y\n" + "\n".join(f"{x},{y}" for x, y in waypoints) + "\n")
    path = tasks.from_waypoints(waypoints)
    cfgs = [
        gym.make("ConventionalSteerRover-v0", path=p).unwrapped.cfg
        for p in (waypoints, str(csv), csv, path)
    ]
    assert all(c.task == "path" for c in cfgs)
    for cfg in cfgs[1:]:
        np.testing.assert_array_equal(cfg.path.x, cfgs[0].path.x)
        np.testing.assert_array_equal(cfg.path.curvature, cfgs[0].path.curvature)
    assert cfgs[3].path is path  # a Path is used as it is


def test_a_reset_option_path_lasts_one_episode():
    env = gym.make("SlipSteerRover-v0", task="circle", radius=10.0)
    fresh = gym.make("SlipSteerRover-v0", task="circle", radius=10.0)
    circle = env.unwrapped.core.paths.path(0)
    route = np.array([[0.0, 0.0], [15.0, 4.0], [30.0, 0.0]])
    _, info = env.reset(seed=2, options={"path": route})
    here = env.unwrapped.core.paths.path(0)
    np.testing.assert_array_equal(here.x, tasks.from_waypoints(route).x)
    assert info["path_length"] == pytest.approx(here.length)
    env.step(env.action_space.sample() * 0)
    # the next reset returns to the env's own path: the episode of a fresh env, bit for bit
    obs, info = env.reset(seed=5)
    obs_f, info_f = fresh.reset(seed=5)
    assert env.unwrapped.core.paths.path(0) == circle
    np.testing.assert_array_equal(obs, obs_f)
    for _ in range(20):
        a = np.full(env.action_space.shape, 0.3, np.float32)
        np.testing.assert_array_equal(env.step(a)[0], fresh.step(a)[0])


def test_reset_option_path_on_the_random_task_keeps_its_draws():
    # the random task draws its path and then the start offsets from the episode's RNG:
    # an options path replaces the path but leaves the offset draws as they were
    env = gym.make("SlipSteerRover-v0", task="random")
    _, plain = env.reset(seed=7)
    _, given = env.reset(seed=7, options={"path": np.array([[0.0, 0.0], [40.0, 0.0]])})
    np.testing.assert_array_equal(plain["state"], given["state"])  # both start at the origin
    assert given["path_length"] == pytest.approx(40.0, abs=0.1)


def test_rollouts_on_a_user_path_are_the_env_stepped_on_it():
    """Rollouts loaded from an env on the user's path give, sequence by sequence, what a
    twin env on that path holding the same state gives when stepped with the same actions
    (cross-track error and progress measured on the user's path), and mppi, planning on
    those rollouts, makes progress along it."""
    route = np.array([[0.0, 0.0], [10.0, 3.0], [20.0, 0.0]])
    env = gym.make("SlipSteerRover-v0", path=route, max_episode_steps=400)
    env.reset(seed=0)
    rng = np.random.default_rng(3)
    for _ in range(10):
        env.step(rng.uniform(-1, 1, 2).astype(np.float32))
    rollouts = Rollouts(env, 3)
    rollouts.load(env.unwrapped.core)
    actions = rng.uniform(-1, 1, (3, 15, 2))
    result = rollouts.run(actions, states=True)
    for k in range(3):
        twin = gym.make("SlipSteerRover-v0", path=route, max_episode_steps=400)
        twin.reset(seed=0)
        # the twin's path is its own fit of the same waypoints
        hold_state(twin.unwrapped.core, env.unwrapped.core, paths=False)
        for t in range(actions.shape[1]):
            _, reward, terminated, _, info = twin.step(actions[k, t])
            np.testing.assert_array_equal(result.states[k, t], info["state"])
            assert result.cross_track[k, t] == info["cross_track"]
            assert result.progress[k, t] == info["progress"]
            assert result.reward[k, t] == reward
            if terminated:
                break
    ctrl = make_controller("mppi", env, samples=16, horizon=5)
    obs, info = env.reset(seed=0)
    start = info["progress"] if "progress" in info else 0.0
    for _ in range(30):
        obs, _, _, _, info = env.step(ctrl.predict(obs)[0])
    assert info["progress"] > start + 0.5


def test_the_vector_env_and_the_sb3_adapter_take_a_path():
    route = np.array([[0.0, 0.0], [10.0, 3.0], [20.0, 0.0]])
    for env_id in ("SlipSteerRover-v0", "ConventionalSteerRover-v0"):
        venv = gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point", path=route)
        venv.reset(seed=0)
        core = venv.unwrapped.core if hasattr(venv.unwrapped, "core") else venv.core
        for i in range(3):
            np.testing.assert_array_equal(core.paths.path(i).x, tasks.from_waypoints(route).x)
        venv.reset(seed=0, options={"path": np.array([[0.0, 0.0], [25.0, 0.0]])})
        assert np.allclose(core.paths.length, 25.0, atol=0.1)
        venv.close()
    from rover_gym.envs.sb3 import make_sb3_vec_env

    sb3 = make_sb3_vec_env("SlipSteerRover-v0", 2, seed=0, path=route)
    obs = sb3.reset()
    assert obs.shape == (2, sb3.observation_space.shape[0])
    np.testing.assert_array_equal(sb3.core.paths.path(1).y, tasks.from_waypoints(route).y)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"path": [[0.0, 0.0]]}, "at least 2 waypoints"),
        ({"path": [[0.0, 0.0], [0.0, 0.0], [1.0, 0.0]]}, "same point"),
        ({"path": [[0.0, 0.0], [float("nan"), 1.0]]}, "not finite"),
        ({"path": [[0, 0], [1, 0], [1, 1], [0, 1]]}, "curvature"),
        ({"path": [[0.0, 0.0], [10.0, 0.0]], "task": "circle"}, "leave task out"),
        ({"path": [[0.0, 0.0], [10.0, 0.0]], "radius": 5.0}, "radius"),
        ({"path": [[0.0, 0.0], [10.0, 0.0]], "path_length": 5.0}, "path_length"),
        ({"path": "no/such/route.csv"}, "no such waypoint file"),
        ({"path": {"x": 1}}, "must be a rover_gym.tasks.Path"),
        ({"path": [1.0, 2.0, 3.0]}, r"\(N, 2\)"),
        ({"task": "path"}, "needs path="),
    ],
)
def test_bad_paths_are_refused_naming_the_problem(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make("SlipSteerRover-v0", **kwargs)


def test_a_bad_reset_option_path_leaves_the_env_as_it_was():
    env = gym.make("SlipSteerRover-v0", task="circle", radius=10.0)
    env.reset(seed=0)
    core = env.unwrapped.core
    before = (core.paths.path(0), core.y.copy(), core.table.copy())
    wide = tasks.from_waypoints([[0.0, 0.0], [10.0, 0.0]], spacing=0.2)
    for bad, match in (([[0.0, 0.0], [0.0, 0.0]], "same point"), (wide, "spacing")):
        with pytest.raises(ValueError, match=match):
            env.reset(seed=1, options={"path": bad})
        assert core.paths.path(0) == before[0]
        np.testing.assert_array_equal(core.y, before[1])  # nothing half reset
        np.testing.assert_array_equal(core.table, before[2])


def test_paths_compare_by_value():
    a = tasks.circle(10.0)
    assert a == tasks.circle(10.0) and a != tasks.circle(11.0) and a != "circle"
    assert rover_gym.tasks.as_path(a) is a
