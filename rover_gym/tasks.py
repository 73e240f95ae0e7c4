"""Reference paths and path-relative errors for the rover environments.

A path is a curvature profile kappa(s) sampled every ``spacing`` metres of arc length and
integrated exactly as a chain of circular arcs, so a constant curvature gives a true circle.
The named tasks' paths start at the origin heading along +X (across the slope of the sloped
variants, whose Y axis points up-slope); :func:`from_waypoints` fits a path through the
user's own waypoints, in their frame. Everything here is usable without an environment::

    from rover_gym import tasks
    path = tasks.make_path("figure_eight", radius=10.0)
    err = tasks.path_errors(path.batch(), state[None], hint=np.zeros(1, int))

Signs: the cross-track error is positive when G lies to the left of the path; the heading
error is psi minus the path heading, wrapped to [-pi, pi).

The projection on the path and the curvature look-up are written once, as the compiled
scalar functions :func:`closest_point` and :func:`curvature_at` that the env kernel calls;
the batched functions map them. The reward terms are the env's
(:mod:`rover_gym.envs.reward`).

One module: the tasks' reference paths and the errors measured against them share the
path arrays and the compiled projection that the env kernel inlines.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.interpolate import CubicSpline

from . import _jit
from ._jit import JIT_OPTIONS
from ._vmath import clip

__all__ = [
    "PATH_SPACING",
    "sample_count",
    "TASKS",
    "Path",
    "PathBatch",
    "PathErrors",
    "make_path",
    "circle",
    "straight",
    "figure_eight",
    "slalom",
    "traverse_turn",
    "random_path",
    "from_waypoints",
    "read_waypoints",
    "as_path",
    "path_errors",
    "curvature_ahead",
    "wrap_angle",
    "wrap",
    "closest_point",
    "turn_errors",
    "task_errors",
    "turn_done",
    "point_turn",
    "check_turn_angle",
    "POINT_TURN",
    "TURN_ANGLE_RANGE",
    "TURN_TOLERANCE",
    "STANDSTILL_SPEED",
    "STANDSTILL_YAW_RATE",
    "curvature_at",
]

PATH_SPACING = 0.1  # m between path samples
PATH_SEARCH_BACK = 10  # segments searched behind and ahead of the previous closest one
PATH_SEARCH_AHEAD = 40
TASKS = ("circle", "straight", "figure_eight", "slalom", "traverse_turn", "random")
# the turn on the spot (slip steering only): no path, a heading change at standstill
POINT_TURN = "point_turn"
TURN_ANGLE_RANGE = (math.pi / 6.0, math.pi)  # |turn_angle| drawn in it, either sign (rad)
TURN_TOLERANCE = 0.02  # rad: the default heading tolerance of a finished turn
STANDSTILL_SPEED = 0.01  # m/s: at standstill below this speed of G
STANDSTILL_YAW_RATE = 0.01  # rad/s: and this yaw rate


@njit(**JIT_OPTIONS)
def wrap(angle):
    """An angle (rad) wrapped to [-pi, pi) (compiled scalar form)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@njit(**JIT_OPTIONS)
def _wrap_loop(angle, out):
    for i in range(angle.size):
        out[i] = wrap(angle[i])


def wrap_angle(angle):
    """Wrap angles (rad) to [-pi, pi)."""
    shape, (flat,) = _jit.flat_broadcast(angle)
    out = np.empty(flat.size)
    _wrap_loop(flat, out)
    return out.reshape(shape)[()]


