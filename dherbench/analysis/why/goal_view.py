"""Why the paper's Figure 3 looks as it does: the goal-view hypothesis.

The paper's Figure 3 compares baselines that read the goal at reset (OpenAI Baselines' rollout) with a DHER that
reads it every step (the companion code's rollout). Every baseline runs live and as published (the ``published``
variant, ``goal_view=initial``); these tests say whether the goal view makes the paper's gap, "no" included.
"""

from __future__ import annotations

import pandas as pd

from .. import stats
from ..claims import (
    DENSE_BASELINES,
    GOAL_VIEW_BASELINES,
    HYPOTHESIS_BASELINES,
    PUBLISHED,
    ROBOT,
    Test,
    cells_of,
    ddpg_name,
)
from ..figure_data import FigureData
from ..markdown import HYPOTHESIS_HEADER, format_hypothesis_test, schedule_line
from ..scores import cell_scores
from ..verdicts import TestResult, evaluate_test, group_missing
from .section import Section


# The goal-view hypothesis: the paper's Figure 3 compares baselines that read the goal at reset (OpenAI
# Baselines' rollout) with a DHER that reads it every step (the companion code's rollout).
def _pooled(a_method, a_variant, b_method, b_variant) -> tuple[tuple, tuple]:
    return cells_of(ROBOT, a_method, a_variant), cells_of(ROBOT, b_method, b_variant)


def _hypothesis_tests(baselines: tuple[str, ...]) -> tuple[Test, ...]:
    """For each baseline: live > as published, DHER > it as published, DHER > it live (pooled over 3a-3c)."""
    return tuple(
        Test(f"3a-3c pooled: {ddpg_name(b)} live > {ddpg_name(b)} as published", "greater", "final",
             *_pooled(b, None, b, PUBLISHED)) for b in baselines) + tuple(
        Test(f"3a-3c pooled: DHER > {ddpg_name(b)} as published", "greater", "final",
             *_pooled("dher", None, b, PUBLISHED)) for b in baselines) + tuple(
        Test(f"3a-3c pooled: DHER > {ddpg_name(b)} live", "greater", "final", *_pooled("dher", None, b, None))
        for b in baselines)


# the question the finding answers, as README's summary asks it
QUESTION = ("Does reading the goal at reset, as the Baselines code the paper cites does, cost Figure 3's "
            "baselines their success?")
HYPOTHESIS = _hypothesis_tests(HYPOTHESIS_BASELINES)
DENSE_HYPOTHESIS = _hypothesis_tests(DENSE_BASELINES)


_COSTS = {"supported": "costs it final success", "contradicted": "does not cost it final success",
          "inconclusive": "is not shown to cost it final success"}
_BEATS = {"supported": "beats it", "contradicted": "does not beat it", "inconclusive": "is not shown to beat it"}


def hypothesis_finding(results: list[TestResult], baselines: tuple[str, ...] = HYPOTHESIS_BASELINES) -> str:
    """What the hypothesis tests (``_hypothesis_tests(baselines)``, two baselines) say, in words, for both together
    and for each; "no" when the data say no. The tests pool Figures 3a-3c, so a baseline's answer can differ from
    the other's."""
    by = {r.test.label: r.verdict for r in results}
    n = len(baselines)
    hurt, beats_published, beats_live = (
        {b: by[t.label] for b, t in zip(baselines, _hypothesis_tests(baselines)[k * n:(k + 1) * n])}
        for k in range(3))
    if any(v == "no data" for v in by.values()):
        missing = group_missing([m for r in results for m in r.missing])
        return (f"**Not decided yet**: the cells it needs lack complete runs ({missing}). "
                "`dherbench run goalview --dry-run` says what is left.")
    each = " ".join(f"{ddpg_name(b)}: reading the goal at reset {_COSTS[hurt[b]]}; "
                    f"DHER {_BEATS[beats_published[b]]} as published and {_BEATS[beats_live[b]]} with the live goal."
                    for b in baselines)
    if all(v == "supported" for v in (*hurt.values(), *beats_published.values())):
        beaten = [ddpg_name(b) for b in baselines if beats_live[b] == "supported"]
        level = [ddpg_name(b) for b in baselines if beats_live[b] != "supported"]
        if not level:
            headline = ("**Partly.** Reading the goal at reset costs both baselines final success, and DHER beats the "
                        "baselines as published, but DHER also beats them like for like: the goal view widens the "
                        "paper's gap without making all of it.")
        elif not beaten:
            headline = ("**Yes.** Reading the goal at reset costs both baselines final success, and DHER beats them as "
                        "published but not like for like: the gap in the paper's Figure 3 is what the goal view makes, "
                        "not what DHER's replay adds.")
        else:
            headline = (f"**Mostly.** Reading the goal at reset costs both baselines final success, and DHER beats "
                        f"them as published; like for like DHER beats {' and '.join(beaten)} but not "
                        f"{' and '.join(level)}: against {' and '.join(level)} the paper's gap is what the goal view "
                        "makes.")
    elif all(v == "contradicted" for v in hurt.values()):
        headline = ("**No.** The baselines do no better with the live goal than as published: the goal view does not "
                    "explain the paper's Figure 3.")
    elif any(v == "supported" for v in hurt.values()):
        costly = [ddpg_name(b) for b in baselines if hurt[b] == "supported"]
        others = [ddpg_name(b) for b in baselines if hurt[b] != "supported"]
        headline = (f"**For {' and '.join(costly)}, not for {' and '.join(others)}.** Reading the goal at reset "
                    f"costs {' and '.join(costly)} final success, pooled over the three tasks; for "
                    f"{' and '.join(others)} the intervals do not show it.")
    else:
        headline = ("**Not shown.** The intervals do not establish that reading the goal at reset costs the baselines "
                    "final success; with more seeds the answer may change.")
    return f"{headline} {each} The table above gives each task."


