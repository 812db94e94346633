"""A curve figure drawn: test success against epochs (episodes on Dy-Snake), one curve per cell.

Each curve is the mean over seeds with a band (``stats.seed_intervals``: a 95% bootstrap CI from 3 seeds, the
seeds' range at 2, none for 1). The caption says once how many seeds a curve has and what its band is; the legend
gives n only for a curve whose count differs. Each method has its own colour, line style and markers, so identical
curves stay visible; a method's variants are drawn in the method's colour with a line style of their own. A figure
may instead draw one panel per value of a setting (``FigureSpec.line_by``: Dy-Snake's TD loss, Huber | squared;
the learner, DDPG | TD3 | SAC), side by side on a shared y axis, each method in the same colour and style in every
panel. A curve may be smoothed over a window of points (a figure's default, or ``--smooth``); the caption names
the window, and scores are always computed unsmoothed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..checks import check_integer
from . import stats
from .figure_data import FigureData, MethodData, state_title
from .figures import figure_grid, legend_name
from .plotting import METHOD_COLORS, cell_style, footnote, pyplot, save_figure

MARKERS_PER_CURVE = 8
LEGEND_INSIDE_MAX = 8  # a curve figure with more cells than this draws its legend beside the axes


def check_smooth(window) -> int:
    """The number of points a curve is averaged over (1: no smoothing)."""
    return check_integer("smooth", window)


def smoothed(matrix: np.ndarray, window: int) -> np.ndarray:
    """Each run's curve as the mean of its last ``window`` points (fewer at the start; NaN stays NaN)."""
    if window <= 1 or matrix.size == 0:
        return matrix
    frame = pd.DataFrame(np.asarray(matrix, dtype=float).T)
    out = frame.rolling(window, min_periods=1).mean().to_numpy().T.copy()
    out[np.isnan(matrix)] = np.nan
    return out


def smoothing_note(data: FigureData, window: int) -> str:
    """The caption's line on smoothing ("" for none)."""
    if window <= 1:
        return ""
    unit = "training episodes" if data.spec.x == "episodes" else "epochs"
    methods = [m for m in data.methods if len(m.x) > 1]
    span = f" ({window * (methods[0].x[1] - methods[0].x[0]):g} {unit})" if methods else ""
    return f"curves smoothed: each point is the mean of the last {window} evaluations{span} of each run"


def curve_panels(data: FigureData) -> list[tuple[str, list[MethodData]]]:
    """(title, its curves) per panel: one untitled panel, or (``line_by``) one per value of the setting that
    has cells, titled as the grid's legends name it ("Huber loss", "squared loss"; else "td_loss=squared")."""
    if data.spec.line_by is None:
        return [("", list(data.methods))]
    name, values = data.spec.line_by
    by_value: dict = {v: [] for v in values}
    for m in data.methods:
        by_value.setdefault(m.settings.get(name, values[0]), []).append(m)
    grid = figure_grid(data.spec.grid)
    titles = {values[0]: grid.base_label} if grid is not None and grid.base_label else {}
    for v in grid.variants if grid is not None else ():
        if set(v.hyperparameters) == {name} and not v.env_kwargs:  # a variant that sets only the panels' setting
            titles.setdefault(v.hyperparameters[name], v.label)
        if v.algo and name == "algo":  # a learner's panel (``learners_data``)
            titles.setdefault(v.algo, v.label)
    return [(titles.get(v, f"{name}={v}"), cells) for v, cells in by_value.items() if cells]


def panel_legend(m: MethodData, algo: str, panel: str) -> str:
    """A curve's legend name in a panel, less the panel's own reading ("DHER (Algorithm 1 assembly)" under
    "squared loss", not "DHER (Algorithm 1 assembly, squared loss)")."""
    if not panel:
        return m.legend
    reading = "" if m.reading == panel else m.reading.removesuffix(f", {panel}")
    name = legend_name(m.method, m.algo or algo)
    return f"{name} ({reading})" if reading else name