@dataclass(frozen=True, eq=False)
class Path:
    """A reference path sampled every ``spacing`` metres.

    Two paths are equal when their name, spacing and samples are (``==``; arrays compared
    element by element).

    Attributes:
        name: task name.
        curvature: kappa at each sample (1/m), positive turning left.
        x, y: sample positions (m).
        heading: path heading at each sample (rad, unwrapped, continuous).
        spacing: arc length between samples (m).
    """

    name: str
    curvature: np.ndarray
    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    spacing: float = PATH_SPACING

    def __eq__(self, other) -> bool:
        if not isinstance(other, Path):
            return NotImplemented
        return (
            self.name == other.name
            and self.spacing == other.spacing
            and all(
                np.array_equal(getattr(self, k), getattr(other, k))
                for k in ("curvature", "x", "y", "heading")
            )
        )

    __hash__ = object.__hash__

    @property
    def length(self) -> float:
        """Arc length (m)."""
        return (len(self.curvature) - 1) * self.spacing

    @property
    def start_pose(self) -> tuple[float, float, float]:
        """(x, y, heading) of the path's first sample (m, m, rad): where an episode starts."""
        return float(self.x[0]), float(self.y[0]), float(self.heading[0])

    @property
    def n_points(self) -> int:
        return len(self.curvature)

    @classmethod
    def from_curvature(cls, curvature, spacing: float = PATH_SPACING, name: str = "custom"):
        """Integrate a curvature profile (1/m per sample) into a path of circular arcs."""
        kappa = np.asarray(curvature, dtype=float)
        if kappa.ndim != 1 or kappa.size < 2 or not np.all(np.isfinite(kappa)):
            raise ValueError("curvature must be a finite 1-D array of at least 2 samples")
        if not (spacing > 0 and math.isfinite(spacing)):
            raise ValueError(f"spacing must be positive, got {spacing}")
        x, y, heading = np.empty(kappa.size), np.empty(kappa.size), np.empty(kappa.size)
        integrate_arcs(kappa, kappa.size, spacing, x, y, heading)
        return cls(name=name, curvature=kappa, x=x, y=y, heading=heading, spacing=spacing)

    def batch(self) -> PathBatch:
        """This path as a batch of one (for :func:`path_errors`)."""
        return PathBatch.stack([self])


@njit(**JIT_OPTIONS)
def integrate_arcs(kappa, n, spacing, x, y, heading):
    """The first n samples of x, y, heading (m, m, rad) of the path of circular arcs whose
    curvature samples (1/m) are ``kappa``, from the origin heading +X: the arc between
    samples k and k + 1 has the mean curvature of its ends, so it turns by
    t = (kappa_k + kappa_k+1) ds / 2, and its chord, of length ds sin(t / 2) / (t / 2),
    points along heading_k + t / 2 (the operations of numpy's sinc and cumsum, in order)."""
    x[0], y[0], heading[0] = 0.0, 0.0, 0.0
    for k in range(n - 1):
        turn = 0.5 * (kappa[k + 1] + kappa[k]) * spacing
        half = 0.5 * turn
        q = half / math.pi
        arg = math.pi * (q if q != 0.0 else 1.0e-20)
        chord = spacing * (math.sin(arg) / arg)
        direction = heading[k] + half
        heading[k + 1] = heading[k] + turn if k > 0 else turn
        x[k + 1] = x[k] + chord * math.cos(direction) if k > 0 else chord * math.cos(direction)
        y[k + 1] = y[k] + chord * math.sin(direction) if k > 0 else chord * math.sin(direction)


@njit(**JIT_OPTIONS)
def random_curvature(rng, n, spacing, min_radius, modes, out):
    """The curvature samples of :func:`random_path` (n of them, ``spacing`` apart) into
    ``out``, drawn from the numpy Generator ``rng`` in its order: ``modes`` wavelengths
    U(8, 40) m, ``modes`` phases U(0, 2 pi), ``modes`` standard normal weights, then the
    peak's share U(0.3, 1). The same function draws the paths of a reset in Python and in
    the compiled reset of the vector env (:mod:`rover_gym.envs.kernels`)."""
    wavelengths, phases, weights = np.empty(modes), np.empty(modes), np.empty(modes)
    for m in range(modes):
        wavelengths[m] = rng.uniform(8.0, 40.0)
    for m in range(modes):
        phases[m] = rng.uniform(0.0, 2.0 * math.pi)
    for m in range(modes):
        weights[m] = rng.normal()
    two_pi = 2.0 * math.pi
    largest = 0.0
    for k in range(n):
        arc = two_pi * (k * spacing)
        total = weights[0] * math.sin(arc / wavelengths[0] + phases[0])
        for m in range(1, modes):
            total = total + weights[m] * math.sin(arc / wavelengths[m] + phases[m])
        out[k] = total
        largest = max(largest, abs(total))
    peak = rng.uniform(0.3, 1.0) / min_radius
    scale = peak / max(largest, 1e-12)
    for k in range(n):
        out[k] = out[k] * scale * clip((k * spacing) / 3.0, 0.0, 1.0)


