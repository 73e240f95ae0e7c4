"""Batched rollouts from full states (rover_gym.envs.rollout) and the MPPI controller on them.

The reference of a rollout is the env itself: a sequence of actions stepped by the env from
the same state gives the same trajectory, rewards and episode ends, bit for bit.
"""

import gymnasium as gym
import numpy as np
import pytest
from routes import hold_state

import rover_gym  # noqa: F401  (registers the ids)
from agents import make_controller
from agents.controllers import MPPIController
from agents.evaluation import run_episode
from rover_gym.envs.rollout import Rollouts


def _env(env_id="SlipSteerRover-v0", **kwargs):
    kwargs.setdefault("task", "random")
    return gym.make(env_id, max_episode_steps=400, **kwargs)


@pytest.mark.parametrize(
    "env_id, kwargs",
    [
        ("SlipSteerRover-v0", {"randomize": True, "slope_deg": 8.0}),
        ("ConventionalSteerRover-v0", {"steer_mode": "two_angle", "max_steer_rate": 0.5}),
    ],
)
def test_a_rollout_is_the_env_stepped_with_the_same_actions(env_id, kwargs):
    env = _env(env_id, **kwargs)
    env.reset(seed=5)
    rng = np.random.default_rng(1)
    for _ in range(7):  # a state in mid-episode: slips, previous action, path index set
        env.step(rng.uniform(-1, 1, env.action_space.shape))
    rollouts = Rollouts(env, 4)
    actions = rng.uniform(-1, 1, (4, 25, env.action_space.shape[0]))
    rollouts.load(env.unwrapped.core)
    result = rollouts.run(actions, states=True)
    for k in (0, 3):  # replay two of the sequences on twins holding the env's full state
        twin = _env(env_id, **kwargs)
        twin.reset(seed=5)
        hold_state(twin.unwrapped.core, env.unwrapped.core)
        for t in range(actions.shape[1]):
            _, reward, terminated, _, info = twin.step(actions[k, t])
            np.testing.assert_array_equal(result.states[k, t], info["state"])
            assert result.reward[k, t] == reward
            assert result.cross_track[k, t] == info["cross_track"]
            assert result.progress[k, t] == info["progress"]
            if terminated:
                assert result.terminated[k, t]
                break
            assert not result.terminated[k, t]


def test_rollouts_leave_the_source_alone_and_load_a_new_path():
    env = _env()
    env.reset(seed=1)
    core = env.unwrapped.core
    before = (core.y.copy(), core.steps.copy(), core.progress.copy())
    rollouts = Rollouts(env, 3)
    rollouts.load(core)
    rollouts.run(np.zeros((3, 5, 2)))
    np.testing.assert_array_equal(core.y, before[0])
    np.testing.assert_array_equal(core.steps, before[1])
    np.testing.assert_array_equal(core.progress, before[2])
    first = rollouts.core.paths.x.copy()
    env.reset(seed=2)  # another random path: loading follows it
    rollouts.load(core)
    assert not np.array_equal(rollouts.core.paths.x, first)
    np.testing.assert_array_equal(rollouts.core.paths.x[2, : core.paths.n_points[0]],
                                  core.paths.x[0, : core.paths.n_points[0]])  # fmt: skip


def test_a_rollout_with_feedback_is_the_env_stepped_with_that_feedback():
    # the feedback law applied by hand on a twin: a_t = clip(seq_t - G [e, e_psi]) with the
    # errors before the step (the loaded state's first, then each step's info); with zero
    # gains the rollout is the one without feedback, bit for bit. K = 37 rollouts make two
    # blocks of the compiled rollout (32 and 5 rovers, in parallel threads): a row of each
    # is replayed
    env = _env(slope_deg=10.0)
    env.reset(seed=2)
    rng = np.random.default_rng(4)
    for _ in range(5):
        env.step(rng.uniform(-1, 1, 2))
    core = env.unwrapped.core
    k = 37
    actions = rng.uniform(-0.5, 0.5, (k, 20, 2))
    gains = np.array([[0.0, 0.0], [8.0, 20.0]])
    errors = np.array(core.path_errors(0))
    rollouts = Rollouts(env, k)
    rollouts.load(core)
    plain = rollouts.run(actions)
    rollouts.load(core)
    zero = rollouts.run(actions, feedback=(np.zeros((2, 2)), errors))
    np.testing.assert_array_equal(zero.cross_track, plain.cross_track)
    np.testing.assert_array_equal(zero.actions, actions)
    rollouts.load(core)
    closed = rollouts.run(actions, feedback=(gains, errors))
    assert not np.array_equal(closed.cross_track, plain.cross_track)
    for row in (1, k - 1):
        twin = _env(slope_deg=10.0)
        twin.reset(seed=2)
        hold_state(twin.unwrapped.core, core)
        e = errors
        for t in range(actions.shape[1]):
            applied = np.clip(actions[row, t] - gains @ e, -1.0, 1.0)
            np.testing.assert_array_equal(closed.actions[row, t], applied)
            _, _, terminated, _, info = twin.step(applied)
            assert closed.cross_track[row, t] == info["cross_track"]
            e = np.array([info["cross_track"], info["heading_error"]])
            if terminated:
                break


