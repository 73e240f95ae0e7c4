"""A reference for one control step of the environments, assembled for the tests from the
public physics library and the env docstring's formulas, not from the env kernel.

The kernel (rover_gym.envs.kernels) arranges the library's scalar functions in its own way:
blocks of rovers in SIMD lanes, flat configuration arrays indexed by layout enums, the
quantities of a control period computed once. This reference goes the plain way, rover by
rover: the commands from the documented action scales and steering laws
(rover_gym.physics.steering), the documented number of RK4 steps
(rover_gym.physics.integrators.rk4), or of exponential RK4 steps (integrators.etdrk4_step), of
rover_gym.physics.dynamics.relaxed_rhs with the documented drive limits, then the path errors
(rover_gym.tasks.path_errors), and the reward terms, observation, episode end and info
written out here from the docstring. A column read from the wrong slot, a weight applied
to the wrong term, a scale or a period constant of the wrong rover: any of them makes the
two differ.
"""

from __future__ import annotations

import math

import numpy as np

from rover_gym import tasks
from rover_gym.physics import dynamics, integrators, steering
from rover_gym.physics.drives import DriveLimits

FLUSH_BELOW = 1e-100  # the docstring: states below this are set to 0 after each period
R_REF = 5.0  # m, the observation's scale of yaw rate and curvature
GRAVITY_SCALE = 0.25  # the gravity components are divided by 0.25 g


def action_scales(cfg):
    """(max_drive_force, max_differential_force, max_drive_power) as the docstring defines
    them: mu_x F_z of the least loaded wheel on flat ground, and mu_x F_z (the most loaded
    wheel) times max_wheel_speed / 2 unless given."""
    veh = cfg.vehicle
    loads = veh.wheel_loads()
    force = veh.mu_x_max * loads.min()
    power = cfg.max_drive_power
    if power is None:
        power = veh.mu_x_max * loads.max() * cfg.max_wheel_speed / 2.0
    return force, force, power


def commands(cfg, vehicle, action, control_angles):
    """(steer (2n,) or 0.0, drive commands (2n,), control angles after this period)."""
    force, differential, _ = action_scales(cfg)
    if cfg.steering == "slip":
        return (
            0.0,
            steering.slip_drive_forces(vehicle, action[0] * force, action[1] * differential),
            control_angles,
        )
    top = cfg.max_steer_angle
    if cfg.steer_mode == "two_angle":
        target = np.array([action[1], action[2]]) * top
    elif cfg.steer_mode == "front":
        target = np.array([action[1] * top, 0.0])
    else:  # minimum-radius law, delta_n = -delta_1
        target = np.array([action[1], -action[1]]) * top
    if cfg.max_steer_rate is not None:
        step = cfg.max_steer_rate * cfg.control_dt
        target = control_angles + np.clip(target - control_angles, -step, step)
    steer = steering.ackermann_angles(vehicle, target[0], target[1])
    if cfg.steer_mode == "front":
        steer[2:] = 0.0  # only the front axle steers
    return steer, np.full(vehicle.n_wheels, action[0] * force), target


def reward_terms(cfg, progress_rate, cross_track, heading_error, speed, target, action, change):
    """The docstring's Rewards section (and Turning on the spot: the target speed of G is
    then zero, its scale still ``target``)."""
    w = cfg.reward_weights
    wanted = 0.0 if cfg.task == "point_turn" else target
    return {
        "progress": w["progress"] * min(progress_rate, 1.0),
        "cross_track": -w["cross_track"] * (cross_track / cfg.max_cross_track) ** 2,
        "heading": -w["heading"] * heading_error**2,
        "speed": -w["speed"] * ((speed - wanted) / target) ** 2,
        "control_effort": -w["control_effort"] * float(np.mean(action**2)),
        "control_rate": -w["control_rate"] * float(np.mean(change**2)),
    }


def observation(cfg, y, errors_row, paths_row, slope, target, action, control_angles):
    """The docstring's Observation Space table, float32, clipped to [-10, 10]."""
    psi, u, v, r = y[2], y[3], y[4], y[5]
    kappa = tasks.curvature_ahead(paths_row, np.array([errors_row["progress"]]), cfg.lookahead)[0]
    parts = [
        u / target,
        v / target,
        r * R_REF / target,
        errors_row["cross_track"] / cfg.max_cross_track,
        errors_row["heading_error"],
        (math.hypot(u, v) - (0.0 if cfg.task == "point_turn" else target)) / target,
        *(kappa * R_REF),
        -math.sin(slope) * math.sin(psi) / GRAVITY_SCALE,
        -math.sin(slope) * math.cos(psi) / GRAVITY_SCALE,
        *action,
    ]
    if cfg.steering == "conventional":
        parts += list(np.asarray(control_angles) / cfg.max_steer_angle)
    if cfg.target_speed_range is not None:
        parts.append(target)
    obs = np.nan_to_num(np.array(parts, dtype=float), nan=0.0)
    return np.clip(obs, -10.0, 10.0).astype(np.float32)


def substeps(cfg, vehicle, y):
    """The docstring's Integration section: ``substeps``, or the fewest n with
    w (control_dt / n) / sigma <= 1.25 for w the contact speed of the fastest wheel at the
    start of the period, at most 20 max_wheel_speed control_dt / (1.25 sigma) rounded up."""
    u, v, r = y[3], y[4], y[5]
    w = float(np.max(np.hypot(u - r * vehicle.wheel_y, v + r * vehicle.wheel_x)))
    most = max(cfg.substeps, math.ceil(20.0 * cfg.max_wheel_speed * cfg.control_dt
                                       / (1.25 * cfg.relaxation_length)))  # fmt: skip
    return min(max(cfg.substeps, math.ceil(w * cfg.control_dt / (1.25 * cfg.relaxation_length))),
               most)  # fmt: skip


