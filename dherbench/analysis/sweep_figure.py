"""A sweep's own figure: final success and AUC against the swept factor, one line per cell.

Figures 4 and 5 show Dy-Reaching's curves at one goal speed each; the
question the velocity sweep asks is how each method's result changes with the
speed. A sweep figure (kind "sweep", against ``FigureSpec.velocities``) draws,
per cell of its grid (each method, and each variant of it: the baselines live
and as published), the mean over complete runs at every velocity with its
interval (``stats.seed_interval``: a 95% bootstrap CI from 3 seeds on, the
seeds' range below), in two panels: final success and AUC. Scores are those of
the report (complete runs only, unsmoothed); the cells and seeds expected come
from the figure's grid. Its data, drawing and table live together here, as one
kind of figure that the command `dherbench sweep` also draws on its own.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..environments import get_task
from . import stats
from .figure_data import FigureData, FigureParts, MethodData, figure_data, smoke_alike, state_title
from .figures import FIGURES, FigureSpec
from .plotting import METHOD_COLORS, cell_style, footnote, pyplot, save_figure
from .scores import FINAL_FRACTION, run_score

# (metric, the panel's axis label)
SWEEP_METRICS = (("final", "final test success"), ("auc", "AUC (mean test success over training)"))


@dataclass
class SweepData(FigureParts):
    """A sweep figure's data: per velocity, the figure data of its cells at that velocity."""

    spec: FigureSpec
    points: dict[float, FigureData]

    def parts(self) -> list[tuple[str, FigureData]]:
        return [(f"v={v:g}", d) for v, d in self.points.items()]

    def cells(self) -> list[tuple[str, str | None, str]]:
        """(method, variant, legend) of every line, in the figure's order."""
        first = next(iter(self.points.values()), None)
        return [] if first is None else [(m.method, m.variant, m.legend) for m in first.methods]


def sweep_figure_spec(grid) -> FigureSpec:
    """The figure of a velocity sweep (``grid.sweep_grid``): the shipped one (``velocity``) where the sweep runs
    the shipped grid's cells, else one of its own (``sweep-velocity``), its cells and seeds from the sweep."""
    shipped = FIGURES["velocity"]
    task = grid.tasks[0]
    if (task, tuple(grid.methods), tuple(grid.velocities)) == (shipped.task, shipped.methods, shipped.velocities) \
            and grid.variants == _shipped_variants():
        return dataclasses.replace(shipped, grid=grid)
    return FigureSpec("sweep-velocity", f"Velocity sweep: {get_task(task).paper_name}, final success and AUC "
                      "against the goal's speed", grid, task, None, tuple(grid.methods),
                      kind="sweep", algo_label=get_task(task).default_algo, velocities=tuple(grid.velocities))


def _shipped_variants():
    from ..experiment.grid import load_grid

    return load_grid("velocity").variants


def sweep_data(frame: pd.DataFrame, spec: FigureSpec) -> SweepData:
    def at(velocity: float, smoke: bool | None = None) -> FigureData:
        return figure_data(frame, dataclasses.replace(spec, velocity=velocity), smoke=smoke)

    return SweepData(spec, smoke_alike({v: at(v) for v in spec.velocities}, lambda v: at(v, smoke=True)))


def scores(m: MethodData, metric: str) -> np.ndarray:
    """Per complete run of a cell: its final success or its AUC, scored as the report scores them."""
    return np.array([run_score(m.x, curve, metric) for curve in m.complete_curves()])


def plot_sweep(data: SweepData, path: Path) -> None:
    """Two panels (final success, AUC) against velocity; each cell a line through its means, with intervals."""
    plt = pyplot()
    fig, axes = plt.subplots(1, len(SWEEP_METRICS), figsize=(12.0, 4.6), dpi=100, sharey=True)
    title = state_title(data.spec.title, data)
    fig.suptitle(title, fontsize=11, x=0.01, ha="left")
    velocities = list(data.points)
    span = (max(velocities) - min(velocities)) if len(velocities) > 1 else 1.0
    cells = data.cells()
    for ax, (metric, label) in zip(axes, SWEEP_METRICS):
        ax.set_xlabel("goal velocity (m per step)")
        ax.set_ylabel(label)
        ax.set_ylim(-0.03, 1.03)
        ax.set_xticks(velocities)
        ax.set_xticklabels([f"{v:g}" for v in velocities])
        ax.set_xlim(min(velocities) - 0.1 * span, max(velocities) + 0.1 * span)  # every velocity, data or not
        ax.grid(alpha=0.3)
        handles = []
        if data.empty:
            ax.text(0.5, 0.5, "no data", transform=ax.transAxes, ha="center", va="center", fontsize=22, color="0.45")
        for k, (method, variant, legend) in enumerate(cells):
            offset = span * 0.02 * (k - (len(cells) - 1) / 2)  # side by side, so equal means stay visible
            xs, means, lows, highs = [], [], [], []
            for v, point in data.points.items():
                found = stats.seed_interval(scores(point.cell(method, variant), metric))
                if found is not None:
                    xs.append(v + offset)
                    means.append(found[0])
                    lows.append(found[0] - found[1])
                    highs.append(found[2] - found[0])
            m = data.points[velocities[0]].cell(method, variant)
            linestyle, marker, face = cell_style(m)
            color = METHOD_COLORS.get(method)
            if not xs:  # in the legend all the same, so that a partial figure names every cell
                handles += ax.plot([], [], color=color, linestyle=linestyle, marker=marker,
                                   markerfacecolor=face or color, label=f"{legend} (no complete run)")
                continue
            handles.append(ax.errorbar(xs, means, yerr=[lows, highs], color=color, linestyle=linestyle,
                                       marker=marker, markerfacecolor=face or color, markersize=6, capsize=3, lw=1.5,
                                       label=legend, zorder=3 + k))
    if not data.empty:  # the cells in the figure's order
        axes[-1].legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=7,
                        framealpha=0.85, borderaxespad=0.0)
    footer = (f"per run: final success (mean over the last {FINAL_FRACTION:.0%} of epochs) and AUC "
              "(area under the test-success curve "
              f"over its span); points: the mean over complete runs; bars: {stats.SEED_INTERVAL}; cells side by "
              "side at each velocity")
    missing = data.missing_lines()
    note = footnote([data.spec.caption, footer] + ([f"missing: {'; '.join(missing)}"] if missing else []),
                     width=170)
    fig.text(0.01, 0.01, note, fontsize=6.5, color="0.3", va="bottom", ha="left")
    fig.subplots_adjust(left=0.055, right=0.72, top=0.9, wspace=0.08, bottom=0.14 + 0.03 * (note.count("\n") + 1))
    try:
        save_figure(fig, path)
    finally:
        plt.close(fig)


def sweep_table(data: SweepData) -> list[str]:
    """The figure's numbers: per cell and velocity, final success and AUC, mean [95% CI] (complete seeds)."""
    lines = ["| cell | velocity | seeds (complete / expected) | final success | AUC |", "|---|---|---|---|---|"]
    for method, variant, legend in data.cells():
        for v, point in data.points.items():
            m = point.cell(method, variant)
            seeds = f"{sum(m.complete)} / {len(m.expected) if m.expected else '-'}"
            lines.append(f"| {legend} | {v:g} | {seeds} | {stats.mean(scores(m, 'final')).format()} | "
                         f"{stats.mean(scores(m, 'auc')).format()} |")
    return lines
