"""A committed run resumed from its own checkpoint after epoch N and trained to the end by today's code.

The same bits as the stored run, late in the run, at the cost of its last epochs
only: the checkpoint (a copy of the run's ``checkpoint.pkl`` after epoch N, kept
while it trained, or left by ``dherbench train ... --stop-after N+1``) goes into a
scratch results folder, the run is rebuilt from its config.json under its own id
(``RunConfig.reproducing``) and ``train`` resumes it, writing a checkpoint after
every epoch as any run does. Every metrics row is then compared with the stored
run's, timing columns aside, as ``dherbench verify`` compares them
(``verify.load``, ``verify.Verdict``). Nothing under ``--results`` is written.

    MUJOCO_GL=egl python benchmarks/resume_check.py CHECKPOINTS EPOCH [--results results]

CHECKPOINTS holds config.json and epochN.pkl.
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
from pathlib import Path

from dherbench.experiment import store, verify
from dherbench.experiment.train import train


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoints", type=Path)
    parser.add_argument("epoch", type=int, help="the checkpoint's epoch (training resumes at the next)")
    parser.add_argument("--results", type=Path, default=Path("results"))
    args = parser.parse_args()
    run_id = json.loads((args.checkpoints / store.CONFIG).read_text())["run_id"]
    target = verify.load(args.results / "runs" / run_id)  # as `dherbench verify` reads and checks it
    config = verify.request(target)
    with tempfile.TemporaryDirectory() as tmp:
        folder = store.run_dir(tmp, config.run_id)
        folder.mkdir(parents=True, exist_ok=True)
        shutil.copy(args.checkpoints / f"epoch{args.epoch}.pkl", folder / store.CHECKPOINT)
        rows = train(config, out=tmp)
    differences, unstored = verify.compare(list(target.rows), rows)
    verdict = verify.Verdict(target, len(rows), tuple(differences), tuple(unstored))
    print(f"run {config.run_id}: resumed after epoch {args.epoch}, epochs {args.epoch + 1}-{rows[-1]['epoch']} "
          f"trained by today's code; all {len(rows)} rows against the stored ones: {verdict.result()}",
          *verdict.lines(), sep="\n  ")


if __name__ == "__main__":
    main()
