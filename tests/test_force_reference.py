"""A second reference of the wheel and body forces of the model with the tire lag and the
drive limits, written in this test from the model page (docs/model.md: eqs. 1, 2, 16, 26,
27, the exponential law of section 5.1.1 with its elliptical interaction, the tire lag, the
drive limits) in numpy, with no call into rover_gym's force functions, held against
``dynamics.relaxed_rhs`` and ``relaxed_wheel_forces`` at random states, slips, steering
angles and commands on random n-axle rovers whose every parameter differs from the presets.

``relaxed_rhs`` is in turn what the env's compiled step is held to over random
configurations (tests/test_kernels.py, to 1e-12), so a bug in the scalar physics the kernel
and the library share (the wheel, its constants, the body rates, the tire law) shows here.
The draws come from a fixed seed: every run checks the same cases."""

import math

import numpy as np
import pytest

from rover_gym.physics import dynamics
from rover_gym.physics.drives import DriveLimits
from rover_gym.physics.vehicles import VehicleParams

SEED = 20261223
SATURATION = 14.0  # C alpha / (mu_y F_z) of the slip limit: ln(1e6) = 13.8, rounded up
ROLLING_SCALE = 0.01  # m/s: rolling resistance ramps in as tanh(v_l / 0.01) (model page)


def _random_vehicle(rng, axles: int) -> VehicleParams:
    axle_x = np.sort(rng.uniform(-1.5, 1.5, axles))[::-1]
    axle_x[0], axle_x[-1] = abs(axle_x[0]) + 0.2, -abs(axle_x[-1]) - 0.2  # G between them
    static = axles == 2 and rng.random() < 0.5
    return VehicleParams(
        mass=rng.uniform(80.0, 900.0),
        gravity=rng.uniform(1.5, 9.9),
        axle_x=tuple(float(x) for x in axle_x),
        track=tuple(float(t) for t in rng.uniform(0.8, 2.2, axles)),
        yaw_inertia=rng.uniform(30.0, 600.0),
        mu_y_max=rng.uniform(0.4, 0.9),
        mu_x_max=rng.uniform(0.4, 0.9),
        cornering_stiffness=rng.uniform(600.0, 8000.0),
        aligning_m0=rng.uniform(0.5, 3.0),
        aligning_c1=rng.uniform(5.0, 30.0),
        load_distribution="static" if static else "equal",
    )


def _loads(veh: VehicleParams, slope: float) -> np.ndarray:
    """F_z of every wheel: m g cos(slope) shared equally, or for two axles by statics,
    front m g cos(slope) b / l and rear a / l, half per wheel."""
    weight = veh.mass * veh.gravity * math.cos(slope)
    n_w = 2 * len(veh.axle_x)
    if veh.load_distribution == "equal":
        return np.full(n_w, weight / n_w)
    a, b = veh.axle_x[0], -veh.axle_x[1]
    return np.array([weight * b / (a + b) / 2] * 2 + [weight * a / (a + b) / 2] * 2)


