"""Reference controllers and Stable-Baselines3 agents for the rover_gym environments."""

from .controllers import (
    CONTROLLERS,
    Controller,
    KinematicAckermann,
    LinearFeedforward,
    PIDController,
    PureLinearFeedforward,
    SteadyStateFeedforward,
    controllers_for,
    make_controller,
)
from .pretrained import load_pretrained

__all__ = [
    "CONTROLLERS",
    "Controller",
    "KinematicAckermann",
    "LinearFeedforward",
    "PIDController",
    "PureLinearFeedforward",
    "SteadyStateFeedforward",
    "controllers_for",
    "make_controller",
    "load_pretrained",
]
