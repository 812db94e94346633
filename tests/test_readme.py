"""README's Python examples run as they are written, and docs/running.md lists every shipped grid, so neither
can silently go stale."""

import re
from pathlib import Path

import pytest

from dherbench.experiment.grid import available_grids

README = Path(__file__).resolve().parents[1] / "README.md"
RUNNING = README.parent / "docs" / "running.md"
BLOCKS = re.findall(r"^```python\n(.*?)^```$", README.read_text(encoding="utf-8"), flags=re.S | re.M)


def test_readme_shows_dher_in_your_own_code():
    """The examples exist: ours, and DHER in SB3 on a stock gymnasium-robotics task and on one of ours."""
    sb3 = [b for b in BLOCKS if "stable_baselines3" in b]
    assert any("DHERReplayBuffer" in b and "FetchReach" in b for b in sb3)
    assert any("sb3_replay" in b and "TASK_IDS" in b for b in sb3)


@pytest.mark.parametrize("code", BLOCKS, ids=[f"block{i}" for i in range(len(BLOCKS))])
def test_readme_python_block_runs(code, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # an example that writes files writes them here
    exec(compile(code, "README.md python block", "exec"), {"__name__": "__readme__"})


def test_running_md_lists_every_shipped_grid():
    """docs/running.md's table of grids names every grid in dherbench/sweeps/ and no other: a new grid file that
    is not described there fails here."""
    text = RUNNING.read_text(encoding="utf-8")
    table = text[text.index("| grid | what it runs |"):].split("\n\n", 1)[0]
    listed = re.findall(r"^\| `([\w-]+)` \|", table, flags=re.M)
    assert sorted(listed) == available_grids(), "list each grid in docs/running.md's table, with its description"


def test_ci_runs_the_readmes_test_command():
    """`.ci/run` runs the README's test command as written (lint included): what a new user pastes is what CI
    checks."""
    text = README.read_text(encoding="utf-8")
    command = re.search(r"^# install, then lint and run the tests\n(.+)$", text, flags=re.M).group(1)
    assert command in (README.parent / ".ci" / "run").read_text(encoding="utf-8")
