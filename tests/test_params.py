"""env.unwrapped.params: the numbers the env derives from its arguments, each from the
definition its docstring gives (computed here from the vehicle and the arguments, not by
the code under test), and the readers that take them from it."""

import dataclasses
import math

import gymnasium as gym
import numpy as np
import pytest

import rover_gym  # noqa: F401  (registers the ids)
from agents import CONTROLLERS, make_controller
from rover_gym.envs import kernels
from rover_gym.envs.layout import Cfg, ICfg
from rover_gym.envs.params import EnvParams
from rover_gym.envs.sb3 import make_sb3_vec_env
from rover_gym.physics.vehicles import LRV, MER


@pytest.mark.parametrize("vehicle", [MER, LRV])
def test_the_parameters_follow_their_definitions(vehicle):
    env = gym.make(
        "ConventionalSteerRover-v0", vehicle=vehicle, control_dt=0.05, substeps=2,
        max_wheel_speed=2.0, relaxation_length=0.2, max_steer_rate=0.8,
    ).unwrapped  # fmt: skip
    p = env.params
    loads = vehicle.wheel_loads()
    assert p.max_drive_force == pytest.approx(vehicle.mu_x_max * loads.min(), rel=1e-15)
    assert p.max_differential_force == p.max_drive_force
    assert p.max_steer_angle == pytest.approx(math.radians(30.0))
    # default power: mu_x F_z of the most loaded wheel times half the wheel-speed limit
    assert p.max_drive_power == pytest.approx(vehicle.mu_x_max * loads.max() * 1.0, rel=1e-15)
    assert p.substep == pytest.approx(0.025) and p.max_steer_step == pytest.approx(0.04)
    # RK4 on the lag: w h / sigma <= 1.25 at 20 x 2 m/s over 0.05 s: h <= 0.00625 s, 8
    assert p.max_substeps == 8
    assert (p.max_wheel_speed, p.rolling_resistance, p.relaxation_length) == (2.0, 0.02, 0.2)


def test_the_exponential_integrator_never_takes_more_than_its_substeps():
    env = gym.make("SlipSteerRover-v0", integrator="etdrk4", max_wheel_speed=10.0).unwrapped
    assert env.params.max_substeps == env.params.substeps == 4
    assert env.params.max_steer_step is None


def test_a_given_power_is_kept_and_params_is_frozen():
    p = gym.make("SlipSteerRover-v0", max_drive_power=42.0).unwrapped.params
    assert p.max_drive_power == 42.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.control_dt = 1.0  # type: ignore[misc]


def test_the_kernel_reads_the_parameters_and_its_substep_rule_is_the_same():
    env = gym.make("SlipSteerRover-v0", max_wheel_speed=2.5).unwrapped
    core, p = env.core, env.params
    assert core.cfg_floats[Cfg.SUBSTEP] == p.substep
    assert core.cfg_floats[Cfg.MAX_DRIVE] == p.max_drive_force
    assert core.cfg_floats[Cfg.MAX_POWER] == p.max_drive_power
    assert core.cfg_ints[ICfg.MAX_SUBSTEPS] == p.max_substeps
    # at the fastest wheel speed max_substeps is built for, the kernel's per-period rule
    # asks for max_substeps itself; slower, for fewer, never below substeps
    fastest = 20.0 * p.max_wheel_speed
    geom, f, i = core.geom, core.cfg_floats, core.cfg_ints
    # a rover spinning in place at yaw rate r: its farthest wheel's contact speed is r d
    d = float(np.max(np.hypot(geom[0], geom[1])))
    assert kernels.substeps_of(0.0, 0.0, fastest / d, geom, f, i) == p.max_substeps
    assert kernels.substeps_of(0.0, 0.0, fastest / d / 2, geom, f, i) == math.ceil(
        p.max_substeps / 2
    )
    assert kernels.substeps_of(0.0, 0.0, 0.0, geom, f, i) == p.substeps


def test_every_front_exposes_the_same_parameters():
    single = gym.make("SlipSteerRover-v0").unwrapped.params
    vector = gym.make_vec("SlipSteerRover-v0", num_envs=2, vectorization_mode="vector_entry_point")
    assert vector.unwrapped.params == single
    sb3 = make_sb3_vec_env("SlipSteerRover-v0", 2)
    assert sb3.get_attr("params") == [single, single]
    assert single == EnvParams.of(gym.make("SlipSteerRover-v0").unwrapped.cfg)


@pytest.mark.parametrize("name", [n for n in CONTROLLERS if n != "breakaway_turn"])
def test_every_controller_takes_its_scales_and_period_from_params(name):
    env_id = "SlipSteerRover-v0" if name != "kinematic_ackermann" else "ConventionalSteerRover-v0"
    env = gym.make(env_id)
    core = env.unwrapped.core
    # altered parameters (twice the scales, half the period) reach the controller
    p = core.params
    core.params = dataclasses.replace(
        p, max_drive_force=2 * p.max_drive_force,
        max_steer_angle=0.5 * p.max_steer_angle, control_dt=0.5 * p.control_dt,
    )  # fmt: skip
    kwargs = {"samples": 8, "horizon": 3} if name == "mppi" else {}
    controller = make_controller(name, env, **kwargs)
    assert controller.params is core.params
    assert controller.max_drive_force == 2 * p.max_drive_force
    assert controller.max_differential_force == 2 * p.max_drive_force  # the same limit
    assert controller.max_steer_angle == 0.5 * p.max_steer_angle
