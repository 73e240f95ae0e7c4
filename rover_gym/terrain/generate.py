"""Generated terrain: fractal roughness, impact craters and a mean slope on a height field,
drawn from a seed (beyond the paper; docs/model.md "Height fields").

:func:`generate_terrain` draws a :class:`~rover_gym.terrain.heightfield.HeightField` from a
:class:`TerrainProfile` and a seed, the sum of three parts:

- **Roughness**: a Gaussian random field with the von Karman (Matern) spectrum of Hurst
  exponent H and correlation length l, whose covariance is

      C(r) = sigma^2 2^(1 - H) / Gamma(H) (r / l)^H K_H(r / l),  2-D spectrum
      S(k) proportional to (1 + k^2 l^2)^-(H + 1)

  (K_H the modified Bessel function of the second kind; H = 1/2 gives C = sigma^2
  exp(-r / l)). Below l it is a fractal of dimension 3 - H; above l it is flat. It is
  synthesised spectrally (white noise shaped by sqrt(S) with the FFT) on a grid padded by
  4 l on every side, so that the FFT's periodicity does not show, and scaled so that its
  RMS over the map is exactly ``roughness``.
- **Craters**: a Poisson number of simple craters (``crater_density`` per 100 m^2 of
  diameter at least the smallest), diameters from a truncated power law of cumulative
  exponent b, N(>D) proportional to D^-b (b near 2 for the equilibrium population of
  small lunar craters: D. E. Gault, "Saturation and equilibrium conditions for impact
  cratering on the lunar surface", Radio Science 5(2), 1970), centres uniform over the
  map and a margin of the largest radius around it, each with the profile of
  :func:`crater_profile`; overlapping craters add.
- **Mean slope**: a plane rising at ``mean_slope`` towards ``slope_heading``, or at a
  slope drawn uniformly from ``mean_slope_range`` (the map's last draw, so the roughness
  and craters are those of the same seed without it).

The same profile and seed give the same terrain, to the bit.

An env on generated terrain (``terrain_profile=``) draws each episode's map from a
:class:`TerrainPool`, maps of one profile generated once per process from one seed
(:func:`terrain_pool`) and shared by every rover: a new map per episode for 4096 rovers
would cost seconds a reset and gigabytes, where a pool of 16 maps of the default profile
is 46 MB.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, fields

import numpy as np

from .heightfield import HeightField, finite_number, whole_number

__all__ = [
    "CRATER_REACH", "TerrainProfile", "TerrainPool", "crater_profile", "draw_craters",
    "generate_terrain", "roughness_covariance", "terrain_pool",
]  # fmt: skip

CRATER_REACH = 4.0  # radii past which a crater's ejecta is taken as 0 (1/64 of its rim there)


@dataclass(frozen=True)
class TerrainProfile:
    """What :func:`generate_terrain` draws (see the module).

    Attributes:
        size: (width along x, depth along y) of the map (m); the default covers the
            random task's 60 m paths from the origin.
        cell_size: the grid's spacing (m).
        origin: where the map's first node lies (m); None centres the map on (0, 0).
        roughness: the RMS height sigma of the fractal roughness over the map (m; 0: none).
        correlation_length: its correlation length l (m).
        hurst: its Hurst exponent H in (0, 1] (1/2: exponential covariance).
        crater_density: craters of diameter at least ``crater_diameters[0]`` per 100 m^2
            (0: none).
        crater_diameters: (smallest, largest) crater diameter D (m).
        crater_exponent: b of the cumulative size distribution N(>D) ~ D^-b.
        depth_ratio: a crater's depth below the surrounding ground over its diameter
            (0.196 for fresh lunar simple craters: R. J. Pike, "Size-dependence in the
            shape of fresh impact craters on the Moon", Impact and Explosion Cratering,
            1977).
        rim_ratio: its rim's height over its diameter (0.036, Pike 1977).
        mean_slope: the plane's slope (rad, |slope| < 45 degrees).
        slope_heading: the direction the plane rises towards (rad, from the x axis).
        mean_slope_range: (low, high) (rad, within (-45, 45) degrees): each map's slope
            drawn uniformly from it, in place of ``mean_slope`` (which must then be 0); a
            pool of maps then spans the range.
    """

    size: tuple[float, float] = (150.0, 150.0)
    cell_size: float = 0.25
    origin: tuple[float, float] | None = None
    roughness: float = 0.03
    correlation_length: float = 2.0
    hurst: float = 0.5
    crater_density: float = 0.5
    crater_diameters: tuple[float, float] = (1.0, 6.0)
    crater_exponent: float = 2.0
    depth_ratio: float = 0.196
    rim_ratio: float = 0.036
    mean_slope: float = 0.0
    slope_heading: float = math.pi / 2
    mean_slope_range: tuple[float, float] | None = None

    def __post_init__(self):
        for f in fields(self):
            value, name = getattr(self, f.name), f"TerrainProfile.{f.name}"
            pair = f.name in ("size", "crater_diameters")
            if pair or (f.name in ("origin", "mean_slope_range") and value is not None):
                if np.ndim(value) != 1 or len(value) != 2:
                    raise ValueError(f"{name} must be a pair, got {value!r}")
                object.__setattr__(self, f.name, tuple(finite_number(name, v) for v in value))
            elif f.name not in ("origin", "mean_slope_range"):
                object.__setattr__(self, f.name, finite_number(name, value))
        checks = (
            ("size", min(self.size) > 0, "positive (m)"),
            ("cell_size", self.cell_size > 0, "positive (m)"),
            ("cell_size", self.cell_size <= min(self.size), "at most the map's size"),
            ("roughness", self.roughness >= 0, "non-negative (m)"),
            ("correlation_length", self.correlation_length > 0, "positive (m)"),
            ("hurst", 0 < self.hurst <= 1, "in (0, 1]"),
            ("crater_density", self.crater_density >= 0, "non-negative (per 100 m^2)"),
            (
                "crater_diameters",
                0 < self.crater_diameters[0] <= self.crater_diameters[1],
                "(smallest, largest) with 0 < smallest <= largest (m)",
            ),  # fmt: skip
            ("crater_exponent", self.crater_exponent > 0, "positive"),
            ("depth_ratio", self.depth_ratio >= 0, "non-negative"),
            ("rim_ratio", self.rim_ratio >= 0, "non-negative"),
            ("mean_slope", abs(self.mean_slope) < math.pi / 4, "within (-45, 45) degrees (rad)"),
        )
        slopes = self.mean_slope_range
        if slopes is not None:
            checks += (
                (
                    "mean_slope_range",
                    -math.pi / 4 < slopes[0] <= slopes[1] < math.pi / 4,
                    "(low, high) with low <= high within (-45, 45) degrees (rad)",
                ),
                ("mean_slope", self.mean_slope == 0.0, "0 beside a mean_slope_range"),
            )  # fmt: skip
        for name, ok, what in checks:
            if not ok:
                got = getattr(self, name)
                raise ValueError(f"TerrainProfile.{name} must be {what}, got {got!r}")
        cells = math.prod(math.ceil(s / self.cell_size) + 1 for s in self.size)
        if cells > 2**24:
            raise ValueError(
                f"TerrainProfile: {cells} nodes ({self.size} m at {self.cell_size} m cells) "
                "is past the 2^24 a generated map may hold; take larger cells or a smaller map"
            )


def roughness_covariance(r, correlation_length: float, hurst: float):
    """C(r) / sigma^2 of the roughness (see the module), batched over ``r`` (m): 1 at 0."""
    from scipy.special import gamma, kv

    x = np.abs(np.asarray(r, dtype=float)) / correlation_length
    with np.errstate(invalid="ignore"):
        c = 2.0 ** (1.0 - hurst) / gamma(hurst) * x**hurst * kv(hurst, x)
    return np.where(x > 0, c, 1.0)[()]


def crater_profile(r, diameter, depth_ratio: float = 0.196, rim_ratio: float = 0.036):
    """The height (m) of a simple crater of ``diameter`` D (m) at the distance ``r`` (m)
    from its centre, batched over broadcast ``r`` and ``diameter``: a parabolic bowl from
    -depth_ratio D at the centre to the rim, +rim_ratio D at r = R = D / 2, and outside the
    rim the ejecta's height falling off as (R / r)^3 (T. R. McGetchin, M. Settle and J. W.
    Head, "Radial thickness variation in impact crater ejecta", Earth Planet. Sci. Lett.
    20, 1973: thickness ~ (r / R)^-3), less its value at 4 R and scaled back to the rim's
    height at R, so that it reaches 0 at :data:`CRATER_REACH` radii and stays 0 beyond."""
    r = np.abs(np.asarray(r, dtype=float))
    radius = 0.5 * np.asarray(diameter, dtype=float)
    rim, depth = rim_ratio * 2.0 * radius, depth_ratio * 2.0 * radius
    rho = r / radius
    inside = rim + (depth + rim) * (rho * rho - 1.0)
    tail = CRATER_REACH**-3.0
    outside = rim * np.maximum(np.maximum(rho, 1.0) ** -3.0 - tail, 0.0) / (1.0 - tail)
    return np.where(rho < 1.0, inside, outside)[()]


def _roughness(profile: TerrainProfile, shape: tuple[int, int], rng) -> np.ndarray:
    c, ell, hurst = profile.cell_size, profile.correlation_length, profile.hurst
    pad = int(math.ceil(4.0 * ell / c))
    ny, nx = shape[0] + 2 * pad, shape[1] + 2 * pad
    noise = rng.standard_normal((ny, nx))
    kx = 2.0 * math.pi * np.fft.rfftfreq(nx, d=c)
    ky = 2.0 * math.pi * np.fft.fftfreq(ny, d=c)
    k2 = ky[:, None] ** 2 + kx[None, :] ** 2
    shaped = np.fft.irfft2(np.fft.rfft2(noise) * (1.0 + k2 * ell * ell) ** (-(hurst + 1) / 2),
                           s=(ny, nx))  # fmt: skip
    field = shaped[pad : pad + shape[0], pad : pad + shape[1]]
    field = field - field.mean()
    rms = math.sqrt(float(np.mean(field * field)))
    return field * (profile.roughness / rms) if rms > 0 else field


def draw_craters(profile: TerrainProfile, extent, rng) -> tuple[np.ndarray, ...]:
    """``(diameters, x, y)`` (m) of the craters of ``profile`` over the map ``extent`` =
    (x_min, x_max, y_min, y_max) (m) and a margin of the largest radius around it, drawn
    with the generator ``rng``: a Poisson count of mean ``crater_density`` times the area
    over 100 m^2, diameters by the inverse of the truncated power law's distribution,
    D = D_min (1 - u (1 - (D_min / D_max)^b))^(-1/b) for u uniform in [0, 1), centres
    uniform."""
    d_min, d_max = profile.crater_diameters
    x_min, x_max, y_min, y_max = extent
    margin = 0.5 * d_max
    area = (x_max - x_min + 2 * margin) * (y_max - y_min + 2 * margin)
    count = rng.poisson(profile.crater_density * area / 100.0)
    b = profile.crater_exponent
    u = rng.random(count)
    diameters = d_min * (1.0 - u * (1.0 - (d_min / d_max) ** b)) ** (-1.0 / b)
    cx = rng.uniform(x_min - margin, x_max + margin, count)
    cy = rng.uniform(y_min - margin, y_max + margin, count)
    return diameters, cx, cy


def generate_terrain(profile: TerrainProfile | None = None, seed=None) -> HeightField:
    """A :class:`~rover_gym.terrain.heightfield.HeightField` drawn from ``profile`` (the
    default :class:`TerrainProfile` when None) with the random generator of ``seed`` (an
    int, a ``numpy.random.Generator`` or None for fresh entropy): roughness, craters and the
    mean slope (see the module)."""
    profile = TerrainProfile() if profile is None else profile
    if not isinstance(profile, TerrainProfile):
        raise ValueError(f"profile must be a TerrainProfile, got {type(profile).__name__}")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    c = profile.cell_size
    nx, ny = (int(math.ceil(s / c)) + 1 for s in profile.size)
    origin = profile.origin
    if origin is None:
        origin = (-0.5 * (nx - 1) * c, -0.5 * (ny - 1) * c)
    x = origin[0] + c * np.arange(nx)
    y = origin[1] + c * np.arange(ny)
    heights = np.zeros((ny, nx))
    if profile.roughness > 0:
        heights += _roughness(profile, (ny, nx), rng)
    if profile.crater_density > 0:
        diameters, cx, cy = draw_craters(profile, (x[0], x[-1], y[0], y[-1]), rng)
        for d, px, py in zip(diameters, cx, cy, strict=True):
            reach = 0.5 * d * CRATER_REACH
            j0, j1 = np.searchsorted(x, [px - reach, px + reach])
            i0, i1 = np.searchsorted(y, [py - reach, py + reach])
            if j0 == j1 or i0 == i1:
                continue
            r = np.hypot(x[None, j0:j1] - px, y[i0:i1, None] - py)
            heights[i0:i1, j0:j1] += crater_profile(r, d, profile.depth_ratio, profile.rim_ratio)
    slope = profile.mean_slope
    if profile.mean_slope_range is not None:  # the map's last draw
        slope = rng.uniform(*profile.mean_slope_range)
    if slope != 0.0:
        grade = math.tan(slope)
        h = profile.slope_heading
        heights += grade * (math.cos(h) * x[None, :] + math.sin(h) * y[:, None])
    return HeightField(heights, c, origin)


@dataclass(frozen=True, eq=False)
class TerrainPool:
    """Maps of one :class:`TerrainProfile` (see :func:`terrain_pool`), on one grid.

    Attributes:
        profile: the profile they are drawn from.
        seed: the seed of the pool (map k draws from the k-th child of
            ``numpy.random.SeedSequence(seed)``).
        heights: the maps' heights stacked, (maps, ny, nx) (m); read-only.
        cell_size: the grid's spacing (m).
        origin: the grid's first node (m).
    """

    profile: TerrainProfile
    seed: int
    heights: np.ndarray
    cell_size: float
    origin: tuple[float, float]

    def __len__(self) -> int:
        return self.heights.shape[0]

    def field(self, k: int) -> HeightField:
        """Map k as a :class:`~rover_gym.terrain.heightfield.HeightField` whose heights are
        a view of the pool's (read-only, checked when the pool was made: not a copy)."""
        if isinstance(k, bool) or not (isinstance(k, (int, np.integer)) and 0 <= k < len(self)):
            raise ValueError(f"map index must be an integer in [0, {len(self)}), got {k!r}")
        field = HeightField.__new__(HeightField)
        field.heights, field.cell_size = self.heights[int(k)], self.cell_size
        field.origin = self.origin
        return field


@functools.lru_cache(maxsize=4)
def terrain_pool(profile: TerrainProfile, maps: int = 16, seed: int = 0) -> TerrainPool:
    """``maps`` maps of ``profile`` (:func:`generate_terrain`), map k drawn with the k-th
    child of ``numpy.random.SeedSequence(seed)``: the same arguments give the same maps,
    to the bit, and within a process the same :class:`TerrainPool` object (built once)."""
    if not isinstance(profile, TerrainProfile):
        raise ValueError(f"profile must be a TerrainProfile, got {type(profile).__name__}")
    maps, seed = whole_number("maps", maps, 1), whole_number("seed", seed, 0)
    children = np.random.SeedSequence(seed).spawn(maps)
    first = generate_terrain(profile, np.random.default_rng(children[0]))
    heights = np.empty((maps, *first.shape))
    heights[0] = first.heights
    for k in range(1, maps):
        heights[k] = generate_terrain(profile, np.random.default_rng(children[k])).heights
    heights.setflags(write=False)
    return TerrainPool(profile, seed, heights, first.cell_size, first.origin)
