"""REPORT.md: per figure a table of scores, and a verdict on each of the paper's claims.

Scores per complete run (runs still training are counted, not scored):
- final success: mean test success over the last 10% of the run's epochs (at
  least its last epoch);
- AUC: area under the test-success curve over the evaluated epochs divided by
  their span (trapezoid rule), in [0, 1]; "early AUC" is the same over the first
  20% of the evaluated points;
- success at x: the value at the evaluated point nearest x (e.g. epoch 5).

Each claim is a list of tests. A test is a statistic (a mean over seeds, or a
difference of means; pooled over tasks where a claim speaks of several) with
its 95% bootstrap CI, and the region the claim asserts (> 0, < threshold,
within a margin). A test is *supported* when the whole CI lies inside that
region, *contradicted* when the whole CI lies outside it, *inconclusive*
otherwise; it has no data when a cell it needs has fewer than 2 complete seeds.
A claim is contradicted if any test is, supported if every test is, and
inconclusive otherwise ("no data: ..." when tests lack data).
"""

from __future__ import annotations

import datetime
import importlib.metadata
import math
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from ..experiment import store
from ..baselines.methods import METHODS
from . import stats
from .figures import FIGURES, FINAL_FRACTION, FigureData, figure_data, make_figures
from .load import load

EARLY_FRACTION = 0.2  # "early", "at the beginning": the first 20% of training (800 episodes on Dy-Snake's 4,000)
WORKS = 0.5  # "works well" / "a good result": mean success >= 0.5; "fails", "does not work well": below
ZERO = 0.05  # "stays at 0": mean success over training below 0.05 (1 test episode in 20)
CLOSE = 0.1  # "close", "approaches", "no benefit": a difference within 0.1
MIN_SEEDS = 2
PACKAGES = ("dherbench", "torch", "stable-baselines3", "gymnasium", "gymnasium-robotics", "mujoco", "numpy")
METRIC_NAMES = {"final": "final success", "auc": "AUC", "early": "early AUC (first 20% of training)"}


@dataclass(frozen=True)
class Test:
    """One checkable part of a claim; ``a`` and ``b`` are (figure id, method) cells, one per task."""

    label: str
    kind: str  # greater (a - b > 0), below / above (a or a - b against threshold), close (|a - b| < threshold)
    metric: str | float  # "final", "auc", "early", or an x value (success at that epoch / episode)
    a: tuple[tuple[str, str], ...]
    b: tuple[tuple[str, str], ...] = ()
    threshold: float = 0.0
    note: str = ""


@dataclass(frozen=True)
class Claim:
    number: int
    text: str
    tests: tuple[Test, ...]
    reading: str  # how the claim was turned into tests


def _d(method: str) -> str:
    return METHODS[method].legend("ddpg")


def _q(method: str) -> str:
    return METHODS[method].legend("dqn")


def _cells(figures, method):
    return tuple((f, method) for f in figures)


