"""The paper's figures: each figure's data shows the trend the paper states (same data as the
PNG, computed once per figure)."""

import re
import subprocess
import sys
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from rover_gym.analysis import figures
from rover_gym.physics.vehicles import LRV, MER

ROOT = Path(__file__).resolve().parents[1]


@cache
def fig(n):
    return figures.make_figure(n)


def _series(f, panel, label):
    return f.panels[panel].get(label)


@pytest.mark.parametrize("n, vehicle, paper", [(3, MER, 17.85), (14, LRV, 62.5)])
def test_tire_figures(n, vehicle, paper):
    f = fig(n)
    fy, mz = f.panels[0].series[0], f.panels[1].series[0]
    i = np.argmin(np.abs(fy.x))
    slope = (fy.y[i + 1] - fy.y[i - 1]) / np.radians(fy.x[i + 1] - fy.x[i - 1])
    # central difference on the grid's finest step (0.02 deg at 0): truncation under 2%
    assert slope == pytest.approx(-vehicle.cornering_stiffness, rel=0.03)
    mslope = (mz.y[i + 1] - mz.y[i - 1]) / np.radians(mz.x[i + 1] - mz.x[i - 1])
    assert mslope == pytest.approx(paper, rel=0.03)
    assert np.max(np.abs(fy.y)) <= vehicle.mu_y_max * vehicle.wheel_loads()[0]
    assert str(paper) in f.caption


@pytest.mark.parametrize("n, vehicle", [(4, MER), (15, LRV)])
def test_kinematic_angles_meet_the_linearized_line_on_large_radii(n, vehicle):
    f = fig(n)
    panel = f.panels[0]
    wheels = [s for s in panel.series if s.label.startswith("wheel")]
    # an axle at x = (a - b) / 2 does not steer under the minimum-radius law (K_i = 0,
    # eq. 23): the Mars rover's central axle; every other axle's two wheels are drawn
    steered = [x for x in vehicle.axle_x if abs(x - (vehicle.a - vehicle.b) / 2) > 1e-9]
    assert len(wheels) == 2 * len(steered)
    line = panel.get("linearized monotrack")
    front = [s for s in wheels if s.label.startswith("wheel 1")]
    for s in front:
        assert abs(s.y[-1] - line.y[-1]) < 0.05 * line.y[-1]  # R = 100 m
        assert abs(s.y[0] - line.y[0]) > 0.05 * line.y[0]  # R = 2 m: far from it


def test_figure_5_mars_rover_understeers_and_beta_changes_sign():
    f = fig(5)
    for s in f.panels[3].series:  # R / R_kin
        assert s.y[0] == pytest.approx(1.0, abs=1e-3) and np.all(np.diff(s.y) > -1e-9)
        assert s.y[-1] > 1.0
    beta = _series(f, 2, "R=5 dynamic").y
    assert beta[0] > 0 > beta[-1]
    kin = _series(f, 2, "R=5 kinematic").y
    assert beta[0] == pytest.approx(kin[0], rel=0.01)  # V -> 0: the kinematic solution


def test_figure_16_lunar_buggy_oversteers_and_beta_negative():
    f = fig(16)
    for s in f.panels[3].series:
        y = s.y[np.isfinite(s.y)]
        assert y[0] == pytest.approx(1.0, abs=1e-3) and y[-1] < 1.0
    beta = _series(f, 2, "R=5 dynamic").y
    beta = beta[np.isfinite(beta)]
    assert beta[0] < 0 and beta[-1] < beta[0]


def test_figures_6_and_17_wheel_sideslip_on_5m():
    mer = fig(6).panels[0]
    speed = mer.series[0].x
    largest = np.max(np.abs([s.y for s in mer.series]), axis=0)
    assert speed[np.argmax(largest > 2.0)] < 2.5  # 2 degrees ("large") well inside the range
    lrv = fig(17).panels[0]
    last = [s.y[np.isfinite(s.y)][-1] for s in lrv.series]
    front, rear = np.mean(np.abs(last[:2])), np.mean(np.abs(last[2:]))
    assert rear > front  # oversteer
    assert abs(last[0] - last[1]) > 0.2 * front  # left and right differ widely


def test_figures_7_and_8_locked_steering_on_a_slope():
    f = fig(7)
    for s in f.panels[0].series + f.panels[1].series:  # v and r
        assert np.all(s.y < 0)  # slides down-slope and bends down-slope
    radius = [s.y for s in f.panels[3].series]  # slopes 2, 5, 10, 15 deg
    assert np.all(np.diff(np.array(radius), axis=0) < 0)  # steeper: tighter
    assert np.all(radius[-1] < 100.0)  # some tens of metres on a steep slope
    beta = [s.y for s in f.panels[2].series]
    assert abs(beta[2][0]) > 1.0  # 10 deg at 5 cm/s: not negligible
    for s in fig(8).panels[0].series:
        assert np.all(s.y < 0)


