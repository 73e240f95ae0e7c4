"""The feasibility certificate and the steady states on sloped curves it is built on.

Every expected value comes from another route than the one under test: the equations of
motion (:func:`rover_gym.physics.dynamics.derivatives`) at the solved point, the closed form of the
straight traverse (eq. 52), the flat-ground solver, the kinematic limit V -> 0, the friction
limit V^2/R = mu_y g and tan(slope) = mu_y.
"""

import math

import numpy as np
import pytest

from rover_gym import tasks
from rover_gym.analysis import feasibility, steady_state
from rover_gym.physics import dynamics, steering
from rover_gym.physics.vehicles import LRV, MER

DEG = math.pi / 180


def _rates(vehicle, res):
    """d[u, v, r]/dt of eq. 27 at a solved steady state (heading frozen at res.heading)."""
    state = np.array([0.0, 0.0, res.heading, res.u, res.v, res.r])
    return dynamics.derivatives(vehicle, state, res.steer, res.drive, slope=res.slope)[3:]


@pytest.mark.parametrize("vehicle", [MER, LRV], ids=["mer", "lrv"])
@pytest.mark.parametrize("steering_mode", ["slip", "conventional"])
@pytest.mark.parametrize(
    "curvature, slope_deg, heading_deg",
    [(0.05, 0.0, 0.0), (-0.05, 8.0, 0.0), (0.03, 10.0, 60.0), (0.0, 12.0, -30.0)],
)
def test_curve_steady_state_balances_the_equations_of_motion(
    vehicle, steering_mode, curvature, slope_deg, heading_deg
):
    # quasi-steady: du/dt = dv/dt = dr/dt = 0 of eq. 27 with the slope at that heading, and
    # the yaw rate is the path's: r = V k
    speed = 0.8
    res = feasibility.curve_steady_state(
        vehicle, steering_mode, curvature, speed, slope_deg * DEG, heading_deg * DEG
    )
    assert res.converged, res.reason
    assert res.r == pytest.approx(speed * curvature, abs=1e-9)
    assert math.hypot(res.u, res.v) == pytest.approx(speed, rel=1e-12)
    scale = np.array([vehicle.gravity, vehicle.gravity, vehicle.gravity / vehicle.wheelbase])
    np.testing.assert_allclose(_rates(vehicle, res) / scale, 0.0, atol=1e-9)
    if steering_mode == "slip":  # unsteered wheels, forces of eq. 44
        np.testing.assert_array_equal(res.steer, 0.0)
        np.testing.assert_allclose(
            res.drive, steering.slip_drive_forces(vehicle, res.fx, res.dfx), rtol=1e-12
        )


@pytest.mark.parametrize("vehicle", [MER, LRV], ids=["mer", "lrv"])
@pytest.mark.parametrize("slope_deg, heading_deg", [(10.0, 0.0), (15.0, 20.0)])
def test_slip_traverse_at_zero_curvature_is_eq_52(vehicle, slope_deg, heading_deg):
    # eq. 52 neglects the Fx-Fy interaction: the closed form and the solver without it agree
    closed = steady_state.slip_slope_straight(vehicle, slope_deg * DEG, heading_deg * DEG)
    res = feasibility.curve_steady_state(
        vehicle, "slip", 0.0, 1.0, slope_deg * DEG, heading_deg * DEG, interaction=False
    )
    assert res.converged and closed.converged
    assert res.dfx == pytest.approx(closed.dfx, rel=1e-8)
    assert res.beta == pytest.approx(closed.beta, rel=1e-8)
    np.testing.assert_allclose(res.friction, closed.friction, rtol=1e-8)


@pytest.mark.parametrize("vehicle", [MER, LRV], ids=["mer", "lrv"])
def test_zero_slope_is_the_flat_solver(vehicle):
    # slip: the flat solver at R = 1/k; conventional: a steady state of the flat solver held
    # at the angle found has the same state and that angle's kinematic limit at low speed
    k, speed = 1.0 / 12.0, 1.2
    res = feasibility.curve_steady_state(vehicle, "slip", k, speed)
    flat = steady_state.slip_steady_state(vehicle, 12.0, speed)
    assert res.dfx == pytest.approx(flat.dfx, rel=1e-10)
    conv = feasibility.curve_steady_state(vehicle, "conventional", k, speed)
    again = steady_state.dynamic_steady_state(vehicle, None, speed, steer=conv.steer)
    assert again.r == pytest.approx(speed * k, rel=1e-9)
    slow = feasibility.curve_steady_state(vehicle, "conventional", k, 1e-3)
    kinematic = float(steering.min_radius_angle(vehicle, 12.0))  # eq. 34: the V -> 0 limit
    np.testing.assert_allclose(
        slow.steer, steering.ackermann_angles(vehicle, kinematic, -kinematic), rtol=1e-4, atol=1e-12
    )


