"""The feasibility certificate against routes written here: its points against the binning
rule its docstring states, its stability against eigenvalues of a finite-difference
Jacobian of the equations of motion (eq. 27) at each point's steady state, its peak and
worst point against the points solved one by one, and left and right turns on a slope,
which the physics tells apart, certified apart."""

import math

import numpy as np
import pytest

from rover_gym.analysis import feasibility
from rover_gym.physics import dynamics
from rover_gym.physics.vehicles import LRV, MER, VehicleParams
from rover_gym.tasks import Path, slalom

SLOPE = math.radians(10.0)
CURVATURE_STEP, HEADING_STEP = 0.002, math.radians(5.0)  # certify's defaults


def _documented_points(path, slope, curvature_step=CURVATURE_STEP, heading_step=HEADING_STEP):
    """certify's docstring rule, transcribed: samples grouped in bins [k step, (k + 1)
    step) of curvature (signed, or |curvature| on flat ground where left and right mirror)
    and, on a slope, of heading (wrapped); each bin gives its sharpest sample, at that
    sample's own curvature and heading (heading 0 on flat ground)."""
    best = {}
    for kappa, heading in zip(path.curvature, path.heading, strict=True):
        key_k = abs(kappa) if slope == 0.0 else kappa
        wrapped = 0.0 if slope == 0.0 else math.atan2(math.sin(heading), math.cos(heading))
        key = (math.floor(key_k / curvature_step), math.floor(wrapped / heading_step))
        if key not in best or abs(key_k) > abs(best[key][0]):
            best[key] = (key_k, wrapped)
    return list(best.values())


def _lateral_eigenvalues(vehicle, res):
    """Eigenvalues of d[dv/dt, dr/dt]/d[v, r] at fixed u and inputs, by central differences
    of dynamics.derivatives (the equations of motion, not the solver's analytic Jacobian)."""
    state = np.array([0.0, 0.0, res.heading, res.u, res.v, res.r])
    jac = np.empty((2, 2))
    for col, index in enumerate((4, 5)):
        h = 1e-6 * max(1.0, abs(state[index]))
        up, down = state.copy(), state.copy()
        up[index] += h
        down[index] -= h
        d_up = dynamics.derivatives(vehicle, up, res.steer, res.drive, res.slope)
        d_down = dynamics.derivatives(vehicle, down, res.steer, res.drive, res.slope)
        jac[:, col] = (d_up[[4, 5]] - d_down[[4, 5]]) / (2.0 * h)
    return np.linalg.eigvals(jac)


def _solved(vehicle, steering, points, speed, slope):
    return [
        feasibility.curve_steady_state(vehicle, steering, k, speed, slope, heading, course=True)
        for k, heading in points
    ]


@pytest.mark.parametrize(
    "vehicle, speed, expect_stable",
    [(LRV, 1.71, False), (MER, 0.5, True)],
    ids=["lrv-1.71", "mer-0.5"],
)
def test_stability_and_points_of_a_slalom_on_a_slope_match_eigenvalues_computed_here(
    vehicle, speed, expect_stable
):
    """The slip-steered slalom across 10 degrees: as many points as the binning rule gives;
    unstable_points is the count of points whose finite-difference eigenvalues have a
    positive real part; stable only when there is none; peak and worst are the largest
    friction use of the points solved one by one."""
    path = slalom()
    cert = feasibility.certify(vehicle, "slip", path, speed, SLOPE)
    points = _documented_points(path, SLOPE)
    assert cert.points == len(points)
    solved = _solved(vehicle, "slip", points, speed, SLOPE)
    assert all(res.converged for res in solved)
    unstable = sum(bool(np.max(_lateral_eigenvalues(vehicle, res).real) > 0.0) for res in solved)
    assert cert.unstable_points == unstable
    assert cert.stable is expect_stable
    assert (unstable == 0) is expect_stable
    if not expect_stable:
        assert 0 < unstable < len(points)  # a mix: the count is not all-or-nothing
    peaks = [res.peak_friction for res in solved]
    worst = int(np.argmax(peaks))
    assert cert.peak_friction == pytest.approx(peaks[worst], rel=1e-9)
    assert cert.worst["curvature"] == pytest.approx(points[worst][0], abs=1e-12)
    assert cert.worst["heading"] == pytest.approx(points[worst][1], abs=1e-12)


