"""The paper's Figures 3-21 regenerated from the code: ``rover-figures [--out DIR] [--only 5,9]
[--page MD]`` (also ``python -m rover_gym.analysis.figures``).

Each ``figure_N()`` returns a :class:`Figure` holding the data of every curve and a caption
with what the paper states about it; :func:`plot` draws it with matplotlib (imported only
there, never by the physics modules). :func:`verdict` says what a figure's data shows
against the paper's statement, with numbers measured on it, and :func:`page` writes the
documentation's figures page from both. The tests check the stated trends on the same data.
"""

from .data import FIGURES, Figure, Panel, Series, make_figure
from .plots import main, plot
from .verdicts import page, verdict

__all__ = ["Series", "Panel", "Figure", "FIGURES", "make_figure", "verdict", "page", "plot", "main"]
