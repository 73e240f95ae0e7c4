"""rover_gym.terrain.generate: roughness, craters and slope drawn from a seed."""

import math

import numpy as np
import pytest

from rover_gym.terrain import HeightField, TerrainProfile, crater_profile, generate_terrain
from rover_gym.terrain.generate import CRATER_REACH, draw_craters, roughness_covariance

SMALL = dict(size=(20.0, 10.0), cell_size=0.25)


def test_the_same_seed_gives_the_same_terrain_and_another_seed_another():
    profile = TerrainProfile(**SMALL)
    a, b = generate_terrain(profile, 7), generate_terrain(profile, 7)
    assert isinstance(a, HeightField)
    assert np.array_equal(a.heights, b.heights) and a.origin == b.origin
    assert np.array_equal(generate_terrain(profile, np.random.default_rng(7)).heights, a.heights)
    assert not np.array_equal(generate_terrain(profile, 8).heights, a.heights)


def test_the_map_covers_its_size_centred_on_the_origin_unless_placed():
    field = generate_terrain(TerrainProfile(**SMALL), 0)
    assert field.extent == (-10.0, 10.0, -5.0, 5.0) and field.shape == (41, 81)
    placed = generate_terrain(TerrainProfile(**SMALL, origin=(2.0, -3.0)), 0)
    assert placed.extent == (2.0, 22.0, -3.0, 7.0)


def test_the_roughness_has_its_stated_rms_and_mean_zero():
    profile = TerrainProfile(**SMALL, roughness=0.04, crater_density=0.0)
    z = generate_terrain(profile, 3).heights
    assert abs(z.mean()) < 1e-15 and math.isclose(np.sqrt(np.mean(z * z)), 0.04, rel_tol=1e-12)


@pytest.mark.parametrize("hurst", [0.5, 1.0])
def test_the_roughness_correlates_as_its_covariance_says(hurst):
    # a second route: the von Karman covariance in closed form (exp(-1) at one correlation
    # length for H = 1/2, K_1(1) = 0.6019 for H = 1) against the sample autocorrelation at
    # a lag of one correlation length, along x and y, of 6 maps of 50 x 50 lengths. The
    # seeds' spread over sqrt(6) puts the mean's sampling error near 0.004 and the grid's
    # sampling of the spectrum shifts it by under 0.01: bound 0.02
    profile = TerrainProfile(size=(200.0, 200.0), cell_size=0.5, roughness=0.05,
                             correlation_length=4.0, hurst=hurst, crater_density=0.0)  # fmt: skip
    lag = 8  # cells: one correlation length
    estimates = []
    for seed in range(6):
        z = generate_terrain(profile, seed).heights
        along_x = np.mean(z[:, :-lag] * z[:, lag:])
        along_y = np.mean(z[:-lag, :] * z[lag:, :])
        estimates.append(0.5 * (along_x + along_y) / np.mean(z * z))
    expected = math.exp(-1.0) if hurst == 0.5 else 0.6019072301972346
    assert math.isclose(roughness_covariance(4.0, 4.0, hurst), expected, rel_tol=1e-12)
    assert abs(np.mean(estimates) - expected) < 0.02


def test_a_crater_has_its_bowl_rim_and_ejecta():
    d = 4.0
    # closed forms of the profile: the floor at -depth_ratio D, the rim at +rim_ratio D
    # from both sides, nothing past CRATER_REACH radii
    assert math.isclose(crater_profile(0.0, d), -0.196 * d)
    for r in (2.0 - 1e-12, 2.0, 2.0 + 1e-12):
        assert math.isclose(crater_profile(r, d), 0.036 * d, rel_tol=1e-9)
    assert crater_profile(CRATER_REACH * 2.0, d) == 0.0 and crater_profile(50.0, d) == 0.0
    r = np.linspace(0.0, 2.0, 50)
    assert np.all(np.diff(crater_profile(r, d)) > 0)  # the bowl rises to the rim
    r = np.linspace(2.0, 8.0, 50)
    assert np.all(np.diff(crater_profile(r, d)) <= 0)  # the ejecta falls away from it
    assert crater_profile(np.array([[0.0], [1.0]]), np.array([2.0, 4.0])).shape == (2, 2)


def test_crater_counts_and_sizes_follow_the_stated_distributions():
    # the Poisson mean (density x area / 100 m^2) and the truncated power law's share of
    # diameters past 2 D_min, ((2^-b - q^b) / (1 - q^b)) with q = D_min / D_max, each
    # within four of its standard errors over 400 draws
    profile = TerrainProfile(**SMALL, crater_density=2.0, crater_diameters=(0.5, 8.0),
                             crater_exponent=2.0)  # fmt: skip
    extent = (-10.0, 10.0, -5.0, 5.0)
    rng = np.random.default_rng(0)
    draws = [draw_craters(profile, extent, rng) for _ in range(400)]
    counts = np.array([len(d[0]) for d in draws])
    mean = 2.0 * (20.0 + 8.0) * (10.0 + 8.0) / 100.0  # the area with a largest radius margin
    assert abs(counts.mean() - mean) < 4.0 * math.sqrt(mean / len(counts))
    diameters = np.concatenate([d[0] for d in draws])
    assert diameters.min() >= 0.5 and diameters.max() <= 8.0
    q = 0.5 / 8.0
    share = (2.0**-2 - q**2) / (1.0 - q**2)
    sd = math.sqrt(share * (1 - share) / len(diameters))
    assert abs(np.mean(diameters > 1.0) - share) < 4.0 * sd
    x, y = np.concatenate([d[1] for d in draws]), np.concatenate([d[2] for d in draws])
    assert x.min() >= -14.0 and x.max() <= 14.0 and y.min() >= -9.0 and y.max() <= 9.0


