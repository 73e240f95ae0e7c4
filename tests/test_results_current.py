"""The committed benchmark results tied to the code: rows of the saved CSVs, rerun with the
current code, give their saved values to the precision the results pages print them (4
significant digits), so that a table can never silently go stale.

The rows are drawn at random on every run among the quick ones (a reference controller,
not mppi or an agent, at 1 m/s or more; on firm ground and soil a path of one seed, on
uneven terrain the family's three 40 m paths); the draw's seed is printed, and
``ROVER_RESULTS_SEED=<seed>`` replays it."""

import csv
import math
import os
import random
from pathlib import Path

import pytest

from agents.controllers import CONTROLLERS
from agents.evaluation import METRICS
from benchmarks.steering.run import rerun_row

ROOT = Path(__file__).resolve().parent.parent
FIRM = ROOT / "docs" / "benchmark_results.csv"
SOIL = ROOT / "docs" / "results" / "soil" / "results.csv"
TERRAIN = ROOT / "docs" / "results" / "terrain" / "results.csv"  # the family's defaults
CERTIFICATE = ("verdict", "open_loop_stable", "friction_margin")
SIGNIFICANT = 4  # the results pages' float format, {:.4g}


def _quick(row) -> bool:
    return (
        row["controller"] in CONTROLLERS
        and row["controller"] != "mppi"
        and row["scenario"] != "random"  # three seeds
        and float(row["speed"]) >= 1.0
    )


def _draw(path: Path, count: int, seed: int) -> list[dict]:
    with open(path, newline="") as fh:
        rows = [r for r in csv.DictReader(fh) if _quick(r)]
    return random.Random(seed).sample(rows, count)


def _seed() -> int:
    seed = int(os.environ.get("ROVER_RESULTS_SEED", random.SystemRandom().randrange(2**31)))
    print(f"rows drawn with ROVER_RESULTS_SEED={seed}")
    return seed


def _printed_equal(saved: str, value) -> bool:
    """Whether ``value`` shows as the saved value does at 4 significant digits, within half
    a unit of the 4th digit (so that round-off of the last bits, which moves a value
    lying on a rounding boundary, is not taken for a change)."""
    if saved in ("", "nan") or (isinstance(value, float) and math.isnan(value)):
        return saved in ("", "nan") and (value is None or math.isnan(float(value)))
    ref = float(saved)
    if ref == 0.0:
        return abs(float(value)) < 1e-12
    unit = 10.0 ** (math.floor(math.log10(abs(ref))) - (SIGNIFICANT - 1))
    return abs(float(value) - ref) <= 0.5 * unit + 1e-12 * abs(ref)


def stale_columns(saved: dict, fresh: dict) -> list[str]:
    """The columns of a saved row whose rerun value differs at the printed precision."""
    out = []
    for col in CERTIFICATE[:2]:
        if ("" if fresh[col] is None else str(fresh[col])) != saved[col]:  # None saved as ""
            out.append(col)
    for col in (CERTIFICATE[2], *METRICS):
        if col in saved and not _printed_equal(saved[col], fresh[col]):
            out.append(col)
    return out


def test_the_printed_comparison_flags_a_change_in_the_fourth_digit():
    """The comparison itself, on values written here: equal within half a unit of the 4th
    significant digit, different a unit away; a changed verdict is stale."""
    assert _printed_equal("0.04190701125305144", 0.0419070112530514)
    assert _printed_equal("0.04190701125305144", 0.041909)
    assert not _printed_equal("0.04190701125305144", 0.04192)
    assert not _printed_equal("310.4", 310.6)
    assert _printed_equal("nan", math.nan) and not _printed_equal("nan", 0.1)
    saved = {"verdict": "feasible", "open_loop_stable": "True", "friction_margin": "0.5"}
    saved.update({m: "1.0" for m in METRICS})
    fresh = {**{k: float(v) for k, v in saved.items() if k in METRICS}, "friction_margin": 0.5}
    fresh.update(verdict="feasible", open_loop_stable=True)
    assert stale_columns(saved, fresh) == []
    assert stale_columns(saved, {**fresh, "verdict": "marginal"}) == ["verdict"]
    assert stale_columns(saved, {**fresh, "rms_cross_track": 1.002}) == ["rms_cross_track"]


@pytest.mark.parametrize(
    "path, count", [(FIRM, 3), (SOIL, 1), (TERRAIN, 1)], ids=["firm", "soil", "terrain"]
)
def test_committed_benchmark_rows_are_what_the_code_gives_now(path, count):
    seed = _seed()
    for saved in _draw(path, count, seed):
        fresh = rerun_row(saved)
        label = " ".join(saved[k] for k in ("vehicle", "terrain", "scenario", "speed", "mode",
                                            "controller"))  # fmt: skip
        stale = stale_columns(saved, fresh)
        assert not stale, (
            f"{path.relative_to(ROOT)} row '{label}' is stale in {stale} "
            f"(ROVER_RESULTS_SEED={seed}): "
            + ", ".join(f"{c} saved {saved[c]}, now {fresh[c]}" for c in stale)
        )
