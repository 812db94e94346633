"""The store stays readable whatever one folder holds, on read-only storage too, and its files follow the umask."""

import errno
import json
import os
import shutil
import stat
import tempfile
from pathlib import Path

import pytest
from typer.testing import CliRunner

from dherbench.cli import app
from dherbench.experiment import store
from dherbench.experiment.config import RunConfig
from dherbench.experiment.runner import run_one
from dherbench.experiment.train import stored_config

COMMITTED = Path(__file__).resolve().parents[1] / "results" / "runs"


@pytest.fixture()
def results(tmp_path):
    """A results folder with one committed (finished) run copied in: its committed files only (not a model that
    training left in this checkout)."""
    run = sorted(p for p in COMMITTED.iterdir() if (p / store.METRICS).exists())[0]
    (tmp_path / "runs" / run.name).mkdir(parents=True)
    for name in (store.CONFIG, store.METRICS):
        shutil.copy2(run / name, tmp_path / "runs" / run.name / name)
    return tmp_path, run.name


BAD_CONFIGS = {
    "corrupt000001": "{not json",
    "empty0000001": "",
    "alist0000001": "[1, 2]",
    "wrongtype001": json.dumps({"task": 5, "method": "her"}),
    "badfields001": json.dumps({"task": "dy-reaching", "method": "her", "colour": "red"}),
    "othername001": json.dumps({"task": "dy-reaching", "method": "her"}),
}


def test_status_names_each_unreadable_folder_and_lists_the_rest(results):
    root, good = results
    for name, text in BAD_CONFIGS.items():
        (root / "runs" / name).mkdir()
        (root / "runs" / name / store.CONFIG).write_text(text)
    result = CliRunner().invoke(app, ["status", "--results", str(root)])
    assert result.exit_code == 0, result.output
    assert "Traceback" not in result.output
    assert good in result.output and "1 done" in result.output
    for name in BAD_CONFIGS:
        assert f"unreadable {root / 'runs' / name}:" in result.output
    assert f"{len(BAD_CONFIGS)} unreadable" in result.output
    as_json = json.loads(CliRunner().invoke(app, ["status", "--results", str(root), "--json"]).output)
    assert [r["run_id"] for r in as_json["runs"]] == [good] and len(as_json["unreadable"]) == len(BAD_CONFIGS)


def test_status_survives_an_unreadable_failed_json(results):
    root, good = results
    config = RunConfig("dy-reaching", "her", epochs=3).resolved()
    folder = store.run_dir(root, config.run_id)
    store.write_json(folder / store.CONFIG, stored_config(config.resolved(), config.resolved().effective()))
    (folder / store.FAILED).write_text("{truncated")
    result = CliRunner().invoke(app, ["status", "--results", str(root)])
    assert result.exit_code == 0 and "Traceback" not in result.output, result.output
    assert f"{config.run_id} corrupt: unreadable run folder" in result.output


def test_status_on_read_only_storage_opens_nothing_for_writing(results, monkeypatch):
    """Root ignores file modes, so read-only storage is simulated: every write-mode open under it fails (EROFS)."""
    root, good = results
    (root / "runs" / good / "run.lock").write_text("")  # a run trained here once
    real_open = os.open
    writes = os.O_WRONLY | os.O_RDWR | os.O_CREAT | os.O_TRUNC | os.O_APPEND

    def read_only_open(path, flags, *args, **kwargs):
        if flags & writes and str(path).startswith(str(root)):
            raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(path))
        return real_open(path, flags, *args, **kwargs)

    monkeypatch.setattr(os, "open", read_only_open)
    result = CliRunner().invoke(app, ["status", "--results", str(root)])
    assert result.exit_code == 0, result.output
    assert "1 done" in result.output, result.output  # not "running" (a lock it could not open) nor a traceback
    assert good in result.output


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o002, 0o664), (0o077, 0o600)])
def test_stored_files_follow_the_umask(tmp_path, umask, mode):
    old = os.umask(umask)
    try:
        store.write_json(tmp_path / store.CONFIG, {"a": 1})
        store.write_metrics(tmp_path / store.METRICS, [{"epoch": 0, "wall_s": 1.0}])
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / store.CONFIG).stat().st_mode) == mode
    assert stat.S_IMODE((tmp_path / store.METRICS).stat().st_mode) == mode


def test_training_leaves_no_sb3_folder_in_the_temporary_directory(tmp_path, monkeypatch):
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    config = RunConfig("dy-snake", "her", epochs=1, episodes_per_epoch=2, test_episodes=1).resolved()
    assert run_one(config.to_dict(), str(tmp_path / "r"))["status"] == "done"
    assert list(scratch.glob("SB3-*")) == []  # (torch may keep its compile cache there: not per run)
