"""Reference controllers: path following, determinism, and the paper's feedforward analysis."""

import math

import gymnasium as gym
import numpy as np
import pytest
from scipy.optimize import brentq
from stable_baselines3.common.evaluation import evaluate_policy

import rover_gym  # noqa: F401  (registers the ids)
from agents import CONTROLLERS, make_controller
from agents.controllers import LQRController
from rover_gym.analysis import steady_state
from rover_gym.physics import steering

FEEDBACK = {
    "SlipSteerRover-v0": ["linear_feedforward", "steady_state_feedforward", "pid", "lqr"],
    "ConventionalSteerRover-v0": [
        "kinematic_ackermann",
        "linear_feedforward",
        "steady_state_feedforward",
        "pid",
        "lqr",
    ],
}


def _episode(env_id, name, seed=0, **kw):
    env = gym.make(env_id, **kw)
    ctrl = make_controller(name, env)
    obs, _ = env.reset(seed=seed)
    errors, actions, done = [], [], False
    while not done:
        action, _ = ctrl.predict(obs)
        obs, _, term, trunc, info = env.step(action)
        errors.append(info["cross_track"])
        actions.append(action)
        done = term or trunc
    return np.array(errors), np.array(actions), info


@pytest.mark.parametrize("env_id, name", [(e, n) for e, names in FEEDBACK.items() for n in names])
def test_feedback_controllers_follow_the_20m_circle(env_id, name):
    errors, actions, info = _episode(
        env_id, name, task="circle", radius=20.0, target_speed=1.0, max_episode_steps=2000
    )
    assert info["success"]
    assert np.sqrt(np.mean(errors**2)) < 0.1
    again, actions2, _ = _episode(
        env_id, name, task="circle", radius=20.0, target_speed=1.0, max_episode_steps=2000
    )
    np.testing.assert_array_equal(actions, actions2)  # deterministic


@pytest.mark.parametrize("name", ["steady_state_feedforward", "pid", "lqr"])
def test_controllers_drive_at_the_episode_target_speed_read_from_the_observation(name):
    # with target_speed_range the controllers read the episode's target from the observation
    # (its last element); their speed loop must settle there, checked against the env's draw
    env = gym.make(
        "SlipSteerRover-v0", task="circle", radius=20.0, target_speed_range=(0.3, 2.0),
        max_episode_steps=600,
    )  # fmt: skip
    ctrl = make_controller(name, env)
    for v_ref in (0.4, 1.8):
        ctrl.reset()
        obs, info = env.reset(seed=0, options={"target_speed": v_ref})
        speeds, done = [], False
        while not done:
            obs, _, term, trunc, info = env.step(ctrl.predict(obs)[0])
            speeds.append(info["speed"])
            done = term or trunc
        assert info["success"] or len(speeds) == 600
        assert np.mean(speeds[-100:]) == pytest.approx(v_ref, rel=0.03)