@pytest.mark.parametrize("n, vehicle, grows", [(9, MER, True), (18, LRV, False)])
def test_slip_linearized_vs_nonlinear_on_very_large_radii(n, vehicle, grows):
    f = fig(n)
    dfx = _series(f, 3, "nonlinear").y
    lin = _series(f, 3, "linearized").y
    assert np.all(np.abs(dfx - lin) < 0.05 * np.abs(lin))  # close
    assert np.all(np.diff(dfx) > 0) if grows else np.all(np.diff(dfx) < 0)


@pytest.mark.parametrize("n, from_speed", [(10, 5.5), (19, 7.0)])
def test_slip_large_radius_wheel_sideslip_same_sign_at_speed(n, from_speed):
    # paper: from about 5 m/s all wheels' sideslip angles have the same sign
    panel = fig(n).panels[0]
    x = panel.series[0].x
    signs = np.sign(np.array([s.y for s in panel.series]))
    same = np.all(signs == signs[0], axis=0)
    assert not same[0]  # at low speed front and rear differ
    first = np.argmax(same)
    assert same[first:].all() and x[first] <= from_speed


@pytest.mark.parametrize("n", [11, 20])
def test_slip_dfx_grows_only_up_to_a_limit_on_sharp_bends(n):
    dfx = {s.label: np.nanmax(s.y) for s in fig(n).panels[3].series}
    assert dfx["R=2"] < 2.5 * dfx["R=20"]  # 1/R grew tenfold
    assert dfx["R=20"] > dfx["R=50"]


def test_figure_12_front_wheels_positive_at_2m():
    panel = fig(12).panels[0]
    slow = panel.series[0].x <= 1.0
    for s in panel.series[:2]:
        assert np.all(s.y[slow] > 0)
    for s in panel.series[2:]:
        assert np.all(s.y[slow] <= 1e-9)


def test_figure_21_rear_wheels_very_large():
    panel = fig(21).panels[0]
    front = max(np.nanmax(np.abs(s.y)) for s in panel.series[:2])
    rear = max(np.nanmax(np.abs(s.y)) for s in panel.series[2:])
    assert rear > front


def test_figure_13_slip_across_a_slope():
    f = fig(13)
    wheels, vehicle = f.panels[0].series
    ok = np.isfinite(wheels.y)
    np.testing.assert_allclose(wheels.y[ok], vehicle.y[ok])  # all share the vehicle's angle
    dfx = f.panels[1].series[0].y[ok]
    assert np.all(np.diff(np.abs(dfx)) > 0)


def test_the_figures_page_is_the_one_the_code_writes():
    # docs/results/figures.md is generated (rover-figures --page): a change to a figure or a
    # verdict that was not regenerated fails here
    committed = (ROOT / "docs" / "results" / "figures.md").read_text()
    assert committed == figures.page(fig)
    assert committed.count("*Here:* ") == len(figures.FIGURES)


def test_verdicts_say_partly_where_the_data_departs_from_the_paper():
    # the verdict is measured, not fixed: the same figure with its data pushed off the
    # paper's statement gets the other word
    import copy

    f = copy.deepcopy(fig(9))
    before = figures.verdict(f)
    assert before.startswith("Matches: ")
    gap = float(re.search(r"within ([0-9.]+)%", before).group(1)) / 100
    f.panels[3].get("linearized").y = 1.1 * f.panels[3].get("linearized").y
    after = figures.verdict(f)
    # |d - 1.1 l| / (1.1 l) with |d - l| <= gap l lies within (0.1 -+ gap) / 1.1 (the
    # printed percentages are rounded to 0.1%: 1e-3 covers both roundings)
    moved = float(re.search(r"within ([0-9.]+)%", after).group(1)) / 100
    assert after.startswith("Partly: ")
    assert (0.1 - gap) / 1.1 - 1e-3 <= moved <= (0.1 + gap) / 1.1 + 1e-3
    f = copy.deepcopy(fig(8))
    f.panels[0].series[0].y = -f.panels[0].series[0].y  # one wheel up the slope
    assert figures.verdict(f).startswith("Partly: 5 of the 6 wheels")


def test_page_option_writes_the_sections_and_refuses_only(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(figures, "make_figure", fig)
    monkeypatch.setattr(figures, "plot", lambda f, path: path)  # the PNGs: test_command_line
    target = tmp_path / "figures.md"
    assert figures.main(["--out", str(tmp_path), "--page", str(target)]) == 0
    assert target.read_text() == figures.page(fig)
    for argv in (["--only", "3", "--page", str(target)], ["--page", str(tmp_path)]):
        with pytest.raises(SystemExit) as exc:
            figures.main(argv)
        assert exc.value.code == 2
        assert capsys.readouterr().err.count("\n") == 1


def test_command_line(tmp_path):
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "rover_gym.analysis.figures",
            "--out",
            str(tmp_path),
            "--only",
            "3,13",
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stderr
    assert sorted(p.name for p in tmp_path.glob("*.png")) == ["fig03.png", "fig13.png"]
    bad = subprocess.run(
        [sys.executable, "-m", "rover_gym.analysis.figures", "--only", "2"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1