ROBOT = ("3a", "3b", "3c")
CLAIMS: tuple[Claim, ...] = (
    Claim(1, "Fig. 3: DHER outperforms all baselines on the three robotic tasks; the baselines do not catch up "
             "after thousands of iterations.",
          tuple(Test(f"{f}: DHER > {_d(b)}", "greater", "final", ((f, "dher"),), ((f, b),))
                for f in ROBOT for b in ("plain", "her", "dense", "dense2")),
          "final success of DHER above each baseline's, on each of the three tasks (12 tests; "
          "final success because the claim is about where training ends)."),
    Claim(2, "Vanilla DDPG is slightly better than DDPG+HER on these tasks.",
          (Test("3a-3c pooled: DDPG > DDPG+HER", "greater", "final", _cells(ROBOT, "plain"), _cells(ROBOT, "her")),),
          "final success of DDPG minus DDPG+HER, averaged over the three tasks (seeds resampled within each task)."),
    Claim(3, "Dense and dense-2 rewards do not work well.",
          tuple(Test(f"{f}: {_d(m)} < {WORKS}", "below", "final", ((f, m),), threshold=WORKS)
                for f in ROBOT for m in ("dense", "dense2")),
          f"final success of DDPG (dense) and DDPG (dense-2) below {WORKS} (\"works well\": at least half the test "
          "episodes succeed) on each robotic task."),
    Claim(4, "DHER learns faster on Dy-Reaching and Dy-Circling than on Dy-Pushing.",
          (Test("AUC DHER: 3a > 3c", "greater", "auc", (("3a", "dher"),), (("3c", "dher"),)),
           Test("AUC DHER: 3b > 3c", "greater", "auc", (("3b", "dher"),), (("3c", "dher"),))),
          "\"learns faster\": a larger area under the success curve (same schedule on both sides)."),
    Claim(5, "v = 0.001: DHER reaches a good result around epoch 5, about 15% better than at v = 0.011.",
          (Test(f"fig 4: DHER success at epoch 5 > {WORKS}", "above", 5.0, (("4", "dher"),), threshold=WORKS),
           Test("final DHER: v=0.001 (fig 4) > v=0.011 (fig 3a)", "greater", "final", (("4", "dher"),),
                (("3a", "dher"),), note="paper: about +0.15")),
          f"success at epoch 5 above {WORKS} (\"a good result\"), and final success at 0.001 above that at 0.011 "
          "(the direction is tested; the size is shown against the paper's +0.15)."),
    Claim(6, "v = 0.016: DHER is worse than at 0.011; DDPG and DDPG+HER stay at 0.",
          (Test("final DHER: v=0.011 (fig 3a) > v=0.016 (fig 5)", "greater", "final", (("3a", "dher"),),
                (("5", "dher"),)),
           Test(f"fig 5: DDPG AUC < {ZERO}", "below", "auc", (("5", "plain"),), threshold=ZERO),
           Test(f"fig 5: DDPG+HER AUC < {ZERO}", "below", "auc", (("5", "her"),), threshold=ZERO)),
          f"final success of DHER lower at 0.016 than at 0.011; \"stay at 0\": mean success over the whole "
          f"training (AUC) below {ZERO}."),
    Claim(7, "Dy-Snake: DHER best; DQN better than DQN+HER; HER fails; DQN approaches DHER around 800 episodes; "
             "dense rewards help early but not in the long run.",
          tuple(Test(f"AUC: DHER > {_q(b)}", "greater", "auc", (("6", "dher"),), (("6", b),))
                for b in ("plain", "her", "dense", "dense2")) + (
              Test("final: DQN > DQN+HER", "greater", "final", (("6", "plain"),), (("6", "her"),)),
              Test(f"final: DQN+HER < {WORKS}", "below", "final", (("6", "her"),), threshold=WORKS),
              Test(f"success at 800 episodes: |DHER - DQN| < {CLOSE}", "close", 800.0, (("6", "dher"),),
                   (("6", "plain"),), threshold=CLOSE),
              Test("early AUC: DQN (dense) > DQN", "greater", "early", (("6", "dense"),), (("6", "plain"),)),
              Test("early AUC: DQN (dense-2) > DQN", "greater", "early", (("6", "dense2"),), (("6", "plain"),)),
              Test(f"final: DQN (dense) - DQN < {CLOSE}", "below", "final", (("6", "dense"),), (("6", "plain"),),
                   threshold=CLOSE),
              Test(f"final: DQN (dense-2) - DQN < {CLOSE}", "below", "final", (("6", "dense2"),), (("6", "plain"),),
                   threshold=CLOSE)),
          f"\"best\": the largest AUC (the paper itself says DQN catches up late, so the whole curve is meant); "
          f"\"fails\": final success below {WORKS}; \"approaches\": success within {CLOSE} at 800 episodes; "
          f"\"help early\": larger AUC over the first {EARLY_FRACTION:.0%} of training; \"not in the long run\": "
          f"final success no more than {CLOSE} above DQN's."),
    Claim(8, "Dy-Snake: HER+ and DHER both beat DQN early; DHER slightly better than HER+.",
          (Test("early AUC: HER+ > DQN", "greater", "early", (("7", "herplus"),), (("7", "plain"),)),
           Test("early AUC: DHER > DQN", "greater", "early", (("7", "dher"),), (("7", "plain"),)),
           Test("AUC: DHER > HER+", "greater", "auc", (("7", "dher"),), (("7", "herplus"),))),
          f"\"early\": AUC over the first {EARLY_FRACTION:.0%} of training; \"slightly better\": a larger AUC "
          "(the paper speaks of efficiency)."),
)


@dataclass
class TestResult:
    test: Test
    verdict: str  # supported, contradicted, inconclusive, no data
    estimate: stats.Estimate | None = None
    poi: stats.Estimate | None = None
    missing: list[tuple[str, str, str]] = field(default_factory=list)  # (figure id, legend, why)
    warnings: list[str] = field(default_factory=list)


