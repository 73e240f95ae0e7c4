"""Hypothesis strategies of env configurations, shared by the tests that hold two routes of
the env equal (the kernel against the library's reference, the vector env against single
envs, the SB3 adapter against DummyVecEnv, rollouts against env steps, compiled against
interpreted). ``examples(n)``: n examples in ``make test`` (the ``ci`` profile), ten times
as many in ``make test-slow``."""

import dataclasses
import math
import os

import numpy as np
from hypothesis import strategies as st

from rover_gym.envs.config import DEFAULT_RANDOMIZE, STEER_MODES
from rover_gym.envs.reward import REWARD_TERMS
from rover_gym.physics.vehicles import VehicleParams
from rover_gym.tasks import POINT_TURN, TASKS


def examples(n: int) -> int:
    """``n`` under the ``ci`` profile, ``10 n`` under ``slow``."""
    return n * (10 if os.environ.get("HYPOTHESIS_PROFILE") == "slow" else 1)


@st.composite
def vehicles(draw):
    """A preset, or a rover of 2 to 4 axles whose parameters all differ (mu_x from mu_y,
    track from track), on equal or (two axles) static loads; the cornering stiffness per
    unit of a wheel's mass as the presets' (30-37 N/rad/kg), so that the default substeps
    stay stable for the tire's spring."""
    if draw(st.booleans()):
        return draw(st.sampled_from(["mer", "lrv"]))
    n_axles = draw(st.integers(2, 4))
    front = draw(st.floats(0.4, 1.5))
    gaps = draw(st.lists(st.floats(0.3, 1.2), min_size=n_axles - 1, max_size=n_axles - 1))
    axle_x = tuple(front - sum(gaps[:k]) for k in range(n_axles))
    mass = draw(st.floats(50.0, 800.0))
    static = n_axles == 2 and axle_x[1] < 0.0 and draw(st.booleans())
    return VehicleParams(
        mass=mass,
        gravity=draw(st.floats(1.6, 9.81)),
        axle_x=axle_x,
        track=tuple(draw(st.lists(st.floats(1.0, 2.2), min_size=n_axles, max_size=n_axles))),
        yaw_inertia=mass * draw(st.floats(0.2, 0.8)),
        mu_y_max=draw(st.floats(0.3, 0.9)),
        mu_x_max=draw(st.floats(0.3, 0.9)),
        cornering_stiffness=draw(st.floats(15.0, 60.0)) * mass / (2 * n_axles),
        aligning_m0=draw(st.floats(0.0, 3.0)),
        aligning_c1=draw(st.floats(5.0, 30.0)),
        load_distribution="static" if static else "equal",
    )


