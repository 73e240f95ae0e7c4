"""The kernel's array layouts: the arrays sized by them, the weights in their named slots,
every observation element decoding to the quantity it is named for."""

import gymnasium as gym
import numpy as np
import pytest

import rover_gym  # noqa: F401  (registers the ids)
from rover_gym.envs import layout
from rover_gym.envs.reward import REWARD_TERMS


def test_the_core_sizes_its_arrays_from_the_layouts():
    core = gym.make("SlipSteerRover-v0").unwrapped.core
    assert core.table.shape[1] == len(layout.Rover)
    assert core.cfg_floats.shape == (len(layout.Cfg),)
    assert core.cfg_ints.shape == (len(layout.ICfg),)
    assert core.geom.shape == (len(layout.Geom), core.n_wheels)
    obs, flags, wheel, scalar = core.new_outputs()
    assert flags.shape[0] == len(layout.Flag) and wheel.shape[0] == len(layout.WheelOut)
    assert scalar.shape[0] == len(layout.ScalarOut)
    # each reward weight sits in its own configuration column
    weights = core.cfg.reward_weights
    np.testing.assert_array_equal(
        core.cfg_floats[list(layout.REWARD_COLUMNS)], [weights[t] for t in REWARD_TERMS]
    )


def _physical(env, info):
    """The observation's quantities by name, from the info and the state (not the layout)."""
    core, cfg = env.core, env.cfg
    _, _, psi, u, v, r = info["state"]
    slope = info["slope"]
    out = {
        "u": u,
        "v": v,
        "r": r,
        "cross_track": info["cross_track"],
        "heading_error": info["heading_error"],
        "speed_error": info["speed"] - env.target_speed,
        "gravity_x": -np.sin(slope) * np.sin(psi),
        "gravity_y": -np.sin(slope) * np.cos(psi),
    }
    kappa = rover_gym.tasks.curvature_ahead(core.paths, np.array([info["progress"]]), cfg.lookahead)
    for d, k in zip(cfg.lookahead, kappa[0], strict=True):
        out[f"curvature_{d:g}m"] = k
    for name, a in zip(env.action_layout.names, core.prev_action[0], strict=True):
        out[f"prev_{name}"] = a
    if cfg.steering == "conventional":
        out["delta_front"], out["delta_rear"] = core.control_angles[0]
    if cfg.target_speed_range is not None:
        out["target_speed"] = env.target_speed
    return out


@pytest.mark.parametrize(
    "env_id, kwargs",
    [
        ("SlipSteerRoverSlope-v0", {"lookahead": (0.5, 3.0, 7.0), "max_cross_track": 1.7}),
        ("ConventionalSteerRoverSlope-v0", {"steer_mode": "two_angle", "max_steer_angle": 0.5}),
        ("ConventionalSteerRover-v0", {"target_speed_range": (0.4, 1.8), "slope_deg": 6.0}),
    ],
)
def test_every_observation_element_decodes_to_the_quantity_it_is_named_for(env_id, kwargs):
    env = gym.make(env_id, **kwargs).unwrapped
    layout = env.observation_layout
    assert env.observation_names == list(layout.names) and len(set(layout.names)) == layout.size
    env.reset(seed=2)
    rng = np.random.default_rng(1)
    for _ in range(30):
        obs, *_, info = env.step(rng.uniform(-0.6, 0.9, env.action_space.shape).astype(np.float32))
        decoded = layout.decode(obs, env.cfg.target_speed)
        expected = _physical(env, info)
        assert set(expected) == set(layout.names)
        for name, value in expected.items():
            # float32 resolution of the scaled value, in the element's units
            element = layout.elements[layout.index(name)]
            scale = (env.target_speed if element.by_speed else element.divisor) / element.factor
            assert decoded[layout.index(name)] == pytest.approx(value, abs=1e-6 * scale), name


def test_the_spaces_of_every_env_kind_come_from_the_layouts():
    from rover_gym.envs.sb3 import make_sb3_vec_env

    for env_id in rover_gym.ENV_IDS:
        single = gym.make(env_id).unwrapped
        vec = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point")
        sb3 = make_sb3_vec_env(env_id, 2)
        obs_space, act_space = single.observation_layout.space(), single.action_layout.space()
        for env in (single, vec.unwrapped):
            spaces = (
                (env.observation_space, env.action_space)
                if env is single
                else (env.single_observation_space, env.single_action_space)
            )
            assert spaces == (obs_space, act_space)
        assert (sb3.observation_space, sb3.action_space) == (obs_space, act_space)
        assert single.max_drive_force == single.action_layout.scale("drive")


def test_the_steering_mode_of_an_id_comes_from_its_registration():
    from rover_gym.envs.rover_env import steering_of

    modes = {env_id: steering_of(env_id) for env_id in rover_gym.ENV_IDS}
    assert modes == {
        "SlipSteerRover-v0": "slip",
        "SlipSteerRoverSlope-v0": "slip",
        "ConventionalSteerRover-v0": "conventional",
        "ConventionalSteerRoverSlope-v0": "conventional",
    }
    for bad in ("Pendulum-v1", "NoSuchEnv-v0"):
        with pytest.raises(ValueError):
            steering_of(bad)


def test_which_controllers_drive_a_mode_comes_from_their_modes():
    from agents import CONTROLLERS, controllers_for, make_controller

    for mode in ("slip", "conventional"):
        names = controllers_for(mode)
        assert names and all(mode in CONTROLLERS[n].modes for n in names)
        env_id = "SlipSteerRover-v0" if mode == "slip" else "ConventionalSteerRover-v0"
        for name in set(CONTROLLERS) - set(names):
            with pytest.raises(ValueError, match="does not drive|needs the point_turn task"):
                make_controller(name, gym.make(env_id))
    assert "kinematic_ackermann" not in controllers_for("slip")
    for mode in ("slip", "conventional"):  # privileged=False: the mppi bound left out
        fair = controllers_for(mode, privileged=False)
        assert "mppi" in controllers_for(mode) and "mppi" not in fair
        assert fair == [n for n in controllers_for(mode) if not CONTROLLERS[n].privileged]
    with pytest.raises(ValueError, match="steering"):
        controllers_for("tracked")
