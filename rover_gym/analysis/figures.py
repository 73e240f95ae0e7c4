"""The paper's Figures 3-21 regenerated from the code: ``rover-figures [--out DIR] [--only 5,9]
[--page MD]`` (also ``python -m rover_gym.analysis.figures``).

Each ``figure_N()`` returns a :class:`Figure` holding the data of every curve and a caption
with what the paper states about it; :func:`plot` draws it with matplotlib (imported only
there, never by the physics modules). :func:`verdict` says what a figure's data shows
against the paper's statement, with numbers measured on it, and :func:`page` writes the
documentation's figures page from both. The tests check the stated trends on the same data.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..commands.cli import ArgumentParser
from ..files import write_text
from ..physics import steering, tires
from ..physics.kinematics import kinematic_steady_state
from ..physics.linear import linear_model
from ..physics.vehicles import LRV, MER
from . import steady_state

__all__ = ["Series", "Panel", "Figure", "FIGURES", "make_figure", "verdict", "page", "plot", "main"]

DEG = 180.0 / math.pi
_PAPER_ALIGNING = {3: 17.85, 14: 62.5}  # N m/rad, the paper's aligning stiffness (Figs. 3, 14)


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
        f"{_PAPER_ALIGNING[number]:g}); the force saturates at mu_y F_z.",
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

# ----------------------------------------------------------------------------- verdicts
# What each figure's data shows against the paper's statement: the "Here" line of the
# documentation's figures page (``rover-figures --page``), every number in it measured on
# the figure's own data. ``tests/test_figures.py`` checks the same trends.


def _vehicle_of(fig: Figure):
    return MER if fig.title.startswith(MER.name.upper()) else LRV


def _word(ok: bool, otherwise: str = "Partly") -> str:
    return "Matches" if ok else otherwise


def _verdict_tire(fig: Figure) -> str:
    """The slope of F_y and of M_z at alpha = 0 (central differences on the grid's finest
    step) against the cornering stiffness and the paper's aligning stiffness (3%), and
    the largest |F_y| against mu_y F_z."""
    vehicle = _vehicle_of(fig)
    fy, mz = fig.panels[0].series[0], fig.panels[1].series[0]
    i = int(np.argmin(np.abs(fy.x)))
    span = math.radians(fy.x[i + 1] - fy.x[i - 1])
    slope = (fy.y[i + 1] - fy.y[i - 1]) / span
    aligning = (mz.y[i + 1] - mz.y[i - 1]) / span
    paper = _PAPER_ALIGNING[fig.number]
    limit = vehicle.mu_y_max * vehicle.wheel_loads()[0]
    ok = (abs(slope + vehicle.cornering_stiffness) < 0.03 * vehicle.cornering_stiffness
          and abs(aligning - paper) < 0.03 * paper)  # fmt: skip
    return (
        f"{_word(ok)}: the curves' slopes at 0 (central differences) are {slope:.0f} N/rad "
        f"against the cornering stiffness {vehicle.cornering_stiffness:g} and "
        f"{aligning:.2f} N m/rad against the paper's aligning stiffness {paper:g}; |F_y| "
        f"reaches {np.max(np.abs(fy.y)):.1f} N at {np.max(np.abs(fy.x)):.0f} degrees, "
        f"saturating at mu_y F_z = {limit:.1f} N."
    )


def _verdict_angles(fig: Figure) -> str:
    """Where the front wheels' angles leave the linearized line l/2R by more than 5%."""
    vehicle = _vehicle_of(fig)
    panel = fig.panels[0]
    line = panel.get("linearized monotrack")
    wheels = [s for s in panel.series if s.label.startswith("wheel")]
    leave = max(float(np.max(s.x[np.abs(s.y - line.y) > 0.05 * np.abs(line.y)], initial=0.0))
                for s in wheels if s.label.startswith("wheel 1"))  # fmt: skip
    ok = leave < line.x[-1]
    central = "; the central wheels do not steer" if vehicle.n_axles == 3 else ""
    return (
        f"{_word(ok)}: the {len(wheels)} steered wheels' angles meet the l/2R line on large "
        f"radii, the front ones within 5% of it from {leave:.0f} m up{central}."
    )


