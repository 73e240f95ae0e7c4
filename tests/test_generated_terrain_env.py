"""The envs on generated terrain (terrain_profile=): a pool of maps, one drawn per episode."""

import gymnasium as gym
import numpy as np
import pytest

import rover_gym  # noqa: F401
from rover_gym.envs.layout import Rover
from rover_gym.envs.sb3 import make_sb3_vec_env
from rover_gym.terrain import TerrainProfile, generate_terrain, terrain_pool

# a small map (60 m square, 0.5 m cells) keeps the pool cheap; rough enough to tilt a rover
PROFILE = dict(size=(60.0, 60.0), cell_size=0.5, roughness=0.05, crater_density=1.0)
KW = dict(terrain_profile=PROFILE, terrain_maps=5, path_length=20.0, max_episode_steps=60)


def _run(env, steps, rng):
    """The states and observations of ``steps`` random actions from ``rng``."""
    rows = []
    for _ in range(steps):
        action = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
        obs, _, term, trunc, info = env.step(action)
        rows.append(np.concatenate([info["state"], obs, [info["slope"]]]))
        if term or trunc:
            break
    return np.array(rows)


def test_the_pool_is_the_profile_drawn_with_the_seed_children():
    # the pool's definition, by a second route: map k is generate_terrain with the k-th
    # child of SeedSequence(seed); the same arguments give the same object
    profile = TerrainProfile(**PROFILE)
    pool = terrain_pool(profile, 3, 7)
    assert terrain_pool(profile, 3, 7) is pool
    children = np.random.SeedSequence(7).spawn(3)
    for k in range(3):
        alone = generate_terrain(profile, np.random.default_rng(children[k]))
        np.testing.assert_array_equal(pool.heights[k], alone.heights)
        assert pool.field(k).origin == alone.origin and pool.field(k).cell_size == alone.cell_size
    assert not np.array_equal(pool.heights[0], pool.heights[1])
    assert not pool.heights.flags.writeable
    with pytest.raises(ValueError, match="map index"):
        pool.field(3)


def test_an_episode_on_its_map_is_the_env_on_that_map_as_a_height_field():
    # the map index reaches the kernel: an episode on pool map k follows the trajectory of
    # the same map given as the user's height field, to the bit (k = 3: not the first)
    env = gym.make("SlipSteerRover-v0", **KW)
    pool = env.unwrapped.core.terrain_pool
    env.reset(seed=4, options={"terrain_map": 3})
    assert int(env.unwrapped.core.table[0, Rover.MAP]) == 3
    got = _run(env, 60, np.random.default_rng(0))
    kw = {k: v for k, v in KW.items() if not k.startswith("terrain_")}
    ref_env = gym.make("SlipSteerRover-v0", height_field=pool.field(3), **kw)
    ref_env.reset(seed=4)
    ref = _run(ref_env, 60, np.random.default_rng(0))
    assert len(got) > 20 and np.ptp(got[:, -1]) > 0.01  # the ground's slope changed
    np.testing.assert_array_equal(got, ref)
    np.testing.assert_array_equal(env.unwrapped.episode_height_field().heights, pool.heights[3])


def test_each_episode_draws_a_map_after_every_other_draw():
    # the map is the episode's last draw: paths, offsets and target speeds are those of the
    # same seed without terrain; over many episodes every map is drawn
    env = gym.make("SlipSteerRover-v0", **KW)
    flat = gym.make("SlipSteerRover-v0", path_length=20.0)
    maps = []
    for seed in range(40):
        _, info = env.reset(seed=seed)
        _, flat_info = flat.reset(seed=seed)
        np.testing.assert_array_equal(env.unwrapped.core.paths.x, flat.unwrapped.core.paths.x)
        np.testing.assert_array_equal(info["state"][:2], flat_info["state"][:2])
        maps.append(int(env.unwrapped.core.table[0, Rover.MAP]))
    assert sorted(set(maps)) == list(range(5))
    # and the draw comes from the seed: numpy's integers after the same draws
    again = gym.make("SlipSteerRover-v0", **KW)
    assert [
        int((again.reset(seed=s), again.unwrapped.core.table[0, Rover.MAP])[1]) for s in range(40)
    ] == maps


