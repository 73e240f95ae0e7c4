"""Limits of the wheel drives: friction, motor power, wheel speed and rolling resistance.

The paper takes the drive force of every wheel as an input (sections 3.1, 4.1). A motor
cannot give any force at any speed, and a rolling wheel loses some: the environments pass
each wheel's commanded force through these limits before eq. 27 sees it.

- friction: the command is clipped to ``mu_x F_z``;
- power: while motoring (force and wheel speed of one sign) the force is at most
  ``max_power / |v_l|``;
- wheel speed: while motoring the force tapers linearly to 0 between 1.0 and 1.1 times
  ``max_wheel_speed`` (a motor at its top speed);
- rolling resistance: ``f_r F_z tanh(v_l / 0.01 m/s)`` opposes the wheel speed (smooth at
  standstill), and the net longitudinal force stays within friction.

The law is written once, as the compiled scalar function :func:`drive_force` that the env
kernel calls; :func:`drive_forces` maps it over arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .. import _jit
from .._jit import JIT_OPTIONS, flat_broadcast
from .._vmath import at, clip, sign, tanh

__all__ = ["ROLLING_SPEED_SCALE", "DriveLimits", "drive_force", "drive_forces"]

ROLLING_SPEED_SCALE = 0.01  # m/s: rolling resistance ramps in over this wheel speed (tanh)


@dataclass(frozen=True)
class DriveLimits:
    """The drive limits of every wheel.

    Attributes:
        max_power: motor power per wheel (W), positive.
        max_wheel_speed: wheel speed (m/s) from which the motor force tapers to zero at
            1.1 times it, positive.
        rolling_resistance: rolling resistance coefficient f_r (-), in [0, mu_x).
    """

    max_power: float
    max_wheel_speed: float
    rolling_resistance: float = 0.0

    def __post_init__(self) -> None:
        for name in ("max_power", "max_wheel_speed"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be positive and finite, got {value}")
        if not (math.isfinite(self.rolling_resistance) and self.rolling_resistance >= 0.0):
            raise ValueError(
                f"rolling_resistance must be finite and >= 0, got {self.rolling_resistance}"
            )


@njit(**JIT_OPTIONS, inline="always")
def drive_force(command, wheel_speed, limit, rolling_force, max_power, max_wheel_speed):
    """``(motor force, net longitudinal force)`` (N) of one wheel (compiled scalar form).

    Args:
        command: commanded drive force (N).
        wheel_speed: v_l, speed of the contact centre along the mid-plane (m/s), eq. 2.
        limit: friction limit mu_x F_z (N).
        rolling_force: f_r F_z (N); 0 for no rolling resistance.
        max_power: motor power (W).
        max_wheel_speed: top wheel speed (m/s).
    """
    force = clip(command, -limit, limit)
    abs_vl = abs(wheel_speed)
    power_cap = max_power / max(abs_vl, 1e-9)
    taper = clip((1.1 * max_wheel_speed - abs_vl) / (0.1 * max_wheel_speed), 0.0, 1.0)
    capped = sign(force) * min(abs(force), power_cap) * taper
    motor = capped if force * wheel_speed > 0.0 else force
    if rolling_force == 0.0:
        return motor, motor
    x = wheel_speed / ROLLING_SPEED_SCALE
    return motor, clip(motor - rolling_force * tanh(x), -limit, limit)


@njit(**JIT_OPTIONS)
def _drive_loop(command, wheel_speed, fz, mu_x, max_power, max_wheel_speed, rolling, motor, net):
    for i in range(motor.size):
        load = at(fz, i)
        motor[i], net[i] = drive_force(
            at(command, i),
            at(wheel_speed, i),
            at(mu_x, i) * load,
            at(rolling, i) * load,
            at(max_power, i),
            at(max_wheel_speed, i),
        )


def drive_forces(command, wheel_speed, fz, mu_x, limits: DriveLimits):
    """Motor and net longitudinal forces (N) of wheels under ``limits``, batched.

    Args:
        command: commanded drive forces (N), any shape broadcastable with the others.
        wheel_speed: v_l of each wheel (m/s).
        fz: normal loads (N), positive.
        mu_x: longitudinal friction coefficient (-).
        limits: the drive limits.

    Returns:
        ``(motor, net)``: the motor forces (what the motors deliver, before rolling
        resistance; their power is ``motor * wheel_speed``) and the net forces at the
        contact (``motor`` less rolling resistance, within friction).
    """
    shape, flats = flat_broadcast(
        command,
        wheel_speed,
        fz,
        mu_x,
        limits.max_power,
        limits.max_wheel_speed,
        limits.rolling_resistance,
    )
    if not all(np.all(np.isfinite(a)) for a in flats[:4]):
        raise ValueError("command, wheel_speed, fz and mu_x must be finite")
    motor, net = np.empty(math.prod(shape)), np.empty(math.prod(shape))
    _drive_loop(*flats, motor, net)
    return motor.reshape(shape)[()], net.reshape(shape)[()]


@njit(cache=True)
def _compiled_fingerprint():
    return _jit.FINGERPRINT


_jit.check_cache(globals(), _compiled_fingerprint)
