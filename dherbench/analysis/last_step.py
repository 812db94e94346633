"""The as-published reading under the success the paper's curves counted: stock Baselines logs the last step's.

Every verdict counts a test episode a success when any of its steps reaches the goal (the companion code's count,
``test_success_rate``). Stock OpenAI Baselines HER, which the as-published reading takes the DDPG baselines from,
logs the success of an episode's last step; the runs store that too (``test_final_success_rate``). This section
decides the as-published reading's tests again with the baselines scored that way (DHER, the companion's, keeps
its any-step count: the scoring the paper's curves would have had), and with every method scored at the last step.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .claims import AS_PUBLISHED, CLAIMS, LIKE_FOR_LIKE, PUBLISHED, Claim
from .figure_data import FigureData
from .markdown import bold, format_test
from .verdicts import ClaimResult, combine, evaluate_test

ANY_STEP, LAST_STEP = "test_success_rate", "test_final_success_rate"
# (short name, column heading, which cells are scored at the last step: (method, variant) -> bool)
SCORINGS = (
    ("any step", "any step, every method (the verdicts table)", lambda method, variant: False),
    ("baselines at the last step", "baselines at the last step, DHER at any step (as the paper's curves counted)",
     lambda method, variant: variant == PUBLISHED),
    ("all at the last step", "every method at the last step", lambda method, variant: True),
)


def rescored(data: FigureData, column: str, which) -> FigureData:
    """A figure's data with the curves of the cells ``which(method, variant)`` picks read from ``column`` of the
    stored metrics instead of any-step test success."""
    frame = data.selection.frame if data.selection is not None else None
    if frame is None or frame.empty or column not in frame.columns:
        return data
    methods = []
    for m in data.methods:
        if not m.run_ids or not which(m.method, m.variant):
            methods.append(m)
            continue
        matrix = np.full_like(m.matrix, np.nan)
        for i, run_id in enumerate(m.run_ids):
            run = frame[frame["run_id"] == run_id]
            matrix[i, run["epoch"].to_numpy()] = run[column].to_numpy(dtype=float)
        methods.append(dataclasses.replace(m, matrix=matrix))
    return dataclasses.replace(data, methods=methods)


def published_results(figures: dict[str, FigureData], which, claims: tuple[Claim, ...] = CLAIMS
                      ) -> list[ClaimResult]:
    """Each claim's as-published reading decided with the cells ``which`` picks scored at the last step (as a
    ClaimResult whose own tests are that reading's)."""
    figures = {fid: rescored(data, LAST_STEP, which) for fid, data in figures.items()}
    out = []
    for claim in claims:
        reading = next((r for r in claim.alternatives if r.name == AS_PUBLISHED), None)
        if reading is not None:
            results = [evaluate_test(t, figures) for t in reading.tests]
            out.append(ClaimResult(claim, combine(results), results))
    return out


def section_lines(figures: dict[str, FigureData]) -> list[str]:
    """The report's "Last-step success" section: per claim read as published, its verdict under each scoring,
    and the tests whose verdict the scoring changes."""
    scored = [published_results(figures, which) for _, _, which in SCORINGS]
    if not scored[0]:
        return []
    lines = ["## The as-published reading with last-step success", "",
             "Stock OpenAI Baselines HER, which the as-published reading takes the DDPG baselines from, logs the "
             "success of an episode's last step; the companion code, which DHER comes from, counts an episode a "
             "success when any step reaches the goal, and so does every other table of this report. The runs store "
             "both. Here the as-published reading's tests are decided again with the baselines' success counted at "
             "the last step (as the paper's curves would have counted it) and with every method's so.", "",
             "| claim | " + " | ".join(heading for _, heading, _ in SCORINGS) + " |",
             "|---" * (len(SCORINGS) + 1) + "|"]
    for results in zip(*scored):
        lines.append(f"| {results[0].claim.number}. {results[0].claim.text} | "
                     + " | ".join(r.reading_summary(LIKE_FOR_LIKE, bold) for r in results) + " |")
    changed = [(name, r) for (name, _, _), results in zip(SCORINGS[1:], scored[1:])
               for last, first in zip(results, scored[0]) for r, base in zip(last.tests, first.tests)
               if r.verdict != base.verdict]
    lines.append("")
    if not changed:
        return lines + ["No test's verdict changes with the score.", ""]
    lines += ["The tests whose verdict changes with the score (any step: the as-published tables of \"The claims, "
              "test by test\"):", "",
              "| scoring | test | metric | estimate [95% CI] | P(improvement) [95% CI] | seeds | result | notes |",
              "|---|---|---|---|---|---|---|---|"]
    lines += [f"| {name} {format_test(r)}" for name, r in changed]
    return lines + [""]
