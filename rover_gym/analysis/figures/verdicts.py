"""What each figure's data shows against the paper's statement, every number measured on
the data, and the documentation's figures page built from the data and the verdicts."""

from __future__ import annotations

import math

import numpy as np

from ...physics.vehicles import LRV, MER
from .data import FIGURES, PAPER_ALIGNING, Figure, make_figure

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
    paper = PAPER_ALIGNING[fig.number]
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