def sample_count(length: float, spacing: float = PATH_SPACING) -> int:
    """The samples of a path of ``length`` (m) at ``spacing``: both ends included."""
    if not (length > 0 and math.isfinite(length)):
        raise ValueError(f"path length must be positive and finite, got {length}")
    return int(round(length / spacing)) + 1


def circle(radius: float = 20.0, laps: float = 1.0, direction: int = 1) -> Path:
    """A circle of ``radius`` (m), left turn for ``direction=1``, ``laps`` times around."""
    if not (radius > 0 and math.isfinite(radius)):
        raise ValueError(f"radius must be positive, got {radius}")
    if direction not in (1, -1):
        raise ValueError("direction must be 1 (left) or -1 (right)")
    n = sample_count(2 * math.pi * radius * laps)
    return Path.from_curvature(np.full(n, direction / radius), name="circle")


def straight(length: float = 30.0) -> Path:
    """A straight line along +X (across the slope)."""
    return Path.from_curvature(np.zeros(sample_count(length)), name="straight")


def figure_eight(radius: float = 10.0) -> Path:
    """A left circle then a right circle of ``radius`` (m), crossing at the start."""
    n = sample_count(2 * math.pi * radius)
    kappa = np.concatenate([np.full(n, 1.0 / radius), np.full(n - 1, -1.0 / radius)])
    return Path.from_curvature(kappa, name="figure_eight")


def slalom(length: float = 60.0, amplitude: float = 2.0, wavelength: float = 20.0) -> Path:
    """A sinusoidal curvature slalom of lateral amplitude about ``amplitude`` (m)."""
    s = np.arange(sample_count(length)) * PATH_SPACING
    k = 2 * math.pi / wavelength
    return Path.from_curvature(amplitude * k * k * np.sin(k * s), name="slalom")


def traverse_turn(leg: float = 15.0, radius: float = 5.0) -> Path:
    """Traverse the slope along +X, turn up-slope through 180 degrees, traverse back."""
    n_leg, n_turn = sample_count(leg), sample_count(math.pi * radius)
    # n_turn - 1 samples of curvature: the arcs turn by (n_turn - 1) * spacing * kappa, set
    # to exactly pi so the return leg runs exactly along -X
    kappa_turn = math.pi / ((n_turn - 1) * PATH_SPACING)
    kappa = np.concatenate([np.zeros(n_leg), np.full(n_turn - 1, kappa_turn), np.zeros(n_leg - 1)])
    return Path.from_curvature(kappa, name="traverse_turn")


RANDOM_PATH_MODES = 4  # sinusoids in a random path's curvature


def random_path(
    rng: np.random.Generator, length: float = 60.0, min_radius: float = 5.0,
    modes: int = RANDOM_PATH_MODES,
) -> Path:  # fmt: skip
    """A smooth random curvature profile drawn from ``rng``.

    kappa(s) is a sum of ``modes`` sinusoids with wavelengths in [8, 40] m and random phases,
    scaled so that its peak is U(0.3, 1) / ``min_radius``; it ramps in over the first 3 m so
    an episode starts on a nearly straight line.
    """
    if not (min_radius > 0):
        raise ValueError(f"min_radius must be positive, got {min_radius}")
    n = sample_count(length)
    kappa = np.empty(n)
    random_curvature(rng, n, PATH_SPACING, float(min_radius), int(modes), kappa)
    return Path.from_curvature(kappa, name="random")