def _verdict_kinematic_vs_dynamic(fig: Figure) -> str:
    """R / R_kin against speed on every radius, and the sideslip beta on R = 5 m."""
    ratios = [s.y[np.isfinite(s.y)] for s in fig.panels[3].series]
    dynamic = fig.panels[2].get("R=5 dynamic")
    kinematic = fig.panels[2].get("R=5 kinematic")
    beta = dynamic.y[np.isfinite(dynamic.y)]
    start = abs(beta[0] - kinematic.y[0]) < 0.01 * abs(kinematic.y[0])
    if _vehicle_of(fig) is MER:
        grows = all(np.all(np.diff(r) > -1e-9) and r[-1] > 1.0 for r in ratios)
        turn = dynamic.x[int(np.argmax(dynamic.y < 0))]
        ok = grows and start and beta[0] > 0 > beta[-1]
        return (
            f"{_word(ok)}: R/R_kin grows with speed on every radius (understeer); on 5 m "
            f"beta starts at its kinematic value and turns negative near {turn:.1f} m/s."
        )
    falls = all(r[-1] < 1.0 for r in ratios)
    ended = [s.label[2:] for s in fig.panels[3].series if not np.isfinite(s.y[-1])]
    where = ("every radius" if len(ended) == len(ratios)
             else f"the {', '.join(ended)} m radii" if ended else "no radius")  # fmt: skip
    ok = falls and start and beta[0] < 0 and beta[-1] < beta[0]
    return (
        f"{_word(ok)}: the buggy oversteers (R/R_kin falls below 1 on every radius); on 5 m "
        f"beta starts negative at its kinematic value and falls; on {where} the steady "
        f"states end before V^2/R = 0.9 mu_y g."
    )


def _verdict_sideslip_5m(fig: Figure) -> str:
    """The Mars rover: the speed where the largest wheel sideslip angle reaches 2 degrees
    ("large" to the paper even at low speed: matched if below 1 m/s). The buggy: the rear
    and front wheels' mean |angle| and the left-right difference at the top speed."""
    panel = fig.panels[0]
    if _vehicle_of(fig) is MER:
        speed = panel.series[0].x
        largest = np.max(np.abs([s.y for s in panel.series]), axis=0)
        two = speed[int(np.argmax(largest > 2.0))]
        return (
            f"{_word(two < 1.0)}: the paper calls the angles large even at low speed; here the "
            f"largest reaches 2 degrees near {two:.1f} m/s and {largest[-1]:.1f} degrees at "
            f"the top speed on 5 m, {speed[-1]:.1f} m/s (V^2/R = 0.9 mu_y g)."
        )
    last = [s.y[np.isfinite(s.y)][-1] for s in panel.series]
    top = max(s.x[np.isfinite(s.y)][-1] for s in panel.series)
    front, rear = np.mean(np.abs(last[:2])), np.mean(np.abs(last[2:]))
    ok = rear > front and abs(last[0] - last[1]) > 0.2 * front
    return (
        f"{_word(ok)}: at {top:.1f} m/s the rear wheels' angles average {rear:.1f} degrees "
        f"against the front ones' {front:.1f}, and the front left and right differ by "
        f"{abs(last[0] - last[1]):.1f} degrees."
    )


def _verdict_locked_slope(fig: Figure) -> str:
    """Signs of v and r at every speed and slope, and the radius on the steepest slope."""
    down = all(np.all(s.y < 0) for s in fig.panels[0].series + fig.panels[1].series)
    radius = np.array([s.y for s in fig.panels[3].series])
    shrinks = bool(np.all(np.diff(radius, axis=0) < 0))
    steep = fig.panels[3].series[-1]
    return (
        f"{_word(down and shrinks)}: the rover slides down-slope (v < 0) and its path bends "
        f"down-slope (r < 0) at every speed; the radius shrinks with the slope, to "
        f"{steep.y.min():.0f}-{steep.y.max():.0f} m on the {steep.label[6:]} slope."
    )


def _verdict_locked_wheels(fig: Figure) -> str:
    """How many wheels' sideslip angles are negative (down-slope) at every speed."""
    panel = fig.panels[0]
    down = sum(bool(np.all(s.y < 0)) for s in panel.series)
    return (
        f"{_word(down == len(panel.series))}: {down} of the {len(panel.series)} wheels slide "
        "down-slope (negative sideslip) at every speed on the 10 degree slope."
    )


def _verdict_slip_linear(fig: Figure) -> str:
    """The largest relative difference of the linearized dF_x from the nonlinear one, and
    the trend of dF_x with speed."""
    dfx = fig.panels[3].get("nonlinear")
    lin = fig.panels[3].get("linearized").y
    gap = float(np.max(np.abs(dfx.y - lin) / np.abs(lin)))
    grows = _vehicle_of(fig) is MER
    steady = np.all(np.diff(dfx.y) > 0) if grows else np.all(np.diff(dfx.y) < 0)
    trend = "grows with speed (understeer)" if grows else "falls with speed (oversteer)"
    radius = fig.title.rsplit("R = ", 1)[1]
    return (
        f"{_word(gap < 0.05 and steady)}: the linearized and nonlinear dF_x agree within "
        f"{100 * gap:.1f}% at {radius}; dF_x is small ({dfx.y.min():.2f}-{dfx.y.max():.2f} N) "
        f"and {trend}."
    )


