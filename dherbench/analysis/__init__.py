"""Analysis of stored results: figures, the claims report, and policy videos.

- ``load(results_dir)``: every run's metrics (plus config columns) as one frame.
- ``FIGURES``: the paper's figures as data; ``make_figures`` draws them.
- ``write_report``: ``<results>/REPORT.md`` with scores and claim verdicts.
- ``render_run``: a finished run's policy as a GIF.

Matplotlib, SB3 and MuJoCo are imported only by the functions that need them.
"""

from .drawing import make_figures, plot_figure
from .figures import FIGURES, FigureSpec
from .load import load, select
from .plotting import FORMATS, METHOD_COLORS
from .render import find_run, render_run
from .report import CLAIMS, evaluate_claims, write_report

__all__ = ["load", "select", "FIGURES", "FORMATS", "METHOD_COLORS", "FigureSpec", "make_figures", "plot_figure",
           "write_report", "evaluate_claims", "CLAIMS", "render_run", "find_run"]
