"""Pure pursuit with the minimum-radius kinematic steering law (eq. 34)."""

from __future__ import annotations

import math

import numpy as np

from .base import Controller, kinematic_steer_angle


class KinematicAckermann(Controller):
    """Pure pursuit with the kinematic steering law (conventional steering only).

    The commanded curvature is that of the arc from G through the path point ``lookahead``
    metres ahead (pure pursuit, k = 2 y / L^2 in the body frame), turned into steering angles
    by the minimum-radius kinematic law (eq. 34). No slip, no slope: by design.

    Args:
        lookahead: (minimum m, seconds at the current speed) of the look-ahead distance.
    """

    name = "kinematic_ackermann"
    modes = ("conventional",)

    def __init__(self, env, lookahead=(1.0, 1.2), **kwargs):
        super().__init__(env, **kwargs)
        self.lookahead = lookahead

    def _target_point(self, d: dict, distance: float):
        """Path point ``distance`` ahead of the closest point, in the body frame of G."""
        s = np.linspace(0.0, distance, 33)
        kappa = np.interp(s, self.cfg.lookahead, d["kappa"])
        heading = np.concatenate([[0.0], np.cumsum(0.5 * (kappa[1:] + kappa[:-1]) * np.diff(s))])
        mid = 0.5 * (heading[1:] + heading[:-1])
        x = np.sum(np.cos(mid) * np.diff(s))
        y = np.sum(np.sin(mid) * np.diff(s))
        dx, dy = x, y - d["cross_track"]  # from G, in the path frame
        c, s_ = math.cos(d["heading_error"]), math.sin(d["heading_error"])
        return dx * c + dy * s_, -dx * s_ + dy * c

    def _act(self, d, state):
        distance = max(self.lookahead[0], self.lookahead[1] * d["speed"])
        xb, yb = self._target_point(d, distance)
        curvature = 2.0 * yb / max(xb * xb + yb * yb, 1e-6)
        delta = kinematic_steer_angle(self.vehicle, curvature, self.steer_mode)
        return np.concatenate([[self._drive(d, state)], self._steer_action(delta)])
