"""The envs on a height field (height_field=): the local ground under the wheels."""

import math

import gymnasium as gym
import numpy as np
import pytest

import rover_gym  # noqa: F401
from agents import make_controller
from rover_gym.terrain import HeightField

TEN = math.radians(10.0)


def _plane(slope=TEN, heading=math.pi / 2, half=150.0, cell=1.0):
    """A plane through the origin rising at ``slope`` towards ``heading``, 2 half wide."""
    return HeightField.plane(slope, (2 * half, 2 * half), cell_size=cell, heading=heading,
                             origin=(-half, -half))  # fmt: skip


def _drive(env, seed, steps, controller=None):
    obs, _ = env.reset(seed=seed)
    states, ctrl = [], controller and make_controller(controller, env)
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        if ctrl is None:
            action = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
        else:
            action = ctrl.predict(obs)[0]
        obs, _, term, trunc, info = env.step(action)
        states.append(np.concatenate([info["state"], obs]))
        if term or trunc:
            break
    return np.array(states), info


@pytest.mark.parametrize("env_id", ["SlipSteerRoverSlope-v0", "ConventionalSteerRoverSlope-v0"])
@pytest.mark.parametrize("controller", [None, "lqr"])
def test_a_planar_height_field_is_the_sloped_env(env_id, controller):
    # the sloped env's plane (10 degrees rising along +y) as a height field: its local
    # ground is that plane, so the trajectories and observations are the sloped env's (to
    # the rounding of the least-squares plane's slope and direction, 1e-9 asked)
    kwargs = dict(task="traverse_turn", max_episode_steps=400)
    ref, ref_info = _drive(gym.make(env_id, **kwargs), 3, 400, controller)
    got, info = _drive(gym.make(env_id, height_field=_plane(), **kwargs), 3, 400, controller)
    assert len(got) == len(ref) and len(ref) > 50  # random actions leave the path by then
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-9)
    assert info["slope"] == pytest.approx(ref_info["slope"], abs=1e-12)
    assert not info["off_map"]


@pytest.mark.parametrize("env_id", ["SlipSteerRover-v0", "ConventionalSteerRover-v0"])
def test_ground_rising_another_way_is_the_sloped_env_turned(env_id):
    # a second route for the ground's direction: the sloped env's scene (its plane rising
    # along +y, its traverse-and-turn path) turned by theta = -90 degrees is a plane rising
    # along +x under the turned path; the physics does not depend on the frame, so the
    # rover's body velocities are the same and its positions the turned ones
    from rover_gym.tasks import Path

    theta = -math.pi / 2
    c, s = math.cos(theta), math.sin(theta)
    ref_env = gym.make(env_id, task="traverse_turn", slope_deg=10.0, max_episode_steps=300)
    ref_env.reset(seed=2)
    path = ref_env.unwrapped.core.paths.path(0)
    turned = Path("turned", path.curvature.copy(), c * path.x - s * path.y,
                  s * path.x + c * path.y, path.heading + theta, path.spacing)  # fmt: skip
    field = _plane(TEN, heading=0.0)
    env = gym.make(env_id, task="path", path=turned, height_field=field, max_episode_steps=300)
    ref_env = gym.make(env_id, task="path", path=path, slope_deg=10.0, max_episode_steps=300)
    ref_states, _ = _drive(ref_env, 2, 300, "lqr")
    states, info = _drive(env, 2, 300, "lqr")
    assert len(states) == len(ref_states) > 200
    x, y = ref_states[:, 0], ref_states[:, 1]
    np.testing.assert_allclose(states[:, 0], c * x - s * y, atol=1e-8)
    np.testing.assert_allclose(states[:, 1], s * x + c * y, atol=1e-8)
    np.testing.assert_allclose(states[:, 2], ref_states[:, 2] + theta, atol=1e-8)
    np.testing.assert_allclose(states[:, 3:], ref_states[:, 3:], atol=1e-8)  # u, v, r, obs
    assert info["slope"] == pytest.approx(TEN, abs=1e-12)


