"""The turn on the spot from the breakaway force (slip steering, the point_turn task)."""

from __future__ import annotations

import math

import numpy as np

from rover_gym.analysis import steady_state

from .base import Controller


class BreakawayTurn(Controller):
    """A turn on the spot (slip steering, the ``point_turn`` task) from the breakaway force.

    At rest the wheels' lateral friction holds the rover until the differential exceeds the
    breakaway force dF_b (:func:`rover_gym.analysis.steady_state.point_turn_breakaway`, with the
    elliptical interaction when the env has it); a differential below it does not turn the
    rover at all, so a proportional law stalls short of the target. This one commands

        dF_x = -sign(e_psi) min(dF_max, dF_b (1 + margin) + gain |e_psi| dF_max)

    while |e_psi| exceeds ``band`` and nothing inside it (the rover then stops within a
    fraction of a degree: friction brakes the yaw at once), with no drive. It reads the
    heading error from the observation.

    Args:
        margin: the share of dF_b above it the turn starts with.
        gain: the differential (share of dF_max) per radian of heading error.
        band: |e_psi| (rad) inside which the differential is zero (default half the env's
            ``turn_tolerance``).
    """

    name = "breakaway_turn"
    modes = ("slip",)
    turns_on_the_spot = True

    def __init__(self, env, margin: float = 0.05, gain: float = 0.3, band=None, **kwargs):
        super().__init__(env, **kwargs)
        for key, value in (("margin", margin), ("gain", gain)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"{key} must be a non-negative number, got {value!r}")
        band = 0.5 * self.cfg.turn_tolerance if band is None else band
        if not (isinstance(band, (int, float)) and 0 < band < self.cfg.turn_tolerance):
            raise ValueError(f"band must lie in (0, turn_tolerance), got {band!r}")
        self.margin, self.gain, self.band = float(margin), float(gain), float(band)
        self.breakaway = steady_state.point_turn_breakaway(self.vehicle, self.cfg.interaction)

    def _act(self, d, state):
        e = d["heading_error"]
        if abs(e) < self.band:
            return np.zeros(2)
        start = self.breakaway * (1.0 + self.margin) / self.max_differential_force
        return np.array([0.0, -math.copysign(min(1.0, start + self.gain * abs(e)), e)])
