"""Reference paths, path-relative errors and reward terms for the rover environments.

A path is a curvature profile kappa(s) sampled every ``spacing`` metres of arc length and
integrated exactly as a chain of circular arcs, so a constant curvature gives a true circle.
Paths start at the origin heading along +X (across the slope of the sloped variants, whose
Y axis points up-slope). Everything here is usable without an environment::

    from rover_gym import tasks
    path = tasks.make_path("figure_eight", radius=10.0)
    err = tasks.path_errors(path.batch(), state[None], hint=np.zeros(1, int))

Signs: the cross-track error is positive when G lies to the left of the path; the heading
error is psi minus the path heading, wrapped to [-pi, pi).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "PATH_SPACING",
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
    "path_errors",
    "curvature_ahead",
    "wrap_angle",
    "REWARD_TERMS",
    "reward_terms",
]

PATH_SPACING = 0.1  # m between path samples
PATH_SEARCH_BACK = 10  # segments searched behind and ahead of the previous closest one
PATH_SEARCH_AHEAD = 40
TASKS = ("circle", "straight", "figure_eight", "slalom", "traverse_turn", "random")


def wrap_angle(angle):
    """Wrap angles (rad) to [-pi, pi)."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


@dataclass(frozen=True)
class Path:
    """A reference path sampled every ``spacing`` metres.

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

    @property
    def length(self) -> float:
        """Arc length (m)."""
        return (len(self.curvature) - 1) * self.spacing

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
        seg = 0.5 * (kappa[1:] + kappa[:-1])  # curvature of each arc
        turn = seg * spacing
        heading = np.concatenate([[0.0], np.cumsum(turn)])
        half = 0.5 * turn
        # chord of an arc: length 2 sin(k ds / 2) / k, direction heading + k ds / 2
        chord = spacing * np.sinc(half / np.pi)
        direction = heading[:-1] + half
        x = np.concatenate([[0.0], np.cumsum(chord * np.cos(direction))])
        y = np.concatenate([[0.0], np.cumsum(chord * np.sin(direction))])
        return cls(name=name, curvature=kappa, x=x, y=y, heading=heading, spacing=spacing)

    def batch(self) -> PathBatch:
        """This path as a batch of one (for :func:`path_errors`)."""
        return PathBatch.stack([self])


def _samples(length: float, spacing: float = PATH_SPACING) -> int:
    if not (length > 0 and math.isfinite(length)):
        raise ValueError(f"path length must be positive and finite, got {length}")
    return int(round(length / spacing)) + 1


def circle(radius: float = 20.0, laps: float = 1.0, direction: int = 1) -> Path:
    """A circle of ``radius`` (m), left turn for ``direction=1``, ``laps`` times around."""
    if not (radius > 0 and math.isfinite(radius)):
        raise ValueError(f"radius must be positive, got {radius}")
    if direction not in (1, -1):
        raise ValueError("direction must be 1 (left) or -1 (right)")
    n = _samples(2 * math.pi * radius * laps)
    return Path.from_curvature(np.full(n, direction / radius), name="circle")


def straight(length: float = 30.0) -> Path:
    """A straight line along +X (across the slope)."""
    return Path.from_curvature(np.zeros(_samples(length)), name="straight")


def figure_eight(radius: float = 10.0) -> Path:
    """A left circle then a right circle of ``radius`` (m), crossing at the start."""
    n = _samples(2 * math.pi * radius)
    kappa = np.concatenate([np.full(n, 1.0 / radius), np.full(n - 1, -1.0 / radius)])
    return Path.from_curvature(kappa, name="figure_eight")


def slalom(length: float = 60.0, amplitude: float = 2.0, wavelength: float = 20.0) -> Path:
    """A sinusoidal curvature slalom of lateral amplitude about ``amplitude`` (m)."""
    s = np.arange(_samples(length)) * PATH_SPACING
    k = 2 * math.pi / wavelength
    return Path.from_curvature(amplitude * k * k * np.sin(k * s), name="slalom")


def traverse_turn(leg: float = 15.0, radius: float = 5.0) -> Path:
    """Traverse the slope along +X, turn up-slope through 180 degrees, traverse back."""
    n_leg, n_turn = _samples(leg), _samples(math.pi * radius)
    # n_turn - 1 samples of curvature: the arcs turn by (n_turn - 1) * spacing * kappa, set
    # to exactly pi so the return leg runs exactly along -X
    kappa_turn = math.pi / ((n_turn - 1) * PATH_SPACING)
    kappa = np.concatenate([np.zeros(n_leg), np.full(n_turn - 1, kappa_turn), np.zeros(n_leg - 1)])
    return Path.from_curvature(kappa, name="traverse_turn")


def random_path(
    rng: np.random.Generator, length: float = 60.0, min_radius: float = 5.0, modes: int = 4
) -> Path:
    """A smooth random curvature profile drawn from ``rng``.

    kappa(s) is a sum of ``modes`` sinusoids with wavelengths in [8, 40] m and random phases,
    scaled so that its peak is U(0.3, 1) / ``min_radius``; it ramps in over the first 3 m so
    an episode starts on a nearly straight line.
    """
    if not (min_radius > 0):
        raise ValueError(f"min_radius must be positive, got {min_radius}")
    n = _samples(length)
    s = np.arange(n) * PATH_SPACING
    wavelengths = rng.uniform(8.0, 40.0, modes)
    phases = rng.uniform(0.0, 2 * math.pi, modes)
    weights = rng.normal(size=modes)
    kappa = (
        weights[:, None] * np.sin(2 * math.pi * s / wavelengths[:, None] + phases[:, None])
    ).sum(0)
    peak = rng.uniform(0.3, 1.0) / min_radius
    kappa *= peak / max(np.abs(kappa).max(), 1e-12)
    kappa *= np.clip(s / 3.0, 0.0, 1.0)
    return Path.from_curvature(kappa, name="random")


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
        """Put ``path`` in row ``index``, widening the arrays if it is longer."""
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
    n = state.shape[0]
    rows = np.arange(n)[:, None]
    last_segment = (paths.n_points - 2)[:, None]
    window = np.clip(hint[:, None] + np.arange(-back, ahead + 1)[None, :], 0, last_segment)
    x0, y0 = paths.x[rows, window], paths.y[rows, window]
    dx, dy = paths.x[rows, window + 1] - x0, paths.y[rows, window + 1] - y0
    seg_len2 = np.maximum(dx * dx + dy * dy, 1e-18)
    px, py = state[:, 0:1] - x0, state[:, 1:2] - y0
    lam = np.clip((px * dx + py * dy) / seg_len2, 0.0, 1.0)
    ex, ey = px - lam * dx, py - lam * dy
    dist2 = ex * ex + ey * ey
    best = np.argmin(dist2, axis=1)
    pick = (np.arange(n), best)
    seg = window[pick]
    lam_b = lam[pick]
    seg_len = np.sqrt(seg_len2[pick])
    tx, ty = dx[pick] / seg_len, dy[pick] / seg_len
    cross = ey[pick] * tx - ex[pick] * ty  # (P - Q) . n with the left normal n = (-t_y, t_x)
    h0 = paths.heading[np.arange(n), seg]
    h1 = paths.heading[np.arange(n), seg + 1]
    path_heading = h0 + lam_b * (h1 - h0)
    return PathErrors(
        index=seg.astype(np.int64),
        progress=(seg + lam_b) * paths.spacing,
        cross_track=cross,
        heading_error=wrap_angle(state[:, 2] - path_heading),
        path_heading=path_heading,
    )


def curvature_ahead(paths: PathBatch, progress: np.ndarray, distances) -> np.ndarray:
    """Path curvature (1/m) at ``progress + d`` for each look-ahead distance d, (N, K).

    Linear interpolation between samples; beyond the end of a path the curvature is 0.
    """
    s = progress[:, None] + np.asarray(distances, dtype=float)[None, :]
    pos = s / paths.spacing
    lo = np.clip(np.floor(pos).astype(np.int64), 0, paths.curvature.shape[1] - 1)
    hi = np.minimum(lo + 1, paths.curvature.shape[1] - 1)
    frac = np.clip(pos - lo, 0.0, 1.0)
    rows = np.arange(len(progress))[:, None]
    kappa = (1 - frac) * paths.curvature[rows, lo] + frac * paths.curvature[rows, hi]
    return np.where(s <= paths.length[:, None], kappa, 0.0)


# ----------------------------------------------------------------------------- rewards

REWARD_TERMS = ("progress", "cross_track", "heading", "speed", "control_effort", "control_rate")


def reward_terms(
    weights: dict,
    progress_rate: np.ndarray,
    cross_track: np.ndarray,
    heading_error: np.ndarray,
    speed_error: np.ndarray,
    action: np.ndarray,
    action_change: np.ndarray,
) -> dict:
    """Named reward terms, each (N,); the reward is their sum.

    - ``progress``: +w * min(path progress this step / (target speed * control period), 1):
      +w per step on the path at the target speed (so ending an episode early never pays),
      and no more for going faster;
    - ``cross_track``: -w * (cross-track error / max_cross_track)^2;
    - ``heading``: -w * heading_error^2 (rad^2);
    - ``speed``: -w * (speed error / target speed)^2;
    - ``control_effort``: -w * mean(action^2);
    - ``control_rate``: -w * mean((action - previous action)^2).

    The caller passes the errors already normalised as above.
    """
    return {
        "progress": weights["progress"] * np.minimum(progress_rate, 1.0),
        "cross_track": -weights["cross_track"] * cross_track**2,
        "heading": -weights["heading"] * heading_error**2,
        "speed": -weights["speed"] * speed_error**2,
        "control_effort": -weights["control_effort"] * np.mean(action**2, axis=-1),
        "control_rate": -weights["control_rate"] * np.mean(action_change**2, axis=-1),
    }