def test_a_vector_env_on_a_height_field_equals_its_single_envs():
    field = _plane(math.radians(6.0), heading=0.7)
    kwargs = dict(task="random", height_field=field)
    vec = gym.make_vec("SlipSteerRover-v0", num_envs=3, vectorization_mode="vector_entry_point",
                       **kwargs)  # fmt: skip
    singles = [gym.make("SlipSteerRover-v0", **kwargs) for _ in range(3)]
    obs, _ = vec.reset(seed=[5, 6, 7])
    for k, env in enumerate(singles):
        np.testing.assert_array_equal(env.reset(seed=5 + k)[0], obs[k])
    rng = np.random.default_rng(0)
    for _ in range(40):
        actions = rng.uniform(-1, 1, (3, 2)).astype(np.float32)
        obs, *_, info = vec.step(actions)
        for k, env in enumerate(singles):
            o, *_, i = env.step(actions[k])
            np.testing.assert_array_equal(o, obs[k])
            np.testing.assert_array_equal(i["state"], info["state"][k])


@pytest.mark.parametrize("psi", [0.0, math.radians(30.0), math.radians(-115.0)])
def test_the_observed_gravity_comes_from_the_local_ground(psi):
    # closed form: on ground rising at 8 degrees towards +x the downhill pull per unit
    # weight is sin(8 deg) along -x; in the body axes of a rover heading psi it is
    # (-sin(8 deg) cos(psi), +sin(8 deg) sin(psi))
    slope = math.radians(8.0)
    env = gym.make("SlipSteerRover-v0", task="straight", height_field=_plane(slope, heading=0.0))
    obs, info = env.reset(seed=0, options={"initial_state": [0.0, 0.0, psi, 0.0, 0.0, 0.0]})
    layout = env.unwrapped.observation_layout
    values = layout.decode(obs, env.unwrapped.cfg.target_speed)
    gx, gy = values[layout.index("gravity_x")], values[layout.index("gravity_y")]
    assert gx == pytest.approx(-math.sin(slope) * math.cos(psi), abs=1e-6)
    assert gy == pytest.approx(math.sin(slope) * math.sin(psi), abs=1e-6)
    assert info["slope"] == pytest.approx(slope, abs=1e-12)
    # and the body takes the same pull: from rest with no drive the rover starts to move
    # downhill, along -cos(psi) in its x axis and +sin(psi) in its y axis
    *_, info = env.step(np.zeros(2, np.float32))
    u, v = info["state"][3], info["state"][4]
    assert np.sign(u) == np.sign(-math.cos(psi))
    if abs(math.sin(psi)) > 0.1:
        assert np.sign(v) == np.sign(math.sin(psi))


def test_leaving_the_map_ends_the_episode_as_off_map_without_nan():
    small = HeightField.plane(math.radians(3.0), (8.0, 8.0), cell_size=0.5, origin=(-4.0, -4.0))
    env = gym.make("SlipSteerRover-v0", task="straight", path_length=30.0, height_field=small)
    env.reset(seed=0)
    ctrl = make_controller("lqr", env)
    obs, info = env.reset(seed=0)
    for _ in range(400):
        obs, _, term, trunc, info = env.step(ctrl.predict(obs)[0])
        assert np.all(np.isfinite(obs))
        if term or trunc:
            break
    assert term and info["off_map"] and not info["success"]
    assert abs(info["state"][0]) > 3.0  # it got to the map's edge first


def test_a_bad_height_field_is_refused():
    with pytest.raises(ValueError, match="height_field must be a rover_gym.terrain.HeightField"):
        gym.make("SlipSteerRover-v0", height_field=np.zeros((3, 3)))


def test_model_predictive_rollouts_run_on_the_height_field():
    env = gym.make("SlipSteerRover-v0", task="circle", height_field=_plane(math.radians(5.0)))
    obs, _ = env.reset(seed=0)
    ctrl = make_controller("mppi", env, samples=16, horizon=5)
    for _ in range(3):
        obs, _, term, _, info = env.step(ctrl.predict(obs)[0])
    assert np.all(np.isfinite(obs)) and not term