@dataclass
class ClaimResult:
    claim: Claim
    verdict: str
    tests: list[TestResult]

    @property
    def headline(self) -> str:
        if self.verdict == "inconclusive":
            missing = [m for t in self.tests for m in t.missing]
            if missing:
                return f"inconclusive (no data: {_group_missing(missing)})"
        return self.verdict


def _group_missing(missing: list[tuple[str, str, str]]) -> str:
    """[(fig, legend, why)] -> 'fewer than 2 complete seeds in fig 3a (DDPG, DHER), fig 6 (DQN)'."""
    groups: dict[str, dict[str, list[str]]] = {}
    for figure_id, legend, why in missing:
        names = groups.setdefault(why, {}).setdefault(figure_id, [])
        if legend not in names:
            names.append(legend)
    return "; ".join(f"{why} in " + ", ".join(f"fig {f} ({', '.join(names)})" for f, names in figs.items())
                     for why, figs in groups.items())


def _run_scores(x: np.ndarray, y: np.ndarray, metric) -> float:
    keep = ~np.isnan(y)
    x, y = x[keep], y[keep]
    if metric == "final":
        return stats.final_score(y, FINAL_FRACTION)
    if metric == "auc":
        return stats.normalised_auc(x, y)
    if metric == "early":
        k = max(2, math.ceil(EARLY_FRACTION * len(y)))
        return stats.normalised_auc(x[:k], y[:k])
    target = float(metric)
    if len(x) == 0 or target > x[-1] + 1e-9:
        return math.nan
    return float(y[int(np.argmin(np.abs(x - target)))])


def cell_scores(data: FigureData, method: str, metric) -> np.ndarray:
    """Per complete run of ``method`` in a figure: its score (NaN where the metric does not reach)."""
    for m in data.methods:
        if m.method == method:
            return np.array([_run_scores(m.x, m.matrix[i], metric) for i, c in enumerate(m.complete) if c])
    return np.zeros(0)


def _legend(data: FigureData, method: str) -> str:
    return next((m.legend for m in data.methods if m.method == method), method)


def evaluate_test(test: Test, figures: dict[str, FigureData]) -> TestResult:
    missing, warnings, samples = [], [], []
    schedules = set()
    for side in (test.a, test.b):
        row = []
        for figure_id, method in side:
            data = figures[figure_id]
            scores = cell_scores(data, method, test.metric)
            valid = scores[~np.isnan(scores)]
            if len(valid) < MIN_SEEDS:
                why = f"fewer than {MIN_SEEDS} complete seeds"
                if len(scores) and not len(valid):
                    why = f"runs end before x = {test.metric:g}"
                missing.append((figure_id, _legend(data, method), why))
            row.append(valid)
            if data.selection is not None and data.selection.schedule is not None:
                schedules.add(data.selection.schedule)
        samples.append(row)
    if missing:
        return TestResult(test, "no data", missing=missing)
    if len(schedules) > 1 and test.metric != "final":
        warnings.append("the compared cells were trained on different schedules")
    a, b = samples
    if b:
        estimate = stats.pooled_difference(list(zip(a, b)))
        poi = stats.probability_of_improvement(list(zip(a, b)))
    else:
        estimate, poi = stats.pooled_mean(a), None
    lo, hi = estimate.low, estimate.high
    t = test.threshold
    if test.kind == "greater":
        verdict = "supported" if lo > 0 else "contradicted" if hi < 0 else "inconclusive"
    elif test.kind == "below":
        verdict = "supported" if hi < t else "contradicted" if lo > t else "inconclusive"
    elif test.kind == "above":
        verdict = "supported" if lo > t else "contradicted" if hi < t else "inconclusive"
    elif test.kind == "close":
        verdict = "supported" if (-t < lo and hi < t) else "contradicted" if (lo > t or hi < -t) else "inconclusive"
    else:
        raise ValueError(f"unknown test kind {test.kind!r}")
    return TestResult(test, verdict, estimate, poi, warnings=warnings)


def combine(results: list[TestResult]) -> str:
    verdicts = [r.verdict for r in results]
    if "contradicted" in verdicts:
        return "contradicted"
    if verdicts and all(v == "supported" for v in verdicts):
        return "supported"
    return "inconclusive"