def _difference(x, y) -> str:
    """The pooled difference of two cells' scores, "-" where either has none."""
    return stats.pooled_difference([(x, y)]).format() if len(x) and len(y) else "-"


def goal_view_table(figures: dict[str, FigureData], figure_ids=ROBOT, baselines=GOAL_VIEW_BASELINES) -> list[str]:
    """Per task and baseline: final success live and as published, and DHER's, with their differences."""
    lines = ["| task | baseline | live goal | as published | live - as published | DHER | DHER - as published | "
             "DHER - live |", "|---|---|---|---|---|---|---|---|"]
    for f in figure_ids:
        data = figures[f]
        dher = cell_scores(data, "dher", "final")
        for b in baselines:
            live, published = cell_scores(data, b, "final"), cell_scores(data, b, "final", PUBLISHED)
            diff = _difference
            task_name = data.spec.title.split(': ')[1].split(',')[0]
            lines.append(f"| {task_name} | {ddpg_name(b)} | {stats.mean(live).format()} "
                         f"({len(live)}) | {stats.mean(published).format()} ({len(published)}) | "
                         f"{diff(live, published)} | {stats.mean(dher).format()} ({len(dher)}) | "
                         f"{diff(dher, published)} | {diff(dher, live)} |")
    return lines


def section(frame: pd.DataFrame, figures: dict[str, FigureData]) -> Section:
    """The goal-view section: the table for the four baselines, the hypothesis's tests on the paper's sparse
    baselines, and the same tests on its dense ones."""
    schedule = schedule_line(figures["3a"])
    hypothesis = [evaluate_test(t, figures) for t in HYPOTHESIS]
    finding = hypothesis_finding(hypothesis)
    dense = [evaluate_test(t, figures) for t in DENSE_HYPOTHESIS]
    return Section("Why the paper's Figure 3 looks as it does", finding, question=QUESTION, lines=(
        "The paper takes DDPG and DDPG+HER from OpenAI Baselines, whose rollout reads the goal once, at reset: the "
        "policy's input, the stored transitions, the learning rewards and the relabelling all use where the goal "
        "was, not where it is. DHER comes from the companion code, whose rollout reads the goal after every step. "
        "The hypothesis: the paper's Figure 3 compares blind baselines with a seeing DHER. Here every method runs "
        "with the live goal (the grid's own cells) and the four baselines run again as published "
        "(`goal_view=initial`; test success is always measured on the real moving goal). For the dense-reward "
        "baselines, as published means the reward computed against the goal read at reset: Baselines' HER "
        "code computes every learning reward from the stored goal.",
        "",
        f"{schedule} Final success per run as above; cells show the mean [95% CI] (complete seeds), differences "
        "resample each side's seeds on their own.",
        "",
        *goal_view_table(figures),
        "",
        *HYPOTHESIS_HEADER,
        *[format_hypothesis_test(r) for r in hypothesis],
        "",
        f"What the data show: {finding}",
        "",
        "The same question for the dense-reward baselines (claim 3 asks whether they work at all):",
        "",
        *HYPOTHESIS_HEADER,
        *[format_hypothesis_test(r) for r in dense],
        "",
        f"What the data show: {hypothesis_finding(dense, DENSE_BASELINES)}",
        "",
    ))
