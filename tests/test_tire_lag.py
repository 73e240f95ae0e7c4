"""The tire lag's transients, each against a route written in this test from the model page
(docs/model.md, "Tire lag"): sigma ds/dt = v_t - |v_l| s, the lateral force
F_y0(atan s) - k_d sigma ds/dt clipped at mu_y F_z, k_d the critical damping of one wheel's
share of the mass on C / sigma, and a sliding tire's deflection that stops growing past the
slip where the exponential law has saturated to 1e-6 of mu_y F_z.

The rover's body is held at a fixed velocity, so each wheel's contact velocity is eq. 1's,
computed here, and the slips evolve alone."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from rover_gym.physics import dynamics
from rover_gym.physics.vehicles import LRV, MER

SIGMA = 0.1  # relaxation length of these tests (m)


def _contact(veh, state):
    """(v_l, v_t) of every wheel of a slip-steered rover at body velocity (u, v, r) (eq. 1)."""
    u, v, r = state[3:]
    x, y = veh.wheel_xy
    return u - r * y, v + r * x


def _static_load(veh):
    """Each wheel's load on level ground with the 'equal' load distribution (N)."""
    return veh.mass * veh.gravity / veh.n_wheels


def _critical_damping(veh):
    """k_d = 2 sqrt(k m_w) for one wheel's mass m_w = m / (2n) on the stiffness k = C / sigma."""
    return 2.0 * math.sqrt(veh.cornering_stiffness / SIGMA * veh.mass / veh.n_wheels)


def _spring_force(veh, fz, slip):
    """The exponential law's lateral force at the angle atan(s) (section 5.1.1, signs of the
    model page: it opposes the slip)."""
    mu_fz = veh.mu_y_max * fz
    alpha = np.arctan(slip)
    saturation = 1.0 - np.exp(-veh.cornering_stiffness * np.abs(alpha) / mu_fz)
    return -np.sign(alpha) * mu_fz * saturation


def _slip_rate(veh, state, slip):
    """The library's ds/dt of every wheel at the held body state."""
    return dynamics.relaxed_derivatives(veh, state, slip, 0.0, 0.0, relaxation_length=SIGMA)[1]


def _lateral_force(veh, state, slip, **kw):
    return dynamics.relaxed_wheel_forces(
        veh, state, slip, 0.0, 0.0, relaxation_length=SIGMA, **kw
    ).fy


@pytest.mark.parametrize("veh", [MER, LRV], ids=lambda v: v.name)
@pytest.mark.parametrize("forward", [1.0, -1.0], ids=["forward", "reverse"])
def test_a_step_in_slip_angle_relaxes_as_the_closed_form(veh, forward):
    """From s = 0 at t = 0 under a held (u, v, r) the lag's linear equation has the closed
    form s(t) = s_ss (1 - exp(-|v_l| t / sigma)), s_ss = v_t / |v_l|: the library's ds/dt,
    integrated by scipy's solver, follows it (reversing, by |v_l|), and the lateral force
    along it is the spring's law less k_d sigma ds/dt with the closed form's rate."""
    state = np.array([0.0, 0.0, 0.0, 0.5 * forward, 0.004, 0.008])
    vl, vt = _contact(veh, state)
    s_ss = vt / np.abs(vl)
    rate = np.abs(vl) / SIGMA
    times = np.linspace(0.0, 4.0 / rate.min(), 9)
    sol = solve_ivp(
        lambda t, s: _slip_rate(veh, state, s),
        (0.0, times[-1]),
        np.zeros(veh.n_wheels),
        t_eval=times,
        rtol=1e-11,
        atol=1e-14,
        method="DOP853",
    )
    closed = s_ss * (1.0 - np.exp(-np.outer(times, rate)))
    np.testing.assert_allclose(sol.y.T, closed, rtol=0.0, atol=1e-9)

    kd = _critical_damping(veh)
    fz = _static_load(veh)
    for t, s in zip(times, closed, strict=True):
        ds_dt = s_ss * rate * np.exp(-rate * t)  # the closed form's derivative
        expected = _spring_force(veh, fz, s) - kd * SIGMA * ds_dt
        assert np.all(np.abs(expected) < veh.mu_y_max * fz)  # inside the clip: the law itself
        np.testing.assert_allclose(_lateral_force(veh, state, s), expected, rtol=1e-9, atol=1e-9)