def _verdict_slip_wheels_large(fig: Figure) -> str:
    """The speed from which all wheels' sideslip angles share a sign, against the paper's
    about 5 m/s (matched within 0.5 m/s)."""
    panel = fig.panels[0]
    speed = panel.series[0].x
    signs = np.sign(np.array([s.y for s in panel.series]))
    same = np.all(signs == signs[0], axis=0)
    first = int(np.argmax(same))
    largest = float(np.max(np.abs([s.y for s in panel.series])))
    together = bool(same[first:].all() and not same[0])
    return (
        f"{_word(together and abs(speed[first] - 5.0) <= 0.5, 'Close')}: small angles (at "
        f"most {largest:.2f} degrees); the wheels' angles share a sign from {speed[first]:.1f} "
        f"m/s on (the paper: about 5 m/s)."
    )


def _verdict_slip_small_radii(fig: Figure) -> str:
    """dF_x's largest value per radius (tenfold curvature from 20 to 2 m), and the radius
    of the largest dF_x at 1 m/s."""
    series = fig.panels[3].series
    peak = {s.label[2:]: float(np.nanmax(s.y)) for s in series}
    at_one = {s.label[2:]: float(np.interp(1.0, s.x, s.y)) for s in series}
    most = max(at_one, key=at_one.get)
    ok = peak["2"] < 2.5 * peak["20"] and peak["20"] > peak["50"]
    return (
        f"{_word(ok)}: dF_x grows as the radius shrinks, but only up to a limit: at most "
        f"{peak['2']:.0f} N on 2 m against {peak['20']:.0f} N on 20 m for a tenfold "
        f"curvature; at 1 m/s it is largest on the {most} m radius of the {len(series)} drawn."
    )


def _verdict_slip_wheels_radii(fig: Figure) -> str:
    """The Mars rover on 2 m: up to which speed the front wheels' angles stay positive and
    the others' not. The buggy: the rear and front wheels' largest |angle|."""
    panel = fig.panels[0]
    if _vehicle_of(fig) is MER:
        speed = panel.series[0].x
        apart = (np.all([s.y > 0 for s in panel.series[:2]], axis=0)
                 & np.all([s.y <= 1e-9 for s in panel.series[2:]], axis=0))  # fmt: skip
        held = len(apart) if apart.all() else int(np.argmin(apart))  # from the start on
        ok = bool(apart[speed <= 1.0].all())
        upto = f"up to {speed[held - 1]:.1f} m/s" if held else "at no speed"
        turned = all(s.y[-1] < 0 for s in panel.series[:2])
        limit = f"the friction limit ({speed[-1]:.1f} m/s)"
        end = f"near {limit} they turn negative too" if turned else f"they stay positive to {limit}"
        return (
            f"{_word(ok)} at low and moderate speed: on 2 m the front wheels' angles stay "
            f"positive while the others' are negative {upto}; {end}."
        )
    front = max(float(np.nanmax(np.abs(s.y))) for s in panel.series[:2])
    rear = max(float(np.nanmax(np.abs(s.y))) for s in panel.series[2:])
    return (
        f"{_word(rear > front)}: the rear wheels' sideslip angles become very large, up to "
        f"{rear:.0f} degrees against the front wheels' {front:.0f} (on 2 m)."
    )


def _verdict_slope_straight(fig: Figure) -> str:
    """Eq. 52: the wheels' and the vehicle's sideslip, and dF_x against the slope."""
    wheels, vehicle = fig.panels[0].series
    ok = np.isfinite(wheels.y)
    same = bool(np.allclose(wheels.y[ok], vehicle.y[ok]))
    dfx = fig.panels[1].series[0].y[ok]
    grows = bool(np.all(np.diff(np.abs(dfx)) > 0))
    friction = math.degrees(math.atan(MER.mu_y_max))
    return (
        f"{_word(same and grows)} (eq. 52 in closed form): the wheels' sideslip equals the "
        f"vehicle's, and dF_x grows with the slope, to {np.max(np.abs(dfx)):.1f} N at "
        f"{wheels.x[ok][-1]:.0f} degrees (the side force reaches friction at tan(slope) = "
        f"mu_y, {friction:.1f} degrees)."
    )


