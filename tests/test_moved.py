"""The former flat module names still import, as the moved module, with a warning."""

import subprocess
import sys
from pathlib import Path

import pytest

import rover_gym
from rover_gym import _moved


def _run(code: str) -> None:
    # a fresh interpreter: in this one an earlier test may have imported the names already
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr


def test_each_former_name_is_the_moved_module_with_one_deprecation_warning():
    _run(f"""
import importlib, warnings
for former, current in {_moved.MOVED!r}.items():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        old = importlib.import_module(former)
    new = importlib.import_module(current)
    assert old is new, (old, new)
    assert new.__spec__.name == current, new.__spec__
    assert [w.category for w in caught] == [DeprecationWarning], caught
    assert current in str(caught[0].message)
""")


def test_from_the_package_import_a_former_name_warns_once():
    _run("""
import warnings
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    from rover_gym import steady_state
    from rover_gym import steady_state as again
    from rover_gym.tires import exponential_law
import rover_gym.analysis.steady_state as new
import rover_gym.physics.tires as tires
assert steady_state is new and again is new and exponential_law is tires.exponential_law
assert [w.category for w in caught] == [DeprecationWarning] * 2, [str(w.message) for w in caught]
""")


def test_no_former_name_is_left_as_a_file_of_the_flat_folder():
    root = Path(rover_gym.__file__).parent
    for former, current in _moved.MOVED.items():
        assert not (root / f"{former.rpartition('.')[2]}.py").exists(), former
        where = root.parent / current.replace(".", "/")
        assert where.with_suffix(".py").exists() or (where / "__init__.py").exists(), current


def test_an_unknown_name_is_still_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'not_a_module'"):
        rover_gym.not_a_module  # noqa: B018


def test_the_reward_names_of_tasks_are_the_env_reward_module_s_with_a_warning():
    from rover_gym import tasks
    from rover_gym.envs import reward

    for name in ("REWARD_TERMS", "reward_terms", "reward_terms_one"):
        with pytest.warns(DeprecationWarning, match=f"rover_gym.envs.reward.{name}"):
            assert getattr(tasks, name) is getattr(reward, name)
    with pytest.raises(AttributeError, match="no attribute 'reward'"):
        tasks.reward  # noqa: B018
