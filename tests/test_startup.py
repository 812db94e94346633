"""What a training process need not import: the compiler front end, scipy.spatial (benchmarks/bench_startup.py)."""

import subprocess
import sys

SKIPPED = ("torch._dynamo", "scipy.spatial")


def test_a_dher_run_starts_trains_checkpoints_and_resumes_without_the_imports_it_does_not_need(tmp_path):
    """``seam.torch_optim`` keeps the optimisers' set-up from importing torch._dynamo (~1.4 CPU-s); DHER's
    training never calls ``find_matches``, the one user of scipy.spatial (~0.6 s)."""
    config = "RunConfig('dy-reaching', 'dher', epochs=2, episodes_per_epoch=2, test_episodes=1)"
    code = ("import sys; from dherbench.experiment.config import RunConfig; "
            "from dherbench.experiment.train import train; "
            f"train({config}, out={str(tmp_path)!r}, stop_after=1); "  # builds, trains an epoch, checkpoints
            f"train({config}, out={str(tmp_path)!r}); "  # resumes from the checkpoint (load_state_dict), finishes
            f"print([name for name in {SKIPPED!r} if name in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip().splitlines()[-1] == "[]"


def test_find_matches_still_finds_matches_with_its_lazy_import():
    import numpy as np

    from dherbench.baselines.dher_search import find_matches

    achieved = np.array([[[0.0, 0, 0], [1, 0, 0]], [[5, 5, 5], [6, 6, 6]]])
    desired = np.array([[[9.0, 9, 9], [9, 9, 9]], [[1, 0, 0], [7, 7, 7]]])
    matches = find_matches(achieved, desired, np.array([True, True]), eps=0.01)
    assert len(matches) == 1
