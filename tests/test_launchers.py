"""The Ray and Slurm (submitit) launchers run the same runs as the local pool."""

import pytest
from typer.testing import CliRunner

from dherbench.cli import app
from dherbench.experiment.grid import expand, load_grid
from dherbench.experiment.launchers import launch
from dherbench.experiment.runner import run_state


def test_ray_launcher_runs_a_smoke_grid_on_a_local_two_cpu_cluster(tmp_path):
    pytest.importorskip("ray")
    runner = CliRunner()
    result = runner.invoke(app, ["run", "herplus", "--smoke", "--launcher", "ray", "--jobs", "2",
                                 "--results", str(tmp_path)])
    assert result.exit_code == 0, result.output
    runs, _ = expand(load_grid("herplus"), smoke=True)
    assert all(run_state(r, tmp_path).state == "done" for r in runs)
    again = launch(runs, tmp_path, jobs=2, launcher="ray")
    assert {r["status"] for r in again} == {"skipped"}


def _is_loopback(ip: str) -> bool:
    import ipaddress

    address = ipaddress.ip_address(ip.split("%")[0])
    mapped = getattr(address, "ipv4_mapped", None)  # gRPC's IPv6 sockets show 127.0.0.1 as ::ffff:127.0.0.1
    return (mapped or address).is_loopback


def test_a_local_ray_listens_on_loopback_only_and_stops_with_the_launcher(tmp_path):
    """While a run is in flight, no process of the private Ray (this process and all it started) listens
    on a network address; when the launcher returns, those processes are gone."""
    pytest.importorskip("ray")
    psutil = pytest.importorskip("psutil")  # Ray ships its own copy (ray/thirdparty_files), on the path once imported
    runs, _ = expand(load_grid("herplus"), smoke=True)
    this = psutil.Process()
    # children from earlier tests are not this Ray's: the local launcher's spawn pool leaves multiprocessing's
    # resource tracker, which lives as long as this process does by design
    earlier = {process.pid for process in this.children(recursive=True)}
    listening, processes = set(), {}

    def look(update):
        if not update["pending"]:
            return
        for process in [this, *this.children(recursive=True)]:
            if process.pid in earlier:
                continue
            try:
                name, sockets = process.name(), process.net_connections(kind="tcp")
            except psutil.Error:  # it ended between the listing and the look
                continue
            processes.setdefault(process.pid, process)
            listening.update((name, s.laddr.ip, s.laddr.port) for s in sockets if s.status == psutil.CONN_LISTEN)

    results = launch(runs[:1], tmp_path, jobs=1, launcher="ray", on_update=look)
    assert [r["status"] for r in results] == ["done"]
    names = {name for name, _, _ in listening}
    assert {"gcs_server", "raylet", "ray::run_one"} <= names, listening  # it saw Ray's servers and the run's worker
    assert [entry for entry in listening if not _is_loopback(entry[1])] == []
    # Ray's agents leave on their own after ray.shutdown(): within seconds on an idle machine, but one was still
    # up after 20 s with both cores training (and they took 55-115 s after a killed driver): they must leave,
    # and the wait is long enough for a loaded machine
    _, alive = psutil.wait_procs([p for pid, p in processes.items() if pid != this.pid], timeout=150)

    def running(process):  # a zombie that no one has reaped yet holds no socket and runs nothing
        try:
            return process.status() != psutil.STATUS_ZOMBIE
        except psutil.NoSuchProcess:
            return False

    assert [p for p in alive if running(p)] == []


def test_a_private_ray_off_loopback_is_said_in_one_line(capsys):
    """Should a Ray ignore the loopback setting, ``--launcher ray`` says so instead of exposing it silently."""
    from dherbench.experiment.launchers import _say_if_on_network

    for loopback in ("127.0.0.1", "::1"):
        _say_if_on_network(loopback, "2.61.0")
    assert capsys.readouterr().err == ""
    _say_if_on_network("192.0.2.2", "2.61.0")
    err = capsys.readouterr().err
    assert err.startswith("warning: Ray 2.61.0 put this machine's private Ray on 192.0.2.2, not on loopback")
    assert len(err.splitlines()) == 1


def test_slurm_launcher_through_submitit_local_executor(tmp_path):
    pytest.importorskip("submitit")
    runs, _ = expand(load_grid("herplus"), smoke=True)
    results = launch(runs[:2], tmp_path, jobs=2, launcher="slurm", slurm_cluster="local")
    assert sorted(r["status"] for r in results) == ["done", "done"]
    assert all(run_state(r, tmp_path).state == "done" for r in runs[:2])