def _reference(veh, state, slip, steer, command, slope, sigma, kd, limits):
    """(d state (6,), d slip (2n,), powers (3,), lateral forces (2n,), net forces (2n,))."""
    _, _, psi, u, v, r = state
    fz = _loads(veh, slope)
    sum_x = sum_y = sum_n = 0.0
    d_slip, lats, nets = [], [], []
    p_drive = p_roll = p_slide = 0.0
    k = 0
    for xi, track in zip(veh.axle_x, veh.track, strict=True):
        for yj in (track / 2, -track / 2):
            d, s, load = steer[k], slip[k], fz[k]
            vx, vy = u - r * yj, v + r * xi  # eq. 1
            vl = vx * math.cos(d) + vy * math.sin(d)  # eq. 2
            vt = -vx * math.sin(d) + vy * math.cos(d)
            # drive limits: friction, power (motoring only), taper, rolling resistance
            limit = veh.mu_x_max * load
            force = min(max(command[k], -limit), limit)
            taper = min(max((1.1 * limits.max_wheel_speed - abs(vl))
                            / (0.1 * limits.max_wheel_speed), 0.0), 1.0)  # fmt: skip
            capped = math.copysign(min(abs(force), limits.max_power / max(abs(vl), 1e-9)), force)
            motor = capped * taper if force * vl > 0 else force
            roll = limits.rolling_resistance * load * math.tanh(vl / ROLLING_SCALE)
            net = min(max(motor - roll, -limit), limit)
            # the tire lag and its fade past the slip limit
            mu_fz = veh.mu_y_max * load
            s_lim = math.tan(min(SATURATION * mu_fz / veh.cornering_stiffness, 1.5))
            rate = (vt - abs(vl) * s) / sigma
            if s * rate > 0:
                x = min(max((abs(s) - s_lim) / (0.5 * s_lim), 0.0), 1.0)
                rate *= (1 - x * x) ** 2
            alpha = math.atan(s)
            sat = 1 - math.exp(-veh.cornering_stiffness * abs(alpha) / mu_fz)
            sgn = (alpha > 0) - (alpha < 0)
            lat = -sgn * mu_fz * sat - kd * sigma * rate
            lat = min(max(lat, -mu_fz), mu_fz)
            lat *= math.sqrt(max(1 - (net / limit) ** 2, 0.0))  # the ellipse
            moment = sgn * veh.aligning_m0 * sat * math.exp(-veh.aligning_c1 * abs(alpha))
            fx = net * math.cos(d) - lat * math.sin(d)
            fy = net * math.sin(d) + lat * math.cos(d)
            sum_x += fx
            sum_y += fy
            sum_n += xi * fy - yj * fx + moment
            p_drive += motor * vl
            p_roll += (motor - net) * vl
            p_slide -= lat * vt + moment * r
            d_slip.append(rate)
            lats.append(lat)
            nets.append(net)
            k += 1
    w_down = veh.mass * veh.gravity * math.sin(slope)
    d_state = np.array([
        u * math.cos(psi) - v * math.sin(psi),  # eq. 16
        u * math.sin(psi) + v * math.cos(psi),
        r,
        (sum_x - w_down * math.sin(psi)) / veh.mass + v * r,  # eq. 27
        (sum_y - w_down * math.cos(psi)) / veh.mass - u * r,
        sum_n / veh.yaw_inertia,
    ])  # fmt: skip
    return d_state, np.array(d_slip), np.array([p_drive, p_roll, p_slide]), np.array(lats), \
        np.array(nets)  # fmt: skip


def _draw(rng, veh):
    n_w = veh.n_wheels
    position = [*rng.uniform(-5, 5, 2), rng.uniform(-math.pi, math.pi)]
    state = np.array([*position, rng.uniform(-2.0, 2.5), rng.uniform(-0.4, 0.4),
                      rng.uniform(-1.0, 1.0)])  # fmt: skip
    slip = rng.uniform(-1.5, 1.5, n_w) * rng.choice([0.02, 0.3, 1.0])  # small to sliding
    steered = rng.random() < 0.6
    steer = rng.uniform(-0.5, 0.5, n_w) if steered else np.zeros(n_w)
    command = rng.uniform(-1.2, 1.2, n_w) * veh.mu_x_max * veh.mass * veh.gravity / n_w
    slope = rng.uniform(-0.3, 0.3) if rng.random() < 0.7 else 0.0
    return state, slip, steer, command, slope


@pytest.mark.parametrize("axles", [2, 3, 4, 5])
def test_the_lagged_model_equals_a_second_reference_on_random_rovers(axles):
    rng = np.random.default_rng([SEED, axles])
    for _ in range(12):
        veh = _random_vehicle(rng, axles)
        sigma = rng.uniform(0.05, 0.3)
        kd = rng.uniform(0.0, 2.0) * dynamics.critical_lag_damping(veh, sigma)
        limits = DriveLimits(rng.uniform(20.0, 400.0), rng.uniform(0.5, 4.0),
                             rng.uniform(0.0, 0.1))  # fmt: skip
        for _ in range(6):
            state, slip, steer, command, slope = _draw(rng, veh)
            d_state, d_slip, powers, lats, nets = _reference(
                veh, state, slip, steer, command, slope, sigma, kd, limits
            )
            y = np.concatenate([state, slip, np.zeros(3)])
            got = dynamics.relaxed_rhs(veh, y, steer, command, slope, True, sigma, kd, limits)
            scale = max(1.0, float(np.max(np.abs(d_state))))
            np.testing.assert_allclose(got[:6], d_state, rtol=1e-10, atol=1e-10 * scale)
            np.testing.assert_allclose(got[6 : 6 + veh.n_wheels], d_slip, rtol=1e-10, atol=1e-9)
            np.testing.assert_allclose(got[6 + veh.n_wheels :], powers, rtol=1e-10, atol=1e-8)
            wheels = dynamics.relaxed_wheel_forces(
                veh, state, slip, steer, command, slope, True, sigma, kd, limits
            )
            np.testing.assert_allclose(wheels.fy, lats, rtol=1e-10, atol=1e-9)
            np.testing.assert_allclose(wheels.fx, nets, rtol=1e-10, atol=1e-9)