def test_front_steering_uses_only_the_front_axle():
    res = feasibility.curve_steady_state(MER, "conventional", 0.1, 0.5, steer_mode="front")
    assert res.converged
    assert res.r == pytest.approx(0.05, rel=1e-9)
    assert np.all(res.steer[:2] > 0) and np.all(res.steer[2:] == 0.0)


def test_friction_utilisation_is_the_ellipse_of_the_wheel_forces():
    res = steady_state.slip_steady_state(MER, 5.0, 1.0)
    expected = np.hypot(res.drive / (MER.mu_x_max * res.fz), res.fy / (MER.mu_y_max * res.fz))
    np.testing.assert_allclose(res.friction, expected, rtol=1e-12)
    assert res.peak_friction == pytest.approx(expected.max(), rel=1e-12)
    np.testing.assert_allclose(res.fz, MER.wheel_loads(0.0))


def test_certificate_of_a_circle_beyond_the_friction_limit_is_infeasible():
    # V^2/R > mu_y g: no lateral force can hold the circle, whatever the steering
    speed = math.sqrt(1.05 * MER.mu_y_max * MER.gravity * 5.0)
    for mode in ("slip", "conventional"):
        cert = feasibility.certify(MER, mode, tasks.circle(5.0), speed)
        assert cert.verdict == "infeasible" and not cert.feasible, mode
        assert cert.worst["reason"]
        assert cert.stable is None


@pytest.mark.parametrize("vehicle", [MER, LRV], ids=["mer", "lrv"])
def test_certificate_of_a_traverse_against_the_side_force_balance(vehicle):
    """Straight across a slope the wheels must hold m g sin(slope) against a capacity of
    mu_y m g cos(slope), so the mean friction use is tan(slope) / mu_y and the peak at
    least that (a necessary condition, whatever the sharing between wheels); above
    tan(slope) = mu_y no steady state exists."""
    for share in (0.3, 0.5):
        slope = math.atan(share * vehicle.mu_y_max)
        for mode in ("slip", "conventional"):
            cert = feasibility.certify(vehicle, mode, tasks.straight(10.0), 0.5, slope)
            assert cert.feasible, (mode, cert)
            assert cert.peak_friction >= share - 1e-9, (mode, cert.peak_friction)
            assert cert.verdict == ("marginal" if cert.margin < feasibility.MARGIN else "feasible")
    slope = math.atan(1.02 * vehicle.mu_y_max)
    for mode in ("slip", "conventional"):
        cert = feasibility.certify(vehicle, mode, tasks.straight(10.0), 0.5, slope)
        assert cert.verdict == "infeasible", (mode, cert)


def test_certificate_margin_is_the_worst_point_of_the_path():
    # a straight traverse is one point; its peak is the steady state's largest utilisation
    slope = 10 * DEG
    cert = feasibility.certify(LRV, "slip", tasks.straight(20.0), 1.0, slope)
    res = feasibility.curve_steady_state(LRV, "slip", 0.0, 1.0, slope, 0.0, course=True)
    assert cert.points == 1 and cert.feasible
    assert cert.peak_friction == pytest.approx(res.peak_friction, rel=1e-12)
    assert cert.margin == pytest.approx(1.0 - res.peak_friction, rel=1e-12)
    assert cert.verdict == ("feasible" if res.peak_friction <= 0.8 else "marginal")
    # a traverse-and-turn adds the turn's points: its peak is at least the straight one's
    turn = feasibility.certify(LRV, "slip", tasks.traverse_turn(10.0, 20.0), 1.0, slope)
    assert turn.points > 1
    assert turn.peak_friction >= cert.peak_friction


def test_certificate_on_flat_ground_has_one_point_per_curvature():
    # a circle on flat ground: every sample has the same curvature (one point, heading 0)
    cert = feasibility.certify(MER, "slip", tasks.circle(20.0), 1.0)
    assert cert.points == 1 and cert.verdict == "feasible"
    direct = steady_state.slip_steady_state(MER, 20.0, 1.0)
    assert cert.peak_friction == pytest.approx(direct.peak_friction, rel=1e-12)
    # on a slope the heading turns through 360 degrees: one point per 5 degree bin
    sloped = feasibility.certify(MER, "slip", tasks.circle(20.0), 1.0, 5 * DEG)
    assert sloped.points == pytest.approx(360 / 5, abs=2)