def test_controllers_work_with_sb3_evaluate_policy_on_a_vector_env():
    """SB3's evaluate_policy on a DummyVecEnv of three envs gives the mean of the returns
    of the same three episodes stepped by hand, one env at a time (env i seeded 11 + i, as
    DummyVecEnv.seed seeds it), with a fresh controller each."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    def make():
        return gym.make("ConventionalSteerRover-v0", task="circle", max_episode_steps=50)

    env = DummyVecEnv([make] * 3)
    env.seed(11)
    ctrl = make_controller("linear_feedforward", make())
    mean, std = evaluate_policy(ctrl, env, n_eval_episodes=3, warn=False)
    returns = []
    for i in range(3):
        single, total, done = make(), 0.0, False
        one = make_controller("linear_feedforward", single)
        obs, _ = single.reset(seed=11 + i)
        while not done:
            action, _ = one.predict(obs, deterministic=True)
            obs, reward, term, trunc, _ = single.step(action)
            total += reward
            done = term or trunc
        returns.append(total)
    assert mean == pytest.approx(np.mean(returns), rel=1e-6)
    assert std == pytest.approx(np.std(returns), rel=1e-6, abs=1e-9)


def test_state_is_carried_and_episode_start_clears_it():
    env = gym.make("SlipSteerRover-v0")
    ctrl = make_controller("pid", env)
    obs, _ = env.reset(seed=0)
    _, state = ctrl.predict(obs)
    _, state = ctrl.predict(obs, state=state)
    assert np.any(state != 0)
    # a started episode begins from a zero state: the same action and state as a fresh
    # controller's first step on the same observation
    action, cleared = ctrl.predict(obs, state=state, episode_start=np.array([True]))
    fresh_action, fresh = make_controller("pid", env).predict(obs)
    np.testing.assert_array_equal(cleared, fresh)
    np.testing.assert_array_equal(action, fresh_action)
    assert not np.array_equal(cleared, ctrl.predict(obs, state=state)[1])
    batch = np.stack([obs, obs])
    actions, states = ctrl.predict(batch, state=np.zeros((2, 2)))
    assert actions.shape == (2, 2) and states.shape == (2, 2)
    np.testing.assert_array_equal(actions[0], actions[1])


def test_mode_checks():
    with pytest.raises(ValueError, match="slip"):
        make_controller("kinematic_ackermann", gym.make("SlipSteerRover-v0"))
    with pytest.raises(ValueError, match="unknown controller"):
        make_controller("mpc", gym.make("SlipSteerRover-v0"))
    assert set(CONTROLLERS) >= {
        "kinematic_ackermann",
        "linear_feedforward",
        "pid",
        "steady_state_feedforward",
        "linear_feedforward_pure",
    }


def _held_radius(env_id, vehicle, radius, speed, seconds=80.0):
    """Run pure linear feedforward on a circle; the radius its path settles to."""
    env = gym.make(
        env_id,
        vehicle=vehicle,
        task="circle",
        radius=radius,
        target_speed=speed,
        max_cross_track=1e6,
        max_episode_steps=100000,
        initial_offset=(0, 0, 1),
    )
    ctrl = make_controller("linear_feedforward_pure", env)
    obs, info = env.reset(seed=0, options={"initial_state": [0, 0, 0, speed, 0, 0]})
    for _ in range(int(seconds / 0.1)):
        action, _ = ctrl.predict(obs)
        obs, _, term, _, info = env.step(action)
        assert not info["sim_unstable"]
    state = info["state"]
    return math.hypot(state[3], state[4]) / state[5], action, env.unwrapped


def test_pure_linear_feedforward_slip_on_large_and_small_circles():
    speed = 1.0
    # 1000 m: the linearized model is right (paper 5.1.4)
    got, _, _ = _held_radius("SlipSteerRover-v0", "mer", 1000.0, speed)
    assert got == pytest.approx(1000.0, rel=0.01)
    # 20 m: the linear dF_x is too large; the rover settles where the nonlinear steady state
    # for that dF_x lies, a tighter circle
    got, action, env = _held_radius("SlipSteerRover-v0", "mer", 20.0, speed)
    dfx = float(action[1]) * env.max_differential_force
    predicted = brentq(lambda r: steady_state.slip_steady_state("mer", r, speed).dfx - dfx, 5, 20)
    assert got == pytest.approx(predicted, rel=0.005)
    assert got < 0.9 * 20.0
    # 5 m: the linear dF_x exceeds the largest dF_x of any steady turn of the nonlinear model
    # at this speed, so no steady turn exists and the rover spins up to its wheel-speed limit
    _, action, env = _held_radius("SlipSteerRover-v0", "mer", 5.0, speed, seconds=30.0)
    dfx = float(action[1]) * env.max_differential_force
    peak = max(steady_state.slip_steady_state("mer", r, speed).dfx for r in np.geomspace(2, 50, 40))
    assert dfx > peak
    state = env.core.y[0, :6]
    assert state[5] * 0.5 * max(env.vehicle.track) > 0.9 * env.cfg.max_wheel_speed


def test_pure_linear_feedforward_conventional_on_large_and_small_circles():
    speed = 2.5
    got, _, _ = _held_radius("ConventionalSteerRover-v0", "mer", 1000.0, speed)
    assert got == pytest.approx(1000.0, rel=0.01)
    got, action, env = _held_radius("ConventionalSteerRover-v0", "mer", 5.0, speed)
    delta = float(action[1]) * env.max_steer_angle
    nonlinear = steady_state.dynamic_steady_state(
        "mer", None, speed, steer=steering.ackermann_angles(env.vehicle, delta, -delta)
    )
    assert got == pytest.approx(nonlinear.radius, rel=0.002)
    # the linear gain was asked for 5 m; the understeering rover runs wide, as the nonlinear
    # model says
    assert got > 1.02 * 5.0


# ---------------------------------------------------------------- lqr


def _lqr_cost(ad, bd, gain, q, r, x0, steps=4000):
    x, cost = x0.copy(), 0.0
    for _ in range(steps):
        u = -gain @ x
        cost += x @ (q * x) + r * u * u
        x = ad @ x + bd[:, 0] * u
    return cost


@pytest.mark.parametrize("vehicle", ["mer", "lrv"])
@pytest.mark.parametrize("env_id", ["SlipSteerRover-v0", "ConventionalSteerRover-v0"])
def test_lqr_schedules_the_optimal_gain_at_every_speed(env_id, vehicle):
    """At every scheduled speed the table's gain is the optimum of the controller's own
    weights on the sampled model at that speed: the cost of the loop simulated from a start
    state is x0' P x0 of the Riccati solution (the closed form of the infinite-horizon
    cost), and every gain element changed by +-10% costs more. A gain scheduled at another
    speed than its model's fails both."""
    from agents.controllers import riccati, sampled_model

    env = gym.make(env_id, vehicle=vehicle)
    ctrl = make_controller("lqr", env)
    assert ctrl.input_filter == 1.0  # firm ground: the plain loop
    x0 = np.array([0.01, 0.02, 0.1, -0.05, 0.0])
    for speed in ctrl.speeds:
        a, b = ctrl.model(speed)
        ad, bd = sampled_model(a, b, ctrl.params.control_dt)
        gain = ctrl._gain_at(speed)
        best = _lqr_cost(ad, bd, gain, ctrl._q, ctrl._r, x0)
        p, _ = riccati(ad, bd, ctrl._q, ctrl._r)
        assert best == pytest.approx(x0 @ p @ x0, rel=1e-6), speed
        for i in range(5):
            for scale in (0.9, 1.1):
                other = gain.copy()
                other[i] *= scale
                assert _lqr_cost(ad, bd, other, ctrl._q, ctrl._r, x0) > best, (speed, i)
    # the open loop (integral, heading) is not stable by itself: the feedback does it
    a, b = ctrl.model(1.0)
    assert np.max(np.linalg.eigvals(a).real) >= 0