def _arc(direction, radius=5.0, angle_deg=30.0, n=60):
    """An arc from heading 0 (along the contour line): turning left it climbs the slope,
    turning right (its mirror image in the contour line) it descends."""
    spacing = math.radians(angle_deg) * radius / (n - 1)
    return Path.from_curvature(np.full(n, direction / radius), spacing=spacing)


def test_left_and_right_turns_on_a_slope_are_certified_apart():
    """Mirrored in the contour line, a left turn from heading h needs a lateral force
    m (V^2 k + g sin(slope) cos h) and the right turn m (g sin(slope) cos h - V^2 k): the
    left turn's peak is the higher, by more than the solver's tolerance. Each peak is the
    one of its own points (signed curvature) solved one by one."""
    speed = 1.0
    peaks = {}
    for direction in (1, -1):
        path = _arc(direction)
        cert = feasibility.certify(MER, "slip", path, speed, SLOPE)
        points = _documented_points(path, SLOPE)
        assert {np.sign(k) for k, _ in points} == {direction}
        solved = _solved(MER, "slip", points, speed, SLOPE)
        assert cert.peak_friction == pytest.approx(max(r.peak_friction for r in solved), rel=1e-9)
        peaks[direction] = cert.peak_friction
    assert peaks[1] > peaks[-1] + 1e-3


def test_a_finer_curvature_bin_on_flat_ground_keeps_the_peak():
    """On flat ground the heading plays no part and every curvature step keeps the path's
    sharpest sample, so refining the step leaves the peak where it was."""
    path = slalom()
    flat = feasibility.certify(LRV, "slip", path, 1.0)
    for step in (CURVATURE_STEP / 2, CURVATURE_STEP / 4):
        fine = feasibility.certify(LRV, "slip", path, 1.0, curvature_step=step)
        assert fine.points > flat.points
        assert fine.peak_friction == pytest.approx(flat.peak_friction, rel=1e-12)


@pytest.mark.parametrize("vehicle, speed", [(MER, 0.5), (LRV, 1.71)], ids=["mer", "lrv"])
def test_a_finer_bin_on_a_slope_never_lowers_the_peak(vehicle, speed):
    """Dividing curvature_step or heading_step by an integer splits every bin, and a
    bin's sharpest sample is the sharpest of the part it falls in: the finer points hold
    the coarser ones, so the peak does not fall. (With points at their bins' centres, as
    the certificate once had them, halving the heading step lowered the Mars rover's peak
    on this slalom.)"""
    path = slalom()
    coarse = feasibility.certify(vehicle, "slip", path, speed, SLOPE)
    coarse_points = set(_documented_points(path, SLOPE))
    for kw in (
        {"curvature_step": CURVATURE_STEP / 2},
        {"heading_step": HEADING_STEP / 2},
        {"curvature_step": CURVATURE_STEP / 4, "heading_step": HEADING_STEP / 3},
    ):
        fine_points = set(_documented_points(path, SLOPE, **kw))
        assert coarse_points <= fine_points, kw
        fine = feasibility.certify(vehicle, "slip", path, speed, SLOPE, **kw)
        assert fine.points == len(fine_points)
        assert fine.peak_friction >= coarse.peak_friction, kw


def _rovers():
    """A 3- and a 4-axle rover with every parameter apart from the presets', and a 2-axle
    one on static loads (front and rear axles loaded by the statics of its axle distances)."""
    common = dict(mass=300.0, gravity=3.71, yaw_inertia=180.0, mu_y_max=0.55, mu_x_max=0.65,
                  cornering_stiffness=1800.0, aligning_m0=1.3, aligning_c1=18.0)  # fmt: skip
    return [
        VehicleParams(axle_x=(0.9, 0.1, -0.7), track=(1.6, 1.7, 1.8), **common),
        VehicleParams(axle_x=(1.2, 0.4, -0.4, -1.1), track=(1.5, 1.6, 1.6, 1.7), **common),
        VehicleParams(
            axle_x=(0.8, -1.2), track=(1.6, 1.8), load_distribution="static", **common
        ),  # fmt: skip
    ]