def test_the_certificate_on_a_planar_height_field_is_the_sloped_one():
    # the certificate posed on the path over a +y plane at 10 degrees takes that slope at
    # every point: the same verdict and peak friction as the sloped certificate; turned by
    # -90 degrees with the ground rising along +x, the same again
    from rover_gym.analysis.feasibility import certify
    from rover_gym.tasks import Path, make_path

    path = make_path("traverse_turn", None)
    for steering, speed in (("slip", 1.0), ("conventional", 2.0)):
        ref = certify("mer", steering, path, speed, TEN)
        got = certify("mer", steering, path, speed, 0.0, height_field=_plane())
        assert (got.verdict, got.feasible) == (ref.verdict, ref.feasible)
        assert got.peak_friction == pytest.approx(ref.peak_friction, abs=1e-9)
        assert got.slope == pytest.approx(TEN, abs=1e-12)
        c, s = 0.0, -1.0  # cos, sin of -90 degrees
        x, y = c * path.x - s * path.y, s * path.x + c * path.y
        turned = Path("turned", path.curvature, x, y, path.heading - math.pi / 2, path.spacing)
        again = certify("mer", steering, turned, speed, 0.0, height_field=_plane(heading=0.0))
        assert again.verdict == ref.verdict
        assert again.peak_friction == pytest.approx(ref.peak_friction, abs=1e-9)


def test_the_certificate_refuses_a_path_off_the_map_and_a_slope_with_a_field():
    from rover_gym.analysis.feasibility import certify
    from rover_gym.tasks import make_path

    path = make_path("traverse_turn", None)
    small = HeightField.plane(0.05, (10.0, 10.0), cell_size=0.5, origin=(-5.0, -5.0))
    cert = certify("mer", "slip", path, 1.0, 0.0, height_field=small)
    assert cert.verdict == "infeasible" and "leaves the height field" in cert.worst["reason"]
    with pytest.raises(ValueError, match="slope must be 0 with a height_field"):
        certify("mer", "slip", path, 1.0, TEN, height_field=_plane())
    with pytest.raises(ValueError, match="height_field must be"):
        certify("mer", "slip", path, 1.0, 0.0, height_field="flat")


def _exact_push(field, vehicle, loads, X, Y, psi):
    """The wheels' patches' push on a rover at (X, Y, psi) in its body axes, (F_x, F_y, M_z)
    (N, N, N m), by 3-D vectors and no linearisation (the route the kernel's first-order sum
    is held to): each wheel's patch normal n from the field's gradient, the plane's normal
    n_P, the load F = f cos(slope) normal to the plane, the push F (n - (n . n_P) n_P) /
    (n . n_P) resolved on the body axes cos h e_c + sin h e_r, -sin h e_c + cos h e_r; also
    the largest |cos^2(slope) d . g| of the wheels, the relative size of the terms the
    first-order sum leaves out (its denominator 1 + cos^2(slope) d . g), and the sum over
    the wheels of each one's |F_x|, |F_y|, |M_z|, which bounds what those terms add up to."""
    from rover_gym.terrain.ground import heading_on_ground, local_ground

    wx, wy = np.asarray(vehicle.wheel_x, float), np.asarray(vehicle.wheel_y, float)
    (x0, y0), cell = field.origin, field.cell_size
    slope, fall_cos, fall_sin, _ = local_ground(field.heights, x0, y0, cell, X, Y, psi, wx, wy)
    g = math.tan(slope) * np.array([fall_sin, fall_cos])
    n_plane = np.array([-g[0], -g[1], 1.0]) / math.hypot(1.0, math.tan(slope))
    e_c = np.array([fall_cos, -fall_sin, 0.0])
    e_r = np.cross(n_plane, e_c)
    sin_h, cos_h = heading_on_ground(math.sin(psi), math.cos(psi), fall_cos, fall_sin)
    body_x, body_y = cos_h * e_c + sin_h * e_r, -sin_h * e_c + cos_h * e_r
    push, spread, worst = np.zeros(3), np.zeros(3), 0.0
    for k in range(wx.size):
        px = X + wx[k] * math.cos(psi) - wy[k] * math.sin(psi)
        py = Y + wx[k] * math.sin(psi) + wy[k] * math.cos(psi)
        grad = np.asarray(field.gradient(px, py), float)
        n = np.array([-grad[0], -grad[1], 1.0]) / math.sqrt(1.0 + grad @ grad)
        force = loads[k] * math.cos(slope) * (n - (n @ n_plane) * n_plane) / (n @ n_plane)
        fx, fy = force @ body_x, force @ body_y
        push += (fx, fy, wx[k] * fy - wy[k] * fx)
        spread += np.abs((fx, fy, wx[k] * fy - wy[k] * fx))
        worst = max(worst, abs(math.cos(slope) ** 2 * (grad - g) @ g))
    return push, spread, slope, sin_h, cos_h, worst