def evaluate_claims(figures: dict[str, FigureData]) -> list[ClaimResult]:
    results = []
    for claim in CLAIMS:
        tests = [evaluate_test(t, figures) for t in claim.tests]
        results.append(ClaimResult(claim, combine(tests), tests))
    return results


def versions() -> dict[str, str]:
    found = {}
    for name in PACKAGES:
        if name == "dherbench":  # the code that runs, also from a checkout on PYTHONPATH
            from .. import __version__

            found[name] = __version__
            continue
        try:
            found[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            found[name] = "not installed"
    return found


def git_commit() -> str:
    root = Path(__file__).resolve().parents[2]
    if not (root / "pyproject.toml").is_file():  # an installed package: any repository around it is not ours
        return "unknown (an installed package, not a checkout)"
    try:
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=10)
        if sha.returncode != 0:
            return "unknown (not a git checkout)"
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", "dherbench", "sweeps",
                                "pyproject.toml"], cwd=root, capture_output=True, text=True, timeout=10)
        note = " (with uncommitted changes to the code)" if dirty.stdout.strip() else ""
        return sha.stdout.strip() + note
    except (OSError, subprocess.SubprocessError):
        return "unknown (git not available)"


def _figure_table(data: FigureData) -> list[str]:
    lines = ["| method | seeds (complete / expected) | final success | final success IQM | AUC |",
             "|---|---|---|---|---|"]
    for m in data.methods:
        finals = cell_scores(data, m.method, "final")
        aucs = cell_scores(data, m.method, "auc")
        seeds = f"{sum(m.complete)} / {len(m.expected) if m.expected else '-'}"
        if m.in_progress:
            seeds += f" (+{m.in_progress} in progress)"
        lines.append(f"| {m.legend} | {seeds} | {stats.mean(finals).format()} | {stats.iqm(finals).format()} | "
                     f"{stats.mean(aucs).format()} |")
    return lines


def _schedule_line(data: FigureData) -> str:
    if data.selection is None or data.selection.schedule is None:
        return "No stored runs."
    import json

    d = json.loads(data.selection.schedule)
    text = (f"Runs: {d.get('algo')}, {d.get('epochs')} epochs of {d.get('episodes_per_epoch')} training episodes, "
            f"{d.get('test_episodes')} test episodes after each epoch")
    if d.get("hyperparameters"):
        text += f", hyperparameters {d['hyperparameters']}"
    if d.get("env_kwargs"):
        text += f", task parameters {d['env_kwargs']}"
    return text + "."


def _format_test(r: TestResult) -> str:
    metric = METRIC_NAMES.get(r.test.metric, None) if isinstance(r.test.metric, str) else \
        f"success at x = {r.test.metric:g}"
    if r.estimate is None:
        estimate, poi, seeds = "-", "-", "-"
    else:
        estimate = r.estimate.format(3)
        poi = r.poi.format(2) if r.poi is not None else "-"
        seeds = ", ".join(str(n) for n in r.estimate.n)
    missing = [f"no data: {_group_missing(r.missing)}"] if r.missing else []
    comment = "; ".join(missing + r.warnings + ([r.test.note] if r.test.note else []))
    return f"| {r.test.label} | {metric} | {estimate} | {poi} | {seeds} | **{r.verdict}** | {comment} |"


@dataclass
class ReportResult:
    path: Path
    claims: list[ClaimResult]
    figures: list


def write_report(results_dir: str | Path, fmt: str = "png") -> ReportResult:
    """Draw every figure and write ``<results>/REPORT.md``; returns the verdicts too."""
    results_dir = Path(results_dir)
    frame = load(results_dir)
    drawn = make_figures(results_dir, fmt=fmt, frame=frame)
    figures = {fid: figure_data(frame, spec) for fid, spec in FIGURES.items() if spec.task is not None}
    claims = evaluate_claims(figures)
    text = render_markdown(results_dir, frame, figures, claims, drawn, fmt)
    path = results_dir / "REPORT.md"
    store.atomic_write(path, lambda tmp: tmp.write_text(text))
    return ReportResult(path, claims, drawn)


