"""Steady-state solvers: limits, closed forms, the paper's findings, time integration, sweeps."""

import json
import math
import re
import subprocess
import sys

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from rover_gym.analysis import steady_state
from rover_gym.analysis.steady_state.dynamic import dynamic_system
from rover_gym.physics import dynamics, kinematics, steering
from rover_gym.physics.vehicles import LRV, MER, get

DEG = math.pi / 180


# ---------------------------------------------------------------- limits and closed forms


@pytest.mark.parametrize("vehicle", [MER, LRV], ids=["mer", "lrv"])
@pytest.mark.parametrize("radius", [2.0, 5.0, 50.0])
def test_zero_speed_limit_is_the_kinematic_solution(vehicle, radius):
    # paper 5.1.2 / 5.2: "when the speed tends to 0 the conditions tend to the kinematic ones"
    delta = float(steering.min_radius_angle(vehicle, radius))
    kin = kinematics.kinematic_steady_state(vehicle, delta, -delta, 1e-3)
    dyn = steady_state.dynamic_steady_state(vehicle, radius, 1e-3)
    assert dyn.converged
    assert dyn.radius == pytest.approx(radius, rel=1e-5)
    assert dyn.beta == pytest.approx(kin.beta, rel=1e-5, abs=1e-9)
    np.testing.assert_allclose(dyn.alpha, 0.0, atol=1e-5)


def test_eq_52_matches_the_general_solver_with_dfx_free():
    # closed form (eq. 52, no interaction) vs Newton on eqs. 45 with R = inf on the slope
    for vehicle in (MER, LRV):
        for slope_deg, heading in ((5, 0.0), (10, 0.0), (15, 0.3)):
            closed = steady_state.slip_slope_straight(vehicle, slope_deg * DEG, heading, speed=0.8)
            newton = steady_state.slip_steady_state(
                vehicle, math.inf, 0.8, interaction=False, slope=slope_deg * DEG, heading=heading
            )
            assert closed.converged and newton.converged
            assert newton.dfx == pytest.approx(closed.dfx, rel=1e-9)
            assert newton.v == pytest.approx(closed.v, rel=1e-9)
            # along the track, straight and steady: the drive forces balance the weight's
            # component, sum F_x = m g sin(slope) sin(psi) (eq. 27's first line with r = 0)
            along = vehicle.weight * math.sin(slope_deg * DEG) * math.sin(heading)
            for res in (closed, newton):
                assert res.fx * vehicle.n_wheels == pytest.approx(along, rel=1e-9, abs=1e-9)
            np.testing.assert_allclose(newton.alpha, closed.alpha, rtol=1e-9)


def test_eq_52_reports_a_slope_beyond_friction():
    res = steady_state.slip_slope_straight(MER, math.atan(0.65))  # tan(slope) > mu_y = 0.6
    assert not res.converged and "friction" in res.reason


# ---------------------------------------------------------------- the paper's findings


def test_mars_rover_understeers_and_lunar_buggy_oversteers():
    # paper: MER dynamic radius grows with speed (Fig. 5d); LRV shrinks (Fig. 16d)
    speeds = np.linspace(0.2, 2.0, 10)
    mer = steady_state.sweep_speed(MER, "dynamic", 5.0, speeds)
    lrv = steady_state.sweep_speed(LRV, "dynamic", 5.0, np.linspace(0.2, 1.8, 9))
    assert all(r.converged for r in mer.results + lrv.results)
    assert np.all(np.diff(mer.field("radius")) > 0) and mer.results[-1].radius > 5.0
    assert np.all(np.diff(lrv.field("radius")) < 0) and lrv.results[-1].radius < 5.0


def test_sideslip_angle_trends():
    # MER: beta positive in kinematic conditions, falls with speed and turns negative (5.1.2)
    mer = steady_state.sweep_speed(MER, "dynamic", 5.0, np.linspace(0.05, 3.0, 20)).field("beta")
    assert mer[0] > 0 and mer[-1] < 0 and np.all(np.diff(mer) < 0)
    # LRV: beta negative already in kinematic conditions and falls further (5.2)
    lrv = steady_state.sweep_speed(LRV, "dynamic", 5.0, np.linspace(0.05, 1.8, 20)).field("beta")
    assert lrv[0] < 0 and np.all(np.diff(lrv) < 0)