def test_certificate_marks_the_tight_slip_turns_of_the_lunar_buggy_marginal():
    """The buggy's 10 m circle at 1 m/s: slip steering's certificate is the slip steady
    state solved directly (steady_state.slip_steady_state, another solver) and, as the
    paper finds, it uses far more friction than conventional steering, whose peak is at
    least the lateral acceleration's share V^2 / (R mu_y g); each verdict follows the
    documented margin."""
    radius, speed = 10.0, 1.0
    cert = feasibility.certify(LRV, "slip", tasks.circle(radius), speed)
    direct = steady_state.slip_steady_state(LRV, radius, speed)
    assert cert.peak_friction == pytest.approx(direct.peak_friction, rel=1e-9)
    conv = feasibility.certify(LRV, "conventional", tasks.circle(radius), speed)
    assert conv.peak_friction >= speed**2 / (radius * LRV.mu_y_max * LRV.gravity)
    assert cert.peak_friction > 2.0 * conv.peak_friction
    for c in (cert, conv):
        assert c.verdict == ("marginal" if c.margin < feasibility.MARGIN else "feasible")
    assert (cert.verdict, conv.verdict) == ("marginal", "feasible")


def test_certify_task_builds_the_env_path():
    cert = feasibility.certify_task("mer", "slip", "straight", 1.0, slope_deg=10.0, length=20.0)
    direct = feasibility.certify(MER, "slip", tasks.straight(20.0), 1.0, 10 * DEG)
    assert cert == direct
    assert cert.to_dict()["verdict"] == cert.verdict


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"vehicle": "rover9"}, "rover9"),
        ({"speed": -1.0}, "speed"),
        ({"speed": 0.0}, "speed"),
        ({"steering": "tank"}, "steering"),
        ({"steer_mode": "crab"}, "steer_mode"),
        ({"slope": math.pi / 2}, "slope"),
        ({"path": np.zeros((3, 2))}, "path"),
    ],
)
def test_certify_refuses_bad_input_naming_it(kwargs, match):
    args = {"vehicle": MER, "steering": "slip", "path": tasks.straight(5.0), "speed": 1.0}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        feasibility.certify(**args)


# ---------------------------------------------------------------- rover-steady --certify


def _cli(*args):
    import subprocess
    import sys

    return subprocess.run(
        [sys.executable, "-m", "rover_gym.commands.steady", *args], capture_output=True, text=True
    )


def test_cli_certify_prints_the_certificate_and_exits_1_when_infeasible():
    import json

    out = _cli("--vehicle", "lrv", "--mode", "slip", "--certify", "straight", "--slope", "10",
               "--speed", "1", "--path-length", "20", "--json")  # fmt: skip
    assert out.returncode == 0, out.stderr
    expected = feasibility.certify(LRV, "slip", tasks.straight(20.0), 1.0, 10 * DEG)
    assert json.loads(out.stdout) == expected.to_dict()
    fast = math.sqrt(1.05 * MER.mu_y_max * MER.gravity * 5.0)  # beyond V^2/R = mu_y g
    out = _cli("--mode", "dynamic", "--certify", "circle", "--radius", "5", "--speed", str(fast))
    assert out.returncode == 1 and "infeasible" in out.stdout


@pytest.mark.parametrize(
    "args",
    [
        ["--certify", "circle"],  # no speed
        ["--certify", "spiral", "--speed", "1"],
        ["--certify", "circle", "--speed", "-1"],
        ["--certify", "circle", "--speed", "1", "--mode", "slip-slope"],
        ["--certify", "straight", "--speed", "1", "--path-length", "-3"],
    ],
)
def test_cli_certify_bad_arguments_exit_2(args):
    out = _cli(*args)
    assert out.returncode == 2 and out.stderr.strip()


def _slope_frame_force(res):
    """The wheels' net force in the slope's frame (x along the contour line, y up-slope)
    at a straight steady state on soil: each wheel's drawbar pull along its mid-plane and
    lateral force across it, summed in the body frame and turned by the yaw."""
    c, s = np.cos(res.steer), np.sin(res.steer)
    pull = np.asarray(res.net_force, dtype=float)
    body_x = float(np.sum(pull * c - res.fy * s))
    body_y = float(np.sum(pull * s + res.fy * c))
    psi = res.heading
    return (body_x * math.cos(psi) - body_y * math.sin(psi),
            body_x * math.sin(psi) + body_y * math.cos(psi))  # fmt: skip