def test_the_map_is_the_sum_of_its_craters_and_its_plane():
    # a second route: the craters drawn from the same generator, their profiles summed on
    # the grid directly, plus the plane
    profile = TerrainProfile(**SMALL, roughness=0.0, crater_density=3.0,
                             mean_slope=math.radians(8.0), slope_heading=0.3)  # fmt: skip
    field = generate_terrain(profile, 11)
    x = field.origin[0] + 0.25 * np.arange(81)
    y = field.origin[1] + 0.25 * np.arange(41)
    diameters, cx, cy = draw_craters(profile, field.extent, np.random.default_rng(11))
    assert len(diameters) > 5
    expected = math.tan(math.radians(8.0)) * (
        math.cos(0.3) * x[None, :] + math.sin(0.3) * y[:, None]
    )
    for d, px, py in zip(diameters, cx, cy, strict=True):
        expected = expected + crater_profile(np.hypot(x[None, :] - px, y[:, None] - py), d)
    np.testing.assert_allclose(field.heights, expected, atol=1e-12)


def test_a_mean_slope_alone_is_a_plane():
    profile = TerrainProfile(**SMALL, roughness=0.0, crater_density=0.0,
                             mean_slope=math.radians(10.0))  # fmt: skip
    field = generate_terrain(profile, 0)
    x, y = np.array([-9.0, 0.3, 9.9]), np.array([-4.9, 0.0, 4.0])
    dzdx, dzdy = field.gradient(x, y)
    np.testing.assert_allclose(dzdx, 0.0, atol=1e-13)
    np.testing.assert_allclose(dzdy, math.tan(math.radians(10.0)), atol=1e-13)


def test_a_slope_range_draws_each_map_s_slope_last():
    # a second route: the map without the slope from the same generator, then the draw
    # rng.uniform(low, high) from where that generator stands, as a plane added on top
    low, high = math.radians(2.0), math.radians(12.0)
    ranged = TerrainProfile(**SMALL, mean_slope_range=(low, high), slope_heading=0.4)
    level = TerrainProfile(**SMALL, slope_heading=0.4)
    slopes = []
    for seed in range(6):
        rng = np.random.default_rng(seed)
        flat = generate_terrain(level, rng)
        slope = rng.uniform(low, high)
        slopes.append(slope)
        x0, y0 = flat.origin
        ny, nx = flat.shape
        x = x0 + flat.cell_size * np.arange(nx)
        y = y0 + flat.cell_size * np.arange(ny)
        plane = math.tan(slope) * (math.cos(0.4) * x[None, :] + math.sin(0.4) * y[:, None])
        got = generate_terrain(ranged, seed)
        np.testing.assert_allclose(got.heights, flat.heights + plane, atol=1e-12)
    assert low <= min(slopes) < max(slopes) <= high


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(size=(0.0, 10.0)), "size must be positive"),
        (dict(size=(10.0,)), "size must be a pair"),
        (dict(cell_size=-1.0), "cell_size must be positive"),
        (dict(cell_size=200.0), "at most the map's size"),
        (dict(roughness=-0.1), "roughness must be non-negative"),
        (dict(correlation_length=0.0), "correlation_length must be positive"),
        (dict(hurst=1.5), r"hurst must be in \(0, 1\]"),
        (dict(hurst=0.0), r"hurst must be in \(0, 1\]"),
        (dict(crater_density=-1.0), "crater_density must be non-negative"),
        (dict(crater_diameters=(3.0, 1.0)), "crater_diameters must be"),
        (dict(crater_exponent=0.0), "crater_exponent must be positive"),
        (dict(mean_slope=1.0), "mean_slope must be within"),
        (dict(mean_slope_range=(0.2, 0.1)), "mean_slope_range must be"),
        (dict(mean_slope_range=(0.0, 1.0)), "mean_slope_range must be"),
        (dict(mean_slope_range=(0.1,)), "mean_slope_range must be a pair"),
        (dict(mean_slope_range=(0.0, 0.1), mean_slope=0.1), "mean_slope must be 0 beside"),
        (dict(roughness=math.nan), "roughness must be finite"),
        (dict(roughness="0.1"), "roughness must be a number"),
        (dict(origin=(0.0, math.inf)), "origin must be finite"),
        (dict(size=(1e4, 1e4), cell_size=0.1), "past the 2\\^24"),
    ],
)
def test_bad_profiles_are_refused_by_field(kwargs, message):
    with pytest.raises(ValueError, match=message):
        TerrainProfile(**kwargs)
    with pytest.raises(ValueError, match="must be a TerrainProfile"):
        generate_terrain(dict(kwargs), 0)
