"""Figures from stored results, ``uavsec plot``: the paper's Figs. 2-7 and a standard report.

- :mod:`uavsec_cli.plots.data` finds results folders and reads them (the
  store only, never an optimisation), and rebuilds each case's trajectory.
- :mod:`uavsec_cli.plots.figures` draws one matplotlib Figure per paper
  figure (Agg canvas, no pyplot state).
"""

from .data import FIGURES, Catalogue, PlotInputError, ResultSet, Trajectory, catalogue, load_results

__all__ = [
    "FIGURES",
    "Catalogue",
    "PlotInputError",
    "ResultSet",
    "Trajectory",
    "catalogue",
    "load_results",
]