def test_locked_steering_on_a_slope_slides_down_and_bends_down_slope():
    # section 5.1.3: even at very low speed the rover slides down-slope (v < 0) and its
    # path bends towards -Y (r < 0): the kinematic model (v = r = 0) cannot predict this
    for speed in (0.05, 0.5, 2.0):
        res = steady_state.dynamic_steady_state(MER, None, speed, slope=10 * DEG, steer=np.zeros(6))
        assert res.converged and res.v < 0 and res.r < 0
    slow = steady_state.dynamic_steady_state(MER, None, 0.05, slope=10 * DEG, steer=np.zeros(6))
    # not negligible at low speed: the sideslip angle stays finite as V -> 0
    assert abs(slow.beta) > 0.5 * DEG
    # steeper slope: tighter bend (Fig. 7d)
    steep = steady_state.dynamic_steady_state(MER, None, 0.5, slope=15 * DEG, steer=np.zeros(6))
    mild = steady_state.dynamic_steady_state(MER, None, 0.5, slope=5 * DEG, steer=np.zeros(6))
    assert abs(steep.radius) < abs(mild.radius)


def test_slip_dfx_trend_with_speed_on_large_radii():
    # Figs. 9 and 18: dF_x grows with speed for the understeering MER, falls for the LRV
    mer = steady_state.sweep_speed(MER, "slip", 1000.0, np.linspace(0.5, 10, 12)).field("dfx")
    lrv = steady_state.sweep_speed(LRV, "slip", 10_000.0, np.linspace(0.5, 10, 12)).field("dfx")
    assert np.all(np.diff(mer) > 0) and np.all(np.diff(lrv) < 0)


def test_slip_dfx_stops_growing_on_sharp_bends():
    # section 5.1.4: on sharp bends the wheels saturate and dF_x does not grow much; the
    # linear law would scale it with 1/R
    radii = [20.0, 10.0, 5.0, 2.0]
    dfx = [steady_state.slip_steady_state(MER, r, 0.5).dfx for r in radii]
    assert dfx[-1] < 2.5 * dfx[0]  # 1/R grew tenfold
    assert dfx[-1] - dfx[-2] < dfx[1] - dfx[0]  # increments shrink


def test_mars_rover_front_wheels_keep_positive_sideslip_at_2m():
    # section 5.1.4 / Fig. 12: at R = 2 m the front wheels' sideslip stays positive
    for speed in (0.2, 0.6, 1.0):
        res = steady_state.slip_steady_state(MER, 2.0, speed)
        assert res.converged
        assert np.all(res.alpha[:2] > 0) and np.all(res.alpha[2:] < 0)


# ---------------------------------------------------------------- time integration


def _integrate(res, vehicle, t_end, perturb):
    """Hold the steering (or dF_x), drive with a slow PI speed loop, integrate eq. 27."""
    side = np.tile([-1.0, 1.0], vehicle.n_axles)
    dfx = 0.0 if res.dfx is None else res.dfx
    kp, ki = 0.5 * vehicle.mass / vehicle.n_wheels, 0.05 * vehicle.mass / vehicle.n_wheels

    def rhs(t, y):
        err = res.speed - math.hypot(y[3], y[4])
        drive = res.fx + y[6] + kp * err + side * dfx
        d = dynamics.derivatives(vehicle, y[:6], res.steer, drive, slope=res.slope)
        return np.append(d, ki * err)

    y0 = np.array([0.0, 0.0, res.heading, res.u, res.v + perturb[0], res.r + perturb[1], 0.0])
    sol = solve_ivp(rhs, (0.0, t_end), y0, method="LSODA", rtol=1e-11, atol=1e-12)
    assert sol.success
    return sol.y[:, -1]


STABLE_CASES = [
    ("mer", "dynamic", 5.0, 1.0),
    ("lrv", "dynamic", 5.0, 1.0),
    ("mer", "dynamic", 20.0, 2.5),
    ("mer", "slip", 5.0, 1.0),
    ("mer", "slip", 2.0, 0.5),
    ("lrv", "slip", 20.0, 1.0),
    ("lrv", "slip", 1000.0, 5.0),
]


@pytest.mark.parametrize("name, mode, radius, speed", STABLE_CASES)
def test_integration_converges_to_a_stable_steady_state(name, mode, radius, speed):
    vehicle = get(name)
    solve = (
        steady_state.dynamic_steady_state if mode == "dynamic" else steady_state.slip_steady_state
    )
    res = solve(vehicle, radius, speed)
    assert res.converged and res.stable
    y = _integrate(res, vehicle, 60.0, perturb=(0.02 * speed, 0.02 * speed / radius))
    assert y[4] == pytest.approx(res.v, rel=1e-4, abs=1e-7 * speed)
    assert y[5] == pytest.approx(res.r, rel=1e-4)
    assert y[3] == pytest.approx(res.u, rel=1e-4)


