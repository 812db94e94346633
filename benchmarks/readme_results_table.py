"""Rewrite README.md's "Results so far" table (final success per seed of each goalview cell) from stored runs.

REPORT.md gives each cell's mean with its interval; the README shows the seeds themselves, so that a reader sees
an all-or-nothing cell (plain DDPG) as such. Only complete runs count, as in the report.

    python benchmarks/readme_results_table.py [--results results] [--readme README.md]
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

from dherbench.analysis import FIGURES, load
from dherbench.analysis.figures import figure_data
from dherbench.analysis.report import cell_scores
from dherbench.environments.registry import get_task

CELLS = (("plain", None), ("plain", "published"), ("her", None), ("her", "published"), ("dher", None))
HEADER = ("| task | DDPG live | DDPG as published | DDPG+HER live | DDPG+HER as published | DHER |\n"
          "|---|---|---|---|---|---|\n")
COUNT = re.compile(r"\*\*What the finished runs show\*\* \(\d+ of")


def table_rows(results: Path) -> tuple[list[str], int]:
    """One row per Figure 3 task; each cell lists its complete runs' final success, seed order."""
    frame = load(results)
    rows, runs = [], 0
    for figure_id in ("3a", "3b", "3c"):
        data = figure_data(frame, FIGURES[figure_id])
        cells = []
        for method, variant in CELLS:
            scores = cell_scores(data, method, "final", variant)
            runs += len(scores)
            cells.append(" / ".join(f"{s:.2f}" for s in scores) or "to run")
        rows.append(f"| {get_task(FIGURES[figure_id].task).paper_name} | " + " | ".join(cells) + " |")
    return rows, runs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", type=Path, default=Path("results"))
    parser.add_argument("--readme", type=Path, default=Path("README.md"))
    args = parser.parse_args()
    rows, runs = table_rows(args.results)
    text = args.readme.read_text()
    start = text.index(HEADER) + len(HEADER)
    end = text.index("\n\n", start)
    text = COUNT.sub(f"**What the finished runs show** ({runs} of", text[:start] + "\n".join(rows) + text[end:])
    args.readme.write_text(text)
    print(f"{runs} complete runs")
    print("\n".join(rows))


if __name__ == "__main__":
    main()
