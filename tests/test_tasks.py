"""Reference paths and path-relative errors (rover_gym.tasks)."""

import math

import numpy as np
import pytest

from rover_gym import tasks


def test_circle_is_a_true_circle_and_closes():
    path = tasks.circle(radius=7.0)
    # exact arcs: every sample lies on the circle centred at (0, R)
    np.testing.assert_allclose(np.hypot(path.x, path.y - 7.0), 7.0, atol=1e-9)
    # geometry of that circle: the point at heading h is (R sin h, R (1 - cos h)), so the
    # heading is the angle the radius to the point has swept, and the end of the path, an
    # arc of its length L (the lap rounded to whole samples), is at angle L / R
    swept = np.unwrap(np.arctan2(path.x, 7.0 - path.y))
    np.testing.assert_allclose(path.heading, swept, atol=1e-9)
    angle = path.length / 7.0
    end = (7.0 * math.sin(angle), 7.0 * (1 - math.cos(angle)))
    assert (path.x[-1], path.y[-1]) == pytest.approx(end, abs=1e-9)
    # every chord of a circle of radius R over an arc ds is 2 R sin(ds / 2R)
    chords = np.hypot(np.diff(path.x), np.diff(path.y))
    np.testing.assert_allclose(chords, 2 * 7.0 * math.sin(path.spacing / 14.0), rtol=1e-9)
    right = tasks.circle(radius=7.0, direction=-1)
    assert right.y[50] < 0


def test_paths_start_at_the_origin_heading_x():
    rng = np.random.default_rng(0)
    for name in tasks.TASKS:
        path = tasks.make_path(name, rng=rng)
        assert (path.x[0], path.y[0], path.heading[0]) == (0.0, 0.0, 0.0)
        assert path.length > 5.0
        # the headings are the directions of travel: each chord points along the mean of
        # the headings at its ends (exact for the arcs, to first order in the curvature)
        chord = np.arctan2(np.diff(path.y), np.diff(path.x))
        mean = 0.5 * (path.heading[1:] + path.heading[:-1])
        np.testing.assert_allclose(np.angle(np.exp(1j * (chord - mean))), 0.0, atol=1e-9)


def test_figure_eight_and_traverse_turn_geometry():
    f8 = tasks.figure_eight(radius=10.0)
    assert np.hypot(f8.x[-1], f8.y[-1]) < 0.1  # returns to the crossing point
    assert f8.y.max() == pytest.approx(20.0, abs=1e-3) and f8.y.min() == pytest.approx(
        -20.0, abs=1e-3
    )
    tt = tasks.traverse_turn(leg=15.0, radius=5.0)
    assert tt.heading[-1] == pytest.approx(math.pi, abs=1e-12)  # back along -X
    assert tt.y[-1] == pytest.approx(10.0, abs=0.01)  # one diameter up-slope


def test_random_paths_are_seeded_and_bounded():
    a = tasks.random_path(np.random.default_rng(3), min_radius=5.0)
    b = tasks.random_path(np.random.default_rng(3), min_radius=5.0)
    c = tasks.random_path(np.random.default_rng(4), min_radius=5.0)
    np.testing.assert_array_equal(a.curvature, b.curvature)
    assert not np.array_equal(a.curvature, c.curvature)
    assert np.abs(a.curvature).max() <= 1 / 5.0 + 1e-12
    # it ramps in over the first 3 m from straight: the heading turned by then is at most the
    # integral of a ramp from 0 to the peak curvature, 3 m x 0.2 / 2 = 0.3 rad
    for path in (a, c):
        at_3m = int(round(3.0 / path.spacing))
        assert abs(path.heading[at_3m]) <= 0.5 * 3.0 / 5.0 + 1e-12


def test_cross_track_and_heading_error_signs():
    batch = tasks.straight(10.0).batch()
    state = np.array([[3.0, 0.4, 0.1]])  # left of the path, nose to the left
    err = tasks.path_errors(batch, state, np.zeros(1, dtype=np.int64))
    assert err.cross_track[0] == pytest.approx(0.4)
    assert err.heading_error[0] == pytest.approx(0.1)
    assert err.progress[0] == pytest.approx(3.0, abs=1e-9)
    circle = tasks.circle(radius=5.0).batch()
    inside = tasks.path_errors(circle, np.array([[0.0, 1.0, 0.0]]), np.zeros(1, dtype=np.int64))
    assert inside.cross_track[0] == pytest.approx(1.0, abs=1e-3)  # centre side is left


def test_projection_follows_the_right_branch_of_a_figure_eight():
    path = tasks.figure_eight(radius=10.0)
    batch = path.batch()
    hint = np.zeros(1, dtype=np.int64)
    # walk along the path: the progress must grow monotonically through the crossing
    progress = []
    for k in range(0, path.n_points, 5):
        state = np.array([[path.x[k], path.y[k] + 0.3, path.heading[k]]])
        err = tasks.path_errors(batch, state, hint)
        hint = err.index
        progress.append(err.progress[0])
    assert np.all(np.diff(progress) > 0)


def test_curvature_ahead_interpolates_and_ends_at_zero():
    batch = tasks.figure_eight(radius=10.0).batch()
    kappa = tasks.curvature_ahead(batch, np.array([0.0]), [0.0, 1.0, 70.0, 1e4])
    np.testing.assert_allclose(kappa[0], [0.1, 0.1, -0.1, 0.0])


