"""The figures of final success drawn: the overview's table of every task, velocity and method, and a
final-success figure's cells on several tasks (each complete run a dot, their mean with its interval).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..environments import get_task
from . import stats
from .figure_data import FinalData, OverviewData, final_scores, state_title
from .figures import FIGURES, row_label
from .plotting import METHOD_COLORS, cell_style, footnote, pyplot, save_figure
from .scores import FINAL_FRACTION


def plot_overview(data: OverviewData, path: Path) -> None:
    """Per method and (task, velocity) its mean final success over complete runs, with the seeds behind it."""
    plt = pyplot()
    n_rows, n_cols = len(data.methods), max(len(data.columns), 1)
    fig, ax = plt.subplots(figsize=(max(6.4, 1.0 * n_cols + 2.4), 4.8), dpi=100)
    title = state_title(FIGURES["overview"].title, data)
    ax.set_title(title, fontsize=10)
    shown = np.ma.masked_invalid(data.values) if data.values.size else np.ma.masked_all((n_rows, n_cols))
    cmap = plt.get_cmap("viridis").with_extremes(bad="0.88")
    image = ax.imshow(shown, cmap=cmap, vmin=0.0, vmax=1.0, aspect="auto")
    fig.colorbar(image, ax=ax, fraction=0.04, pad=0.02, label="final test success")
    for i in range(n_rows):
        for j in range(len(data.columns)):
            value = data.values[i, j]
            text = "-" if math.isnan(value) else f"{value:.2f}"
            text += f"\nn={data.counts[i, j]}/{data.expected[i, j]}" if data.expected[i, j] else \
                f"\nn={data.counts[i, j]}"
            if data.running[i, j]:
                text += f"\n+{data.running[i, j]} running"
            dark = not math.isnan(value) and value < 0.6
            ax.text(j, i, text, ha="center", va="center", fontsize=6.5, color="white" if dark else "0.15")
    ax.set_yticks(range(n_rows))
    ax.set_yticklabels([row_label(m) for m in data.methods], fontsize=8)
    ax.set_xticks(range(len(data.columns)))
    ax.set_xticklabels([f"{get_task(t).paper_name}\nv={v:g}" for t, v in data.columns], fontsize=7)
    if data.empty:
        ax.text(0.5, 0.5, "no data", transform=ax.transAxes, ha="center", va="center", fontsize=22, color="0.35")
    footer = (f"final success: mean over the last {FINAL_FRACTION:.0%} of epochs of complete runs; n = complete / "
              "expected seeds; grey: no complete run. DDPG on the robotic tasks, DQN on Dy-Snake. "
              + FIGURES["overview"].caption.replace("`", ""))
    fig.text(0.01, 0.01, footer, fontsize=6.5, color="0.3", va="bottom", ha="left", wrap=True)
    fig.subplots_adjust(left=0.2, right=0.95, top=0.92, bottom=0.16)
    try:
        save_figure(fig, path)
    finally:
        plt.close(fig)


def plot_final(data: FinalData, path: Path) -> None:
    """Per task a group of cells: each complete run's final success (dots) and their mean with its interval."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(9.0, 4.8), dpi=100)
    title = state_title(data.spec.title, data)
    fig.suptitle(title, fontsize=10, x=0.01, ha="left")
    ax.set_ylabel("final test success")
    ax.set_ylim(-0.03, 1.03)
    ax.grid(alpha=0.3, axis="y")
    tasks = list(data.tasks)
    labelled: set[str] = set()
    n_cells = max((len(d.methods) for d in data.tasks.values()), default=1)
    width = 0.8 / n_cells
    for j, task in enumerate(tasks):
        for k, m in enumerate(data.tasks[task].methods):
            x = j - 0.4 + width * (k + 0.5)
            scores = final_scores(m)
            color = METHOD_COLORS.get(m.method)
            _, marker, face = cell_style(m)
            label = None if m.legend in labelled else m.legend
            labelled.add(m.legend)
            if len(scores) == 0:  # in the legend all the same, so that a partial figure names every cell
                ax.plot([x], [0.0], marker="x", color=color, markersize=4, linestyle="none", label=label)
                continue
            center, low, high = stats.seed_interval(scores)
            ax.errorbar([x], [center], yerr=[[center - low], [high - center]], color=color, marker=marker,
                        markerfacecolor=face or color, markersize=7, capsize=3, lw=1.5, label=label, zorder=3)
            ax.scatter(np.full(len(scores), x) + 0.02, scores, s=8, color=color, alpha=0.5, zorder=2)
    ax.set_xticks(range(len(tasks)))
    ax.set_xticklabels([get_task(t).paper_name for t in tasks])
    if not data.empty:
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, framealpha=0.85)
    footer = (f"final success: mean over the last {FINAL_FRACTION:.0%} of epochs of each complete run (dots); bars: "
              f"mean with {stats.SEED_INTERVAL}; x: no complete run")
    missing = data.missing_lines()
    note = footnote([footer] + ([f"missing: {'; '.join(missing)}"] if missing else []), width=150)
    fig.text(0.01, 0.01, note, fontsize=6.5, color="0.3", va="bottom", ha="left")
    fig.subplots_adjust(left=0.07, right=0.68, top=0.92, bottom=0.1 + 0.03 * (note.count("\n") + 1))
    try:
        save_figure(fig, path)
    finally:
        plt.close(fig)
