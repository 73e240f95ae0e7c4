"""The env's reward terms against their documented formulas, away from the defaults.

The defaults hide a weight read from the wrong slot: control_rate = control_dt = 0.1,
heading = speed = 0.5, progress = cross_track = 1.0. Here every weight is distinct, none is
1 or equal to the control period, and the control period, target speed and cross-track
limit are not their defaults. The expected value of each term is its formula (the env
docstring's Rewards section) evaluated on the step's own errors, speed and actions.
"""

import math

import gymnasium as gym
import numpy as np
import pytest

import rover_gym  # noqa: F401  (registers the ids)
from rover_gym.envs.reward import REWARD_TERMS, reward_terms

WEIGHTS = {
    "progress": 0.7,
    "cross_track": 2.3,
    "heading": 0.35,
    "speed": 0.55,
    "control_effort": 0.031,
    "control_rate": 0.27,
}
KWARGS = {
    "reward_weights": WEIGHTS,
    "control_dt": 0.05,
    "substeps": 2,
    "target_speed": 0.8,
    "max_cross_track": 3.5,
    "task": "slalom",
}


def _expected_terms(info, previous_progress, action, previous_action):
    v_ref, dt, limit = KWARGS["target_speed"], KWARGS["control_dt"], KWARGS["max_cross_track"]
    u, v = info["state"][3], info["state"][4]
    rate = (info["progress"] - previous_progress) / (v_ref * dt)
    return {
        "progress": WEIGHTS["progress"] * min(rate, 1.0),
        "cross_track": -WEIGHTS["cross_track"] * (info["cross_track"] / limit) ** 2,
        "heading": -WEIGHTS["heading"] * info["heading_error"] ** 2,
        "speed": -WEIGHTS["speed"] * ((math.hypot(u, v) - v_ref) / v_ref) ** 2,
        "control_effort": -WEIGHTS["control_effort"] * np.mean(action**2),
        "control_rate": -WEIGHTS["control_rate"] * np.mean((action - previous_action) ** 2),
    }


@pytest.mark.parametrize("env_id", ["SlipSteerRover-v0", "ConventionalSteerRoverSlope-v0"])
def test_every_reward_term_follows_its_formula_at_non_default_weights(env_id):
    env = gym.make(env_id, **KWARGS)
    env.reset(seed=4)
    rng = np.random.default_rng(0)
    shape = env.action_space.shape
    previous_action, previous_progress = np.zeros(shape), None
    checked = 0
    for step in range(60):
        # alternating steering and drive beyond the bounds at times: the rate and effort
        # terms are large, the rover stays near the path
        action = rng.uniform(0.05, 0.25, shape) * (-1) ** step
        action[0] = rng.choice([0.3, 0.6, 1.4])
        _, reward, term, trunc, info = env.step(action.astype(np.float32))
        applied = np.clip(action.astype(np.float32).astype(np.float64), -1.0, 1.0)
        terms = info["reward_terms"]
        if previous_progress is not None:
            expected = _expected_terms(info, previous_progress, applied, previous_action)
            for name, value in expected.items():
                assert terms[name] == pytest.approx(value, rel=1e-12, abs=1e-15), name
            checked += 1
        assert reward == pytest.approx(sum(terms.values()), rel=1e-12, abs=1e-15)
        if term or trunc:
            break
        previous_action, previous_progress = applied, info["progress"]
    assert checked >= 50


def test_reward_terms_follow_their_formulas_with_distinct_weights():
    # weights all distinct and none 1: a term that ignores its weight, or reads another's,
    # gives another value; expected values computed by hand from the docstring's formulas
    weights = dict(zip(REWARD_TERMS, (0.7, 2.3, 0.35, 0.55, 0.031, 0.27), strict=True))
    terms = reward_terms(
        weights,
        np.array([0.8, 1.5]),
        np.array([0.5, 0.0]),
        np.array([0.1, -0.2]),
        np.array([0.2, 0.0]),
        np.array([[0.3, -0.4], [1.0, 0.0]]),
        np.array([[0.1, 0.3], [0.0, -2.0]]),
    )
    np.testing.assert_allclose(terms["progress"], [0.7 * 0.8, 0.7])  # capped at 1 per step
    np.testing.assert_allclose(terms["cross_track"], [-2.3 * 0.25, 0.0])
    np.testing.assert_allclose(terms["heading"], [-0.35 * 0.01, -0.35 * 0.04])
    np.testing.assert_allclose(terms["speed"], [-0.55 * 0.04, 0.0])
    np.testing.assert_allclose(terms["control_effort"], [-0.031 * 0.125, -0.031 * 0.5])
    np.testing.assert_allclose(terms["control_rate"], [-0.27 * 0.05, -0.27 * 2.0])