def test_lqr_gain_is_the_riccati_optimum():
    # an independent route: the cost of the loop simulated from a start state is lowest at
    # the Riccati gain (every gain changed by +-10% in turn costs more)
    from agents.controllers import discrete_lqr, zero_order_hold
    from rover_gym.physics import linear
    from rover_gym.physics.vehicles import MER

    a, b = linear.linear_model(MER, 1.0).tracking_matrices("slip")
    q, r, dt = np.array([4.0, 4.0, 400.0, 100.0, 25.0]), 1 / 6.7**2, 0.1
    gain = discrete_lqr(a, b, q, r, dt)
    ad, bd = zero_order_hold(a, b, dt)
    x0 = np.array([0.01, 0.02, 0.1, -0.05, 0.0])
    best = _lqr_cost(ad, bd, gain, q, r, x0)
    for i in range(5):
        for scale in (0.9, 1.1):
            other = gain.copy()
            other[i] *= scale
            assert _lqr_cost(ad, bd, other, q, r, x0) > best


def _filtered_lqr_cost(ad, bd, gain, q, r, share, x0, steps=4000):
    # the plant takes f[k] = (1 - share) f[k-1] + share u[k]; the cost weighs x and u
    x, f, cost = x0.copy(), 0.0, 0.0
    for _ in range(steps):
        u = -gain @ np.append(x, f)
        cost += x @ (q * x) + r * u * u
        f = (1.0 - share) * f + share * u
        x = ad @ x + bd[:, 0] * f
    return cost


