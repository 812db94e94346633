"""Figure 3b read as a speed: which unit of v the paper's Dy-Circling used.

The companion code advances Dy-Circling's goal by v radians per step on the 0.1 m circle (``speed_unit=angle``,
the task's default): at v = 0.011 that is 1.1 mm per step, a ninth of the 10 mm tolerance, and every method
reaches 1.00. The paper says only "v = 0.011" for all its tasks, and publishes no Dy-Circling training script, so
its 3b may have moved the goal 11 mm per step, as on Dy-Reaching (``speed_unit=arc``, the ``arc`` grid). This
section tests, in both units and both goal views, the picture the paper's 3b shows (the baselines fail, DHER
learns and beats them), and claims 1, 2 and 4 on Dy-Circling in the arc reading; it says which unit the data
favour, "neither" included.
"""

from __future__ import annotations

import pandas as pd

from ..claims import (
    AS_PUBLISHED,
    CLAIMS,
    HYPOTHESIS_BASELINES,
    LIKE_FOR_LIKE,
    PUBLISHED,
    WORKS,
    Claim,
    Reading,
    Test,
    cells_of,
    ddpg_name,
)
from ..figure_data import FigureData
from ..markdown import HYPOTHESIS_HEADER, bold, format_hypothesis_test, format_test, schedule_line
from ..verdicts import TestResult, combine, evaluate_claims, evaluate_test, group_missing
from .goal_view import goal_view_table
from .section import Section

ANGLE, ARC = "3b", "3b-arc"  # Figure 3b's runs in the companion's unit (fig3 grid) and read as a speed (arc grid)
# the question the finding answers, as README's summary asks it
QUESTION = "Which unit of v = 0.011 gives the paper's Figure 3b, both baselines failing while DHER learns?"
UNITS = ((ANGLE, "angle", "v radians per step, 1.1 mm"), (ARC, "arc", "v metres of arc per step, 11 mm"))
VIEWS = ((None, "live goal"), (PUBLISHED, "as published"))


def picture_tests(figure_id: str, variant: str | None) -> tuple[Test, ...]:
    """The paper's 3b as tests on one reading: each sparse baseline fails, DHER learns and beats each."""
    view = " as published" if variant else ""
    dher = ((figure_id, "dher"),)
    return tuple(Test(f"{figure_id}: {ddpg_name(b)}{view} final < {WORKS}", "below", "final",
                      cells_of((figure_id,), b, variant), threshold=WORKS) for b in HYPOTHESIS_BASELINES) + (
        Test(f"{figure_id}: DHER final > {WORKS}", "above", "final", dher, threshold=WORKS),) + tuple(
        Test(f"{figure_id}: DHER > {ddpg_name(b)}{view}", "greater", "final", dher, cells_of((figure_id,), b, variant))
        for b in HYPOTHESIS_BASELINES)


def _claim_tests(number: int, variant: str | None) -> tuple[Test, ...]:
    """Claims 1, 2 and 4 of Figure 3, asked of Dy-Circling in the arc reading with the baselines in one view."""
    view = " as published" if variant else ""
    if number == 1:
        return tuple(Test(f"{ARC}: DHER > {ddpg_name(b)}{view}", "greater", "final", ((ARC, "dher"),),
                          cells_of((ARC,), b, variant)) for b in HYPOTHESIS_BASELINES)
    if number == 2:
        return (Test(f"{ARC}: DDPG > DDPG+HER{', both' if variant else ''}{view}", "greater", "final",
                     cells_of((ARC,), "plain", variant), cells_of((ARC,), "her", variant)),)
    return (Test(f"AUC DHER: {ARC} > 3c", "greater", "auc", ((ARC, "dher"),), (("3c", "dher"),)),)


_HOW = {1: "final success of DHER above DDPG's and DDPG+HER's on Dy-Circling with the goal at 11 mm per step "
           "(the arc grid runs the paper's two sparse baselines only)",
        2: "final success of DDPG minus DDPG+HER on Dy-Circling with the goal at 11 mm per step",
        4: "a larger area under DHER's success curve on Dy-Circling at 11 mm per step than on Dy-Pushing"}
ARC_CLAIMS = tuple(
    Claim(n, next(c.text for c in CLAIMS if c.number == n), _claim_tests(n, None), _HOW[n] + "; the live goal.",
          (Reading(AS_PUBLISHED, _claim_tests(n, PUBLISHED),
                   "the same with the baselines as published (the goal read at reset)" if n != 4 else
                   "DHER sees the live goal in both readings, so both verdicts rest on the same runs."),))
    for n in (1, 2, 4))


def _reading_name(unit: str, view: str) -> str:
    return f"{unit} unit, {view}"