def step_row(core, i, action):
    """The expected outcome of one control step of rover i of ``core`` under ``action``
    (A,), from the core's state before the step. Returns a dict of y, obs, reward, terms,
    terminated, truncated, success, unstable and the info quantities."""
    cfg = core.cfg
    vehicle, slope, target = core.vehicles[i], float(core.slope[i]), float(core.target_speed[i])
    applied = np.clip(np.asarray(action, dtype=float), -1.0, 1.0)
    previous_action = core.prev_action[i].copy()
    steer, command, angles = commands(cfg, vehicle, applied, core.control_angles[i].copy())
    _, _, power = action_scales(cfg)
    limits = DriveLimits(power, cfg.max_wheel_speed, cfg.rolling_resistance)
    damping = dynamics.critical_lag_damping(vehicle, cfg.relaxation_length, cfg.lag_damping_ratio)

    def rhs(y, _):
        return dynamics.relaxed_rhs(
            vehicle, y, steer, command, slope, cfg.interaction, cfg.relaxation_length,
            damping, limits,
        )  # fmt: skip

    y0 = core.y[i].copy()
    with np.errstate(all="ignore"):
        if cfg.integrator == "etdrk4":  # the docstring: the lag exactly, always ``substeps``

            def rates(y, _):
                return dynamics.relaxed_lag_rates(vehicle, y, steer, cfg.relaxation_length)

            y1, h = y0, cfg.control_dt / cfg.substeps
            for _ in range(cfg.substeps):
                y1 = integrators.etdrk4_step(rhs, rates, y1, None, h)
        else:
            y1 = integrators.rk4(rhs, y0, None, cfg.control_dt, substeps(cfg, vehicle, y0))
    y1[np.abs(y1) < FLUSH_BELOW] = 0.0
    bound = 10.0 * cfg.max_wheel_speed
    unstable = bool(
        not np.all(np.isfinite(y1)) or abs(y1[3]) > bound or abs(y1[4]) > bound or abs(y1[5]) > 20.0
    )
    if unstable:
        y1 = y0
    paths = core.paths
    row = tasks.PathBatch(
        paths.x[i : i + 1], paths.y[i : i + 1], paths.heading[i : i + 1],
        paths.curvature[i : i + 1], paths.n_points[i : i + 1], paths.spacing,
    )  # fmt: skip
    speed = math.hypot(y1[3], y1[4])
    if cfg.task == "point_turn":  # the docstring's Turning on the spot: about the origin
        heading_error = float(tasks.wrap_angle(y1[2] - core.turn_target(i)))
        errors = {
            "progress": -abs(heading_error),
            "cross_track": math.hypot(y1[0], y1[1]),
            "heading_error": heading_error,
        }
        reference = target / np.max(np.hypot(vehicle.wheel_x, vehicle.wheel_y))  # rad/s
    else:
        err = tasks.path_errors(row, y1[None], core.path_index[i : i + 1].copy())
        errors = {
            "progress": float(err.progress[0]),
            "cross_track": float(err.cross_track[0]),
            "heading_error": float(err.heading_error[0]),
        }
        reference = target  # m/s
    rate = (errors["progress"] - core.progress[i]) / (reference * cfg.control_dt)
    terms = reward_terms(
        cfg, rate, errors["cross_track"], errors["heading_error"], speed, target, applied,
        applied - previous_action,
    )  # fmt: skip
    if unstable:
        terms = dict.fromkeys(terms, 0.0)
    if cfg.task == "point_turn":
        length = 0.0
        success = (
            abs(errors["heading_error"]) < cfg.turn_tolerance and speed < 0.01 and abs(y1[5]) < 0.01
        )
    else:
        length = (int(paths.n_points[i]) - 1) * paths.spacing
        success = errors["progress"] >= length - 0.5 * paths.spacing
    terminated = abs(errors["cross_track"]) > cfg.max_cross_track or success or unstable
    truncated = (
        cfg.max_episode_steps is not None
        and core.steps[i] + 1 >= cfg.max_episode_steps
        and not terminated
    )
    n = vehicle.n_wheels
    wheels = dynamics.relaxed_wheel_forces(
        vehicle, y1[:6], y1[6 : 6 + n], steer, command, slope, cfg.interaction,
        cfg.relaxation_length, damping, limits,
    )  # fmt: skip
    energy = y1[-3:]
    power_step = (y1[-3:] - y0[-3:]) / cfg.control_dt
    return {
        "y": y1,
        "obs": observation(cfg, y1, errors, row, slope, target, applied, angles),
        "terms": terms,
        "reward": sum(terms.values()),
        "terminated": terminated,
        "truncated": truncated,
        "info": {
            "state": y1[:6],
            "wheel_slip_angle": np.arctan(y1[6 : 6 + n]),
            "wheel_steer": np.broadcast_to(steer, (n,)),
            "wheel_fx": wheels.fx,
            "wheel_motor_force": wheels.motor,
            "wheel_fy": wheels.fy,
            "wheel_mz": wheels.mz,
            "wheel_fz": wheels.fz,
            "friction_utilisation": np.hypot(
                wheels.fx / (vehicle.mu_x_max * wheels.fz),
                wheels.fy / (vehicle.mu_y_max * wheels.fz),
            ),
            "drive_power": power_step[0],
            "rolling_power": power_step[1],
            "sliding_power": power_step[2],
            "drive_energy": energy[0],
            "rolling_energy": energy[1],
            "sliding_energy": energy[2],
            "cross_track": errors["cross_track"],
            "heading_error": errors["heading_error"],
            "speed": speed,
            "progress": errors["progress"],
            "path_length": length,
            "slope": slope,
            "success": success,
            "sim_unstable": unstable,
        },
    }
