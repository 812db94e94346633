"""A committed run trained again from its first epoch by today's code: its bits and its cost, epoch by epoch.

What ``dherbench verify RUN --epochs 50`` checks (every metrics row against the
stored one, timing columns aside), plus what verify throws away: each epoch's
``cpu_s`` beside the stored run's, and copies of the checkpoint after chosen
epochs (``--keep 29,48 --keep-to DIR``: the ``epochN.pkl`` files and
config.json that ``bench_run_floor.py`` and ``resume_check.py`` read). The run
trains under its own id (``RunConfig.reproducing``) in a scratch folder;
nothing under ``--results`` is written. The stored run is read, and its
verdict worded, as ``dherbench verify`` does (``verify.load``, ``verify.Verdict``):
a run made on another CPU type trains all the same (its cost is real), and its
differences are reported as not expected to match.

    MUJOCO_GL=egl python benchmarks/retrain_run.py RUN_ID [--keep 29,48 --keep-to DIR] [--csv FILE]

The growth figure: ``cpu_s`` of the last 5 epochs
over the first 5, and each epoch over the first.
"""

from __future__ import annotations

import argparse
import csv
import os
import shutil
import tempfile
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MUJOCO_GL", "egl")

from dherbench.experiment import store, verify
from dherbench.experiment.train import train


def growth(cpu: list[float]) -> float:
    """cpu_s of the last 5 epochs over the first 5."""
    return sum(cpu[-5:]) / sum(cpu[:5])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_id")
    parser.add_argument("--results", type=Path, default=Path("results"))
    parser.add_argument("--keep", default="", help="epochs after which to copy the checkpoint, e.g. 29,48")
    parser.add_argument("--keep-to", type=Path, help="folder for the epochN.pkl copies and config.json")
    parser.add_argument("--csv", type=Path, help="write epoch, stored cpu_s, retrained cpu_s here")
    args = parser.parse_args()
    keep = {int(e) for e in args.keep.split(",") if e}
    if keep and args.keep_to is None:
        parser.error("--keep needs --keep-to")
    target = verify.load(args.results / "runs" / args.run_id)  # as `dherbench verify` reads and checks it
    config, stored = verify.request(target), target.rows
    if keep:
        args.keep_to.mkdir(parents=True, exist_ok=True)
        shutil.copy(target.folder / store.CONFIG, args.keep_to / store.CONFIG)
    with tempfile.TemporaryDirectory() as tmp:
        folder = store.run_dir(tmp, config.run_id)

        def keep_checkpoint(row: dict) -> None:
            print(f"epoch {row['epoch']}: {row['cpu_s']:.1f} CPU-s (stored {stored[row['epoch']]['cpu_s']:.1f})",
                  flush=True)
            if row["epoch"] in keep:
                shutil.copy(folder / store.CHECKPOINT, args.keep_to / f"epoch{row['epoch']}.pkl")

        rows = train(config, out=tmp, resume=False, on_epoch=keep_checkpoint)
    differences, unstored = verify.compare(list(stored), rows)
    verdict = verify.Verdict(target, len(rows), tuple(differences), tuple(unstored))
    ours, theirs = [r["cpu_s"] for r in rows], [r["cpu_s"] for r in stored]
    if args.csv:
        with args.csv.open("w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(["epoch", "stored_cpu_s", "retrained_cpu_s"])
            writer.writerows([r["epoch"], s, o] for r, s, o in zip(rows, theirs, ours))
    worst = max(ours) / ours[0]
    print(f"run {config.run_id} ({config.task} {config.method} seed {config.seed}), {len(rows)} epochs: "
          f"{verdict.result()}", *verdict.lines(), sep="\n  ")
    print(f"  CPU-min: retrained {sum(ours) / 60:.1f}, stored {sum(theirs) / 60:.1f}; last 5 / first 5 epochs: "
          f"retrained {growth(ours):.2f}, stored {growth(theirs):.2f}; slowest epoch / first: {worst:.2f}")


if __name__ == "__main__":
    main()