def test_rollouts_refuse_bad_input():
    env = _env()
    env.reset(seed=0)
    for k in (0, -1, 2.5, True):
        with pytest.raises(ValueError, match="num_rollouts"):
            Rollouts(env, k)
    rollouts = Rollouts(env, 2)
    with pytest.raises(ValueError, match="shape"):
        rollouts.run(np.zeros((3, 4, 2)))
    with pytest.raises(ValueError, match="H >= 1"):
        rollouts.run(np.zeros((2, 0, 2)))
    bad = np.zeros((2, 4, 2))
    bad[1, 2, 0] = np.nan  # the compiled rollout does not look: refused before it runs
    with pytest.raises(ValueError, match=r"finite, got nan at index \(1, 2, 0\)"):
        rollouts.run(bad)
    with pytest.raises(ValueError, match="row"):
        rollouts.load(env.unwrapped.core, row=1)
    other = _env(target_speed=2.0)
    with pytest.raises(ValueError, match="configuration"):
        rollouts.load(other.unwrapped.core)
    rollouts.load(env.unwrapped.core)
    for feedback in ((np.zeros((2, 3)), np.zeros(2)), (np.zeros((2, 2)), np.array([np.nan, 0]))):
        with pytest.raises(ValueError, match="feedback"):
            rollouts.run(np.zeros((2, 3, 2)), feedback=feedback)


# ---------------------------------------------------------------- mppi


def test_mppi_follows_a_circle_and_is_reproducible():
    env = gym.make("SlipSteerRover-v0", task="circle", radius=20.0, max_episode_steps=150)
    ctrl = make_controller("mppi", env, samples=64, horizon=15)
    assert ctrl.privileged and not make_controller("pid", env).privileged
    first = run_episode(env, ctrl, seed=3, record=True)
    again = run_episode(env, ctrl, seed=3, record=True)
    np.testing.assert_array_equal(first["states"], again["states"])  # seeded, deterministic
    assert first["rms_cross_track"] < 0.1
    assert first["max_cross_track"] < 0.3


@pytest.mark.parametrize("feedback", [False, True])
def test_mppi_lowers_the_cost_of_its_plan(feedback):
    # one iteration moves the plan to the weighted mean of the samples: its rollout costs
    # less than the zero plan it started from (an independent check of the update's sign);
    # with the feedback, both rollouts closed by it
    env = _env(task="circle", radius=5.0)
    env.reset(seed=0)
    ctrl = make_controller("mppi", env, samples=256, horizon=20, seed=0, feedback=feedback)
    zero = np.zeros((1, 20, 2))
    rollouts = Rollouts(env, 1)
    core = env.unwrapped.core
    start = (core.prev_action[0].copy(), float(core.progress[0]), float(core.target_speed[0]))
    closed = (ctrl._feedback_gains(0), np.array(core.path_errors(0))) if feedback else None

    def cost(plan):
        rollouts.load(core)
        result = rollouts.run(plan, feedback=closed)
        return float(ctrl.costs(result, result.actions, *start)[0])

    ctrl.plan_step(0)
    assert cost(ctrl.last_plan[None]) < cost(zero)


def test_mppi_terminal_cost_holds_a_slow_rover_on_its_path():
    # at 0.2 m/s a horizon of 15 steps reaches 0.3 m: without the terminal cost (the
    # cross-track error projected to 1 m ahead) the plan cannot tell drifting off from
    # staying on, and wanders past the benchmark's bar of 0.10 m RMS; with it, it holds
    # the 5 m circle within the bar
    rms = {}
    for terminal in (MPPIController.COST_WEIGHTS["terminal"], 0.0):
        env = gym.make(
            "ConventionalSteerRover-v0", task="circle", radius=5.0, target_speed=0.2,
            max_episode_steps=300,
        )  # fmt: skip
        ctrl = make_controller(
            "mppi", env, samples=64, horizon=15, cost_weights={"terminal": terminal}
        )  # fmt: skip
        rms[terminal] = run_episode(env, ctrl, seed=0)["rms_cross_track"]
    assert rms[MPPIController.COST_WEIGHTS["terminal"]] < 0.10 < rms[0.0]