def test_the_terrain_is_the_same_per_seed_in_single_vector_and_sb3_envs():
    steps, n = 40, 3
    singles = []
    for i in range(n):
        env = gym.make("ConventionalSteerRover-v0", **KW)
        env.reset(seed=10 + i)
        singles.append(
            (
                int(env.unwrapped.core.table[0, Rover.MAP]),
                _run(env, steps, np.random.default_rng(i)),
            )
        )
    vec = gym.make_vec("ConventionalSteerRover-v0", num_envs=n,
                       vectorization_mode="vector_entry_point", **KW)  # fmt: skip
    vec.reset(seed=10)
    sb3 = make_sb3_vec_env("ConventionalSteerRover-v0", n, seed=10, **KW)
    sb3.reset()
    for batch in (vec, sb3):
        core = batch.core if hasattr(batch, "core") else batch.unwrapped.core
        assert [int(m) for m in core.table[:, Rover.MAP]] == [m for m, _ in singles]
    assert len({m for m, _ in singles}) > 1 or n == 1
    # the vector env's rover i steps as the single env of seed 10 + i
    rngs = [np.random.default_rng(i) for i in range(n)]
    for k in range(steps):
        actions = np.stack([r.uniform(-1, 1, vec.single_action_space.shape) for r in rngs])
        _, _, term, trunc, info = vec.step(actions.astype(np.float32))
        for i, (_, states) in enumerate(singles):
            if k < len(states):
                np.testing.assert_array_equal(info["state"][i], states[k][:6])


def test_two_envs_of_one_profile_share_one_pool():
    a = gym.make("SlipSteerRover-v0", **KW).unwrapped.core
    b = gym.make_vec("SlipSteerRover-v0", num_envs=8, vectorization_mode="vector_entry_point",
                     **KW).core  # fmt: skip
    assert a.heights is b.heights is a.terrain_pool.heights
    assert a.heights.shape == (5, 121, 121)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(terrain_profile={"roughnes": 0.1}), "terrain_profile keys"),
        (dict(terrain_profile={"roughness": -1.0}), "roughness"),
        (dict(terrain_profile="craters"), "terrain_profile must be"),
        (dict(terrain_maps=4), "applies to generated terrain"),
        (dict(terrain_profile={}, terrain_maps=0), "terrain_maps must be an integer"),
        (dict(terrain_profile={}, terrain_seed=-1), "terrain_seed must be an integer"),
        (dict(terrain_profile={}, terrain_maps=2.5), "terrain_maps must be an integer"),
    ],
)
def test_bad_generated_terrain_is_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make("SlipSteerRover-v0", **kwargs)


def test_a_height_field_and_a_profile_together_are_refused():
    field = generate_terrain(TerrainProfile(**PROFILE), 0)
    with pytest.raises(ValueError, match="two grounds"):
        gym.make("SlipSteerRover-v0", height_field=field, terrain_profile=PROFILE)


def test_the_terrain_map_option_is_checked():
    env = gym.make("SlipSteerRover-v0", **KW)
    for bad in (5, -1, 1.0, True):
        with pytest.raises(ValueError, match="terrain_map"):
            env.reset(options={"terrain_map": bad})
    with pytest.raises(ValueError, match="generated terrain only"):
        gym.make("SlipSteerRover-v0").reset(options={"terrain_map": 0})
    assert gym.make("SlipSteerRover-v0").unwrapped.episode_height_field() is None


def test_the_ground_shading_of_planes_against_its_closed_form():
    # level ground is the regolith colour itself; a plane of grade g rising towards the
    # light (north-west) is lit by (sin a - cos a g) / sqrt(1 + g^2) over sin a, a = 45
    # degrees, and one rising away from it brighter; the contour lines are the multiples of
    # CONTOUR_INTERVAL the view's heights cross, counted by hand
    import math

    from rover_gym.envs.render import CONTOUR_INTERVAL, REGOLITH, ground_shading
    from rover_gym.terrain import HeightField

    level = ground_shading(HeightField(np.zeros((4, 4)), 10.0, (-15, -15)), 0, 0, 14, 50)
    assert np.all(level == np.asarray(REGOLITH, np.uint8))
    slope = math.radians(5.0)
    towards = HeightField.plane(slope, (60, 60), 0.5, heading=0.75 * math.pi, origin=(-30, -30))
    away = HeightField.plane(slope, (60, 60), 0.5, heading=-0.25 * math.pi, origin=(-30, -30))
    g = math.tan(slope)
    lit = (math.sqrt(0.5) - math.sqrt(0.5) * g) / math.sqrt(1 + g * g) / math.sqrt(0.5)
    lit_away = (math.sqrt(0.5) + math.sqrt(0.5) * g) / math.sqrt(1 + g * g) / math.sqrt(0.5)
    for field, expect in ((towards, lit), (away, lit_away)):
        img = ground_shading(field, 0, 0, 14, 60).astype(float)
        common = np.median(img[..., 0])  # off the contour lines
        assert common == pytest.approx(REGOLITH[0] * (0.45 + 0.55 * expect), abs=1.0)
    # a plane rising along +x: contour lines in the columns where z crosses a multiple
    rising = HeightField.plane(slope, (60, 60), 0.5, heading=0.0, origin=(-30, -30))
    img = ground_shading(rising, 0, 0, 14, 141)
    xs = np.linspace(-7, 7, 141)
    z = rising.height(xs, np.zeros_like(xs))
    crossings = int(np.count_nonzero(np.diff(np.floor(z / CONTOUR_INTERVAL))))
    dark = np.flatnonzero(img[70, :, 0] < img[70, :, 0].max() * 0.9)
    assert crossings == math.floor(z[-1] / CONTOUR_INTERVAL) - math.floor(z[0] / CONTOUR_INTERVAL)
    assert len(dark) == crossings > 3
    # off the map: darkened
    edge = ground_shading(rising, 29, 0, 14, 141)
    assert edge[70, -1, 0] < 0.7 * edge[70, 0, 0]