@pytest.mark.parametrize("steering_mode", ["slip", "conventional"])
def test_course_steady_state_travels_along_the_heading(steering_mode):
    """course=True: the direction of travel yaw + beta is the heading asked for, and the
    wheels' forces, turned into the slope's frame (a second route from the solver's body
    frame), push nothing along the contour line and hold the slope's pull m g sin(slope)
    across it. The body-yaw solve at yaw 0 is a steady state too, but it travels off the
    contour line, down-slope by its sideslip: not the path's."""
    slope = 10 * DEG
    res = feasibility.curve_steady_state(
        MER, steering_mode, 0.0, 1.0, slope, 0.0, terrain="lunar_nominal", course=True
    )
    assert res.converged
    assert res.heading + res.beta == pytest.approx(0.0, abs=1e-9)
    assert res.heading > 0.15  # the nose turned up-slope by the soil's large sideslip
    along, across = _slope_frame_force(res)
    assert along == pytest.approx(0.0, abs=1e-6 * MER.weight)
    assert across == pytest.approx(MER.weight * math.sin(slope), rel=1e-6)
    body = feasibility.curve_steady_state(
        MER, steering_mode, 0.0, 1.0, slope, 0.0, terrain="lunar_nominal"
    )
    assert body.heading == 0.0
    assert body.heading + body.beta < -0.15  # its course, down-slope of the contour line


def test_course_is_the_yaw_on_level_ground():
    """On level ground the heading does not enter: course=True is the same solve."""
    a = feasibility.curve_steady_state(MER, "slip", 0.05, 0.8, 0.0, 0.3, course=True)
    b = feasibility.curve_steady_state(MER, "slip", 0.05, 0.8, 0.0, 0.3)
    assert a.to_dict() == b.to_dict()


def test_no_straight_traverse_where_no_wheel_state_holds_the_slope():
    """The Mars rover on lunar soil across 15 degrees: over every command and slip angle
    of the soil's table (a wheel at the static load), no wheel state holds the slope's
    pull across its travel, tan(15 deg) of its load, and still pushes forward along it,
    so no straight traverse exists at any speed (an independent route: the table itself,
    searched on a grid). The certificate, solving at the course, says infeasible; at 10
    degrees the same search finds wheel states that do, and the certificate finds the
    traverse."""
    from rover_gym.analysis.steady_state.terrain import soil_contact

    table = soil_contact(MER, "lunar_nominal").table
    w0 = table.static_load
    q = np.linspace(0.0, 1.2, 241)[:, None]
    alpha = np.radians(np.linspace(0.0, 80.0, 161))[None, :]
    forces, _ = table.forces_for_torque(q * table.radius * w0, alpha, w0)
    pull, side = forces.drawbar_pull / w0, -forces.lateral_force / w0
    along = pull * np.cos(alpha) - side * np.sin(alpha)
    across = side * np.cos(alpha) + pull * np.sin(alpha)
    for deg, exists in ((15.0, False), (10.0, True)):
        holds = across >= math.tan(deg * DEG)
        assert bool(np.any(holds & (along >= 0.0))) == exists
        for mode in ("slip", "conventional"):
            cert = feasibility.certify(
                MER, mode, tasks.straight(20.0), 1.0, deg * DEG, terrain="lunar_nominal"
            )
            assert cert.feasible == exists, (deg, mode, cert.worst)


@pytest.mark.parametrize("steer_mode", ["ackermann", "two_angle", "front"])
def test_the_conventional_curve_returns_its_control_angle(steer_mode):
    # the wheels' angles are the steering law's at the returned control angle, and the
    # steady state turns at r = V k there
    res = feasibility.curve_steady_state(MER, "conventional", 0.1, 1.0, steer_mode=steer_mode)
    assert res.converged and math.isfinite(res.control_angle)
    expected = steering.control_steer(MER, res.control_angle, steer_mode)
    np.testing.assert_allclose(res.steer, expected, rtol=0, atol=1e-15)
    assert res.r == pytest.approx(1.0 * 0.1, abs=1e-9)
    assert res.to_dict()["control_angle"] == res.control_angle
    assert steady_state.dynamic_steady_state(MER, 10.0, 1.0).control_angle is None


def test_the_root_search_steps_past_a_gap_in_the_branch():
    # a function without values (NaN: no steady state) on part of the bracket: Brent's
    # method alone stops at the first NaN it meets; the search resamples and finds the
    # root of the valued stretch, and reports NaN where the root lies in the gap
    def with_gap(x, gap=(0.45, 0.55), root=0.3):
        return math.nan if gap[0] < x < gap[1] else math.tanh(5.0 * (x - root))

    with pytest.raises(ValueError):  # its first secant step lands in the gap
        feasibility.brentq(with_gap, 0.0, 1.0)
    ends = with_gap(0.0), with_gap(1.0)
    assert feasibility._root_on_branch(with_gap, 0.0, ends[0], 1.0, ends[1]) == pytest.approx(0.3)

    def root_in_gap(x):
        return with_gap(x, root=0.5)

    ends = root_in_gap(0.0), root_in_gap(1.0)
    assert math.isnan(feasibility._root_on_branch(root_in_gap, 0.0, ends[0], 1.0, ends[1]))