def check_turn_angle(name: str, value) -> float:
    """``value`` as a turn angle (rad): a number with 0 < |value| <= pi; ValueError naming
    ``name`` otherwise."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ValueError(f"{name} must be an angle (rad), got {value!r}")
    if not (math.isfinite(value) and 0.0 < abs(value) <= math.pi):
        raise ValueError(f"{name} must lie in [-pi, pi] and not be 0 (rad), got {value}")
    return float(value)


def point_turn(turn_angle: float, x: float = 0.0, y: float = 0.0, heading: float = 0.0) -> Path:
    """The marker of a turn on the spot at (x, y) from ``heading`` by ``turn_angle`` (rad,
    positive left): two samples from the turn point along the target heading, which
    :func:`turn_errors` reads (the env's ``point_turn`` task; no path is followed)."""
    target = heading + check_turn_angle("turn_angle", turn_angle)
    return Path(
        name=POINT_TURN,
        curvature=np.zeros(2),
        x=np.array([x, x + PATH_SPACING * math.cos(target)]),
        y=np.array([y, y + PATH_SPACING * math.sin(target)]),
        heading=np.array([target, target]),
    )


def read_waypoints(file) -> np.ndarray:
    """The (N, 2) waypoints of a CSV file of two columns x, y in metres (a header line of
    names is skipped; blank lines too)."""

    rows = []
    with open(file, newline="") as fh:
        for k, row in enumerate(csv.reader(fh)):
            cells = [c.strip() for c in row if c.strip()]
            if not cells:
                continue
            try:
                values = [float(c) for c in cells]
            except ValueError:
                if k == 0 and not rows:
                    continue  # a header
                raise ValueError(f"{file}: line {k + 1} is not two numbers: {row}") from None
            if len(values) != 2:
                raise ValueError(f"{file}: line {k + 1} has {len(values)} columns, not x, y")
            rows.append(values)
    return np.array(rows, dtype=float).reshape(-1, 2)


def from_waypoints(
    waypoints, min_radius: float = 5.0, spacing: float = PATH_SPACING, name: str = "waypoints"
) -> Path:
    """A path through the user's waypoints, in their own frame (metres; on the sloped envs
    the Y axis points up-slope).

    The fit: a cubic spline through the waypoints in their chord-length parameter (natural
    ends: zero curvature at both; two waypoints give a straight line), resampled every
    ``spacing`` metres of its arc length (the last sample within ``spacing`` of the last
    waypoint). Position, heading and curvature of each sample come from the same spline,
    kappa = (x' y'' - y' x'') / |r'|^3.

    Raises ValueError naming the problem: fewer than 2 waypoints, a non-finite one, two
    consecutive ones at the same place, or a fitted curvature above 1 / ``min_radius``
    (with where it peaks): a path the rover cannot be asked to follow.
    """

    pts = np.asarray(waypoints, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"waypoints must be an (N, 2) array of x, y, got shape {pts.shape}")
    if pts.shape[0] < 2:
        raise ValueError(f"a path needs at least 2 waypoints, got {pts.shape[0]}")
    if not np.all(np.isfinite(pts)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(pts), axis=1))[0])
        raise ValueError(f"waypoint {bad} is not finite: {pts[bad].tolist()}")
    chords = np.hypot(*np.diff(pts, axis=0).T)
    if np.any(chords < 1e-9):
        k = int(np.flatnonzero(chords < 1e-9)[0])
        raise ValueError(f"waypoints {k} and {k + 1} are the same point {pts[k].tolist()}")
    if not (math.isfinite(min_radius) and min_radius > 0):
        raise ValueError(f"min_radius must be positive, got {min_radius}")
    if not (math.isfinite(spacing) and spacing > 0):
        raise ValueError(f"spacing must be positive, got {spacing}")
    t = np.concatenate([[0.0], np.cumsum(chords)])
    spline = CubicSpline(t, pts, bc_type="natural" if len(pts) > 2 else "not-a-knot")
    # the spline's arc length on a fine grid, then samples every ``spacing`` metres of it
    fine = np.linspace(0.0, t[-1], 20 * int(math.ceil(t[-1] / spacing)) + 1)
    speed = np.hypot(*spline(fine, 1).T)
    arc = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(fine))])
    n = max(int(math.floor(arc[-1] / spacing * (1.0 + 1e-12))), 1) + 1
    u = np.interp(np.arange(n) * spacing, arc, fine)
    (x, y), (dx, dy), (ddx, ddy) = spline(u).T, spline(u, 1).T, spline(u, 2).T
    kappa = (dx * ddy - dy * ddx) / np.hypot(dx, dy) ** 3
    peak = int(np.argmax(np.abs(kappa)))
    if abs(kappa[peak]) > 1.0 / min_radius * (1.0 + 1e-9):
        raise ValueError(
            f"the fitted path's curvature reaches {abs(kappa[peak]):.4g} 1/m (radius "
            f"{1 / abs(kappa[peak]):.4g} m) at {peak * spacing:.4g} m of its "
            f"{arc[-1]:.4g} m, above 1/min_radius = {1 / min_radius:.4g} 1/m: space the "
            "waypoints out or lower min_radius"
        )
    heading = np.unwrap(np.arctan2(dy, dx))
    return Path(name=name, curvature=kappa, x=x, y=y, heading=heading, spacing=spacing)