def _bumps(amplitude, tilt=0.03):
    """Bumps of ``amplitude`` (m) on ground rising at ``tilt`` along +x, 60 m square."""
    x = np.arange(-30.0, 30.001, 0.25)
    xx, yy = np.meshgrid(x, x)
    heights = amplitude * np.sin(1.1 * xx + 0.3) * np.cos(0.7 * yy) + tilt * xx
    return HeightField(heights, 0.25, origin=(-30.0, -30.0))


def test_the_patches_push_is_the_3d_normals_to_first_order():
    # the kernel's sums (ground_and_tilt) against the push of the 3-D normals: wheel by
    # wheel the first-order sum is the exact push times 1 + eps, eps = cos^2 d . g (the
    # neglected denominator), so the difference is at most eps / (1 - eps) of the wheels'
    # summed magnitudes; relative to the push it is first order in the bumps' height
    # (halving the height halves it, within 15%); on a plane the push vanishes
    from rover_gym.physics import vehicles
    from rover_gym.terrain.ground import ground_and_tilt, heading_on_ground, patch_push

    vehicle = vehicles.get("mer")
    wx, wy = np.asarray(vehicle.wheel_x, float), np.asarray(vehicle.wheel_y, float)
    loads = vehicle.wheel_loads()
    errors = []
    for amplitude in (0.1, 0.05):
        field = _bumps(amplitude, tilt=0.2)  # 11 degrees mean slope: every term counts
        rng = np.random.default_rng(1)
        worst_error = 0.0
        for _ in range(20):
            X, Y, psi = rng.uniform(-15, 15), rng.uniform(-15, 15), rng.uniform(-3, 3)
            ref, spread, _, _, _, worst = _exact_push(field, vehicle, loads, X, Y, psi)
            out = ground_and_tilt(field.heights, *field.origin, field.cell_size, X, Y, psi,
                                  wx, wy, loads)  # fmt: skip
            _, fall_cos, fall_sin = out[:3]
            sin_h, cos_h = heading_on_ground(math.sin(psi), math.cos(psi), fall_cos, fall_sin)
            got = np.array(patch_push(0.0, 0.0, 0.0, *out[4:], sin_h, cos_h))
            assert np.all(np.abs(got - ref) <= worst / (1.0 - worst) * spread + 1e-9)
            worst_error = max(worst_error, np.abs(got - ref).max() / np.abs(ref).max())
        errors.append(worst_error)
    assert errors[0] / errors[1] == pytest.approx(2.0, rel=0.15)  # relative: first order
    plane = _plane(math.radians(12.0), heading=0.7)
    out = ground_and_tilt(plane.heights, *plane.origin, plane.cell_size, 3.0, -2.0, 0.4,
                          wx, wy, loads)  # fmt: skip
    assert np.abs(out[4:]).max() < 1e-9 * vehicle.weight


def test_a_rover_at_rest_takes_the_push_of_its_wheels_patches():
    # released at rest on bumps with no drive, the rover's first accelerations are the
    # plane's downhill pull plus its patches' push (3-D normals, _exact_push), over the
    # mass and yaw inertia: the tires' forces grow from zero with the velocity, so over
    # a short period (1e-4 s) they add little (0.5% of each acceleration allowed, beside
    # the first-order sum's own share); without the push the yaw acceleration is zero
    field = _bumps(0.08)
    env = gym.make("SlipSteerRover-v0", height_field=field, control_dt=1e-4)
    base = env.unwrapped
    vehicle = base.cfg.vehicle
    X, Y, psi = 1.0, 0.5, 0.4
    env.reset(seed=0, options={"initial_state": [X, Y, psi, 0.0, 0.0, 0.0]})
    *_, info = env.step(np.zeros(2, np.float32))
    got = np.asarray(info["state"][3:6]) / 1e-4
    push, _, slope, sin_h, cos_h, worst = _exact_push(
        field, vehicle, base.core.flat_loads[0], X, Y, psi
    )
    down = vehicle.mass * vehicle.gravity * math.sin(slope)
    expected = np.array([(push[0] - down * sin_h) / vehicle.mass,
                         (push[1] - down * cos_h) / vehicle.mass,
                         push[2] / vehicle.yaw_inertia])  # fmt: skip
    scale = np.abs(push / [vehicle.mass, vehicle.mass, vehicle.yaw_inertia])
    tolerance = worst * scale + 0.005 * np.abs(expected)
    assert np.all(np.abs(got - expected) <= tolerance)
    assert abs(expected[2]) > 20 * tolerance[2]  # the push is seen: without it, r' = 0
