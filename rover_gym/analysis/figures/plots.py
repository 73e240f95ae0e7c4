"""Drawing a figure with matplotlib (imported only here) and the ``rover-figures`` command
line."""

from __future__ import annotations

import math
from pathlib import Path

from ...commands.cli import ArgumentParser
from ...files import write_text
from .data import FIGURES, Figure, make_figure
from .verdicts import page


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