def make_path(task: str, rng: np.random.Generator | None = None, **kwargs) -> Path:
    """Build the path of a task by name (one of :data:`TASKS`); ``random`` needs ``rng``."""
    builders = {
        "circle": circle,
        "straight": straight,
        "figure_eight": figure_eight,
        "slalom": slalom,
        "traverse_turn": traverse_turn,
    }
    if task == "random":
        if rng is None:
            raise ValueError("the random task needs a numpy Generator")
        return random_path(rng, **kwargs)
    if task not in builders:
        raise ValueError(f"unknown task {task!r}; tasks are {TASKS}")
    return builders[task](**kwargs)


@dataclass
class PathBatch:
    """Paths of a batch of rovers, padded to a common number of samples.

    Attributes:
        x, y, heading, curvature: (N, M) sample arrays (the last sample repeated as padding).
        n_points: (N,) samples of each path.
        spacing: arc length between samples (m), shared.
    """

    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    curvature: np.ndarray
    n_points: np.ndarray
    spacing: float = PATH_SPACING

    @property
    def length(self) -> np.ndarray:
        return (self.n_points - 1) * self.spacing

    @classmethod
    def stack(cls, paths: list[Path], width: int | None = None) -> PathBatch:
        width = max(p.n_points for p in paths) if width is None else width
        arrays = {
            name: np.empty((len(paths), width)) for name in ("x", "y", "heading", "curvature")
        }
        batch = cls(
            **arrays, n_points=np.zeros(len(paths), dtype=np.int64), spacing=paths[0].spacing
        )
        for i, path in enumerate(paths):
            batch.set(i, path)
        return batch

    def set(self, index: int, path: Path) -> None:
        """Put ``path`` in row ``index``, widening the arrays if it is longer (its spacing
        must be the batch's, :meth:`check`)."""
        self.check(path)
        if path.n_points > self.x.shape[1]:
            extra = path.n_points - self.x.shape[1]
            for name in ("x", "y", "heading", "curvature"):
                arr = getattr(self, name)
                setattr(self, name, np.concatenate([arr, np.repeat(arr[:, -1:], extra, 1)], 1))
        n = path.n_points
        for name in ("x", "y", "heading", "curvature"):
            row = getattr(self, name)[index]
            row[:n] = getattr(path, name)
            row[n:] = getattr(path, name)[-1]
        self.curvature[index, n:] = 0.0  # beyond the end the path goes straight on
        self.n_points[index] = n

    def check(self, path: Path) -> None:
        """ValueError unless ``path`` can go in the batch: its samples as far apart."""
        if path.spacing != self.spacing:
            raise ValueError(
                f"the path's samples are {path.spacing} m apart, the batch's {self.spacing} m:"
                f" build it with spacing={self.spacing}"
            )

    def start_pose(self, index: int) -> tuple[float, float, float]:
        """(x, y, heading) of row ``index``'s first sample (m, m, rad)."""
        return float(self.x[index, 0]), float(self.y[index, 0]), float(self.heading[index, 0])

    def path(self, index: int) -> Path:
        n = int(self.n_points[index])
        return Path(
            name="row",
            curvature=self.curvature[index, :n].copy(),
            x=self.x[index, :n].copy(),
            y=self.y[index, :n].copy(),
            heading=self.heading[index, :n].copy(),
            spacing=self.spacing,
        )


@dataclass
class PathErrors:
    """Errors of each rover relative to its path, all (N,).

    Attributes:
        index: segment index of the closest point (the next search's hint).
        progress: arc length of the closest point (m).
        cross_track: signed distance of G from the path, positive to the left (m).
        heading_error: psi minus the path heading, wrapped (rad).
        path_heading: heading of the path at the closest point (rad).
    """

    index: np.ndarray
    progress: np.ndarray
    cross_track: np.ndarray
    heading_error: np.ndarray
    path_heading: np.ndarray


@njit(**JIT_OPTIONS)
def turn_errors(x0, y0, target, x, y, psi):
    """The errors of a turn on the spot about (x0, y0) to the heading ``target`` (compiled
    scalar form, in :func:`closest_point`'s order): ``(0, progress = -|e_psi| (rad),
    drift = distance of G from the turn point (m), heading error e_psi = psi - target
    (rad, wrapped), target)``. Progress grows by the angle turned toward the target."""
    err = wrap(psi - target)
    return 0, -abs(err), math.hypot(x - x0, y - y0), err, target