def test_lqr_gain_with_an_input_filter_is_the_optimum_of_the_filtered_loop():
    # independent route: the loop simulated with the filter as a recursion (not the
    # augmented matrices) costs least at the gain, and with the filter open (share 1) the
    # gain is the unfiltered one
    from agents.controllers import discrete_lqr, zero_order_hold
    from rover_gym.physics import linear
    from rover_gym.physics.vehicles import MER

    a, b = linear.linear_model(MER, 1.0).tracking_matrices("conventional")
    q, r, dt, share = np.array([400.0, 100.0, 400.0, 400.0, 400.0]), 1 / 0.15**2, 0.1, 0.5
    gain = discrete_lqr(a, b, q, r, dt, input_filter=share)
    assert gain.shape == (6,)
    ad, bd = zero_order_hold(a, b, dt)
    x0 = np.array([0.01, 0.02, 0.1, -0.05, 0.0])
    best = _filtered_lqr_cost(ad, bd, gain, q, r, share, x0)
    for i in range(6):
        for scale in (0.9, 1.1):
            other = gain.copy()
            other[i] *= scale
            assert _filtered_lqr_cost(ad, bd, other, q, r, share, x0) > best
    np.testing.assert_array_equal(discrete_lqr(a, b, q, r, dt, 1.0), discrete_lqr(a, b, q, r, dt))


def test_lqr_preview_gains_are_the_first_input_of_the_batch_optimum():
    # independent route: the finite-horizon problem with the disturbance known over the
    # whole horizon, stacked and solved as one least-squares problem in the inputs (the
    # terminal cost x_T' P x_T with scipy's Riccati solution makes it the infinite-horizon
    # problem, since w is zero after the horizon); its first input is -K x0 + sum G_j w_j
    from scipy.linalg import solve_discrete_are

    from agents.controllers import discrete_lqr, preview_gains, zero_order_hold
    from rover_gym.physics import linear
    from rover_gym.physics.vehicles import MER

    a, b = linear.linear_model(MER, 1.0).tracking_matrices("slip")
    q, r, dt, steps = np.array([4.0, 4.0, 400.0, 100.0, 25.0]), 1 / 6.7**2, 0.1, 40
    ad, bd = zero_order_hold(a, b, dt)
    ed = np.array([-0.3, -1.0, 0.0, 0.3, 0.0])
    rng = np.random.default_rng(3)
    x0, w = rng.normal(size=5) * 0.05, rng.normal(size=steps) * 0.1
    n = 5
    # X = S_x x0 + S_u u + S_w w for X = (x_0 .. x_T)
    s_x = np.zeros(((steps + 1) * n, n))
    s_u = np.zeros(((steps + 1) * n, steps))
    s_w = np.zeros(((steps + 1) * n, steps))
    s_x[:n] = np.eye(n)
    for k in range(1, steps + 1):
        rows, prev = slice(k * n, (k + 1) * n), slice((k - 1) * n, k * n)
        s_x[rows] = ad @ s_x[prev]
        s_u[rows] = ad @ s_u[prev]
        s_w[rows] = ad @ s_w[prev]
        s_u[rows, k - 1] += bd[:, 0]
        s_w[rows, k - 1] += ed
    weight = np.kron(np.eye(steps + 1), np.diag(q))
    weight[-n:, -n:] = solve_discrete_are(ad, bd, np.diag(q), np.array([[r]]))
    lhs = s_u.T @ weight @ s_u + r * np.eye(steps)
    u = np.linalg.solve(lhs, -s_u.T @ weight @ (s_x @ x0 + s_w @ w))
    gain = discrete_lqr(a, b, q, r, dt)
    g = preview_gains(ad, bd, ed, q, r, steps)
    assert u[0] == pytest.approx(-gain @ x0 + g @ w, rel=1e-8, abs=1e-12)
    assert abs(g @ w) > 0.1 * abs(u[0])  # the preview's share is no rounding error
    u_blind = np.linalg.solve(lhs, -s_u.T @ weight @ (s_x @ x0))  # nothing ahead: -K x0
    assert u_blind[0] == pytest.approx(-gain @ x0, rel=1e-8)


def test_lqr_stabilises_the_lunar_buggys_open_loop_unstable_slip_turns():
    # the buggy's slip-steered steady turns of 8-15 m at 0.5-1.5 m/s are open-loop unstable
    # with dF_x held (at 10 m and 1 m/s an eigenvalue of about +0.46 /s); the scheduled gain
    # on the turn's own linearization (steady_state.linearize) closes a stable loop, at the
    # table's points and between them (interpolated gains)
    env = gym.make("SlipSteerRover-v0", vehicle="lrv")
    ctrl = make_controller("lqr", env)
    checked = 0
    for radius in (8.0, 10.0, 12.0, 15.0):
        for speed in (0.5, 1.0, 1.5, *ctrl.speeds[2:6]):
            res = steady_state.slip_steady_state("lrv", radius, speed)
            if not res.converged or res.stable:
                continue
            a, b = ctrl.model(speed, res)
            assert np.max(np.linalg.eigvals(a[:2, :2]).real) > 0  # open loop: unstable
            eig = ctrl.closed_loop_eigenvalues(a, b, speed, 1.0 / radius)
            assert np.all(eig.real < 0), (radius, speed)
            checked += 1
    assert checked >= 6


