"""Rewrite README.md's "Results so far" tables (final success per seed of each cell) from stored runs.

Three tables: Figure 3's goalview cells (each of the four DDPG baselines live and as published, beside DHER;
a row per cell, a column per task), the velocity grid's Dy-Reaching cells of figures 4 and 5 (a column per
goal speed) and Dy-Snake's cells of figures 6 and 7 (each with the companion's Huber TD loss and with the
squared one). REPORT.md gives
each cell's mean with its interval; the README shows the seeds themselves, so that a reader sees an
all-or-nothing cell (plain DDPG) as such. Only complete runs count, as in the report.

    python benchmarks/readme_results_table.py [--results results] [--readme README.md]
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

from dherbench.analysis import FIGURES, load
from dherbench.analysis.figures import figure_data
from dherbench.analysis.scores import cell_scores
from dherbench.analysis.sweep_figure import sweep_data
from dherbench.baselines.methods import METHODS
from dherbench.environments.registry import get_task
from dherbench.experiment.grid import expand, load_grid

ROBOT = ("3a", "3b", "3c")
CELLS = tuple((m, v) for m in ("plain", "her", "dense", "dense2") for v in (None, "published")) + (("dher", None),)
HEADER = ("| Figure 3 cell | " + " | ".join(get_task(FIGURES[f].task).paper_name for f in ROBOT) + " |\n"
          "|---|---|---|---|\n")
COUNT = re.compile(r"\*\*What the finished runs show\*\* \(\d+ of the grid's \d+")
# Figures 4 and 5: the velocity grid's cells, a column per goal speed
VELOCITY_CELLS = (("plain", None), ("plain", "published"), ("her", None), ("her", "published"), ("herplus", None),
                  ("dher", None))
VELOCITY_HEADER = ("| Dy-Reaching cell | " + " | ".join(f"v = {v:g}" for v in FIGURES["velocity"].velocities)
                   + " |\n|---|---|---|---|\n")
VELOCITY_SEEDS = 3  # the velocity sweep's runs so far: seeds 0-2 at the paper's schedule; its seeds 3-4 are for later
VELOCITY_COUNT = re.compile(r"\*\*What the finished velocity runs show\*\* \(\d+ of the grid's \d+")
# Dy-Snake: (figure, method, the variant with the Huber loss, the variant with the squared loss, the row's name)
SNAKE_CELLS = (("6", "plain", None, "squared", None), ("6", "her", None, "squared", None),
               ("6", "dense", None, "squared", None), ("6", "dense2", None, "squared", None),
               ("6", "dher", None, "squared", "DHER (companion assembly)"),
               ("6", "dher", "algorithm1", "algorithm1_squared", "DHER (Algorithm 1 assembly)"),
               ("7", "herplus", None, "squared", None))
SNAKE_HEADER = "| Dy-Snake cell | Huber loss (the companion's) | squared TD loss |\n|---|---|---|\n"
SNAKE_COUNT = re.compile(r"\*\*What the finished Dy-Snake runs show\*\* \(\d+ of")


def _seeds(scores) -> str:
    return " / ".join(f"{s:.2f}" for s in scores) or "to run"


def _row(name: str, columns) -> tuple[str, int]:
    """A table row: per (figure data, method, variant) column, its complete runs' final success in seed order; and
    how many runs it shows."""
    scores = [cell_scores(data, method, "final", variant) for data, method, variant in columns]
    return f"| {name} | " + " | ".join(_seeds(s) for s in scores) + " |", sum(len(s) for s in scores)


def _ddpg_names(cells) -> list[str]:
    """Each (method, variant) cell's row name: " live" or " as published" where the table has both readings."""
    published = {method for method, variant in cells if variant}
    return [METHODS[method].legend("ddpg") + (" as published" if variant else " live" if method in published else "")
            for method, variant in cells]


def _table(rows_and_runs) -> tuple[list[str], int]:
    rows_and_runs = list(rows_and_runs)
    return [row for row, _ in rows_and_runs], sum(runs for _, runs in rows_and_runs)


def table_rows(frame) -> tuple[list[str], int]:
    """One row per Figure 3 cell, one column per task."""
    data = [figure_data(frame, FIGURES[f]) for f in ROBOT]
    return _table(_row(name, [(d, method, variant) for d in data])
                  for name, (method, variant) in zip(_ddpg_names(CELLS), CELLS))


def velocity_rows(frame) -> tuple[list[str], int]:
    """One row per velocity-grid cell, one column per goal speed."""
    points = sweep_data(frame, FIGURES["velocity"]).points.values()
    return _table(_row(name, [(d, method, variant) for d in points])
                  for name, (method, variant) in zip(_ddpg_names(VELOCITY_CELLS), VELOCITY_CELLS))


def snake_rows(frame) -> tuple[list[str], int]:
    """One row per Dy-Snake cell, a column per TD loss."""
    data = {fid: figure_data(frame, FIGURES[fid]) for fid in ("6", "7")}
    return _table(_row(name or METHODS[method].legend("dqn"), [(data[fid], method, v) for v in (huber, squared)])
                  for fid, method, huber, squared, name in SNAKE_CELLS)


def _replace(text: str, header: str, count: re.Pattern, marker: str, rows: list[str], runs: int,
             planned: int | None = None) -> str:
    """The table under ``header`` replaced by ``rows``, and the count before it by ``runs`` (and ``planned``)."""
    start = end = text.index(header) + len(header)
    while text.startswith("|", end):  # the table's rows: the lines after its header that start with "|"
        end = text.index("\n", end) + 1
    of = f"{runs} of" if planned is None else f"{runs} of the grid's {planned}"
    return count.sub(f"{marker} ({of}", text[:start] + "".join(row + "\n" for row in rows) + text[end:])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", type=Path, default=Path("results"))
    parser.add_argument("--readme", type=Path, default=Path("README.md"))
    args = parser.parse_args()
    text = args.readme.read_text()
    frame = load(args.results)
    rows, runs = table_rows(frame)
    planned = len(expand(load_grid("goalview"), resolve=False)[0])
    text = _replace(text, HEADER, COUNT, "**What the finished runs show**", rows, runs, planned)
    velocity, velocity_runs = velocity_rows(frame)
    velocity_planned = len(expand(load_grid("velocity"), seeds=VELOCITY_SEEDS, resolve=False)[0])
    text = _replace(text, VELOCITY_HEADER, VELOCITY_COUNT, "**What the finished velocity runs show**", velocity,
                    velocity_runs, velocity_planned)
    snake, snake_runs = snake_rows(frame)
    text = _replace(text, SNAKE_HEADER, SNAKE_COUNT, "**What the finished Dy-Snake runs show**", snake, snake_runs)
    args.readme.write_text(text)
    print(f"Figure 3: {runs} complete runs")
    print("\n".join(rows))
    print(f"Figures 4 and 5: {velocity_runs} complete runs")
    print("\n".join(velocity))
    print(f"Dy-Snake: {snake_runs} complete runs")
    print("\n".join(snake))


if __name__ == "__main__":
    main()
