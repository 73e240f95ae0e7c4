"""The numbers an env derives from its configuration, each computed here once.

:class:`EnvParams` is built from an :class:`~rover_gym.envs.config.EnvConfig`
(``EnvParams.of(cfg)``) and exposed as ``env.unwrapped.params`` by the single, vector and
SB3 envs. The env core fills the kernel's configuration arrays from it, and the controllers
read their scales and periods from it, so a derived value (a substep length, the most
substeps a period takes, a steer limit per period, an action scale, the default motor
power) has one definition.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .._jit import python_function
from ..physics.integrators import lag_substeps
from .config import EnvConfig
from .layout import LAG_STEP

__all__ = ["EnvParams"]

# the wheel speed, as a multiple of max_wheel_speed, up to which RK4's substeps keep the
# tire lag stable (a rover past 10 x is flagged sim_unstable and restored)
FASTEST_WHEEL = 20.0


@dataclass(frozen=True)
class EnvParams:
    """Derived parameters of a rover env (units in each field's comment).

    Attributes:
        control_dt: the control period (s).
        substeps: the substeps of a period at ordinary wheel speeds.
        substep: their length, control_dt / substeps (s).
        max_substeps: the most substeps a period takes: with RK4, those the tire lag's
            stability bound asks for at wheel speeds of 20 x ``max_wheel_speed``, at least
            ``substeps``; with the exponential RK4, which takes the lag exactly,
            ``substeps``.
        max_drive_force: the drive force per wheel at a drive action of 1 (N): mu_x F_z of
            the least loaded wheel on flat ground, which every wheel can deliver.
        max_differential_force: dF_x per wheel at a differential action of 1 (N, slip
            steering): the same friction limit, derived from ``max_drive_force``.
        max_steer_angle: the control angle at a steering action of 1 (rad).
        max_steer_step: the most a control angle moves in one period (rad; None: no rate
            limit), ``max_steer_rate`` control_dt.
        max_drive_power: the motor power limit per wheel (W): ``max_drive_power`` or, by
            default, mu_x F_z of the most loaded wheel times max_wheel_speed / 2.
        max_wheel_speed: the motors' wheel-speed limit (m/s; no force above 1.1 times it).
        rolling_resistance: f_r, the rolling resistance force per unit load.
        relaxation_length: sigma, the tire lag's relaxation length (m).
    """

    control_dt: float
    substeps: int
    max_substeps: int
    max_drive_force: float
    max_steer_angle: float
    max_steer_step: float | None
    max_drive_power: float
    max_wheel_speed: float
    rolling_resistance: float
    relaxation_length: float

    @property
    def substep(self) -> float:
        return self.control_dt / self.substeps

    @property
    def max_differential_force(self) -> float:
        return self.max_drive_force

    @classmethod
    def of(cls, cfg: EnvConfig) -> EnvParams:
        """The derived parameters of the env configured by ``cfg``."""
        veh = cfg.vehicle
        loads = veh.wheel_loads()
        force = float(veh.mu_x_max * loads.min())
        power = cfg.max_drive_power
        if power is None:
            power = float(veh.mu_x_max * loads.max() * 0.5 * cfg.max_wheel_speed)
        if cfg.integrator == "etdrk4":
            most = cfg.substeps
        else:
            needed = python_function(lag_substeps)(
                FASTEST_WHEEL * cfg.max_wheel_speed, cfg.control_dt, cfg.relaxation_length,
                LAG_STEP,
            )  # fmt: skip
            most = max(cfg.substeps, math.ceil(needed))
        return cls(
            control_dt=cfg.control_dt,
            substeps=cfg.substeps,
            max_substeps=most,
            max_drive_force=force,
            max_steer_angle=float(cfg.max_steer_angle),
            max_steer_step=(
                None if cfg.max_steer_rate is None else cfg.max_steer_rate * cfg.control_dt
            ),
            max_drive_power=power,
            max_wheel_speed=cfg.max_wheel_speed,
            rolling_resistance=cfg.rolling_resistance,
            relaxation_length=cfg.relaxation_length,
        )