def test_linearize_matches_the_steady_state_eigenvalues_and_a_finite_difference():
    # A's eigenvalues are the solver's stability; B against a central difference of eq. 27
    from rover_gym.physics import dynamics
    from rover_gym.physics.vehicles import LRV

    res = steady_state.slip_steady_state(LRV, 10.0, 1.0)
    a, b = steady_state.linearize(res)
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(a).real), np.sort(res.eigenvalues.real))
    h = 1e-3
    rates = []
    for sign in (1, -1):
        drive = steering.slip_drive_forces(LRV, res.fx, res.dfx + sign * h)
        state = np.array([0, 0, 0, res.u, res.v, res.r])
        rates.append(dynamics.derivatives(LRV, state, 0.0, drive)[4:])
    np.testing.assert_allclose(b, (rates[0] - rates[1]) / (2 * h), rtol=1e-6)
    dyn = steady_state.dynamic_steady_state(LRV, 10.0, 1.0)
    assert steady_state.linearize(dyn)[1] is None
    with pytest.raises(ValueError, match="converge"):
        steady_state.linearize(steady_state.slip_steady_state(LRV, 1.0, 3.0))


def _traverse(vehicle, slope_deg, options=None):
    env = gym.make(
        "SlipSteerRover-v0", task="straight", path_length=20.0, slope_deg=slope_deg,
        vehicle=vehicle, target_speed=1.0, max_episode_steps=600,
    )  # fmt: skip
    ctrl = make_controller("lqr", env)
    obs, _ = env.reset(seed=0, options=options)
    errors, done = [], False
    while not done:
        obs, _, term, trunc, info = env.step(ctrl.predict(obs)[0])
        errors.append(info["cross_track"])
        done = term or trunc
    return np.array(errors), info


@pytest.mark.parametrize(
    "vehicle, slope_deg", [("mer", 10.0), ("mer", 15.0), ("lrv", 10.0), ("lrv", 15.0)]
)
def test_lqr_holds_slip_steered_straight_traverses(vehicle, slope_deg):
    # the cases the slip controllers failed: straight traverses, which eq. 52 holds with 1-2%
    # of the drive force. Started on the path at speed (no crab angle yet), the transient
    # to the steady traverse stays within 2 cm RMS
    errors, info = _traverse(vehicle, slope_deg, {"initial_state": [0, 0, 0, 1.0, 0, 0]})
    assert info["success"]
    assert np.sqrt(np.mean(errors**2)) < 0.02
    assert np.max(np.abs(errors[-50:])) < 0.01  # and it settles (the integral's work)
    # from the env's own start (offset, heading error, speed from rest) within half the
    # benchmark's bar of 0.10 m (the buggy's 15 degrees: 0.12 m before the start from rest
    # was scaled, see LQRController's low_speed; checked: it fails without the scaling)
    errors, info = _traverse(vehicle, slope_deg)
    assert info["success"] and np.sqrt(np.mean(errors**2)) < 0.05


