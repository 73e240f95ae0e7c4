"""The kernel's array layouts: every name is its own row or column of its own array."""

import gymnasium as gym
import numpy as np

import rover_gym  # noqa: F401  (registers the ids)
from rover_gym.envs import layout
from rover_gym.tasks import REWARD_TERMS


def test_every_name_maps_to_a_distinct_index_within_its_array():
    for enum_class in layout.ENUMS:
        values = [int(member) for member in enum_class]
        names = [member.name for member in enum_class]
        # no aliases (an alias is left out of iteration: count the raw name table too)
        assert len(enum_class.__members__) == len(names), enum_class.__name__
        assert values == list(range(len(names))), enum_class.__name__
        assert len(set(names)) == len(names)


def test_layouts_follow_the_public_names():
    weights = [layout.Cfg[f"W_{term.upper()}"] for term in REWARD_TERMS]
    assert list(layout.REWARD_COLUMNS) == weights
    assert [m.name.lower() for m in layout.WheelOut] == list(layout.WHEEL_INFO)
    terms = [layout.ScalarOut[f"TERM_{t.upper()}"] for t in REWARD_TERMS]
    assert [int(t) for t in terms] == list(range(len(REWARD_TERMS)))
    assert layout.ScalarOut.REWARD == len(layout.ScalarOut) - 1


def test_the_core_sizes_its_arrays_from_the_layouts():
    core = gym.make("SlipSteerRover-v0").unwrapped.core
    assert core.table.shape[1] == len(layout.Rover)
    assert core._cfg_f.shape == (len(layout.Cfg),) and core._cfg_i.shape == (len(layout.ICfg),)
    assert core._geom.shape == (len(layout.Geom), core.n_wheels)
    obs, flags, wheel, scalar = core._new_outputs()
    assert flags.shape[0] == len(layout.Flag) and wheel.shape[0] == len(layout.WheelOut)
    assert scalar.shape[0] == len(layout.ScalarOut)
    # each reward weight sits in its own configuration column
    weights = core.cfg.reward_weights
    np.testing.assert_array_equal(
        core._cfg_f[list(layout.REWARD_COLUMNS)], [weights[t] for t in REWARD_TERMS]
    )