VERDICTS = {
    3: _verdict_tire, 14: _verdict_tire,
    4: _verdict_angles, 15: _verdict_angles,
    5: _verdict_kinematic_vs_dynamic, 16: _verdict_kinematic_vs_dynamic,
    6: _verdict_sideslip_5m, 17: _verdict_sideslip_5m,
    7: _verdict_locked_slope, 8: _verdict_locked_wheels,
    9: _verdict_slip_linear, 18: _verdict_slip_linear,
    10: _verdict_slip_wheels_large, 19: _verdict_slip_wheels_large,
    11: _verdict_slip_small_radii, 20: _verdict_slip_small_radii,
    12: _verdict_slip_wheels_radii, 21: _verdict_slip_wheels_radii,
    13: _verdict_slope_straight,
}  # fmt: skip


def verdict(fig: Figure) -> str:
    """What ``fig``'s data shows against the paper's statement (its caption), with the
    numbers measured on the data: "Matches: ...", or "Partly" / "Close" where it differs."""
    return VERDICTS[fig.number](fig)


def page(make=None) -> str:
    """The figures page's sections, Markdown: per figure its title, its PNG (as ``main``
    writes it, ``figures/figNN.png`` beside the page), the caption and :func:`verdict`.
    ``make``: the function that builds a figure from its number (:func:`make_figure`)."""
    make = make_figure if make is None else make
    sections = []
    for number in sorted(FIGURES):
        fig = make(number)
        sections.append(
            f"## Fig. {number}: {fig.title}\n\n![Fig. {number}](figures/fig{number:02d}.png)\n\n"
            f"*Paper:* {fig.caption}\n\n*Here:* {verdict(fig)}\n"
        )
    return "\n".join(sections)


def make_figure(number: int) -> Figure:
    if number not in FIGURES:
        raise ValueError(f"figure {number} is not among {sorted(FIGURES)}")
    return FIGURES[number]()


def plot(fig: Figure, path: str | Path) -> Path:
    """Draw ``fig`` to a PNG file (matplotlib, Agg backend)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(fig.panels)
    cols = 2 if n > 1 else 1
    rows = math.ceil(n / cols)
    mfig, axes = plt.subplots(rows, cols, figsize=(6 * cols, 4 * rows), squeeze=False)
    for ax, panel in zip(axes.ravel(), fig.panels, strict=False):
        for s in panel.series:
            ax.plot(s.x, s.y, "--" if s.dashed else "-", lw=1.4, label=s.label)
        ax.set_xlabel(panel.xlabel)
        ax.set_ylabel(panel.ylabel)
        ax.grid(alpha=0.3)
        if len(panel.series) > 1:
            ax.legend(fontsize=7)
    for ax in axes.ravel()[n:]:
        ax.axis("off")
    mfig.suptitle(f"Fig. {fig.number}: {fig.title}", fontsize=11)
    mfig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    mfig.savefig(path, dpi=90)
    plt.close(mfig)
    return path


def main(argv=None) -> int:
    parser = ArgumentParser(prog="rover-figures", description="Regenerate Genta (2010) Figs. 3-21.")
    parser.add_argument("--out", default="docs/figures", help="output folder (docs/figures)")
    parser.add_argument("--only", default=None, help="comma-separated figure numbers, e.g. 5,9")
    parser.add_argument(
        "--page", default=None, metavar="MD",
        help="also write the figures page's sections (title, PNG, the paper's statement and "
        "what the data shows) to MD, for the documentation (all figures: not with --only)",
    )  # fmt: skip
    args = parser.parse_args(argv)
    if args.page is not None and args.only:
        parser.error("--page writes every figure's section: leave out --only")
    parser.check_output_file("--page", args.page)
    numbers = sorted(FIGURES)
    if args.only:
        try:
            numbers = [int(x) for x in args.only.split(",") if x.strip()]
        except ValueError:
            parser.error(f"--only takes comma-separated integers, got {args.only!r}")
        bad = [n for n in numbers if n not in FIGURES]
        if bad or not numbers:
            parser.error(f"--only: figures must be among 3-21, got {bad or args.only}")
    out = parser.make_output_folder("--out", args.out)
    made = {}
    for number in numbers:
        fig = made[number] = make_figure(number)
        path = plot(fig, out / f"fig{number:02d}.png")
        print(f"{path}: {fig.title}", flush=True)
    if args.page is not None:
        write_text(args.page, page(made.__getitem__))
        print(f"{args.page}: the figures page's sections", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
