"""The package's former flat module names, kept importable with a ``DeprecationWarning``.

``import rover_gym.steady_state``, ``from rover_gym import tires`` and
``from rover_gym.tasks import Path`` give the module at its new place in the layered tree
(the same module object, so a patch through either name patches both). :data:`MOVED` maps
each former name to the current one; the names are removed in a later release.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
import warnings

__all__ = ["MOVED", "install", "resolve"]

MOVED = {
    "rover_gym.vehicles": "rover_gym.physics.vehicles",
    "rover_gym.tires": "rover_gym.physics.tires",
    "rover_gym.drives": "rover_gym.physics.drives",
    "rover_gym.steering": "rover_gym.physics.steering",
    "rover_gym.dynamics": "rover_gym.physics.dynamics",
    "rover_gym.integrators": "rover_gym.physics.integrators",
    "rover_gym.kinematics": "rover_gym.physics.kinematics",
    "rover_gym.linear": "rover_gym.physics.linear",
    "rover_gym.steady_state": "rover_gym.analysis.steady_state",
    "rover_gym.feasibility": "rover_gym.analysis.feasibility",
    "rover_gym.figures": "rover_gym.analysis.figures",
    "rover_gym.render": "rover_gym.envs.render",
}


def resolve(name: str):
    """The module a former name ``name`` now is, imported, after a ``DeprecationWarning``."""
    current = MOVED[name]
    warnings.warn(
        f"{name} is now {current}; the old name will be removed", DeprecationWarning, stacklevel=3
    )
    return importlib.import_module(current)


class _Alias(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Finds a former name and loads it as the module it now is."""

    def find_spec(self, fullname, path=None, target=None):
        if fullname not in MOVED:
            return None
        return importlib.util.spec_from_loader(fullname, self)

    def __init__(self):
        self._specs = {}  # former name -> the moved module's own spec, while it loads

    def create_module(self, spec):
        module = resolve(spec.name)
        self._specs[spec.name] = module.__spec__  # the import system sets the alias's spec
        return module

    def exec_module(self, module):
        # already executed under its current name: give it its own spec back
        module.__spec__ = self._specs.pop(module.__spec__.name)


def install() -> None:
    """Put the finder of former names on ``sys.meta_path`` (once)."""
    if not any(isinstance(finder, _Alias) for finder in sys.meta_path):
        sys.meta_path.append(_Alias())