@njit(**JIT_OPTIONS)
def task_errors(point_turn, px, py, ph, n_points, spacing, x, y, psi, hint, back, ahead):
    """:func:`closest_point` on a path, or :func:`turn_errors` for a turn on the spot (its
    turn point and target heading are the marker path's first sample, :func:`point_turn`)."""
    if point_turn:
        return turn_errors(px[0], py[0], ph[0], x, y, psi)
    return closest_point(px, py, ph, n_points, spacing, x, y, psi, hint, back, ahead)


@njit(**JIT_OPTIONS)
def turn_done(heading_error, speed, yaw_rate, tolerance):
    """A turn on the spot is done: |heading error| below ``tolerance`` (rad) at standstill
    (speed below :data:`STANDSTILL_SPEED`, |yaw rate| below :data:`STANDSTILL_YAW_RATE`)."""
    return (
        abs(heading_error) < tolerance
        and speed < STANDSTILL_SPEED
        and abs(yaw_rate) < STANDSTILL_YAW_RATE
    )


@njit(**JIT_OPTIONS)  # not inlined: one compiled copy serves the kernel's three callers
def closest_point(px, py, ph, n_points, spacing, x, y, psi, hint, back, ahead):
    """Closest point of G at (x, y) on one polyline path (samples ``px``, ``py``, headings
    ``ph``, ``n_points`` of them ``spacing`` apart) among the segments from ``hint - back``
    to ``hint + ahead`` (compiled scalar form): ``(segment, progress (m), cross-track error
    (m, positive left), heading error psi - path heading (rad, wrapped), path heading)``."""
    last = n_points - 2
    best_d = np.inf
    seg = 0
    lam_b = 0.0
    ex_b = 0.0
    ey_b = 0.0
    len2_b = 1.0
    dx_b = 1.0
    dy_b = 0.0
    for j in range(-back, ahead + 1):
        k = min(max(hint + j, 0), last)
        x0, y0 = px[k], py[k]
        dx, dy = px[k + 1] - x0, py[k + 1] - y0
        len2 = max(dx * dx + dy * dy, 1e-18)
        qx, qy = x - x0, y - y0
        lam = clip((qx * dx + qy * dy) / len2, 0.0, 1.0)
        ex, ey = qx - lam * dx, qy - lam * dy
        d2 = ex * ex + ey * ey
        if d2 < best_d:
            best_d = d2
            seg, lam_b, ex_b, ey_b, len2_b, dx_b, dy_b = k, lam, ex, ey, len2, dx, dy
    seg_len = math.sqrt(len2_b)
    tx, ty = dx_b / seg_len, dy_b / seg_len
    cross = ey_b * tx - ex_b * ty  # (P - Q) . n with the left normal n = (-t_y, t_x)
    h0, h1 = ph[seg], ph[seg + 1]
    heading = h0 + lam_b * (h1 - h0)
    return seg, (seg + lam_b) * spacing, cross, wrap(psi - heading), heading


@njit(**JIT_OPTIONS)
def curvature_at(curvature, spacing, length, s):
    """Curvature (1/m) of one sampled path at arc length ``s`` (m): linear between samples,
    0 beyond the end ``length`` (compiled scalar form)."""
    m = curvature.shape[0]
    pos = s / spacing
    lo_f = math.floor(pos)
    lo = int(min(max(lo_f, 0.0), m - 1.0)) if math.isfinite(lo_f) else 0
    hi = min(lo + 1, m - 1)
    frac = clip(pos - lo, 0.0, 1.0)
    if s <= length:
        return (1 - frac) * curvature[lo] + frac * curvature[hi]
    return 0.0


@njit(**JIT_OPTIONS)
def _path_errors_loop(px, py, ph, n_points, spacing, state, hint, back, ahead, out, index):
    for i in range(state.shape[0]):
        seg, progress, cross, err, heading = closest_point(
            px[i], py[i], ph[i], n_points[i], spacing, state[i, 0], state[i, 1], state[i, 2],
            hint[i], back, ahead,
        )  # fmt: skip
        index[i] = seg
        out[0, i], out[1, i], out[2, i], out[3, i] = progress, cross, err, heading