@pytest.mark.parametrize("steering", ["slip", "conventional"])
@pytest.mark.parametrize("vehicle", _rovers(), ids=["3-axle", "4-axle", "2-axle-static"])
def test_certificates_of_n_axle_rovers_and_static_loads_hold_the_equations(vehicle, steering):
    """On a slalom across 5 degrees at 0.5 m/s, every point's steady state is one of the
    equations of motion (eq. 27 through dynamics.derivatives: no acceleration, the yaw rate
    V k the course needs, the velocity along the point's heading), on the loads of the
    rover's own distribution; each wheel's friction use, computed here from its forces and
    load, gives the certificate's peak."""
    slope, speed = math.radians(5.0), 0.5
    path = slalom()
    cert = feasibility.certify(vehicle, steering, path, speed, slope)
    points = _documented_points(path, slope)
    assert cert.points == len(points) and cert.feasible
    weight = vehicle.mass * vehicle.gravity * math.cos(slope)
    if vehicle.load_distribution == "static":  # front m g b / l, rear m g a / l, per axle
        a, b = vehicle.axle_x[0], -vehicle.axle_x[1]
        loads = np.repeat([weight * b / (a + b) / 2, weight * a / (a + b) / 2], 2)
    else:
        loads = np.full(vehicle.n_wheels, weight / vehicle.n_wheels)
    np.testing.assert_allclose(
        feasibility.curve_steady_state(vehicle, steering, 0.0, speed, slope, 0.0).fz,
        loads, rtol=1e-12,
    )  # fmt: skip
    peak = 0.0
    for (k, heading), res in zip(points, _solved(vehicle, steering, points, speed, slope),
                                 strict=True):  # fmt: skip
        assert res.converged
        state = np.array([0.0, 0.0, res.heading, res.u, res.v, res.r])
        rates = dynamics.derivatives(vehicle, state, res.steer, res.drive, slope)
        np.testing.assert_allclose(rates[3:5], 0.0, atol=1e-7 * vehicle.gravity)
        assert rates[5] == pytest.approx(0.0, abs=1e-7)
        assert res.r == pytest.approx(speed * k, rel=1e-6, abs=1e-9)
        course = res.heading + math.atan2(res.v, res.u)  # the velocity's direction
        assert math.remainder(course - heading, 2 * math.pi) == pytest.approx(0.0, abs=1e-7)
        use = np.hypot(
            res.drive / (vehicle.mu_x_max * res.fz), res.fy / (vehicle.mu_y_max * res.fz)
        )
        peak = max(peak, float(use.max()))
    assert cert.peak_friction == pytest.approx(peak, rel=1e-9)


def test_the_course_is_found_however_slowly_the_yaw_iteration_contracts():
    """solve_at_course finds yaw + beta(yaw) = course where beta follows the yaw by nearly
    as much as the yaw itself (beta = 0.2 - 0.97 (yaw - 0.8) + 0.05 (yaw - 0.8)^2, course 1:
    the yaw 0.8; the plain fixed-point iteration shrinks its step by about 0.97 a round and
    needs some 600 to settle to 1e-9), and the
    buggy's slip slalom at 1 m/s across 10 degrees, where the plain iteration had not
    settled in 20 steps, certifies with every point on its course."""
    from types import SimpleNamespace

    calls = []

    def at_yaw(yaw):
        calls.append(yaw)
        d = yaw - 0.8
        return SimpleNamespace(converged=True, beta=0.2 - 0.97 * d + 0.05 * d * d, heading=yaw)

    res = feasibility.solve_at_course(at_yaw, 1.0)
    assert res.converged and len(calls) <= 12
    assert res.heading == pytest.approx(0.8, abs=1e-8)
    assert res.heading + res.beta == pytest.approx(1.0, abs=1e-9)
    cert = feasibility.certify(LRV, "slip", slalom(), 1.0, SLOPE)
    assert "did not settle" not in cert.worst.get("reason", "")
    points = _documented_points(slalom(), SLOPE)
    for (_, heading), res in zip(points, _solved(LRV, "slip", points, 1.0, SLOPE), strict=True):
        if res.converged:
            course = res.heading + math.atan2(res.v, res.u)
            assert math.remainder(course - heading, 2 * math.pi) == pytest.approx(0.0, abs=1e-8)
