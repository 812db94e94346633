"""README's results block is generated from the runs, and the README in the repository carries the block its
committed runs give: one home for each number."""

import shutil
import subprocess
from pathlib import Path

import pytest
from stored_runs import rising, write_run
from typer.testing import CliRunner

from dherbench.analysis.claims import Test as ClaimTest
from dherbench.analysis.report import write_report
from dherbench.analysis.summary import END, START, check_readme, readme_summary, statistic, write_readme
from dherbench.analysis.why import snake_loss
from dherbench.cli import app

ROOT = Path(__file__).resolve().parents[1]


def _block(text: str) -> str:
    return text[text.index(START):text.index(END) + len(END)]


def test_the_block_replaces_only_what_lies_between_its_markers(tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text(f"# title\n\nbefore\n\n{START}\nold\n{END}\n\nafter\n")
    write_readme(readme, f"{START}\nnew\n{END}\n")
    assert readme.read_text() == f"# title\n\nbefore\n\n{START}\nnew\n{END}\n\nafter\n"
    plain = tmp_path / "PLAIN.md"
    plain.write_text("# no block\n")
    with pytest.raises(ValueError, match="has no results block"):
        check_readme(plain)
    assert plain.read_text() == "# no block\n"


def test_report_readme_writes_the_block_and_refuses_a_readme_without_one(tmp_path):
    results = tmp_path / "results"
    for seed in range(3):
        for method, top in (("her", 0.3), ("dher", 0.9)):
            write_run(results, "dy-pushing", method, seed, rising(top, 3, seed))
    readme = tmp_path / "README.md"
    readme.write_text(f"intro\n{START}\n{END}\nrest\n")
    done = CliRunner().invoke(app, ["report", "--results", str(results), "--readme", str(readme)])
    assert done.exit_code == 0, done.output
    text = readme.read_text()
    assert text.startswith("intro\n") and text.endswith(f"{END}\nrest\n")
    assert "From the 6 complete runs in `results/`, the verdicts rest on 3 complete seeds per cell; a verdict " \
        "from fewer than 5 is preliminary" in text
    assert f"(results/REPORT.md#why-dy-snakes-dqn-fails): {snake_loss.QUESTION} **No data yet.**" in text
    assert "| 4. DHER learns faster on Dy-Reaching and Dy-Circling than on Dy-Pushing. |" in text
    assert "](results/REPORT.md#why-dy-snakes-dqn-fails)" in text  # anchors as GitHub renders the headings
    assert "(results/figures/fig3a.png)" in text
    # Dy-Pushing's DDPG+HER learns in its first 10 epochs: claim 10 (no positive feedback early) is contradicted
    assert "Claims by verdict: *like for like*: contradicted 10; no data yet 1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12" in text
    assert "*as published*: contradicted 10; no data yet 1, 2, 3, 4, 5, 6, 9, 11" in text
    assert "*mixed*: contradicted 10; no data yet 1, 2, 3, 4, 5, 6, 9, 11" in text
    assert "| claim | like for like | as published | mixed | squared TD loss | why" in text
    assert "<br>Figure 3a (no data)" in text and "<br>Figure 3c (partial)" in text  # 3 of 5 seeds
    bare = tmp_path / "BARE.md"
    bare.write_text("no block here\n")
    refused = CliRunner().invoke(app, ["report", "--results", str(results), "--readme", str(bare)])
    assert refused.exit_code == 2 and "has no results block" in refused.output
    assert bare.read_text() == "no block here\n"


@pytest.mark.parametrize("test, said", [
    (ClaimTest("3a: DHER > DDPG", "greater", "final", (("3a", "dher"),), (("3a", "plain"),)),
     "final success, DHER - DDPG"),
    (ClaimTest("3a: DDPG (dense) < 0.5", "below", "final", (("3a", "dense"),), threshold=0.5),
     "final success"),
    (ClaimTest("final: DQN (dense) - DQN < 0.1", "below", "final", (("6", "dense"),), (("6", "plain"),),
               threshold=0.1), "final success, DQN (dense) - DQN"),
    (ClaimTest("success at 800 episodes: |DHER - DQN| < 0.1", "close", 800.0, (("6", "dher"),), (("6", "plain"),),
               threshold=0.1), "success at x = 800, DHER - DQN"),
    (ClaimTest("over 700-900 episodes: DHER - DQN within 0.1", "close", (700.0, 900.0), (("6", "dher"),),
               (("6", "plain"),), threshold=0.1), "mean success over x = 700 to 900, DHER - DQN"),
])
def test_the_why_column_says_what_the_estimate_measures(test, said):
    """A number in README's "why" column names its metric and whether it is a difference (a - b) or a value."""
    assert statistic(test) == said


def _committed_runs(into: Path) -> Path:
    """A copy of results/runs as committed (runs training in this checkout left out), so the test never writes
    into results/."""
    runs = ROOT / "results" / "runs"
    listed = subprocess.run(["git", "ls-files", "--", "results/runs"], cwd=ROOT, capture_output=True, text=True)
    folders = sorted({Path(p).parts[2] for p in listed.stdout.split()}) if listed.returncode == 0 and \
        listed.stdout.strip() else sorted(p.name for p in runs.iterdir())
    for name in folders:
        shutil.copytree(runs / name, into / "runs" / name,
                        ignore=lambda _, names: [n for n in names if n not in ("config.json", "metrics.parquet")])
    return into


def test_the_readme_block_is_what_the_committed_runs_give(tmp_path):
    """Fails when a run lands without `dherbench report --readme README.md`: the README and REPORT.md would
    disagree."""
    results = _committed_runs(tmp_path / "results")
    written = write_report(results)
    expected = readme_summary(written.claims, written.sections, written.complete_runs, "results",
                              {figure.id: figure.state for figure in written.figures})
    assert _block((ROOT / "README.md").read_text(encoding="utf-8")) == expected.rstrip("\n"), \
        "README's results block is stale: run `dherbench report --readme README.md`"