@pytest.mark.parametrize(
    "name, radius, speed", [("lrv", 5.0, 1.0), ("lrv", 2.0, 0.5), ("mer", 20.0, 5.5)]
)
def test_integration_leaves_an_unstable_steady_state(name, radius, speed):
    vehicle = get(name)
    res = steady_state.slip_steady_state(vehicle, radius, speed)
    assert res.converged and res.stable is False
    assert max(e.real for e in res.eigenvalues) > 0
    kick = 1e-4 * abs(res.r)
    y = _integrate(res, vehicle, 60.0, perturb=(1e-4 * speed, kick))
    # the perturbation grows at least tenfold (a stable state would shrink it)
    assert abs(y[5] - res.r) > 10 * kick


# ---------------------------------------------------------------- sweeps and failures

PAPER_KINEMATIC_RADII = [2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 1000.0]
PAPER_SLIP_RADII = [1000.0, 100.0, 50.0, 20.0, 10.0, 5.0, 2.0]


@pytest.mark.parametrize("vehicle", [MER, LRV], ids=["mer", "lrv"])
@pytest.mark.parametrize("mode", ["dynamic", "slip"])
def test_paper_sweeps_converge_or_report_the_branch_end(vehicle, mode):
    radii = PAPER_KINEMATIC_RADII if mode == "dynamic" else PAPER_SLIP_RADII
    for radius in radii:
        vmax = math.sqrt(0.9 * vehicle.mu_y_max * vehicle.gravity * radius)
        sweep = steady_state.sweep_speed(vehicle, mode, radius, np.linspace(0.01, vmax, 25))
        converged = [r.converged for r in sweep.results]
        if sweep.branch_end is None:
            assert all(converged), (radius, [r.reason for r in sweep.results if not r.converged])
        else:
            # converged up to the branch end, none beyond, and each failure says why
            n = converged.index(False)
            assert all(converged[:n]) and not any(converged[n:])
            assert sweep.results[n - 1].speed <= sweep.branch_end < sweep.results[n].speed
            assert all("branch" in r.reason for r in sweep.results[n:])
        for res in sweep.results:
            if res.converged:
                assert np.all(np.isfinite(res.alpha)) and isinstance(res.stable, bool)
                # a steady state of the equations of motion, by the physics library rather
                # than the solver's own residual: du/dt = dv/dt = dr/dt = 0
                state = np.array([0.0, 0.0, res.heading, res.u, res.v, res.r])
                rates = dynamics.derivatives(vehicle, state, res.steer, res.drive, res.slope)
                g, length = vehicle.gravity, vehicle.wheelbase
                assert np.abs(rates[3:5]).max() <= 1e-8 * g and abs(rates[5]) <= 1e-8 * g / length


def test_branch_end_of_the_oversteering_buggy_is_a_fold():
    # An independent sign that no steady state lies beyond the reported end: the Jacobian
    # of the steady-state equations becomes singular as the branch folds back.
    vmax = math.sqrt(0.9 * LRV.mu_y_max * LRV.gravity * 20.0)
    sweep = steady_state.sweep_speed(LRV, "dynamic", 20.0, np.linspace(0.5, vmax, 20))
    assert sweep.branch_end is not None
    dets = []
    for frac in (0.8, 0.95, 0.999):
        res = steady_state.dynamic_steady_state(LRV, 20.0, frac * sweep.branch_end)
        fun = dynamic_system(LRV, res.speed, res.steer, LRV.wheel_loads(), 0.0, 0.0, True)
        z = np.array([res.v / res.speed, res.r / res.speed, res.fx * LRV.n_wheels / LRV.weight])
        dets.append(abs(np.linalg.det(fun(z)[1])))
    assert dets[0] > dets[1] > dets[2] and dets[2] < 0.1 * dets[0]


def test_beyond_the_friction_limit_says_so():
    res = steady_state.slip_steady_state(MER, 2.0, 3.0)  # V^2/R = 4.5 > mu g = 2.26
    assert not res.converged and "friction" in res.reason and res.stable is None
    res = steady_state.dynamic_steady_state(MER, 2.0, 3.0)
    assert not res.converged and res.reason


