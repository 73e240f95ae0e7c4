"""Gymnasium environments of rover_gym (registered by importing :mod:`rover_gym`)."""

from .rover_env import ConventionalSteerRoverEnv, RoverEnv, SlipSteerRoverEnv

__all__ = ["RoverEnv", "SlipSteerRoverEnv", "ConventionalSteerRoverEnv"]
