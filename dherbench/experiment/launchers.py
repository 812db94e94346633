"""Launchers: the same independent runs on a local process pool, on Ray, or on Slurm.

No scheduler of our own: each run is one ``runner.run_one`` call and the
engine (concurrent.futures, Ray, submitit) does the placing. Every run trains
with one torch thread (``train.build_run`` sets it), so one worker per core
uses the machine fully. ``LaunchOptions`` says how (the launcher, the number
of jobs, ``force``, the cluster), checked once, when it is made.

Every launcher stops on the first Ctrl-C or SIGTERM (``interrupt``): nothing
more is scheduled, runs in flight are stopped (locally their workers unwind
and exit; on Ray and Slurm their tasks are cancelled) and resume from their
last finished epoch; ``Interrupted`` carries what had finished.
"""

from __future__ import annotations

import contextlib
import ipaddress
import logging
import multiprocessing
import os
import shutil
import socket
import sys
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path

from ..checks import check_integer
from . import workers
from .config import RunConfig
from .interrupt import WorkerLost, sigint_ignored, stop_signals
from .runner import run_one

LAUNCHERS = ("local", "ray", "slurm")
POLL_S = 0.5  # how often the wait loops look for a stop signal and report progress
STOP_GRACE_S = 10.0  # how long stopped workers get to unwind before SIGKILL
RAY_CONNECT_TIMEOUT_S = 10.0  # a Ray head's port that does not accept within this is an error, not a hang
RAY_JOIN_TIMEOUT_S = 20.0  # nor is a port that accepts but does not let ray.init finish within this


@dataclass(frozen=True)
class LaunchOptions:
    """How a grid's runs are launched, checked once, when made: a bad launcher or job count is a one-line
    ``ValueError`` before anything is planned or started."""

    jobs: int | None = None  # parallel runs; None: one per core
    launcher: str = "local"  # one of LAUNCHERS
    force: bool = False  # retrain finished runs too
    ray_address: str | None = None  # a Ray cluster to join (ray launcher); None: a private Ray on this machine
    slurm_cluster: str | None = None  # submitit's cluster (slurm launcher); None: Slurm

    def __post_init__(self):
        if self.launcher not in LAUNCHERS:
            raise ValueError(f"unknown launcher {self.launcher!r}; choose one of {', '.join(LAUNCHERS)}")
        if self.jobs is not None:
            object.__setattr__(self, "jobs", check_integer("jobs", self.jobs))

    @property
    def workers(self) -> int:
        """The number of runs trained at once."""
        return self.jobs or os.cpu_count() or 1

    def check_cluster(self, connect: bool = True) -> None:
        """The cluster's part, as a one-line error before any run is planned: Slurm is there (``sbatch``), and
        with ``connect`` a Ray head to join answers."""
        if self.launcher == "slurm":
            check_slurm(self.slurm_cluster)
        if self.launcher == "ray" and self.ray_address and connect:
            check_ray_address(self.ray_address)


def launch(configs: Sequence[RunConfig], out: str | Path, options: LaunchOptions | None = None,
           on_update: Callable[[dict], None] | None = None, **fields) -> list[dict]:
    """Run every config; returns one result dict per run (status done/skipped/failed/...).

    ``options`` or, in its place, its fields by name (``launch(configs, out, jobs=2, launcher="ray")``).
    """
    if options is not None and fields:
        raise TypeError("launch takes options or their fields by name, not both")
    options = options or LaunchOptions(**fields)
    args = [(c.to_dict(), str(out), options.force) for c in configs]
    if not args:
        return []
    if options.launcher == "local":
        return _local(args, options.workers, on_update)
    if options.launcher == "ray":
        return _ray(args, options.workers, on_update, options.ray_address)
    return _slurm(args, out, on_update, options.slurm_cluster)


