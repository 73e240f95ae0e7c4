"""The reference controllers on soft soil: their models read the env's terrain, and their
drive stops at the soil's peak drawbar pull (traction control)."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import rover_gym  # noqa: F401  (registers the ids)
from agents import make_controller
from agents.controllers import (
    SOIL_LOW_SPEED,
    SOIL_SLIP_HOLD_SPEED,
    SOIL_SLIP_INTEGRAL_LIMIT,
    SOIL_STEER_FILTER,
)
from agents.evaluation import run_episode
from rover_gym.analysis.steady_state.terrain import soil_contact
from rover_gym.physics import terramechanics as tm
from rover_gym.physics.soil import SOILS
from rover_gym.physics.vehicles import get as get_vehicle


def _traverse(eid, terrain, **kw):
    """A 20 m straight traverse on ``terrain``: the Mars rover across 10 degrees at 1 m/s
    unless ``kw`` says otherwise."""
    args = dict(vehicle="mer", task="straight", path_length=20.0, slope_deg=10.0,
                target_speed=1.0, max_episode_steps=2000)  # fmt: skip
    return gym.make(eid, terrain=terrain, **{**args, **kw})


@pytest.mark.parametrize("soil_name", sorted(SOILS))
def test_the_peak_pull_command_is_the_reference_models_torque_at_its_peak_pull(soil_name):
    # independent route: the reference model's drawbar pull over the slip, its peak, and
    # the torque there (the table holds the reference within 2% of the load)
    vehicle = get_vehicle("mer")
    contact = soil_contact(vehicle, soil_name)
    load = vehicle.weight / vehicle.n_wheels
    slips = np.linspace(0.0, 0.95, 381)
    ref = tm.wheel_soil_forces(SOILS[soil_name], vehicle.wheel_radius, vehicle.wheel_width,
                               load, slips, 0.0)  # fmt: skip
    peak = int(np.argmax(ref.drawbar_pull))
    torque = ref.torque[peak] / (vehicle.wheel_radius * load)
    assert contact.peak_pull_command == pytest.approx(torque, abs=0.02)
    assert contact.towing < contact.peak_pull_command < contact.torque_capacity


def test_controllers_on_soil_take_the_soils_models_and_limits():
    env = _traverse("SlipSteerRover-v0", "lunar_nominal")
    ctrl = make_controller("lqr", env)
    contact = soil_contact(get_vehicle("mer"), "lunar_nominal")
    assert ctrl.model_vehicle.cornering_stiffness == contact.cornering_stiffness
    share = contact.peak_pull_command * get_vehicle("mer").weight / 6 / ctrl.max_drive_force
    assert ctrl.drive_share == pytest.approx(share)
    assert ctrl.slip_states[0][1].terrain_name == "lunar_nominal"
    assert ctrl.input_filter == 1.0  # slip steering keeps its differential unfiltered
    firm = make_controller("lqr", _traverse("SlipSteerRover-v0", "firm"))
    assert firm.drive_share == 1.0 and firm.model_vehicle is firm.vehicle


@pytest.mark.parametrize("eid", ["SlipSteerRover-v0", "ConventionalSteerRover-v0"])
def test_lqr_follows_a_feasible_slope_traverse_on_lunar_soil(eid):
    # the certificate calls it feasible; without the stop at the peak pull the rover's
    # wheels dig in at full drive from the start and it drifts down the slope (0.43 m RMS)
    env = _traverse(eid, "lunar_nominal")
    ctrl = make_controller("lqr", env)
    ep = run_episode(env, ctrl, seed=0)
    assert ep["completed"] == 1.0
    assert ep["rms_cross_track"] <= 0.10
    assert ep["peak_sinkage"] > 0.0
    ctrl.drive_share = 1.0  # the same controller driving past the peak pull
    dug_in = run_episode(env, ctrl, seed=0)
    assert dug_in["completed"] == 0.0 and dug_in["rms_cross_track"] > 0.2


def test_the_steered_lqr_on_soil_keeps_out_of_a_period_two_cycle():
    # the Mars rover on the Martian preset's 20 m circle at 1 m/s: with the firm ground's
    # steering weight the loop alternates its steering action every period and the rover
    # crawls; with the soil's (scaled by the square root of the stiffness ratio) it follows
    env = gym.make("ConventionalSteerRover-v0", vehicle="mer", terrain="mars_meridiani",
                   task="circle", radius=20.0, target_speed=1.0, max_episode_steps=600)  # fmt: skip
    soft = make_controller("lqr", env)
    ratio = soft.model_vehicle.cornering_stiffness / soft.vehicle.cornering_stiffness
    assert soft.weights[5] == pytest.approx(0.15 * np.sqrt(ratio))
    firm_weights = (*soft.weights[:5], 0.15)
    firm = make_controller("lqr", env, weights=firm_weights, input_filter=1.0)
    for ctrl, cycling in ((soft, False), (firm, True)):
        obs, _ = env.reset(seed=0)
        steer = []
        for _ in range(400):
            action, _ = ctrl.predict(obs)
            obs, _, _, _, info = env.step(action)
            steer.append(float(action[1]))
        flips = np.sign(np.diff(steer[-40:]))
        alternating = bool(np.all(flips[1:] * flips[:-1] < 0))
        assert alternating == cycling
        assert (info["speed"] > 0.95) == (not cycling)


def test_the_steered_lqr_on_a_soil_slope_filters_its_steering_out_of_a_period_two_cycle():
    # the Mars rover crossing 10 degrees of Mars soil at 2.5 m/s (certified feasible):
    # with the steering unfiltered and the gains held at 0.8 V_ref from rest, the loop
    # falls into a period-2 cycle from about 1.3 m/s on, the alternating wheels drag the
    # rover back to about 0.5 m/s and it slides 1.3 m below the path (RMS 1.0 m); with the
    # soil's lower hold (SOIL_LOW_SPEED) and no filter it misses the path by 0.22 m RMS;
    # with the filter in its design it follows
    env = _traverse("ConventionalSteerRover-v0", "mars_meridiani", target_speed=2.5,
                    max_episode_steps=320)  # fmt: skip
    ctrl = make_controller("lqr", env)
    assert ctrl.input_filter == SOIL_STEER_FILTER < 1.0
    ep = run_episode(env, ctrl, seed=0)
    assert ep["completed"] == 1.0 and ep["rms_cross_track"] <= 0.10
    unfiltered = make_controller("lqr", env, input_filter=1.0)
    assert run_episode(env, unfiltered, seed=0)["rms_cross_track"] > 0.10
    unfiltered.low_speed = 0.8
    assert run_episode(env, unfiltered, seed=0)["rms_cross_track"] > 0.5
    assert (
        make_controller("lqr", _traverse("ConventionalSteerRover-v0", "firm")).input_filter == 1.0
    )


def test_the_filtered_lqr_closes_a_stable_loop_and_refuses_a_bad_share():
    # the sampled loop of the model it was designed on, the filter's state included: every
    # eigenvalue inside the unit circle at each scheduled speed
    env = _traverse("ConventionalSteerRover-v0", "mars_meridiani")
    ctrl = make_controller("lqr", env)
    assert ctrl.gain_table.shape[2] == 6
    for speed in ctrl.speeds:
        a, b = ctrl.model(speed)
        assert np.all(ctrl.closed_loop_eigenvalues(a, b, speed).real < 0), speed
    for bad in (0.0, 1.5, float("nan"), "half"):
        with pytest.raises(ValueError, match="input_filter"):
            make_controller("lqr", env, input_filter=bad)


def test_the_slip_lqr_on_soil_meets_a_curvature_reversal_with_its_preview():
    # the buggy on the Martian preset's 10 m figure-eight at 1 m/s (certified feasible), to
    # 20 s past its first reversal of curvature: blind to the curvature ahead, the loop holds
    # its differential at the grip budget through the reversal, the drive keeps its 5% floor
    # and the rover slows to under half its target speed 0.25 m off the path (0.16 m/s
    # measured; 0.017 m/s, a stall, with the integral of e dt instead of the integral by
    # distance); with the LQ-optimal preview (the default on soil) it starts the reversal
    # early and stays near speed
    env = gym.make("SlipSteerRover-v0", vehicle="lrv", terrain="mars_meridiani",
                   task="figure_eight", radius=10.0, target_speed=1.0,
                   max_episode_steps=900)  # fmt: skip
    soft = make_controller("lqr", env)
    assert soft.curvature_preview and soft.low_speed == 0.8  # slip keeps the firm hold
    assert not make_controller(
        "lqr", gym.make("SlipSteerRover-v0", vehicle="lrv")
    ).curvature_preview
    for bad in (1, "yes", 0.5):
        with pytest.raises(ValueError, match="curvature_preview"):
            make_controller("lqr", env, curvature_preview=bad)
    runs = {}
    for preview, ctrl in (
        (True, soft),
        (False, make_controller("lqr", env, curvature_preview=False)),
    ):
        obs, _ = env.reset(seed=0)
        errors, speeds = [], []
        for _ in range(900):
            action, _ = ctrl.predict(obs)
            obs, _, term, trunc, info = env.step(action)
            errors.append(info["cross_track"])
            speeds.append(info["speed"])
            if term or trunc:
                break
        runs[preview] = np.array(errors), np.array(speeds[300:])
    errors, speeds = runs[True]
    assert len(errors) == 900 and np.sqrt(np.mean(errors**2)) <= 0.10 and speeds.min() > 0.8
    errors, speeds = runs[False]
    assert np.abs(errors).max() > 0.2 and speeds.min() < 0.5


def test_the_steered_lqr_on_soil_holds_its_gains_at_a_lower_speed_from_rest():
    # the buggy crossing 15 degrees of the Martian preset at 2.5 m/s (certified feasible):
    # it needs about 12 s of its 20 m path to reach 2.4 m/s, so with the gains held at
    # 0.8 V_ref the slope's side pull goes uncorrected for most of the path and the rover
    # swings 0.19 m below it (0.114 m RMS measured); held at SOIL_LOW_SPEED it follows
    env = _traverse("ConventionalSteerRover-v0", "mars_meridiani", vehicle="lrv", slope_deg=15.0,
                    target_speed=2.5, max_episode_steps=400)  # fmt: skip
    ctrl = make_controller("lqr", env)
    assert ctrl.low_speed == SOIL_LOW_SPEED < 0.8
    ep = run_episode(env, ctrl, seed=0)
    assert ep["completed"] == 1.0 and ep["rms_cross_track"] <= 0.10
    ctrl.low_speed = 0.8  # the same tables and gains, held at the firm ground's speed
    assert run_episode(env, ctrl, seed=0)["rms_cross_track"] > 0.10
    assert make_controller("lqr", _traverse("ConventionalSteerRover-v0", "firm")).low_speed == 0.8


def test_the_slip_lqr_on_soil_does_not_wind_its_integral_up_in_a_stall():
    # the Mars rover on the lunar preset's random path at 0.2 m/s, its first 60 s: starting
    # 0.15 m off the path, its feedback takes the differential to the grip budget, the
    # rover stalls with its outer wheels at the peak pull, and an integral of e dt winds up
    # in the stall and holds the differential there (93% of the time below 0.05 m/s, 1.4 m
    # covered, measured); grown by the distance covered instead it gets going (6.9 m)
    from benchmarks.steering.cases import SCENARIOS

    scenario = next(s for s in SCENARIOS if s.name == "random")
    env = gym.make("SlipSteerRover-v0", **scenario.env_kwargs, vehicle="mer", target_speed=0.2,
                   terrain="lunar_nominal", max_episode_steps=600)  # fmt: skip
    ctrl = make_controller("lqr", env)
    assert ctrl.integral_by_distance
    covered = {}
    for by_distance in (True, False):
        ctrl.integral_by_distance = by_distance
        obs, _ = env.reset(seed=scenario.seeds[0])
        ctrl.reset()
        speeds = []
        for _ in range(600):
            action, _ = ctrl.predict(obs)
            obs, _, term, trunc, info = env.step(action)
            speeds.append(info["speed"])
        covered[by_distance] = (info["progress"], np.mean(np.array(speeds) < 0.05))
    assert covered[True][0] > 5.0 and covered[True][1] < 0.5
    assert covered[False][0] < 2.0 and covered[False][1] > 0.9
    firm = gym.make("SlipSteerRover-v0", vehicle="mer")
    assert not make_controller("lqr", firm).integral_by_distance
    with pytest.raises(ValueError, match="integral_by_distance"):
        make_controller("lqr", firm, integral_by_distance="yes")


def test_the_slip_lqr_on_soil_caps_its_speed_floor_from_rest():
    # the buggy crossing 15 degrees of the lunar preset at 2.5 m/s, the benchmark's case
    # (certified feasible): with the gains held at 0.8 V_ref = 2 m/s through its slow start
    # the slope's side pull goes uncorrected (0.135 m RMS measured); with the floor capped
    # at SOIL_SLIP_HOLD_SPEED it follows (0.083 m)
    from benchmarks.steering.cases import SCENARIOS
    from benchmarks.steering.run import case_env

    scenario = next(s for s in SCENARIOS if s.name == "traverse_15deg")
    *_, env = case_env("lrv", scenario, 2.5, "slip", "lunar_nominal")
    ctrl = make_controller("lqr", env)
    assert ctrl.hold_speed == SOIL_SLIP_HOLD_SPEED < 0.8 * 2.5
    assert ctrl.speed_floor(2.5) == SOIL_SLIP_HOLD_SPEED and ctrl.speed_floor(0.5) == 0.4
    ep = run_episode(env, ctrl, seed=0)
    assert ep["completed"] == 1.0 and ep["rms_cross_track"] <= 0.10
    uncapped = make_controller("lqr", env, hold_speed=math.inf)
    assert uncapped.speed_floor(2.5) == 0.8 * 2.5
    assert run_episode(env, uncapped, seed=0)["rms_cross_track"] > 0.10
    firm = make_controller("lqr", gym.make("SlipSteerRover-v0", vehicle="lrv"))
    assert firm.hold_speed == math.inf  # firm ground's results stand as they were run
    for bad in (0.0, -1.0, float("nan"), "fast"):
        with pytest.raises(ValueError, match="hold_speed"):
            make_controller("lqr", env, hold_speed=bad)


def test_the_slip_lqr_on_soil_holds_its_integral_while_the_differential_saturates():
    # the buggy on the Martian preset, two of the benchmark's cases certified feasible: its
    # slalom at 1.71 m/s puts the differential at its budget through each reversal, and an
    # integral grown there overshoots the next turn (0.1015 m RMS measured, over the 0.10
    # bar); held while the differential is saturated it follows (0.076 m). Its 15 degree
    # traverse at 2.5 m/s, whose integral settles past 1 m s with the hold, needs the
    # larger limit SOIL_SLIP_INTEGRAL_LIMIT (0.102 m at the old 1 m s, 0.099 m with it)
    from benchmarks.steering.cases import SCENARIOS
    from benchmarks.steering.run import case_env

    def rms(name, speed, **kw):
        scenario = next(s for s in SCENARIOS if s.name == name)
        *_, env = case_env("lrv", scenario, speed, "slip", "mars_meridiani")
        ctrl = make_controller("lqr", env, **kw)
        return run_episode(env, ctrl, seed=scenario.seeds[0])["rms_cross_track"], ctrl

    held, ctrl = rms("slalom", 1.71)
    assert ctrl.integral_hold and ctrl.integral_limit == SOIL_SLIP_INTEGRAL_LIMIT
    assert held <= 0.10 < rms("slalom", 1.71, integral_hold=False)[0]
    assert rms("traverse_15deg", 2.5)[0] <= 0.10 < rms("traverse_15deg", 2.5, integral_limit=1.0)[0]
    firm = make_controller("lqr", gym.make("SlipSteerRover-v0", vehicle="lrv"))
    assert not firm.integral_hold and firm.integral_limit == 1.0  # firm results stand
    with pytest.raises(ValueError, match="integral_hold"):
        make_controller("lqr", gym.make("SlipSteerRover-v0"), integral_hold=1)