def plot_curves(data: FigureData, path: Path, smooth: int | None = None) -> None:
    """Draw a curve figure into ``path`` (``smooth``: the curves' window in points; None: the figure's)."""
    window = check_smooth(data.spec.smooth if smooth is None else smooth)
    plt = pyplot()
    panels = curve_panels(data)
    # many curves on one axes (Figure 3's nine): the legend goes beside the axes, not over the curves
    outside = len(panels) == 1 and len(data.methods) > LEGEND_INSIDE_MAX
    width = 5.6 * len(panels) if len(panels) > 1 else 9.5 if outside else 6.4
    fig, axes = plt.subplots(1, len(panels), figsize=(width, 5.2 if len(panels) > 1 else 4.6), dpi=100,
                             sharey=True, squeeze=False)
    axes = list(axes[0])
    title = state_title(data.spec.title, data)
    if len(panels) > 1:
        fig.suptitle(title, fontsize=11)
    for ax, (panel, cells) in zip(axes, panels):
        ax.set_title(panel or title, fontsize=10 if panel else 11)
        _draw_curves(ax, data, cells, window, panel if len(panels) > 1 else "")
    axes[0].set_ylabel("test success rate")
    note = footnote([data.spec.caption, smoothing_note(data, window), data.summary()] + data.notes)
    lines = note.count("\n") + 1 if note else 0
    if note:
        fig.text(0.01, 0.01, note, fontsize=6.5, color="0.3", va="bottom", ha="left")
    if len(panels) > 1:
        # one legend under the panels: a method's colour and style are the same in each
        entries = {}
        for ax in axes:
            entries.update({label: handle for handle, label in zip(*ax.get_legend_handles_labels())
                            if label not in entries})
        ncol = min(len(entries), 3) or 1
        foot = 0.015 + 0.022 * lines
        if entries:
            fig.legend(list(entries.values()), list(entries), loc="lower center", bbox_to_anchor=(0.5, foot),
                       ncol=ncol, fontsize=8, frameon=False)
        rows = -(-len(entries) // ncol)
        fig.subplots_adjust(left=0.06, right=0.98, top=0.87, bottom=foot + 0.04 * rows + 0.1, wspace=0.05)
    else:
        if not data.empty and outside:
            axes[0].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, framealpha=0.85,
                           borderaxespad=0.0)
        elif not data.empty:
            axes[0].legend(loc="best", fontsize=8, framealpha=0.85)
        # outside: the legend's 0.36 of 9.5 inches holds Figure 3's longest label (a dense baseline as published)
        fig.subplots_adjust(left=0.075 if outside else 0.11, right=0.64 if outside else 0.97, top=0.92,
                            bottom=0.12 + 0.03 * lines)
    try:
        save_figure(fig, path)
    finally:
        plt.close(fig)


def _draw_curves(ax, data: FigureData, cells: list[MethodData], window: int, panel: str) -> None:
    """One axes' curves: each cell's mean over seeds with its band, in its method's colour and style."""
    ax.set_xlabel(_x_label(data))
    ax.set_ylim(-0.03, 1.03)
    ax.grid(alpha=0.3)
    if data.empty:
        ax.text(0.5, 0.5, "no data", transform=ax.transAxes, ha="center", va="center", fontsize=22, color="0.45")
        ax.set_xticks([])
    drawn = [m for m in cells if m.run_ids]
    if not drawn and not data.empty:  # a panel whose cells have no runs yet, beside panels that have some
        ax.text(0.5, 0.5, "no runs yet", transform=ax.transAxes, ha="center", va="center", fontsize=16, color="0.45")
        ax.set_xlim(0, max(float(m.x[-1]) for m in data.methods if len(m.x)) + 1)  # the drawn panels' span
    for k, m in enumerate(drawn):
        mean, low, high, count = stats.seed_intervals(smoothed(m.matrix, window))
        single = count < 2  # a single seed's range is its curve: no band
        low[single] = high[single] = np.nan
        seeds = data.seeds_label(m)  # the caption gives the common count and the band
        # in a legend shared by the panels, a count of one panel's curve says which panel
        seeds = f"{seeds}, {panel}" if seeds and panel else seeds
        label = panel_legend(m, data.spec.algo_label, panel) + (f" ({seeds})" if seeds else "")
        color = METHOD_COLORS.get(m.method)
        linestyle, marker, face = cell_style(m)
        # markers at staggered points (each method its own offset), so curves on top of each other all show
        step = max(len(drawn), len(m.x) // MARKERS_PER_CURVE) if len(m.x) >= len(drawn) else 1
        ax.plot(m.x, mean, color=color, label=label, lw=1.8, linestyle=linestyle, marker=marker, markersize=5,
                markerfacecolor=face or color, markevery=(k % step, step), zorder=3 + k)
        if np.isfinite(low).any():
            ax.fill_between(m.x, low, high, color=color, alpha=0.2, lw=0)
    for x, label in data.spec.marks:  # drawn over the whole planned length, so the mark sits where it belongs
        planned = data.selection.runs["epochs_planned"].max() if data.selection is not None and not data.empty else x
        ax.set_xlim(0, max(float(planned), float(x)) * 1.02)
        ax.axvline(x, color="0.35", lw=1.0, linestyle=(0, (4, 3)), zorder=2)
        ax.annotate(label, (x, 0.5), xytext=(-3, 0), textcoords="offset points", fontsize=7, color="0.3",
                    va="center", ha="right", rotation=90)
    if data.spec.x == "epochs" or data.empty:
        from matplotlib.ticker import MaxNLocator

        ax.xaxis.set_major_locator(MaxNLocator(integer=True))


def _x_label(data: FigureData) -> str:
    if data.spec.x == "episodes":
        return "training episodes"
    frame = data.selection.frame if data.selection is not None else None
    if frame is not None and not frame.empty and frame["episodes_per_epoch"].notna().any():
        return f"epoch ({int(frame['episodes_per_epoch'].dropna().iloc[0])} training episodes each)"
    return "epoch"
