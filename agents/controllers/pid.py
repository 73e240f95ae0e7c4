"""PID on the cross-track error plus heading: no model."""

from __future__ import annotations

import math

import numpy as np

from .base import Controller


class PIDController(Controller):
    """The plain baseline: PID on the cross-track error plus a heading term, no model.

    steer (or differential) action = -(kp e + ki integral(e) + kd de/dt) - kh heading_error,
    with de/dt = V sin(course error) from the observation.
    """

    name = "pid"

    def __init__(self, env, gains=None, **kwargs):
        super().__init__(env, **kwargs)
        if gains is None:  # set by hand, checked on the 20 m circle and random paths at 1 m/s
            gains = (0.6, 0.05, 0.8, 1.2) if self.mode == "slip" else (0.5, 0.05, 0.8, 1.5)
        self.kp, self.ki, self.kd, self.kh = gains

    def _act(self, d, state):
        e = d["cross_track"]
        state[1] = float(np.clip(state[1] + e * self.params.control_dt, -10.0, 10.0))
        e_rate = d["speed"] * math.sin(d["course_error"])
        command = (
            -(self.kp * e + self.ki * state[1] + self.kd * e_rate) - self.kh * d["heading_error"]
        )
        if self.mode == "slip":
            return self._slip_action(d, state, command * self.max_differential_force)
        steer = self._steer_action(command * self.max_steer_angle)
        return np.concatenate([[self._drive(d, state)], steer])
