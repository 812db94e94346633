"""Launchers: the same independent runs on a local process pool, on Ray, or on Slurm.

No scheduler of our own: each run is one ``runner.run_one`` call and the
engine (concurrent.futures, Ray, submitit) does the placing. Every run trains
with one torch thread (``train.build_run`` sets it), so one worker per core
uses the machine fully.
"""

from __future__ import annotations

import multiprocessing
import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path

from .config import RunConfig
from .runner import run_one, run_state

LAUNCHERS = ("local", "ray", "slurm")


def launch(configs: Sequence[RunConfig], out: str | Path, jobs: int, launcher: str = "local", force: bool = False,
           on_update: Callable[[dict], None] | None = None, ray_address: str | None = None,
           slurm_cluster: str | None = None) -> list[dict]:
    """Run every config; returns one result dict per run (status done/skipped/failed/...)."""
    if launcher not in LAUNCHERS:
        raise ValueError(f"unknown launcher {launcher!r}; choose one of {', '.join(LAUNCHERS)}")
    if isinstance(jobs, bool) or int(jobs) != jobs or jobs < 1:
        raise ValueError(f"jobs must be an integer >= 1, got {jobs!r}")
    args = [(c.to_dict(), str(out), force) for c in configs]
    if not args:
        return []
    if launcher == "local":
        return _local(args, int(jobs), on_update)
    if launcher == "ray":
        return _ray(args, int(jobs), on_update, ray_address)
    return _slurm(args, out, on_update, slurm_cluster)


def _local(args, jobs, on_update) -> list[dict]:
    results = []
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=min(jobs, len(args)), mp_context=context) as pool:
        pending = {pool.submit(run_one, *a) for a in args}
        while pending:
            done, pending = wait(pending, timeout=2.0, return_when=FIRST_COMPLETED)
            for future in done:
                results.append(future.result())
            if on_update is not None:
                on_update({"finished": results, "pending": len(pending)})
    return results


def _ray(args, jobs, on_update, address) -> list[dict]:
    try:
        import ray
    except ImportError:
        raise ValueError("the ray launcher needs Ray: pip install 'dherbench[ray]'") from None
    started_here = not ray.is_initialized()
    if started_here:
        # Ray starts workers at nice 15; here the workers *are* the work, so they
        # should not yield to everything else on the machine.
        os.environ.setdefault("RAY_worker_niceness", "0")
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(num_cpus=jobs, include_dashboard=False, log_to_driver=False)
    try:
        remote = ray.remote(num_cpus=1)(run_one)
        pending = [remote.remote(*a) for a in args]
        results = []
        while pending:
            done, pending = ray.wait(pending, num_returns=1, timeout=2.0)
            results += ray.get(done)
            if on_update is not None:
                on_update({"finished": results, "pending": len(pending)})
        return results
    finally:
        if started_here:
            ray.shutdown()


def _slurm(args, out, on_update, cluster) -> list[dict]:
    try:
        import submitit
    except ImportError:
        raise ValueError("the slurm launcher needs submitit: pip install 'dherbench[slurm]'") from None
    executor = submitit.AutoExecutor(folder=str(Path(out) / "slurm" / "%j"), cluster=cluster)
    executor.update_parameters(cpus_per_task=1, timeout_min=24 * 60, name="dherbench")
    jobs = executor.map_array(run_one, *zip(*args))
    results = []
    pending = list(jobs)
    while pending:
        still = []
        for job in pending:
            if job.done():
                results.append(job.result())
            else:
                still.append(job)
        pending = still
        if on_update is not None:
            on_update({"finished": results, "pending": len(pending)})
        if pending:
            time.sleep(2.0)
    return results

