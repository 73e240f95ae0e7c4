"""The data of the paper's Figures 3-21: every curve computed from the model, with a caption
of what the paper states about it."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ...physics import steering, tires
from ...physics.kinematics import kinematic_steady_state
from ...physics.linear import linear_model
from ...physics.vehicles import LRV, MER
from .. import steady_state

DEG = 180.0 / math.pi
PAPER_ALIGNING = {3: 17.85, 14: 62.5}  # N m/rad, the paper's aligning stiffness (Figs. 3, 14)


@dataclass
class Series:
    label: str
    x: np.ndarray
    y: np.ndarray
    dashed: bool = False


@dataclass
class Panel:
    xlabel: str
    ylabel: str
    series: list[Series] = field(default_factory=list)

    def get(self, label: str) -> Series:
        for s in self.series:
            if s.label == label:
                return s
        raise KeyError(label)


@dataclass
class Figure:
    number: int
    title: str
    caption: str
    panels: list[Panel]


def _speeds(vehicle, radius, top, n=40, start=0.05):
    """Speeds up to V^2/R = 0.9 mu_y g (or ``top``)."""
    vmax = min(top, math.sqrt(0.9 * vehicle.mu_y_max * vehicle.gravity * radius))
    return np.linspace(start, vmax, n)


# ----------------------------------------------------------------------------- tires


def _tire_figure(number, vehicle):
    alpha = np.radians(30.0 * np.sinh(np.linspace(-4, 4, 401)) / np.sinh(4.0))  # dense near 0
    fz = vehicle.wheel_loads()[0]
    fy = tires.lateral_force(alpha, fz, vehicle.mu_y_max, vehicle.cornering_stiffness)
    mz = tires.aligning_moment(
        alpha,
        fz,
        vehicle.mu_y_max,
        vehicle.cornering_stiffness,
        vehicle.aligning_m0,
        vehicle.aligning_c1,
    )
    stiff = tires.aligning_stiffness(
        fz, vehicle.mu_y_max, vehicle.cornering_stiffness, vehicle.aligning_m0
    )
    return Figure(
        number,
        f"{vehicle.name.upper()}: cornering force and aligning torque",
        f"Exponential tire law of section 5.1.1 (F_z = {fz:.1f} N): cornering stiffness "
        f"{vehicle.cornering_stiffness:g} N/rad, aligning stiffness {stiff:.2f} N m/rad (paper: "
        f"{PAPER_ALIGNING[number]:g}); the force saturates at mu_y F_z.",
        [
            Panel("sideslip angle alpha (deg)", "F_y (N)", [Series("F_y", alpha * DEG, fy)]),
            Panel("sideslip angle alpha (deg)", "M_z (N m)", [Series("M_z", alpha * DEG, mz)]),
        ],
    )


def figure_3():
    return _tire_figure(3, MER)


def figure_14():
    return _tire_figure(14, LRV)


# ----------------------------------------------------------------------------- kinematic angles


def _angles_figure(number, vehicle):
    radii = np.geomspace(2.0, 100.0, 120)
    steer = steering.min_radius_steer(vehicle, radii)
    series = []
    for k in range(vehicle.n_wheels):
        if abs(vehicle.wheel_x[k] - 0.5 * (vehicle.a - vehicle.b)) < 1e-12:
            continue  # a wheel at x = (a - b)/2 does not steer
        series.append(Series(f"wheel {k // 2 + 1}{k % 2 + 1}", radii, steer[:, k] * DEG))
    linear = vehicle.wheelbase / (2 * radii)  # monotrack, R >> l: delta_1 = l / 2R
    series.append(Series("linearized monotrack", radii, linear * DEG, dashed=True))
    series.append(Series("linearized monotrack rear", radii, -linear * DEG, dashed=True))
    return Figure(
        number,
        f"{vehicle.name.upper()}: kinematic steering angles against radius",
        "Minimum-radius Ackermann steering (eqs. 34, 6) of every steered wheel; dashed: the "
        "linearized monotrack value l/2R. Paper: the curves meet the linearized line on large "
        "radii" + ("; the central wheels do not steer." if vehicle.n_axles == 3 else "."),
        [Panel("radius R (m)", "steering angle (deg)", series)],
    )


def figure_4():
    return _angles_figure(4, MER)


def figure_15():
    return _angles_figure(15, LRV)


# ----------------------------------------------------------------------------- dynamic steering


def _dynamic_sweeps(vehicle, radii, top):
    out = {}
    for radius in radii:
        sweep = steady_state.sweep_speed(vehicle, "dynamic", radius, _speeds(vehicle, radius, top))
        out[radius] = sweep
    return out


def _kinematic_vs_dynamic(number, vehicle, top):
    radii = (5.0, 10.0, 20.0, 50.0)
    sweeps = _dynamic_sweeps(vehicle, radii, top)
    panels = [
        Panel("speed V (m/s)", "v (m/s)"),
        Panel("speed V (m/s)", "r (rad/s)"),
        Panel("speed V (m/s)", "beta (deg)"),
        Panel("speed V (m/s)", "R / R_kin"),
    ]
    for radius, sweep in sweeps.items():
        v = sweep.speeds
        delta = float(steering.min_radius_angle(vehicle, radius))

        kin = [kinematic_steady_state(vehicle, delta, -delta, s) for s in v]
        panels[0].series += [
            Series(f"R={radius:g} dynamic", v, sweep.field("v")),
            Series(f"R={radius:g} kinematic", v, np.array([k.v for k in kin]), True),
        ]
        panels[1].series += [
            Series(f"R={radius:g} dynamic", v, sweep.field("r")),
            Series(f"R={radius:g} kinematic", v, np.array([k.r for k in kin]), True),
        ]
        panels[2].series += [
            Series(f"R={radius:g} dynamic", v, sweep.field("beta") * DEG),
            Series(f"R={radius:g} kinematic", v, np.array([k.beta for k in kin]) * DEG, True),
        ]
        panels[3].series.append(Series(f"R={radius:g}", v, sweep.field("radius") / radius))
    over = (
        "understeering: the dynamic radius grows"
        if vehicle is MER
        else "oversteering: the dynamic radius shrinks"
    )
    beta = (
        "beta is positive in kinematic conditions and falls, turning negative"
        if vehicle is MER
        else "beta is negative already in kinematic conditions and falls further"
    )
    return Figure(
        number,
        f"{vehicle.name.upper()}: kinematic vs dynamic steering against speed",
        f"Minimum-radius steering for several kinematic radii (dashed: kinematic model). Paper: "
        f"the rover is {over} with speed; {beta}; as V -> 0 the dynamic solution tends to the "
        "kinematic one.",
        panels,
    )


def figure_5():
    return _kinematic_vs_dynamic(5, MER, 6.0)


def figure_16():
    return _kinematic_vs_dynamic(16, LRV, 10.0)


def _wheel_sideslip_panel(sweep, vehicle, label_prefix=""):
    panel = Panel("speed V (m/s)", "wheel sideslip angle (deg)")
    alpha = sweep.field("alpha") * DEG
    for k in range(vehicle.n_wheels):
        panel.series.append(
            Series(f"{label_prefix}wheel {k // 2 + 1}{k % 2 + 1}", sweep.speeds, alpha[:, k])
        )
    return panel


def _sideslip_5m(number, vehicle, top):
    sweep = steady_state.sweep_speed(vehicle, "dynamic", 5.0, _speeds(vehicle, 5.0, top))
    text = (
        "the sideslip angles are large even at low speed (2 degrees is already large), "
        "owing to the short radius and the low gravity; here 2 degrees is reached near "
        "2 m/s"
        if vehicle is MER
        else "the rear wheels' sideslip angles are on average larger than the front ones' "
        "(oversteer), and left and right differ widely on the short radius"
    )
    return Figure(
        number,
        f"{vehicle.name.upper()}: wheel sideslip angles on a 5 m radius",
        f"Dynamic steering, kinematic radius 5 m. Paper: {text}.",
        [_wheel_sideslip_panel(sweep, vehicle)],
    )


def figure_6():
    return _sideslip_5m(6, MER, 6.0)


def figure_17():
    return _sideslip_5m(17, LRV, 10.0)


# ----------------------------------------------------------------------------- slope, locked


def _locked_sweep(vehicle, slope_deg, speeds):
    results = [
        steady_state.dynamic_steady_state(
            vehicle, None, float(v), slope=math.radians(slope_deg), steer=np.zeros(vehicle.n_wheels)
        )
        for v in speeds
    ]
    return steady_state.Sweep(results)


def figure_7():
    speeds = np.linspace(0.05, 3.0, 30)
    panels = [
        Panel("speed V (m/s)", "v (m/s)"),
        Panel("speed V (m/s)", "r (rad/s)"),
        Panel("speed V (m/s)", "beta (deg)"),
        Panel("speed V (m/s)", "|R| (m)"),
    ]
    for slope in (2.0, 5.0, 10.0, 15.0):
        sweep = _locked_sweep(MER, slope, speeds)
        label = f"slope {slope:g} deg"
        panels[0].series.append(Series(label, speeds, sweep.field("v")))
        panels[1].series.append(Series(label, speeds, sweep.field("r")))
        panels[2].series.append(Series(label, speeds, sweep.field("beta") * DEG))
        panels[3].series.append(Series(label, speeds, np.abs(sweep.field("radius"))))
    return Figure(
        7,
        "MER: response to a side slope with the wheels locked straight",
        "Section 5.1.3: the rover slides down-slope (v < 0), with a lateral velocity not "
        "negligible against the speed at low speed, and its path bends down-slope (r < 0) as an "
        "understeering vehicle's does; the radius can be some tens of metres on steep slopes. "
        "The kinematic model predicts a straight line.",
        panels,
    )


def figure_8():
    speeds = np.linspace(0.05, 3.0, 30)
    sweep = _locked_sweep(MER, 10.0, speeds)
    return Figure(
        8,
        "MER: wheel sideslip angles on a 10 degree slope, wheels locked",
        "Section 5.1.3 (slope 10 degrees): all wheels slide down-slope.",
        [_wheel_sideslip_panel(sweep, MER)],
    )


# ----------------------------------------------------------------------------- slip steering


def _slip_linear_vs_nonlinear(number, vehicle, radius, top):
    speeds = _speeds(vehicle, radius, top, n=30, start=0.1)
    sweep = steady_state.sweep_speed(vehicle, "slip", radius, speeds)
    models = [linear_model(vehicle, v) for v in speeds]
    dfx_lin = np.array([m.dfx_for_radius(radius) for m in models])
    beta_lin = np.array(
        [
            m.slip_sideslip_gain * sum(vehicle.track) * d
            for m, d in zip(models, dfx_lin, strict=True)
        ]
    )
    v_lin = speeds * np.sin(beta_lin)
    panels = [
        Panel(
            "speed V (m/s)",
            "v (m/s)",
            [
                Series("nonlinear", speeds, sweep.field("v")),
                Series("linearized", speeds, v_lin, True),
            ],
        ),
        Panel(
            "speed V (m/s)",
            "r (rad/s)",
            [
                Series("nonlinear", speeds, sweep.field("r")),
                Series("linearized", speeds, speeds / radius, True),
            ],
        ),
        Panel(
            "speed V (m/s)",
            "beta (deg)",
            [
                Series("nonlinear", speeds, sweep.field("beta") * DEG),
                Series("linearized", speeds, beta_lin * DEG, True),
            ],
        ),
        Panel(
            "speed V (m/s)",
            "dF_x (N)",
            [
                Series("nonlinear", speeds, sweep.field("dfx")),
                Series("linearized", speeds, dfx_lin, True),
            ],
        ),
    ]
    trend = (
        "grows with speed (understeering)" if vehicle is MER else "falls with speed (oversteering)"
    )
    return Figure(
        number,
        f"{vehicle.name.upper()}: slip steering, linearized vs nonlinear, R = {radius:g} m",
        f"Sections 5.1.4 / 5.2: the linearized and nonlinear solutions are close on very large "
        f"radii; the differential force is small and {trend}; the interaction of longitudinal "
        "and lateral forces is marginal here.",
        panels,
    )


def figure_9():
    return _slip_linear_vs_nonlinear(9, MER, 1000.0, 6.0)


def figure_18():
    return _slip_linear_vs_nonlinear(18, LRV, 10_000.0, 10.0)


def _slip_wheels_large(number, vehicle, radius, top):
    sweep = steady_state.sweep_speed(
        vehicle, "slip", radius, _speeds(vehicle, radius, top, n=30, start=0.1)
    )
    return Figure(
        number,
        f"{vehicle.name.upper()}: wheel sideslip angles, slip steering, R = {radius:g} m",
        "The sideslip angles are small; from about 5 m/s (MER; about 6 m/s here for "
        "the buggy) all have the same sign, so all side forces act against the "
        "centrifugal force.",
        [_wheel_sideslip_panel(sweep, vehicle)],
    )


def figure_10():
    return _slip_wheels_large(10, MER, 1000.0, 6.0)


def figure_19():
    return _slip_wheels_large(19, LRV, 10_000.0, 10.0)


def _slip_small_radii(number, vehicle, top):
    panels = [
        Panel("speed V (m/s)", "v (m/s)"),
        Panel("speed V (m/s)", "r (rad/s)"),
        Panel("speed V (m/s)", "beta (deg)"),
        Panel("speed V (m/s)", "dF_x (N)"),
    ]
    for radius in (2.0, 5.0, 10.0, 20.0, 50.0):
        speeds = _speeds(vehicle, radius, top, n=25, start=0.05)
        sweep = steady_state.sweep_speed(vehicle, "slip", radius, speeds)
        label = f"R={radius:g}"
        panels[0].series.append(Series(label, speeds, sweep.field("v")))
        panels[1].series.append(Series(label, speeds, sweep.field("r")))
        panels[2].series.append(Series(label, speeds, sweep.field("beta") * DEG))
        panels[3].series.append(Series(label, speeds, sweep.field("dfx")))
    return Figure(
        number,
        f"{vehicle.name.upper()}: slip steering on smaller radii",
        "On sharper bends the differential force grows, but only up to a limit: the wheels work "
        "where the side force hardly grows with the sideslip angle and the Fx-Fy interaction "
        "lets them slide sideways without large yaw torques.",
        panels,
    )


def figure_11():
    return _slip_small_radii(11, MER, 6.0)


def figure_20():
    return _slip_small_radii(20, LRV, 10.0)


def _slip_wheels_radii(number, vehicle, top):
    panels = []
    for radius in (2.0, 5.0, 20.0):
        sweep = steady_state.sweep_speed(
            vehicle, "slip", radius, _speeds(vehicle, radius, top, n=25, start=0.05)
        )
        panel = _wheel_sideslip_panel(sweep, vehicle, f"R={radius:g} ")
        panel.ylabel = f"wheel sideslip (deg), R = {radius:g} m"
        panels.append(panel)
    text = (
        "at R = 2 m the front wheels' sideslip angles stay positive, opposite to the others' "
        "(here up to about 1.5 m/s; they turn negative close to the friction limit)"
        if vehicle is MER
        else "the sideslip angles become very large on the rear wheels"
    )
    return Figure(
        number,
        f"{vehicle.name.upper()}: wheel sideslip angles on different radii",
        f"Slip steering. Paper: {text}.",
        panels,
    )


def figure_12():
    return _slip_wheels_radii(12, MER, 6.0)


def figure_21():
    return _slip_wheels_radii(21, LRV, 10.0)


def figure_13():
    slopes = np.linspace(0.5, 25.0, 50)
    results = [steady_state.slip_slope_straight(MER, math.radians(s)) for s in slopes]
    ok = np.array([r.converged for r in results])
    alpha = np.array([r.alpha[0] if r.converged else np.nan for r in results]) * DEG
    beta = np.array([r.beta if r.converged else np.nan for r in results]) * DEG
    dfx = np.array([r.dfx if r.converged else np.nan for r in results])
    slopes_ok = np.where(ok, slopes, np.nan)
    return Figure(
        13,
        "MER: slip steering straight across a slope",
        "Eq. 52: on a straight traverse all wheels share the sideslip angle, equal to the "
        "vehicle's; a differential force keeps the path straight, and the path is inclined "
        "down-slope by beta.",
        [
            Panel(
                "slope (deg)",
                "sideslip angle (deg)",
                [Series("wheels", slopes_ok, alpha), Series("vehicle", slopes_ok, beta, True)],
            ),
            Panel("slope (deg)", "dF_x (N)", [Series("dF_x", slopes_ok, dfx)]),
        ],
    )


FIGURES = {n: globals()[f"figure_{n}"] for n in range(3, 22)}


def make_figure(number: int) -> Figure:
    if number not in FIGURES:
        raise ValueError(f"figure {number} is not among {sorted(FIGURES)}")
    return FIGURES[number]()