def _local(args, jobs, on_update) -> list[dict]:
    """A spawn-context process pool whose workers stop with their owner (see ``workers``)."""
    results: list[dict] = []
    context = multiprocessing.get_context("spawn")
    with stop_signals() as stop:
        pool = ProcessPoolExecutor(max_workers=min(jobs, len(args)), mp_context=context,
                                   initializer=workers.init_worker, initargs=(os.getpid(),))
        clean = False
        try:
            with sigint_ignored():  # the workers are spawned here, at submit
                pending = {pool.submit(workers.run_in_worker, *a) for a in args}
            while pending and not stop:
                done, pending = wait(pending, timeout=POLL_S, return_when=FIRST_COMPLETED)
                for future in done:
                    try:
                        results.append(future.result())
                    except BrokenProcessPool:
                        raise WorkerLost(results) from None
                if on_update is not None:
                    on_update({"finished": results, "pending": len(pending)})
            stop.raise_if_set(results)
            clean = True
        finally:
            if clean:
                pool.shutdown(wait=True)
            else:
                _stop_pool(pool)
    return results


def _stop_pool(pool: ProcessPoolExecutor) -> None:
    """Cancel queued runs, SIGTERM the workers (they unwind and exit), SIGKILL any that linger."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    for process in processes:
        if process.is_alive():
            process.terminate()
    pool.shutdown(wait=False, cancel_futures=True)
    deadline = time.monotonic() + STOP_GRACE_S
    for process in processes:
        process.join(max(0.0, deadline - time.monotonic()))
    for process in processes:
        if process.is_alive():
            process.kill()
            process.join(1.0)


def check_ray_address(address: str, timeout: float = RAY_CONNECT_TIMEOUT_S) -> None:
    """A one-line error within ``timeout`` seconds if nothing answers at a Ray head's host:port.

    ``ray.init`` waits on an unreachable head without a bound; a TCP connect
    with a timeout tells us first. "auto" and "local" are left to Ray.
    """
    if address in ("auto", "local"):
        return
    target = address.split("://", 1)[-1].rstrip("/")
    host, _, port = target.rpartition(":")
    if not host or not port.isdigit():
        raise ValueError(f"--address {address!r}: expected HOST:PORT (or ray://HOST:PORT, auto)")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=timeout):
            pass
    except OSError as error:
        reason = "no answer" if isinstance(error, TimeoutError) else (error.strerror or str(error))
        raise ValueError(f"--address {address}: cannot reach a Ray head there ({reason}, "
                         f"tried for {timeout:g} s)") from None


@contextlib.contextmanager
def _stderr_silenced():
    sys.stderr.flush()
    saved = os.dup(2)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)


def _join_ray(ray, address: str, timeout: float = RAY_JOIN_TIMEOUT_S) -> None:
    """``ray.init(address)`` with a bound: Ray keeps retrying a port that accepts but never answers as a head.

    It runs in a daemon thread; if it has not returned in ``timeout`` seconds the
    command fails in one line and the process exits, leaving that thread behind.
    """
    outcome: list = []

    def join() -> None:
        try:
            ray.init(address=address, log_to_driver=False, logging_level=logging.ERROR)
            outcome.append(None)
        except Exception as error:  # Ray's own reasons (authentication, versions, ...)
            outcome.append(error)

    thread = threading.Thread(target=join, name="ray-join", daemon=True)
    with _stderr_silenced():  # Ray's C++ core logs its retries straight to fd 2; the outcome is said below
        thread.start()
        thread.join(timeout)
    if not outcome:
        raise ValueError(f"--address {address}: no Ray head answered there within {timeout:g} s")
    if outcome[0] is not None:
        error = outcome[0]
        first = str(error).strip().splitlines()[0] if str(error).strip() else ""
        raise ValueError(f"--address {address}: cannot join that Ray cluster ({type(error).__name__}: {first[:300]})")


# Ray's switch for multi-node clusters, off by default on macOS and Windows: off, a
# Ray started here takes 127.0.0.1 as this machine's address and binds every port there.
RAY_CLUSTERS_ENV = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"


@contextlib.contextmanager
def _ray_on_loopback():
    """While ``ray.init`` starts a private Ray, keep all of its ports on loopback.

    On Linux Ray takes the machine's network address as the node's and binds its
    ports (GCS, raylet, workers, agents) to every interface; ``ray.init`` turns a
    ``_node_ip_address`` of 127.0.0.1 back into that address. With Ray's
    multi-node switch off the node is 127.0.0.1 and each port binds to it. The
    switch is an environment variable that Ray reads once, on import: the variable
    reaches the processes Ray starts, and the constant it was read into is set too
    for this process, which imported Ray already.
    """
    from ray._private import ray_constants

    saved_env, saved_constant = os.environ.get(RAY_CLUSTERS_ENV), ray_constants.ENABLE_RAY_CLUSTER
    os.environ[RAY_CLUSTERS_ENV] = "0"
    ray_constants.ENABLE_RAY_CLUSTER = False
    try:
        yield
    finally:
        ray_constants.ENABLE_RAY_CLUSTER = saved_constant
        if saved_env is None:
            os.environ.pop(RAY_CLUSTERS_ENV, None)
        else:
            os.environ[RAY_CLUSTERS_ENV] = saved_env


def _say_if_on_network(node_ip: str, ray_version: str) -> None:
    """One line on stderr when a Ray ignored the loopback setting: its ports are then on the network."""
    try:
        loopback = ipaddress.ip_address(node_ip).is_loopback
    except ValueError:
        loopback = False
    if not loopback:
        print(f"warning: Ray {ray_version} put this machine's private Ray on {node_ip}, not on loopback: "
              "its ports take connections from the network (see the README on --launcher ray)",
              file=sys.stderr)


def _ray(args, jobs, on_update, address) -> list[dict]:
    try:
        import ray
    except ImportError:
        raise ValueError("the ray launcher needs Ray: pip install 'dherbench[ray]'") from None
    started_here = not ray.is_initialized()
    if started_here:
        if address:
            check_ray_address(address)
        # Ray starts workers at nice 15; here the workers *are* the work, so they
        # should not yield to everything else on the machine.
        os.environ.setdefault("RAY_worker_niceness", "0")
        if address:
            _join_ray(ray, address)
        else:
            with _ray_on_loopback():
                ray.init(num_cpus=jobs, include_dashboard=False, log_to_driver=False)
            _say_if_on_network(ray.util.get_node_ip_address(), ray.__version__)
    try:
        with stop_signals() as stop:
            remote = ray.remote(num_cpus=1)(run_one)
            pending = [remote.remote(*a) for a in args]
            results = []
            while pending and not stop:
                done, pending = ray.wait(pending, num_returns=1, timeout=POLL_S)
                results += ray.get(done)
                if on_update is not None:
                    on_update({"finished": results, "pending": len(pending)})
            if stop:
                for ref in pending:  # the run's lock dies with its worker; it resumes from its checkpoint
                    ray.cancel(ref, force=True)
            stop.raise_if_set(results)
            return results
    finally:
        if started_here:
            ray.shutdown()


def check_slurm(cluster: str | None) -> None:
    """Refuse to pretend: without Slurm, submitit would quietly run everything on this machine."""
    if cluster in (None, "slurm") and shutil.which("sbatch") is None:
        raise ValueError("--launcher slurm: no Slurm cluster here (sbatch is not on PATH); "
                         "use --launcher local or --launcher ray")


def _slurm(args, out, on_update, cluster) -> list[dict]:
    check_slurm(cluster)
    try:
        import submitit
    except ImportError:
        raise ValueError("the slurm launcher needs submitit: pip install 'dherbench[slurm]'") from None
    executor = submitit.AutoExecutor(folder=str(Path(out) / "slurm" / "%j"), cluster=cluster)
    executor.update_parameters(cpus_per_task=1, timeout_min=24 * 60, name="dherbench")
    with stop_signals() as stop:
        jobs = executor.map_array(run_one, *zip(*args))
        results = []
        pending = list(jobs)
        while pending and not stop:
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
                time.sleep(POLL_S)
        if stop:
            for job in pending:  # scancel: the job gets SIGTERM and resumes from its checkpoint next time
                job.cancel(check=False)
        stop.raise_if_set(results)
    return results