def test_lqr_yaw_governor_keeps_a_slow_start_across_a_slope_from_sliding():
    # the buggy's 15 degree traverse at 0.2 m/s from the env's start (7 cm offset, heading
    # error): the heading feedback asked for the whole differential at rest, the rover
    # skid-turned (r 0.17 rad/s at u 0.1 m/s: slip angles of l r / u ~ 60 degrees), the
    # tires' lateral grip went to the yaw and the rover slid down the slope. The governor
    # (max_yaw_slip) fades the feedback that turns the wheels' yaw slip past 0.1 rad: the
    # slide and the error it leaves are cut to less than half of what they are without it
    # (0 turns it off; measured 0.19 -> 0.06 m/s peak, 0.042 -> 0.015 m at 10 s)
    results = {}
    for max_yaw_slip in (0.1, 0.0):
        env = gym.make(
            "SlipSteerRover-v0", task="straight", path_length=20.0, slope_deg=15.0,
            vehicle="lrv", target_speed=0.2,
        )  # fmt: skip
        ctrl = make_controller("lqr", env, max_yaw_slip=max_yaw_slip)
        obs, _ = env.reset(seed=0)
        slide = 0.0
        for _ in range(100):  # 10 s
            obs, _, term, trunc, info = env.step(ctrl.predict(obs)[0])
            slide = max(slide, abs(float(env.unwrapped.core.y[0, 4])))
            assert not (term or trunc)
        results[max_yaw_slip] = slide, abs(info["cross_track"])
    (slide, error), (slide_off, error_off) = results[0.1], results[0.0]
    assert slide < 0.5 * slide_off and error < 0.5 * error_off


def test_lqr_integral_takes_up_what_the_feedforward_misses():
    # without its slope feedforward (eq. 52's dF_x and crab angle zeroed) the LQR still
    # settles on the path of a 10 degree traverse: the integral of e holds the slope's yaw
    # moment; without the integral a steady offset remains (dF_x = -K_e e)
    env = gym.make(
        "SlipSteerRover-v0", task="straight", path_length=40.0, slope_deg=10.0, vehicle="mer",
        target_speed=1.0, max_episode_steps=800,
    )  # fmt: skip
    finals = {}
    for limit in (1.0, 1e-9):
        ctrl = make_controller("lqr", env, integral_limit=limit)
        ctrl.slope_dfx = np.zeros_like(ctrl.slope_dfx)
        ctrl.slope_beta = np.zeros_like(ctrl.slope_beta)
        obs, _ = env.reset(seed=0, options={"initial_state": [0, 0, 0, 1.0, 0, 0]})
        done = False
        while not done:
            obs, _, term, trunc, info = env.step(ctrl.predict(obs)[0])
            done = term or trunc
        finals[limit] = abs(info["cross_track"])
    assert finals[1.0] < 0.003
    assert finals[1e-9] > 3 * finals[1.0]


def test_lqr_refuses_bad_weights():
    env = gym.make("SlipSteerRover-v0")
    for weights in ((1.0,) * 5, (1, 1, 1, 1, 1, 0), (1, 1, 1, 1, 1, float("nan"))):
        with pytest.raises(ValueError, match="weights"):
            make_controller("lqr", env, weights=weights)
    with pytest.raises(ValueError, match="integral_limit"):
        make_controller("lqr", env, integral_limit=0.0)
    for low_speed in (0.0, 1.5, float("nan"), "fast"):
        with pytest.raises(ValueError, match="low_speed"):
            make_controller("lqr", env, low_speed=low_speed)
    for max_yaw_slip in (-0.1, float("inf"), "x"):
        with pytest.raises(ValueError, match="max_yaw_slip"):
            make_controller("lqr", env, max_yaw_slip=max_yaw_slip)


def test_the_speed_loop_does_not_wind_up_on_a_start_from_rest():
    # from rest the relative speed error is 1 for seconds; integrated, it overshot the
    # target by 31% (the buggy on the 5 m circle at 1.71 m/s) and the turn's lateral
    # acceleration with it (0.11 m RMS). The integral waits for the error to fall below
    # speed_integral_band: within 10% of the target, and the case within the benchmark's bar
    env = gym.make(
        "ConventionalSteerRover-v0", task="circle", radius=5.0, vehicle="lrv",
        target_speed=1.71, max_episode_steps=400,
    )  # fmt: skip
    peaks, rms = {}, {}
    for band in (LQRController.speed_integral_band, math.inf):
        ctrl = make_controller("lqr", env)
        ctrl.speed_integral_band = band
        obs, _ = env.reset(seed=0)
        speeds, errors, done = [], [], False
        while not done:
            obs, _, term, trunc, info = env.step(ctrl.predict(obs)[0])
            speeds.append(info["speed"])
            errors.append(info["cross_track"])
            done = term or trunc
        peaks[band] = max(speeds) / 1.71
        rms[band] = float(np.sqrt(np.mean(np.square(errors))))
    assert peaks[LQRController.speed_integral_band] < 1.1 < peaks[math.inf]
    assert rms[LQRController.speed_integral_band] < 0.10 < rms[math.inf]