def test_a_frame_on_generated_terrain_shows_the_ground():
    env = gym.make("SlipSteerRover-v0", render_mode="rgb_array", **KW)
    env.reset(seed=1)
    frame = env.render()
    flat = gym.make("SlipSteerRover-v0", render_mode="rgb_array", path_length=20.0)
    flat.reset(seed=1)
    plain = flat.render()
    assert frame.shape == plain.shape == (480, 480, 3)
    corner = (slice(300, 480), slice(0, 180))  # the ground only: no rover, text or path
    assert np.ptp(plain[corner][..., 0]) == 0 and np.ptp(frame[corner][..., 0]) > 20


def _plane_fit(field, X, Y, psi, vehicle):
    """(slope, direction it rises towards) of the least-squares plane through a rover's
    wheel contact heights at (X, Y, psi), by numpy's lstsq (a second route to the kernel's
    one-pass moments)."""
    import math

    c, s = math.cos(psi), math.sin(psi)
    wx, wy = np.asarray(vehicle.wheel_x), np.asarray(vehicle.wheel_y)
    px, py = X + wx * c - wy * s, Y + wx * s + wy * c
    z = field.height(px, py)
    (gx, gy, _), *_ = np.linalg.lstsq(np.stack([px, py, np.ones_like(px)], 1), z, rcond=None)
    return math.atan(math.hypot(gx, gy)), math.atan2(gy, gx)


def test_the_slope_preview_observes_the_ground_ahead_along_the_heading():
    # gravity_x_ahead, gravity_y_ahead: -sin(slope) times the sine and cosine of the heading
    # measured from the contour line of the ground under the rover moved d ahead, against
    # a least-squares fit by numpy; the rest of the observation is the env's without it
    import math

    kw = dict(KW, slope_preview=1.5)
    env = gym.make("SlipSteerRover-v0", **kw)
    plain = gym.make("SlipSteerRover-v0", **KW)
    layout = env.unwrapped.observation_layout
    gx_at, gy_at = layout.index("gravity_x_ahead"), layout.index("gravity_y_ahead")
    assert gy_at == gx_at + 1 == layout.index("gravity_y") + 2
    obs, _ = env.reset(seed=2)
    ref, _ = plain.reset(seed=2)
    rng = np.random.default_rng(1)
    for _ in range(30):
        keep = [k for k in range(obs.size) if k not in (gx_at, gy_at)]
        np.testing.assert_array_equal(obs[keep], ref)
        X, Y, psi = env.unwrapped.core.y[0, :3]
        slope, rises = _plane_fit(env.unwrapped.episode_height_field(),
                                  X + 1.5 * math.cos(psi), Y + 1.5 * math.sin(psi), psi,
                                  env.unwrapped.vehicle)  # fmt: skip
        from_contour = psi + math.pi / 2 - rises
        scale = layout.elements[gx_at].divisor
        expect = -math.sin(slope) * np.array([math.sin(from_contour), math.cos(from_contour)])
        np.testing.assert_allclose(obs[[gx_at, gy_at]], expect / scale, atol=2e-7)
        action = rng.uniform(-1, 1, 2).astype(np.float32)
        obs, *_ = env.step(action)
        ref, *_ = plain.step(action)


def test_the_controllers_take_the_ground_ahead_where_the_env_previews_it():
    from agents import make_controller

    env = gym.make("ConventionalSteerRover-v0", slope_preview=1.0, **KW)
    obs, _ = env.reset(seed=0)
    ctrl = make_controller("lqr", env)
    layout = env.unwrapped.observation_layout
    d = ctrl._decode(obs)
    values = layout.decode(obs, env.unwrapped.cfg.target_speed)
    g = env.unwrapped.vehicle.gravity
    ahead = (values[layout.index("gravity_x_ahead")], values[layout.index("gravity_y_ahead")])
    assert d["gravity_body"] == pytest.approx((ahead[0] * g, ahead[1] * g))
    with pytest.raises(ValueError, match="needs height_field or terrain_profile"):
        gym.make("SlipSteerRover-v0", slope_preview=1.0)
    with pytest.raises(ValueError, match="slope_preview must be positive"):
        gym.make("SlipSteerRover-v0", slope_preview=-1.0, **KW)