@st.composite
def configurations(draw):
    """(steering, kwargs) over the documented ranges; substeps at least what the tire lag's
    stability needs at the drawn period, wheel speed and relaxation length."""
    steering = draw(st.sampled_from(["slip", "conventional"]))
    kw = {
        "vehicle": draw(vehicles()),
        "task": draw(st.sampled_from(TASKS + ((POINT_TURN,) if steering == "slip" else ()))),
        "reward_weights": dict(
            zip(
                REWARD_TERMS,
                draw(st.lists(st.floats(0.01, 5.0), min_size=6, max_size=6, unique=True)),
                strict=True,
            )
        ),
        "control_dt": draw(st.floats(0.02, 0.25)),
        "max_wheel_speed": draw(st.floats(0.5, 4.0)),
        "max_drive_power": draw(st.one_of(st.none(), st.floats(5.0, 200.0))),
        "rolling_resistance": draw(st.sampled_from([0.0, 0.01, 0.02, 0.08])),  # < every mu_x
        "interaction": draw(st.booleans()),
        "relaxation_length": draw(st.floats(0.05, 0.3)),
        "lag_damping_ratio": draw(st.floats(0.3, 2.0)),
        "target_speed": draw(st.floats(0.2, 2.5)),
        "max_cross_track": draw(st.floats(0.5, 5.0)),
        "lookahead": tuple(draw(st.lists(st.floats(0.0, 10.0), min_size=1, max_size=6))),
        "initial_offset": (draw(st.floats(0, 0.5)), draw(st.floats(0, 0.3)), draw(st.floats(0, 1))),
        "max_episode_steps": draw(st.one_of(st.none(), st.integers(3, 40))),
    }
    if draw(st.booleans()):
        kw["slope_deg"] = draw(st.floats(-20.0, 20.0))
    else:
        low = draw(st.floats(-20.0, 20.0))
        kw["slope_deg_range"] = (low, low + draw(st.floats(0.0, 10.0)))
    if draw(st.booleans()):
        low = draw(st.floats(0.2, 2.0))
        kw["target_speed_range"] = (low, low + draw(st.floats(0.0, 1.0)))
    keys = draw(st.lists(st.sampled_from(sorted(DEFAULT_RANDOMIZE)), unique=True))
    kw["randomize"] = {k: draw(st.floats(0.0, 0.3)) for k in keys}
    if kw["task"] == POINT_TURN:
        kw["turn_tolerance"] = draw(st.floats(0.005, 0.3))
        if draw(st.booleans()):
            kw["turn_angle"] = draw(st.floats(0.1, math.pi)) * draw(st.sampled_from([-1, 1]))
    if steering == "conventional":
        kw["steer_mode"] = draw(st.sampled_from(STEER_MODES))
        kw["max_steer_angle"] = draw(st.floats(0.2, 0.9))
        kw["max_steer_rate"] = draw(st.one_of(st.none(), st.floats(0.2, 3.0)))
    # any substeps: the kernel adds those the tire lag's stability needs, per rover and
    # period (the reference follows the documented rule); the exponential integrator takes
    # the lag exactly and adds none, so it gets substeps no longer than the default's 25 ms,
    # which the tire's spring needs (at these cornering stiffnesses) with either method
    kw["integrator"] = draw(st.sampled_from(["rk4", "etdrk4"]))
    fewest = 1 if kw["integrator"] == "rk4" else math.ceil(kw["control_dt"] / 0.025)
    kw["substeps"] = draw(st.integers(fewest, max(fewest, 6)))
    return steering, kw


@st.composite
def env_configurations(draw, slip_only: bool = False):
    """(steering, kwargs) of :func:`configurations` with what only the env fronts take
    (not the kernel's reference): observation and action noise and an action delay, now
    and then a soft soil (``terrain``), and now and then the user's own path (waypoints)
    instead of a task."""
    steering, kw = draw(configurations())
    if slip_only and steering != "slip":
        steering = "slip"
        for key in ("steer_mode", "max_steer_angle", "max_steer_rate"):
            kw.pop(key, None)
    if draw(st.booleans()):
        kw["obs_noise"] = draw(st.floats(0.0, 0.1))
        kw["action_noise"] = draw(st.floats(0.0, 0.2))
        kw["action_delay"] = draw(st.integers(0, 3))
    if draw(st.integers(0, 3)) == 0:  # soft soil: the soil's wheels are compiled apart
        kw["terrain"] = draw(st.sampled_from(["lunar_nominal", "mars_meridiani"]))
        if isinstance(kw["vehicle"], VehicleParams):  # a drawn rover gets its wheels
            kw["vehicle"] = dataclasses.replace(
                kw["vehicle"], wheel_radius=draw(st.floats(0.1, 0.4)),
                wheel_width=draw(st.floats(0.1, 0.3)),
            )  # fmt: skip
    if kw["task"] != POINT_TURN and draw(st.integers(0, 3)) == 0:
        bend = draw(st.floats(-2.0, 2.0))
        kw["path"] = np.array([[0.0, 0.0], [6.0, 0.5 * bend], [12.0, bend], [18.0, 0.0]])
        kw.pop("task")
    return steering, kw


def env_id(steering: str) -> str:
    """The flat id of a steering mode (a drawn slope or slope range rides in its kwargs)."""
    return "SlipSteerRover-v0" if steering == "slip" else "ConventionalSteerRover-v0"
