"""The Dy-Snake reference runs at the full budget (200 epochs x 20 episodes), one process per run.

    python benchmarks/snake_full_budget.py SEED METHOD[:ASSEMBLY] ...   # runs them in order, into results/

Each run is what ``dherbench train --task dy-snake --method METHOD --seed SEED
[--hp replay.assembly=ASSEMBLY] --results results`` makes; a separate process per
run so that each imports the code as it stands when it starts.
"""

from __future__ import annotations

import subprocess
import sys
import time

CHILD = """
import sys, time
from dherbench.experiment.runner import run_one
seed, method, assembly = int(sys.argv[1]), sys.argv[2], sys.argv[3]
hyper = {"replay.assembly": assembly} if assembly else {}
start = time.perf_counter()
result = run_one({"task": "dy-snake", "method": method, "seed": seed, "hyperparameters": hyper}, "results",
                 on_epoch=lambda row: print(row["epoch"], row["env_steps"], row["test_success_rate"],
                                            round(row["wall_s"], 2), flush=True))
print(result, f"{time.perf_counter() - start:.0f} s", flush=True)
"""

if __name__ == "__main__":
    seed = sys.argv[1]
    for item in sys.argv[2:]:
        method, _, assembly = item.partition(":")
        print(f"== {method} {assembly or '(default)'} seed {seed} at {time.strftime('%H:%M:%S')}", flush=True)
        subprocess.run([sys.executable, "-c", CHILD, seed, method, assembly], check=False)