@pytest.mark.parametrize(
    "call",
    [
        lambda: steady_state.dynamic_steady_state(MER, 5.0, 0.0),
        lambda: steady_state.dynamic_steady_state(MER, 5.0, float("nan")),
        lambda: steady_state.dynamic_steady_state(MER, 0.0, 1.0),
        lambda: steady_state.dynamic_steady_state(MER, None, 1.0),
        lambda: steady_state.dynamic_steady_state(MER, 5.0, 1.0, slope=2.0),
        lambda: steady_state.dynamic_steady_state(MER, None, 1.0, steer=np.zeros(4)),
        lambda: steady_state.slip_steady_state(MER, float("nan"), 1.0),
        lambda: steady_state.slip_steady_state("nope", 5.0, 1.0),
        lambda: steady_state.slip_slope_straight(MER, float("inf")),
        lambda: steady_state.sweep_speed(MER, "slip", 5.0, [1.0, 0.5]),
        lambda: steady_state.sweep_speed(MER, "drift", 5.0, [1.0]),
    ],
)
def test_bad_input_raises_value_error(call):
    with pytest.raises(ValueError):
        call()


def test_result_to_dict_is_json():
    res = steady_state.slip_steady_state(MER, 5.0, 1.0)
    data = json.loads(json.dumps(res.to_dict()))
    for key in (
        "u",
        "v",
        "r",
        "beta",
        "radius",
        "fx",
        "dfx",
        "alpha",
        "steer",
        "converged",
        "iterations",
        "residual",
        "eigenvalues",
        "stable",
    ):
        assert key in data
    assert len(data["eigenvalues"]) == 2 and len(data["eigenvalues"][0]) == 2
    straight = steady_state.slip_slope_straight(MER, 0.1).to_dict()
    assert straight["radius"] is None  # inf is not JSON


# ---------------------------------------------------------------- command line


def _cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "rover_gym.commands.steady", *args], capture_output=True, text=True
    )


def test_cli_table_json_and_sweep():
    out = _cli("--vehicle", "mer", "--mode", "slip", "--radius", "5", "--speed", "1")
    assert out.returncode == 0 and "dFx" in out.stdout
    out = _cli("--vehicle", "mer", "--mode", "slip", "--radius", "5", "--speed", "1", "--json")
    data = json.loads(out.stdout)
    expected = steady_state.slip_steady_state(MER, 5.0, 1.0)
    assert data["dfx"] == pytest.approx(expected.dfx) and data["converged"] is True
    out = _cli("--vehicle", "lrv", "--radius", "20", "--sweep-speed", "0.1:3:30")
    assert out.returncode == 0 and len(out.stdout.splitlines()) >= 32


@pytest.mark.parametrize("vehicle, n_wheels", [("mer", 6), ("lrv", 4)])
def test_cli_wheel_columns_are_labelled_and_aligned(vehicle, n_wheels):
    """The per-wheel table names each column by axle and side, in the documented order
    (left before right, front axle first), and each label ends where its column's numbers
    end; the numbers are those of the JSON output, column by column."""
    args = ("--vehicle", vehicle, "--mode", "slip", "--radius", "20", "--speed", "1")
    lines = _cli(*args).stdout.splitlines()
    wheel = next(line for line in lines if line.startswith("wheel"))
    alpha = next(line for line in lines if line.startswith("alpha deg"))
    labels = re.findall(r"\d (?:left|right)", wheel)
    expected = [f"{i} {side}" for i in range(1, n_wheels // 2 + 1) for side in ("left", "right")]
    assert labels == expected
    label_ends = [m.end() for m in re.finditer(r"\d (?:left|right)", wheel)]
    value_ends = [m.end() for m in re.finditer(r"-?\d+\.\d+", alpha)]
    assert label_ends == value_ends
    data = json.loads(_cli(*args, "--json").stdout)
    shown = [float(v) for v in re.findall(r"-?\d+\.\d+", alpha)]
    assert shown == pytest.approx(np.degrees(data["alpha"]), abs=1e-4)


@pytest.mark.parametrize(
    "args",
    [
        ["--vehicle", "rover9", "--radius", "5", "--speed", "1"],
        ["--radius", "5"],
        ["--radius", "5", "--speed", "abc"],
        ["--radius", "5", "--sweep-speed", "1:0.5:3"],
        ["--mode", "slip", "--speed", "1"],
        ["--radius", "5", "--speed", "-1"],
    ],
)
def test_cli_bad_arguments_exit_2(args):
    out = _cli(*args)
    assert out.returncode == 2 and out.stderr.strip()
