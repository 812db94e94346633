"""README's Python examples run as they are written, so editing README cannot silently break them."""

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
BLOCKS = re.findall(r"^```python\n(.*?)^```$", README.read_text(encoding="utf-8"), flags=re.S | re.M)


def test_readme_shows_dher_in_your_own_code():
    """The examples exist: ours, and DHER in SB3 on a stock gymnasium-robotics task and on one of ours."""
    sb3 = [b for b in BLOCKS if "stable_baselines3" in b]
    assert any("DHERReplayBuffer" in b and "FetchReach" in b for b in sb3)
    assert any("sb3_replay" in b and "TASK_IDS" in b for b in sb3)


@pytest.mark.parametrize("code", BLOCKS, ids=[f"block{i}" for i in range(len(BLOCKS))])
def test_readme_python_block_runs(code, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # an example that writes files writes them here
    exec(compile(code, f"README.md python block", "exec"), {"__name__": "__readme__"})
