"""rover_gym: conventional and slip steering of multi-wheel planetary rovers.

Physics of G. Genta, "Conventional and slip steering for multi-wheel planetary rovers"
(Acc. Sc. Torino, Memorie Sc. Fis. 34, 2010), with the signs of MODEL.md:

- :mod:`rover_gym.vehicles`: parameters and the paper's presets (MER, LRV)
- :mod:`rover_gym.tires`: tire laws (section 5.1)
- :mod:`rover_gym.steering`: Ackermann, minimum-radius and slip-steering laws (eqs. 6, 34, 44)
- :mod:`rover_gym.dynamics`: non-steady equations of motion (eq. 27)
- :mod:`rover_gym.kinematics`: the non-holonomic model (eqs. 5, 15, 17-20)
- :mod:`rover_gym.linear`: linearized model and gains (eqs. 31, 32, 39, 40, 49)
- :mod:`rover_gym.steady_state`: Newton steady-state solvers (sections 3.3, 3.4, 4.2)

Importing the package is cheap: submodules load on first use.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

_SUBMODULES = (
    "vehicles",
    "tires",
    "steering",
    "dynamics",
    "kinematics",
    "linear",
    "steady_state",
)

__all__ = list(_SUBMODULES) + ["__version__"]


def __getattr__(name: str):
    if name in _SUBMODULES:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