def test_mppi_terminal_cost_is_off_where_the_horizon_covers_the_lookahead():
    # 1 m/s x 20 steps x 0.1 s = 2 m >= lookahead 1 m: the cost is the running cost alone
    env = _env(task="circle", radius=5.0, target_speed=1.0)
    env.reset(seed=0)
    core = env.unwrapped.core
    start = (core.prev_action[0].copy(), float(core.progress[0]), float(core.target_speed[0]))
    actions = np.random.default_rng(0).uniform(-0.3, 0.3, (8, 20, 2))
    rollouts = Rollouts(env, 8)
    rollouts.load(core)
    result = rollouts.run(actions)
    costs = {}
    for terminal in (8000.0, 0.0):
        ctrl = make_controller(
            "mppi", env, samples=8, horizon=20, cost_weights={"terminal": terminal}
        )
        costs[terminal] = ctrl.costs(result, actions, *start)
    np.testing.assert_array_equal(costs[8000.0], costs[0.0])
    # and short of it (0.2 m/s: 0.4 m of 1 m) it adds to every running rollout's cost
    slow = make_controller("mppi", env, samples=8, horizon=20)
    short = slow.costs(result, actions, start[0], start[1], 0.2)
    running = make_controller("mppi", env, samples=8, horizon=20, cost_weights={"terminal": 0.0})
    base = running.costs(result, actions, start[0], start[1], 0.2)
    assert np.all(short[~result.terminated[:, -1]] > base[~result.terminated[:, -1]])


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"samples": 0}, "samples"),
        ({"samples": 2.5}, "samples"),
        ({"horizon": 0}, "horizon"),
        ({"temperature": 0.0}, "temperature"),
        ({"temperature": -1.0}, "temperature"),
        ({"temperature": float("nan")}, "temperature"),
        ({"noise": 0.0}, "noise"),
        ({"noise": (0.1, 0.2, 0.3)}, "noise|broadcast"),
        ({"seed": 1.5}, "seed"),
        ({"smoothing": 1.0}, "smoothing"),
        ({"smoothing": -0.1}, "smoothing"),
        ({"cost_weights": {"speeed": 1.0}}, "cost_weights"),
        ({"cost_weights": {"speed": -1.0}}, "cost_weights"),
        ({"lookahead": -1.0}, "lookahead"),
        ({"lookahead": float("inf")}, "lookahead"),
    ],
)
def test_mppi_refuses_bad_arguments_naming_them(kwargs, match):
    env = gym.make("SlipSteerRover-v0")
    with pytest.raises(ValueError, match=match):
        make_controller("mppi", env, **kwargs)


def test_mppi_feedback_is_for_slip_steering_and_on_there_by_default():
    slip, steered = gym.make("SlipSteerRover-v0"), gym.make("ConventionalSteerRover-v0")
    assert make_controller("mppi", slip, samples=4, horizon=2).feedback
    assert not make_controller("mppi", steered, samples=4, horizon=2).feedback
    with pytest.raises(ValueError, match="slip steering only"):
        make_controller("mppi", steered, feedback=True)
    with pytest.raises(ValueError, match="feedback"):
        make_controller("mppi", slip, feedback="yes")


def test_mppi_feedback_holds_a_slow_slip_steered_traverse():
    # the buggy's 15 degree traverse at 0.2 m/s: open-loop plans of the 2.5 s horizon let
    # the rover drift off the path (0.46 m RMS in the benchmark), the rollouts closed by the
    # lqr's path-error gains hold it (0.044 m there). Here 25 s of it, K = 64: the error at
    # the end is less than half of the open-loop plans'. Checked failing when the feedback
    # is in the rollouts but not in the action applied (the plan then answers a model the
    # rover does not follow); a reversed gain holds the traverse too (MPPI plans around
    # the loop it knows), so the test is about having the loop, not its sign
    env = gym.make("SlipSteerRover-v0", task="straight", path_length=20.0, slope_deg=15.0,
                   vehicle="lrv", target_speed=0.2)  # fmt: skip
    finals = {}
    for feedback in (True, False):
        ctrl = make_controller("mppi", env, samples=64, horizon=25, feedback=feedback)
        obs, _ = env.reset(seed=0)
        for _ in range(250):
            obs, _, term, trunc, info = env.step(ctrl.predict(obs)[0])
            assert not (term or trunc)
        finals[feedback] = abs(info["cross_track"])
    assert finals[True] < 0.5 * finals[False]


def test_mppi_steps_only_the_env_it_was_built_on():
    env = gym.make("SlipSteerRover-v0")
    ctrl = make_controller("mppi", env, samples=4, horizon=2)
    obs, _ = env.reset(seed=0)
    with pytest.raises(ValueError, match="1 rovers"):
        ctrl.predict(np.stack([obs, obs]))