def render_markdown(results_dir: Path, frame: pd.DataFrame, figures: dict[str, FigureData], claims, drawn,
                    fmt: str) -> str:
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    n_runs = frame["run_id"].nunique() if not frame.empty else 0
    n_complete = frame.drop_duplicates("run_id")["complete"].astype(bool).sum() if not frame.empty else 0
    out = [
        "# DHER reproduction report",
        "",
        f"Generated {now} from `{results_dir}` ({n_runs} runs with metrics, {n_complete} complete) by "
        f"`dherbench report`, commit `{git_commit()}`.",
        "",
        "| package | version |", "|---|---|",
        *[f"| {k} | {v} |" for k, v in versions().items()],
        "",
        "## How the numbers are made",
        "",
        f"- **Final success**: per run, the mean test success rate over the last {FINAL_FRACTION:.0%} of its epochs "
        "(at least the last epoch); test success is the fraction of deterministic test episodes in which the goal "
        "was reached at some step (the companion code's count).",
        "- **AUC**: per run, the area under its test-success curve over the evaluated epochs divided by their span "
        "(trapezoid rule), so it lies in [0, 1]; 1 is success from the first evaluation on. **Early AUC**: the same "
        f"over the first {EARLY_FRACTION:.0%} of the evaluations.",
        f"- **Intervals**: 95% percentile bootstrap over seeds ({stats.N_RESAMPLES} resamples, fixed seed), each "
        "method and task resampled on its own; a statistic pooled over tasks is the mean over tasks of the per-task "
        "means (rliable's stratified bootstrap). **IQM** (25%-trimmed mean over runs) and **P(improvement)** "
        "(probability that a run of the first method scores above a run of the second, ties counted half) follow "
        "rliable's definitions, computed with scipy.",
        f"- Only **complete** runs are scored; runs in progress are counted in the seed column and drawn in the "
        f"figures. A cell with fewer than {MIN_SEEDS} complete seeds gives no interval.",
        "- **Verdict rule**: each claim is split into tests; a test asserts a region for a statistic (a difference "
        "> 0, a value below or above a threshold, a difference within a margin). *Supported*: the whole 95% CI lies "
        "inside the region; *contradicted*: the whole CI lies outside it; *inconclusive*: the CI straddles its "
        "border. A claim is contradicted if any of its tests is, supported if all are, inconclusive otherwise "
        "(\"no data\" when a cell it needs lacks complete seeds). Thresholds for the paper's words: \"works well\" / "
        f"\"a good result\" = success >= {WORKS}; \"fails\" = below {WORKS}; \"stays at 0\" = mean success over "
        f"training < {ZERO}; \"close\" / \"no benefit\" = a difference within {CLOSE}.",
        "- **Read verdicts with their seeds and schedule.** A percentile bootstrap over 2 or 3 seeds gives "
        "intervals that are far too narrow, and a schedule shorter than the paper's answers a different question; "
        "each figure's section states both. Treat verdicts from fewer than 5 seeds or a reduced schedule as "
        "preliminary.",
        "",
        "## Verdicts",
        "",
        "| claim | verdict |", "|---|---|",
        *[f"| {c.claim.number}. {c.claim.text} | **{c.headline}** |" for c in claims],
        "",
    ]
    drawn_by_id = {d.id: d for d in drawn}
    for fid, spec in FIGURES.items():
        result = drawn_by_id.get(fid)
        state = "" if result is None else " (no data)" if result.empty else " (partial)" if result.partial else ""
        out += [f"## {spec.title}{state}", ""]
        if result is not None:
            out += [f"![{spec.title}](figures/{result.path.name})", ""]
        if spec.task is None:
            out += ["Final success per method, task and velocity over every stored run (complete runs only).", ""]
        else:
            data = figures[fid]
            out += [_schedule_line(data), "", *_figure_table(data), ""]
        if result is not None and (result.missing or result.notes):
            out += ["Missing or left out:", "", *[f"- {line}" for line in result.missing + result.notes], ""]
    out += ["## The claims, test by test", ""]
    for c in claims:
        out += [
            f"### Claim {c.claim.number}: {c.claim.text}",
            "",
            f"**Verdict: {c.headline}.** Reading: {c.claim.reading}",
            "",
            "| test | metric | estimate [95% CI] | P(improvement) [95% CI] | seeds | result | notes |",
            "|---|---|---|---|---|---|---|",
            *[_format_test(r) for r in c.tests],
            "",
        ]
    skipped = frame.attrs.get("skipped", [])
    out += ["## Data problems", ""]
    out += [f"- skipped unreadable run: {line}" for line in skipped] or ["None: every stored run could be read."]
    out.append("")
    return "\n".join(out)


__all__ = ["CLAIMS", "Claim", "ClaimResult", "Test", "TestResult", "evaluate_claims", "write_report", "versions",
           "git_commit"]