@njit(**JIT_OPTIONS)
def _curvature_loop(curvature, n_points, spacing, progress, distances, out):
    for i in range(progress.shape[0]):
        length = (n_points[i] - 1) * spacing
        for k in range(distances.shape[0]):
            out[i, k] = curvature_at(curvature[i], spacing, length, progress[i] + distances[k])


def path_errors(
    paths: PathBatch,
    state: np.ndarray,
    hint: np.ndarray,
    back: int = PATH_SEARCH_BACK,
    ahead: int = PATH_SEARCH_AHEAD,
) -> PathErrors:
    """Project each rover's centre of mass onto its path near the ``hint`` segment.

    Searching a window of segments around the previous closest one keeps the projection on
    the right branch where a path crosses itself (figure-eight). Exact for the polyline.

    Args:
        paths: N paths.
        state: (N, >= 3) rows ``[X, Y, psi, ...]``.
        hint: (N,) segment index from the previous call (0 at reset).
    """
    state = np.ascontiguousarray(state, dtype=float)
    n = state.shape[0]
    out = np.empty((4, n))
    index = np.empty(n, dtype=np.int64)
    _path_errors_loop(
        paths.x, paths.y, paths.heading, paths.n_points.astype(np.int64), float(paths.spacing),
        state, np.asarray(hint, dtype=np.int64), int(back), int(ahead), out, index,
    )  # fmt: skip
    return PathErrors(
        index=index, progress=out[0], cross_track=out[1], heading_error=out[2], path_heading=out[3]
    )


def curvature_ahead(paths: PathBatch, progress: np.ndarray, distances) -> np.ndarray:
    """Path curvature (1/m) at ``progress + d`` for each look-ahead distance d, (N, K).

    Linear interpolation between samples; beyond the end of a path the curvature is 0.
    """
    progress = np.ascontiguousarray(progress, dtype=float)
    distances = np.ascontiguousarray(distances, dtype=float)
    out = np.empty((progress.shape[0], distances.shape[0]))
    _curvature_loop(
        paths.curvature, paths.n_points.astype(np.int64), float(paths.spacing), progress,
        distances, out,
    )  # fmt: skip
    return out


@njit(cache=True)
def _compiled_fingerprint():
    return _jit.FINGERPRINT


_jit.check_cache(globals(), _compiled_fingerprint)


def as_path(path, min_radius: float = 5.0) -> Path:
    """A :class:`Path` from what a user gives for one: a :class:`Path` (returned as it is),
    an (N, 2) array of waypoints (m), or the name of a CSV file of them (x, y columns,
    :func:`read_waypoints`); waypoints are fitted by :func:`from_waypoints` with the
    curvature bound 1 / ``min_radius``. Raises ValueError naming the problem."""

    if isinstance(path, Path):
        if path.n_points < 2 or not (
            np.all(np.isfinite(path.x)) and np.all(np.isfinite(path.y))
            and np.all(np.isfinite(path.heading)) and np.all(np.isfinite(path.curvature))
        ):  # fmt: skip
            raise ValueError("path: a Path needs at least 2 finite samples")
        return path
    if isinstance(path, (str, os.PathLike)):
        if not os.path.isfile(path):
            raise ValueError(f"path: no such waypoint file {os.fspath(path)!r}")
        return from_waypoints(read_waypoints(path), min_radius=min_radius, name="waypoints")
    wrong = ValueError(
        "path must be a rover_gym.tasks.Path, an (N, 2) array of waypoints (m) or a CSV "
        f"file of x, y columns, got {type(path).__name__}"
    )
    if isinstance(path, (bytes, dict, bool)) or path is None:
        raise wrong
    try:
        points = np.asarray(path, dtype=float)
    except (TypeError, ValueError):
        raise wrong from None
    return from_waypoints(points, min_radius=min_radius)


_REWARD_NAMES = ("REWARD_TERMS", "reward_terms", "reward_terms_one")


def __getattr__(name: str):
    if name in _REWARD_NAMES:
        import warnings

        from .envs import reward

        warnings.warn(
            f"rover_gym.tasks.{name} is now rover_gym.envs.reward.{name}; the old name will be "
            "removed",
            DeprecationWarning,
            stacklevel=2,
        )
        return getattr(reward, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
