"""The controllers by name, in the order of the evaluation tables."""

from __future__ import annotations

from rover_gym.physics.steering import STEERINGS

from .base import Controller
from .breakaway import BreakawayTurn
from .feedforward import LinearFeedforward, PureLinearFeedforward, SteadyStateFeedforward
from .kinematic import KinematicAckermann
from .lqr import LQRController
from .mppi import MPPIController
from .pid import PIDController

# in the order of the evaluation tables
CONTROLLERS = {
    cls.name: cls
    for cls in (
        KinematicAckermann,
        PureLinearFeedforward,
        LinearFeedforward,
        SteadyStateFeedforward,
        PIDController,
        LQRController,
        MPPIController,
        BreakawayTurn,
    )
}


def controllers_for(steering: str, privileged: bool = True, point_turn: bool = False) -> list[str]:
    """The names of the controllers that drive ``steering`` (``"slip"`` or
    ``"conventional"``: their :attr:`Controller.modes`), in :data:`CONTROLLERS` order;
    ``privileged=False`` leaves out those that read the simulator's state (``mppi``);
    ``point_turn=True``: those of the turn on the spot instead of the path followers."""
    if steering not in STEERINGS:
        raise ValueError(f"steering must be 'slip' or 'conventional', got {steering!r}")
    return [
        name
        for name, cls in CONTROLLERS.items()
        if steering in cls.modes
        and (privileged or not cls.privileged)
        and cls.turns_on_the_spot == point_turn
    ]


def make_controller(name: str, env, **kwargs) -> Controller:
    """A controller by name (keys of :data:`CONTROLLERS`) for ``env``."""
    if name not in CONTROLLERS:
        raise ValueError(f"unknown controller {name!r}; controllers are {sorted(CONTROLLERS)}")
    return CONTROLLERS[name](env, **kwargs)
