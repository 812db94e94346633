"""Does a run's planned length leak into its training? A short run's first epochs against a long run's.

Two stored runs of one cell and seed that differ only in their epoch count (Figure 3c's 50-epoch run and
long.toml's 150-epoch run) must agree, bit for bit, over the epochs both have, on the CPU type that made
them. Where both were made on this CPU type by today's code, comparing the stored rows is the whole check
(``--epochs N`` compares the first N). Where the short run is older (another version, or no CPU type
recorded), a difference says nothing about the length: ``--retrain`` trains the short run's own recipe again
here for N epochs (``dherbench verify``'s retrain) and compares that with both stored runs, so the verdict
separates "the planned length leaks" (the retrain equals the short run, not the long one) from "the short run
is not reproducible here" (it equals the long one, not the short one).

    MUJOCO_GL=egl python benchmarks/prefix_check.py SHORT_ID LONG_ID [--epochs 50] [--retrain]

Exit status: 0 when the long run's first epochs equal the reference (the stored short run, or with
``--retrain`` the retrained one), 1 otherwise.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MUJOCO_GL", "egl")

from dherbench.experiment import verify


def _rows(rows: list[dict]) -> list[dict]:
    """Rows less their run id: the two runs' ids differ by their epoch count, which is the point."""
    return [{k: v for k, v in row.items() if k != "run_id"} for row in rows]


def _verdict(name: str, expected: list[dict], actual: list[dict]) -> bool:
    differences, _ = verify.compare(_rows(expected), _rows(actual))
    print(f"{name}: {'identical' if not differences else 'different'} over {len(actual)} epochs",
          *[f"  {d.text()}" for d in differences[:5]], sep="\n")
    return not differences


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("short_id")
    parser.add_argument("long_id")
    parser.add_argument("--results", type=Path, default=Path("results"))
    parser.add_argument("--epochs", type=int, default=50, help="epochs to compare, from the first")
    parser.add_argument("--retrain", action="store_true", help="train the short run's recipe again here and "
                        "compare it with both stored runs")
    args = parser.parse_args()
    short = verify.load(verify.find_folder(args.results, args.short_id))
    long_ = verify.load(verify.find_folder(args.results, args.long_id))
    n = min(args.epochs, short.epochs_stored, long_.epochs_stored)
    for target in (short, long_):
        print(f"{target.describe()}{'' if target.expected_identical else ' (' + ', '.join(target.notes(True)) + ')'}")
    long_rows = verify.stored_rows(long_, n)
    if not args.retrain:
        return 0 if _verdict("long run against the stored short run", verify.stored_rows(short, n), long_rows) else 1
    retrained = verify.retrain(short, n)
    as_short = _verdict("retrained short run against the stored short run", verify.stored_rows(short, n), retrained)
    as_long = _verdict("long run against the retrained short run", retrained, long_rows)
    print("the planned length does not leak" if as_long else
          "the planned length leaks: the long run differs from its own recipe at the short length" if as_short else
          "the long run differs from the retrained short run and the stored one")
    return 0 if as_long else 1


if __name__ == "__main__":
    sys.exit(main())