def unit_finding(verdicts: dict[tuple[str, str], str], missing: list) -> str:
    """In plain words, which unit's readings show the paper's 3b ((unit, view) -> the picture tests' verdict)."""
    each = " ".join(f"{_reading_name(u, view)}: {v}." for (u, view), v in verdicts.items())
    if "no data" in verdicts.values():
        return (f"**Not decided yet**: the cells it needs lack complete runs ({group_missing(missing)}). "
                f"`dherbench run arc --dry-run` says what is left. So far, per reading: {each}")
    fits = {unit: [view for (u, view), v in verdicts.items() if u == unit and v == "supported"]
            for unit in ("angle", "arc")}
    fails = {unit: all(v == "contradicted" for (u, _), v in verdicts.items() if u == unit) for unit in ("angle", "arc")}
    if fits["arc"] and not fits["angle"]:
        headline = (f"**The arc unit.** Only with the goal at 11 mm per step ({' and '.join(fits['arc'])}) do the "
                    "baselines fail while DHER learns and beats them, as in the paper's 3b; at the companion's "
                    "1.1 mm per step they do not.")
    elif fits["angle"] and not fits["arc"]:
        headline = ("**The angle unit.** Only at the companion's 1.1 mm per step "
                    f"({' and '.join(fits['angle'])}) does the data show the paper's 3b.")
    elif fits["angle"] and fits["arc"]:
        headline = "**Either.** Both units show the paper's 3b in some goal view: the data cannot tell them apart."
    elif fails["angle"] and fails["arc"]:
        headline = ("**Neither.** In no unit and no goal view do the baselines fail while DHER beats them: the "
                    "paper's 3b is not what either speed gives on today's stack.")
    else:
        headline = ("**Not shown.** No reading shows the paper's 3b with intervals that decide it; more seeds may "
                    "change the answer.")
    return f"{headline} The picture tests' verdict per reading: {each}"


def _unique(results) -> list[TestResult]:
    """Each test once (claim 4's test is the same in both goal views: DHER always sees the live goal)."""
    seen: dict[str, TestResult] = {}
    for r in results:
        seen.setdefault(r.test.label, r)
    return list(seen.values())


def section(frame: pd.DataFrame, figures: dict[str, FigureData]) -> Section | None:
    """The speed-unit section: the goal-view table of the arc runs, the paper's 3b tested in four readings, and
    claims 1, 2 and 4 in the arc reading."""
    if ARC not in figures:
        return None
    readings: dict[tuple[str, str], list[TestResult]] = {}
    for figure_id, unit, _ in UNITS:
        for variant, view in VIEWS:
            readings[(unit, view)] = [evaluate_test(t, figures) for t in picture_tests(figure_id, variant)]
    # a reading is decided against the paper's 3b by one contradicted test, as a claim is; else it waits for data
    verdicts = {key: combine(results) if "contradicted" in [r.verdict for r in results] or
                not any(r.missing for r in results) else "no data" for key, results in readings.items()}
    missing = [m for results in readings.values() for r in results for m in r.missing]
    claims = evaluate_claims(figures, ARC_CLAIMS)
    finding = unit_finding(verdicts, missing)
    claim_header = ["| test | metric | estimate [95% CI] | P(improvement) [95% CI] | seeds | result | notes |",
                    "|---|---|---|---|---|---|---|"]
    return Section("Why Figure 3b may have moved its goal faster: the speed unit", finding, question=QUESTION, lines=(
        "The companion code advances Dy-Circling's goal by v radians per step (`speed_unit=angle`, the default), "
        "which on the 0.1 m circle is 1.1 mm per step at v = 0.011, a ninth of the 10 mm tolerance: every method "
        "reaches the goal there (Figure 3b's section). The paper says \"the velocity we use is v = 0.011\" for all "
        "its tasks and publishes no Dy-Circling training script, so its 3b may have moved the goal 11 mm per step, "
        "as on Dy-Reaching. The arc grid runs that reading (`--env speed_unit=arc`): DDPG and DDPG+HER live and as "
        "published, beside DHER. The paper's 3b shows both baselines failing while DHER learns; each reading below "
        f"is tested for that picture (each baseline's final success below {WORKS}, DHER's above it, and DHER above "
        "each baseline).",
        "",
        f"{schedule_line(figures[ARC])} Final success per run as in Figure 3b's section; cells show the mean "
        "[95% CI] (complete seeds).",
        "",
        *goal_view_table(figures, (ARC,), HYPOTHESIS_BASELINES),
        "",
        "| reading | the paper's 3b: baselines fail, DHER learns and beats them |", "|---|---|",
        *[f"| {_reading_name(unit, view)} ({detail}) | {bold(verdicts[(unit, view)])} |"
          for _, unit, detail in UNITS for _, view in VIEWS],
        "",
        *HYPOTHESIS_HEADER,
        *[format_hypothesis_test(r) for results in readings.values() for r in results],
        "",
        f"What the data say about the unit of the paper's 3b: {finding}",
        "",
        "Claims 1, 2 and 4 asked of Dy-Circling in the arc reading (the verdicts table above reads them in the "
        "companion's unit):",
        "",
        "| claim | live goal | as published |", "|---|---|---|",
        *[f"| {c.claim.number}. {c.claim.text} | {c.reading_summary(LIKE_FOR_LIKE, bold)} | "
          f"{c.reading_summary(AS_PUBLISHED, bold)} |" for c in claims],
        "",
        *claim_header,
        *[format_test(r) for r in _unique(r for c in claims for r in (*c.tests, *c.alternatives[AS_PUBLISHED][1]))],
        "",
    ))