def test_slurm_launcher_without_slurm_refuses_instead_of_running_locally(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path))  # no sbatch, no srun
    result = CliRunner().invoke(app, ["run", "herplus", "--smoke", "--launcher", "slurm", "--results", str(tmp_path)])
    assert result.exit_code == 2, result.output
    assert "no Slurm cluster here (sbatch is not on PATH)" in result.output
    assert not list(tmp_path.glob("runs/*/metrics.parquet"))


def test_ray_address_with_nothing_listening_fails_fast_in_one_line(tmp_path):
    """Run as a subprocess: before the fix, ray.init waited on such an address with no bound."""
    import socket
    import subprocess
    import sys
    import time

    pytest.importorskip("ray")
    with socket.socket() as probe:  # a port that was free a moment ago: nothing listens there
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    start = time.monotonic()
    result = subprocess.run([sys.executable, "-m", "dherbench", "run", "herplus", "--smoke", "--launcher", "ray",
                             "--address", f"127.0.0.1:{port}", "--results", str(tmp_path)],
                            capture_output=True, text=True, timeout=120)
    assert time.monotonic() - start < 60
    assert result.returncode == 2, result.stderr
    assert f"--address 127.0.0.1:{port}: cannot reach a Ray head there" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_ray_address_check_is_bounded_for_a_silent_host(monkeypatch):
    """A head that never answers: the connect is given the timeout, and its expiry is a one-line error."""
    import socket

    from dherbench.experiment.launchers import check_ray_address

    seen = {}

    def silent(address, timeout=None):
        seen["timeout"] = timeout
        raise TimeoutError("timed out")

    monkeypatch.setattr(socket, "create_connection", silent)
    with pytest.raises(ValueError, match=r"--address 10.0.0.9:6379: cannot reach a Ray head there \(no answer, "
                                         r"tried for 1 s\)"):
        check_ray_address("10.0.0.9:6379", timeout=1.0)
    assert seen["timeout"] == 1.0


def test_ray_address_of_something_that_is_not_a_ray_head_is_one_line(tmp_path):
    """A port that accepts but is no Ray head: Ray's own error, or its endless retries, become one line, exit 2."""
    import socket
    import subprocess
    import sys

    pytest.importorskip("ray")
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen()
        port = server.getsockname()[1]
        result = subprocess.run([sys.executable, "-m", "dherbench", "run", "herplus", "--smoke", "--launcher", "ray",
                                 "--address", f"127.0.0.1:{port}", "--results", str(tmp_path)],
                                capture_output=True, text=True, timeout=120)
    assert result.returncode == 2, result.stderr
    assert result.stderr.startswith(f"error: --address 127.0.0.1:{port}: "), result.stderr
    assert "cannot join that Ray cluster" in result.stderr or "no Ray head answered there within" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("fields, message", [
    (dict(launcher="pbs"), "unknown launcher 'pbs'; choose one of local, ray, slurm"),
    (dict(jobs=0), "jobs must be an integer >= 1, got 0"),
    (dict(jobs=1.5), "jobs must be an integer >= 1, got 1.5"),
    (dict(jobs=True), "jobs must be an integer >= 1, got True"),
])
def test_launch_options_are_checked_once_when_made(fields, message):
    from dherbench.experiment.launchers import LaunchOptions

    with pytest.raises(ValueError) as error:
        LaunchOptions(**fields)
    assert str(error.value) == message
    with pytest.raises(ValueError) as error:  # launch's fields by name build the same options
        launch([], ".", **fields)
    assert str(error.value) == message


def test_launch_options_count_the_workers_and_are_given_one_way(tmp_path):
    import os

    from dherbench.experiment.launchers import LaunchOptions

    assert LaunchOptions(jobs=3.0).jobs == 3 and LaunchOptions(jobs=3).workers == 3
    assert LaunchOptions().workers == (os.cpu_count() or 1)
    with pytest.raises(TypeError, match="not both"):
        launch([], tmp_path, LaunchOptions(), jobs=2)
    assert launch([], tmp_path, LaunchOptions(launcher="ray")) == []  # nothing to run: no Ray is started


def test_run_with_a_bad_job_count_fails_in_one_line_before_planning(tmp_path):
    result = CliRunner().invoke(app, ["run", "herplus", "--smoke", "--jobs", "0", "--results", str(tmp_path / "r")])
    assert result.exit_code == 2
    assert result.output == "error: jobs must be an integer >= 1, got 0\n"
    assert not (tmp_path / "r").exists()  # refused before the results folder is probed