def test_path_batch_widens_for_longer_paths():
    batch = tasks.PathBatch.stack([tasks.straight(2.0), tasks.straight(3.0)])
    batch.set(0, tasks.straight(10.0))
    assert batch.x.shape[1] == tasks.straight(10.0).n_points
    np.testing.assert_allclose(batch.length, [10.0, 3.0])
    np.testing.assert_allclose(batch.x[1, -1], 3.0)  # padding repeats the end


def test_bad_input():
    with pytest.raises(ValueError):
        tasks.make_path("spiral")
    with pytest.raises(ValueError):
        tasks.make_path("random")
    with pytest.raises(ValueError):
        tasks.circle(radius=-1.0)
    with pytest.raises(ValueError):
        tasks.Path.from_curvature([0.0, np.nan])


# ---------------------------------------------------------------- paths from waypoints


def test_waypoints_on_a_circle_converge_to_its_curvature_and_geometry():
    # an independent route: waypoints on a half circle of 10 m. The spline through them
    # tends to the circle as the waypoints get denser (curvature 1/R on the middle third,
    # away from the natural ends' zero curvature; every sample at distance R from the centre)
    errors = []
    for n in (16, 32, 64):
        angles = np.linspace(0.0, math.pi, n)
        pts = np.stack([10 * np.sin(angles), 10 * (1 - np.cos(angles))], axis=1)
        path = tasks.from_waypoints(pts, min_radius=5.0)
        assert path.spacing == tasks.PATH_SPACING
        steps = np.hypot(np.diff(path.x), np.diff(path.y))
        np.testing.assert_allclose(steps, tasks.PATH_SPACING, rtol=1e-4)  # by arc length
        middle = slice(path.n_points // 3, 2 * path.n_points // 3)
        errors.append(
            (
                np.max(np.abs(path.curvature[middle] / 0.1 - 1)),
                np.max(np.abs(np.hypot(path.x, path.y - 10.0) - 10.0)),
            )
        )
        # heading and curvature agree: the heading (from the tangent) is the integral of the
        # curvature (from the second derivatives) over the arc length
        turned = np.cumsum(0.5 * (path.curvature[1:] + path.curvature[:-1]) * path.spacing)
        np.testing.assert_allclose(path.heading[1:] - path.heading[0], turned, atol=5e-4)
        assert (path.x[0], path.y[0]) == (0.0, 0.0)
        assert path.length == pytest.approx(10 * math.pi, abs=0.02)
    for coarse, fine in zip(errors[:-1], errors[1:], strict=True):
        assert fine[0] < coarse[0] / 4 and fine[1] < coarse[1] / 3  # converging
    assert errors[-1][0] < 2e-4 and errors[-1][1] < 2e-3


def test_two_waypoints_give_a_straight_line_in_the_users_frame():
    path = tasks.from_waypoints([[1.0, 2.0], [4.0, 6.0]])
    np.testing.assert_allclose(path.curvature, 0.0, atol=1e-12)
    np.testing.assert_allclose(path.heading, math.atan2(4, 3), atol=1e-12)
    assert path.length == pytest.approx(5.0, abs=tasks.PATH_SPACING)
    assert (path.x[0], path.y[0]) == (1.0, 2.0)


def test_the_issues_example_path():
    path = tasks.from_waypoints([[0, 0], [10, 0], [20, 5]])
    assert path.x[-1] == pytest.approx(20.0, abs=0.11) and path.y[-1] == pytest.approx(5, abs=0.1)
    assert np.max(np.abs(path.curvature)) < 1 / 5.0


def test_read_waypoints_reads_csv_with_or_without_a_header(tmp_path):
    plain = tmp_path / "plain.csv"
    plain.write_text("0, 0\n10, 0\n\n20, 5\n")
    named = tmp_path / "named.csv"
    named.write_text("x,y\n0,0\n10,0\n20,5\n")
    for file in (plain, named):
        np.testing.assert_array_equal(tasks.read_waypoints(file), [[0, 0], [10, 0], [20, 5]])
    bad = tmp_path / "bad.csv"
    bad.write_text("x,y\n0,0\n1,2,3\n")
    with pytest.raises(ValueError, match="line 3 has 3 columns"):
        tasks.read_waypoints(bad)
    words = tmp_path / "words.csv"
    words.write_text("0,0\nten,0\n")
    with pytest.raises(ValueError, match="line 2 is not two numbers"):
        tasks.read_waypoints(words)


@pytest.mark.parametrize(
    "points, kwargs, match",
    [
        ([[0, 0]], {}, "at least 2 waypoints"),
        ([0, 1, 2], {}, r"\(N, 2\)"),
        ([[0, 0], [1, float("nan")]], {}, "waypoint 1 is not finite"),
        ([[0, 0], [1, 0], [1, 0], [2, 0]], {}, "waypoints 1 and 2 are the same point"),
        ([[0, 0], [2, 0], [2, 2], [0, 2]], {}, "curvature reaches"),  # a tight square
        ([[0, 0], [1, 0]], {"min_radius": 0.0}, "min_radius"),
        ([[0, 0], [1, 0]], {"spacing": -1.0}, "spacing"),
    ],
)
def test_bad_waypoints_are_refused_naming_the_problem(points, kwargs, match):
    with pytest.raises(ValueError, match=match):
        tasks.from_waypoints(points, **kwargs)
