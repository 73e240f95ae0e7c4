"""rover_gym: conventional and slip steering of multi-wheel planetary rovers.

Physics of G. Genta, "Conventional and slip steering for multi-wheel planetary rovers"
(Acc. Sc. Torino, Memorie Sc. Fis. 34, 2010), with the signs of docs/model.md:

- :mod:`rover_gym.vehicles`: parameters and the paper's presets (MER, LRV)
- :mod:`rover_gym.tires`: tire laws (section 5.1)
- :mod:`rover_gym.steering`: Ackermann, minimum-radius and slip-steering laws (eqs. 6, 34, 44)
- :mod:`rover_gym.dynamics`: non-steady equations of motion (eq. 27)
- :mod:`rover_gym.kinematics`: the non-holonomic model (eqs. 5, 15, 17-20)
- :mod:`rover_gym.linear`: linearized model and gains (eqs. 31, 32, 39, 40, 49)
- :mod:`rover_gym.steady_state`: Newton steady-state solvers (sections 3.3, 3.4, 4.2)
- :mod:`rover_gym.feasibility`: whether the steady states along a path exist, their friction
  margin and stability (the benchmark's certificate of a case)

Importing the package registers the Gymnasium ids (idempotently) and loads nothing else:
submodules load on first use.

- ``SlipSteerRover-v0``, ``SlipSteerRoverSlope-v0``: slip steering (actions drive, dF_x)
- ``ConventionalSteerRover-v0``, ``ConventionalSteerRoverSlope-v0``: Ackermann steering
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

_SUBMODULES = (
    "vehicles",
    "tasks",
    "integrators",
    "envs",
    "tires",
    "steering",
    "dynamics",
    "kinematics",
    "linear",
    "steady_state",
    "feasibility",
)

__all__ = list(_SUBMODULES) + ["__version__", "ENV_IDS"]


ENV_IDS = (
    "SlipSteerRover-v0",
    "SlipSteerRoverSlope-v0",
    "ConventionalSteerRover-v0",
    "ConventionalSteerRoverSlope-v0",
)
MAX_EPISODE_STEPS = 1000


def _register() -> None:
    from gymnasium.envs.registration import register, registry

    entries = {
        "SlipSteerRover-v0": ("SlipSteerRoverEnv", "make_slip_vector", {}),
        "SlipSteerRoverSlope-v0": ("SlipSteerRoverEnv", "make_slip_vector", {"slope_deg": 10.0}),
        "ConventionalSteerRover-v0": ("ConventionalSteerRoverEnv", "make_conventional_vector", {}),
        "ConventionalSteerRoverSlope-v0": (
            "ConventionalSteerRoverEnv",
            "make_conventional_vector",
            {"slope_deg": 10.0},
        ),
    }
    for env_id, (cls, vec, kwargs) in entries.items():
        if env_id in registry:
            continue
        register(
            id=env_id,
            entry_point=f"rover_gym.envs.rover_env:{cls}",
            vector_entry_point=f"rover_gym.envs.vector:{vec}",
            max_episode_steps=MAX_EPISODE_STEPS,
            kwargs=kwargs,
        )


_register()


def __getattr__(name: str):
    if name in _SUBMODULES:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
