"""A running grid on the console: a live table in a terminal; elsewhere (a pipe, a log, CI) plain lines.

Every finished run gets a line in both; outside a terminal a status line
follows every ``HEARTBEAT_S`` seconds, so that a log shows the grid is alive.
A run is named by its cell (``cell_name``), as the plan of ``--dry-run`` and
the figures' legends name it.
"""

from __future__ import annotations

import time
from pathlib import Path

from rich.console import Console
from rich.table import Table

from .experiment.plan import Pace
from .experiment.runner import safe_state


def method_name(config, readings: dict[str, str]) -> str:
    """The method, and which of its cells where the grid runs it in several: "her (as published, ...)"."""
    reading = readings.get(config.run_id, "")
    return f"{config.method} ({reading})" if reading else config.method


def cell_name(config, readings: dict[str, str]) -> str:
    """A run's cell in one line: "dy-circling her (as published, goal at reset) v=0.011 seed 1"."""
    return f"{config.task} {method_name(config, readings)} v={config.velocity:g} seed {config.seed}"


class GridProgress:
    """A launch's ``on_update`` (``launchers.launch``) that shows the grid's progress on ``console``; a context
    manager (the live table lasts as long as it)."""

    HEARTBEAT_S = 60.0

    def __init__(self, console: Console, name: str, todo, out: Path, jobs: int, readings: dict[str, str]):
        self.console, self.name, self.todo, self.out, self.jobs = console, name, todo, out, jobs
        self.readings = readings
        self.pace = Pace(todo, out, jobs)
        self.by_id = {c.run_id: c for c in todo}
        self.reported = 0
        self.last_beat = time.monotonic()
        self.live = None

    def __enter__(self):
        if self.console.is_terminal:
            from rich.live import Live

            self.live = Live(self._table({"finished": []}), console=self.console, transient=True,
                             refresh_per_second=1)
            self.live.__enter__()
        return self

    def __exit__(self, *exc):
        if self.live is not None:
            self.live.__exit__(*exc)
        return False

    def update(self, update: dict) -> None:
        finished = update["finished"]
        printer = self.live.console if self.live is not None else self.console
        for result in finished[self.reported:]:
            self.reported += 1
            config = self.by_id.get(result["run_id"])
            what = cell_name(config, self.readings) if config else ""
            line = f"[{self.reported}/{len(self.todo)}] {result['status']:<8} {result['run_id']}  {what}"
            if result.get("seconds"):
                line += f"  {result['seconds'] / 60:.1f} min wall"  # this call's; `status` gives CPU time
            printer.print(line, markup=False, highlight=False)
        if self.live is not None:
            self.live.update(self._table(update))
        elif time.monotonic() - self.last_beat >= self.HEARTBEAT_S:
            self.last_beat = time.monotonic()
            running = self._running({r["run_id"] for r in finished})
            self.console.print(self._headline(finished, len(running)) + "; running: " +
                               ", ".join(f"{c.run_id} (epoch {s.epochs_done}/{s.epochs})" for c, s in running),
                               markup=False, highlight=False)

    def _running(self, finished_ids: set[str]):
        running = []
        for config in self.todo:
            if config.run_id not in finished_ids and len(running) < self.jobs:
                state = safe_state(config, self.out)
                if state.state == "running":
                    running.append((config, state))
        return running

    def _headline(self, finished: list[dict], running: int) -> str:
        failed = sum(r["status"] == "failed" for r in finished)
        minutes, measured = self.pace.minutes_left({r["run_id"]: r["status"] for r in finished})
        eta = f"{'' if measured else '~'}{minutes:.0f} min"
        return (f"{self.name}: done {len(finished) - failed}/{len(self.todo)}, running {running}, failed {failed}, "
                f"ETA {eta}")

    def _table(self, update: dict) -> Table:
        finished = update["finished"]
        running = self._running({r["run_id"] for r in finished})
        table = Table(title=self._headline(finished, len(running)), box=None, title_justify="left")
        for column in ("running run", "task", "method", "velocity", "seed", "epoch"):
            table.add_column(column, no_wrap=True)
        for config, state in running:
            table.add_row(config.run_id, config.task, method_name(config, self.readings), f"{config.velocity:g}",
                          str(config.seed), f"{state.epochs_done}/{state.epochs}")
        return table