def test_the_damping_force_is_the_given_coefficient_times_sigma_ds_dt():
    """With an explicit k_d the force less the spring's is -k_d sigma ds/dt, ds/dt from the
    lag's equation written here; twice the coefficient, twice the force."""
    state = np.array([0.0, 0.0, 0.0, 0.4, -0.01, 0.02])
    vl, vt = _contact(MER, state)
    slip = np.full(MER.n_wheels, 0.01)
    ds_dt = (vt - np.abs(vl) * slip) / SIGMA
    fz = _static_load(MER)
    for kd in (200.0, 400.0):
        got = _lateral_force(MER, state, slip, damping=kd) - _spring_force(MER, fz, slip)
        np.testing.assert_allclose(got, -kd * SIGMA * ds_dt, rtol=1e-9, atol=1e-10)


def test_spring_and_damping_are_clipped_at_the_friction_limit():
    """A wheel pushed sideways fast from s = 0: the spring gives nothing and the damping
    -k_d v_t would exceed mu_y F_z; the force is mu_y F_z against the motion, not more."""
    state = np.array([0.0, 0.0, 0.0, 0.3, 0.25, 0.0])
    vl, vt = _contact(MER, state)
    fz = _static_load(MER)
    kd = _critical_damping(MER)
    assert np.all(kd * vt > MER.mu_y_max * fz)  # the unclipped damping force would pass it
    got = _lateral_force(MER, state, np.zeros(MER.n_wheels))
    np.testing.assert_allclose(got, -MER.mu_y_max * fz, rtol=1e-12)
    # and a wheel inside the limit is not touched by the clip
    slow = np.array([0.0, 0.0, 0.0, 0.3, 0.01, 0.0])
    inside = _lateral_force(MER, slow, np.zeros(MER.n_wheels))
    np.testing.assert_allclose(inside, -kd * 0.01, rtol=1e-9)


@pytest.mark.parametrize("veh", [MER, LRV], ids=lambda v: v.name)
def test_the_slip_limit_is_where_the_law_has_saturated_to_1e_6(veh):
    """slip_limit's angle is the first where 1 - |F_y0| / (mu_y F_z) = exp(-C alpha /
    (mu_y F_z)) is at most 1e-6, i.e. alpha* = ln(1e6) mu_y F_z / C, rounded up by at most 2%
    (a rounder constant); capped at 1.5 rad where a heavy wheel's alpha* passes it."""
    static = _static_load(veh)
    for fz in static * np.array([0.3, 0.7, 1.0, 1.6]):
        mu_fz = veh.mu_y_max * fz
        exact = math.log(1e6) * mu_fz / veh.cornering_stiffness
        assert exact < 1.5
        angle = math.atan(dynamics.slip_limit(veh, fz))
        residual = math.exp(-veh.cornering_stiffness * angle / mu_fz)
        assert residual <= 1e-6
        assert exact <= angle <= 1.02 * exact
    heavy = 2.0 * 1.5 * veh.cornering_stiffness / (math.log(1e6) * veh.mu_y_max)
    assert dynamics.slip_limit(veh, heavy) == pytest.approx(math.tan(1.5), rel=1e-12)


def test_the_outward_slip_rate_fades_to_zero_past_the_slip_limit():
    """Past the limit s_lim an outward ds/dt is the lag's times (1 - x^2)^2, x = (|s| -
    s_lim) / (s_lim / 2), so it is the lag's at s_lim and zero from 1.5 s_lim on; an inward
    rate (a tire coming back) is never faded. Both signs of slip."""
    veh = MER
    fz = _static_load(veh)
    s_lim = float(dynamics.slip_limit(veh, fz))
    # a wheel speed small against its slip speed: the lag drives every slip outwards
    state = np.array([0.0, 0.0, 0.0, 0.05, 1.0, 0.0])
    vl, vt = _contact(veh, state)
    assert np.all(vt / np.abs(vl) > 3.0 * s_lim)
    for frac in (0.5, 1.0, 1.1, 1.25, 1.4, 1.5, 1.7):
        for sign in (1.0, -1.0):
            s = np.full(veh.n_wheels, sign * frac * s_lim)
            vt_signed = sign * vt  # the slip speed with the slip's sign: outward
            st = state.copy()
            st[4] *= sign
            lag = (vt_signed - np.abs(vl) * s) / SIGMA
            x = min(max((frac - 1.0) / 0.5, 0.0), 1.0)
            expected = lag * (1.0 - x * x) ** 2
            np.testing.assert_allclose(_slip_rate(veh, st, s), expected, rtol=1e-12, atol=1e-12)
            if frac >= 1.5:
                assert np.all(expected == 0.0)
            # the same slip relaxing inwards (the slip speed reversed): the lag's rate
            st_in = st.copy()
            st_in[4] = -st[4]
            inward = (-vt_signed - np.abs(vl) * s) / SIGMA
            np.testing.assert_allclose(_slip_rate(veh, st_in, s), inward, rtol=1e-12)
