"""Markdown pieces the report's sections share: a figure's score table, a schedule line, test rows."""

from __future__ import annotations

import json

from . import stats
from .figure_data import FigureData
from .scores import cell_scores
from .verdicts import TestResult, group_missing

METRIC_NAMES = {"final": "final success", "auc": "AUC", "early": "early AUC (first 20% of training)",
                "drop": "drop from the peak"}
DIGITS = 2  # every estimate and bound: at 3 seeds a bound's third decimal moves with the bootstrap's seed
# the header of a section's table of hypothesis tests (``format_hypothesis_test`` rows)
HYPOTHESIS_HEADER = ["| test | estimate [95% CI] | P(improvement) [95% CI] | seeds | result |", "|---|---|---|---|---|"]


def metric_name(metric) -> str:
    """A test's metric as its table says it."""
    if isinstance(metric, tuple):
        return f"mean success over x = {metric[0]:g} to {metric[1]:g}"
    return METRIC_NAMES.get(metric, metric) if isinstance(metric, str) else f"success at x = {metric:g}"


def iqm_cell(values) -> str:
    """The IQM with its interval, from ``stats.IQM_MIN_RUNS`` runs on ("-" below: it would be the mean)."""
    return stats.iqm(values).format(DIGITS) if len(values) >= stats.IQM_MIN_RUNS else "-"


def figure_table(data: FigureData) -> list[str]:
    lines = [f"| method | seeds (complete / expected) | final success | final success IQM (from {stats.IQM_MIN_RUNS} "
             "seeds) | AUC |", "|---|---|---|---|---|"]
    for m in data.methods:
        finals = cell_scores(data, m.method, "final", m.variant)
        aucs = cell_scores(data, m.method, "auc", m.variant)
        seeds = f"{sum(m.complete)} / {len(m.expected) if m.expected else '-'}"
        if m.in_progress:
            seeds += f" (+{m.in_progress} in progress)"
        lines.append(f"| {m.legend} | {seeds} | {stats.mean(finals).format(DIGITS)} | {iqm_cell(finals)} | "
                     f"{stats.mean(aucs).format(DIGITS)} |")
    return lines


def schedule_line(data: FigureData) -> str:
    if data.selection is None or data.selection.schedule is None:
        return "No stored runs."
    d = json.loads(data.selection.schedule)
    text = (f"Runs: {d.get('algo')}, {d.get('epochs')} epochs of {d.get('episodes_per_epoch')} training episodes, "
            f"{d.get('test_episodes')} test episodes after each epoch")
    if d.get("hyperparameters"):
        text += f", hyperparameters {d['hyperparameters']}"
    if d.get("env_kwargs"):
        text += f", task parameters {d['env_kwargs']}"
    return text + "."


def estimate_columns(r: TestResult) -> tuple[str, str, str]:
    """A test's estimate [CI], P(improvement) [CI] and seeds per sample, as table cells."""
    if r.estimate is None:
        return "-", "-", "-"
    poi = r.poi.format(DIGITS) if r.poi is not None else "-"
    return r.estimate.format(DIGITS), poi, ", ".join(str(n) for n in r.estimate.n)


def format_test(r: TestResult) -> str:
    metric = metric_name(r.test.metric)
    estimate, poi, seeds = estimate_columns(r)
    missing = [f"no data: {group_missing(r.missing)}"] if r.missing else []
    comment = "; ".join(missing + r.warnings + ([r.test.note] if r.test.note else []))
    return (f"| {table_cell(r.test.label)} | {metric} | {estimate} | {poi} | {seeds} | **{r.verdict}** "
            f"| {table_cell(comment)} |")


def table_cell(text: str) -> str:
    """Text for a markdown table cell: a "|" in it (as in |DHER - DQN|) would end the cell."""
    return text.replace("|", "\\|")


def bold(headline: str) -> str:
    return headline if headline == "-" else f"**{headline}**"


def format_hypothesis_test(r: TestResult) -> str:
    estimate, poi, seeds = estimate_columns(r)
    return f"| {table_cell(r.test.label)} | {estimate} | {poi} | {seeds} | **{r.verdict}** |"
