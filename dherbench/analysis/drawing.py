"""Drawing the paper's figures into files: one entry point for every kind (curves, final, sweep, overview).

A figure's ``FigureSpec.kind`` picks how its data is assembled (``figure_data``, ``sweep_figure``) and drawn
(``curve_plots``, ``final_plots``, ``sweep_figure``). It sits above them, so the package reads top down: a figure
module never imports the module that dispatches to it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from .curve_plots import check_smooth, plot_curves
from .figure_data import figure_data, figure_state, final_data, overview_data
from .figures import FIGURES, FigureSpec, get_figure
from .final_plots import plot_final, plot_overview
from .load import load
from .plotting import check_format
from .sweep_figure import plot_sweep, sweep_data


@dataclass
class FigureResult:
    id: str
    path: Path
    partial: bool
    empty: bool
    missing: list[str]
    notes: list[str]
    smoke: bool = False

    @property
    def state(self) -> str:
        """"no data", "smoke", "partial", both, or "" (complete): ``figure_state``."""
        return figure_state(self)


def plot_figure(frame: pd.DataFrame, figure_id: str | FigureSpec, out_dir: str | Path, fmt: str = "png",
                smooth: int | None = None) -> FigureResult:
    """Draw one figure (an id of FIGURES, or a spec of its own) from a loaded frame into
    ``out_dir/fig<id>.<fmt>`` (``smooth``: the curves' window in points; None: the figure's default)."""
    spec = figure_id if isinstance(figure_id, FigureSpec) else get_figure(figure_id)
    fmt = check_format(fmt)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / f"fig{spec.id}.{fmt}"
    if spec.kind == "sweep":
        sweep = sweep_data(frame, spec)
        plot_sweep(sweep, path)
        return FigureResult(spec.id, path, sweep.partial, sweep.empty, sweep.missing_lines(), sweep.notes(),
                            sweep.smoke)
    if spec.kind == "final":
        final = final_data(frame, spec)
        plot_final(final, path)
        return FigureResult(spec.id, path, final.partial, final.empty, final.missing_lines(), final.notes(),
                            final.smoke)
    if spec.kind == "overview":
        data = overview_data(frame, spec.grid)
        plot_overview(data, path)
        return FigureResult(spec.id, path, data.partial, data.empty, data.missing_lines(), data.notes, data.smoke)
    data = figure_data(frame, spec)  # kind "curves"
    plot_curves(data, path, smooth)
    return FigureResult(spec.id, path, data.partial, data.empty, data.missing_lines(), data.notes, data.smoke)


def make_figures(results_dir: str | Path, figure_ids=None, fmt: str = "png", frame: pd.DataFrame | None = None,
                 smooth: int | None = None) -> list[FigureResult]:
    """Draw figures (default: all) from ``<results>/runs`` into ``<results>/figures``."""
    ids = list(figure_ids) if figure_ids else list(FIGURES)
    for figure_id in ids:
        if not isinstance(figure_id, FigureSpec):
            get_figure(figure_id)  # fail on a bad id before drawing anything
    check_format(fmt)
    if smooth is not None:
        check_smooth(smooth)
    frame = load(results_dir) if frame is None else frame
    out_dir = Path(results_dir) / "figures"
    return [plot_figure(frame, figure_id, out_dir, fmt, smooth) for figure_id in ids]
