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
from rover_gym.physics.vehicles import LRV, MER
from rover_gym.tasks import Path, slalom

SLOPE = math.radians(10.0)
CURVATURE_STEP, HEADING_STEP = 0.002, math.radians(5.0)  # certify's defaults


def _documented_points(path, slope, curvature_step=CURVATURE_STEP, heading_step=HEADING_STEP):
    """certify's docstring rule, transcribed: samples grouped in bins of ``curvature_step``
    (signed, or of |curvature| on flat ground where left and right mirror) and, on a slope,
    of heading (wrapped, bins of ``heading_step``, the point at the bin's centre); each bin
    keeps its sharpest sample."""
    best = {}
    for kappa, heading in zip(path.curvature, path.heading, strict=True):
        key_k = abs(kappa) if slope == 0.0 else kappa
        wrapped = math.atan2(math.sin(heading), math.cos(heading))
        h_bin = 0 if slope == 0.0 else round(wrapped / heading_step)
        key = (round(key_k / curvature_step), h_bin)
        if key not in best or abs(key_k) > abs(best[key]):
            best[key] = key_k
    return [(k, key[1] * heading_step) for key, k in best.items()]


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


@pytest.mark.xfail(
    strict=True,
    reason="a point sits at its heading bin's centre, and "
    "round() bins do not nest when halved: a finer heading bin can lower the peak",
)
def test_a_finer_heading_bin_on_a_slope_never_lowers_the_peak():
    """The Mars rover's slalom across 10 degrees at 0.5 m/s: its peak at heading bins of
    2.5 degrees falls below the one at 5 degrees (0.98191 against 0.98215 when measured),
    so the binned certificate is neither a bound nor monotone in its step. Strict: this
    fails once a refinement can no longer lower the peak."""
    path = slalom()
    coarse = feasibility.certify(MER, "slip", path, 0.5, SLOPE)
    fine = feasibility.certify(MER, "slip", path, 0.5, SLOPE, heading_step=HEADING_STEP / 2)
    assert fine.peak_friction >= coarse.peak_friction
