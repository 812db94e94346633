"""The `dherbench` command line: thin wrappers, one library call per command."""

from __future__ import annotations

import os
import time
from pathlib import Path

import typer
from rich.console import Console
from rich.table import Table

from .baselines.methods import ALGOS, METHODS
from .environments import TASKS

app = typer.Typer(add_completion=False, no_args_is_help=True, help="Reproduce DHER (Fang et al., ICLR 2019).")
console = Console()


@app.callback()
def _root() -> None:
    """Reproduce DHER (Fang et al., ICLR 2019) on a current stack."""


@app.command()
def envs() -> None:
    """List the four dynamic-goal tasks with their parameters and defaults."""
    table = Table(title="dherbench tasks")
    for column in ("name", "gymnasium id", "paper", "algorithm", "max velocity", "parameters (defaults)"):
        table.add_column(column, overflow="fold")
    for spec in TASKS.values():
        params = ", ".join(f"{k}={v!r}" for k, v in spec.parameters().items())
        vmax = "-" if spec.velocity_limit() is None else f"{spec.velocity_limit():.4f}"  # with the default goal_start
        table.add_row(spec.name, spec.env_id, spec.paper_name, ALGOS[spec.default_algo].label, vmax, params)
    console.print(table)


def _fail(message: str) -> None:
    """A one-line error on stderr and exit status 2; nothing stored is touched."""
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(2)


def _parse_overrides(items: list[str] | None, what: str) -> tuple:
    """NAME=VALUE pairs, values read as Python literals where they parse (else strings)."""
    import ast

    pairs = []
    for item in items or []:
        if "=" not in item:
            _fail(f"{what} override {item!r} is not NAME=VALUE")
        name, raw = item.split("=", 1)
        try:
            value = ast.literal_eval(raw)
        except (ValueError, SyntaxError):
            value = raw
        pairs.append((name.strip(), value))
    return tuple(sorted(pairs))


@app.command()
def train(
    task: str = typer.Option("dy-reaching", help=f"one of {', '.join(TASKS)}"),
    method: str = typer.Option("dher", help=f"one of {', '.join(METHODS)}"),
    velocity: float = typer.Option(None, help="goal speed (m/step; cells/step on dy-snake); default: the task's"),
    seed: int = typer.Option(0, min=0),
    epochs: int = typer.Option(None, help="default: the algorithm's (50 for DDPG, 200 for DQN)"),
    episodes_per_epoch: int = typer.Option(None, help="default: 100 (DDPG), 20 (DQN)"),
    test_episodes: int = typer.Option(None, help="default: 20 (DDPG), 10 (DQN)"),
    algo: str = typer.Option(None, help=f"one of {', '.join(ALGOS)}; default: ddpg, or dqn on dy-snake"),
    hp: list[str] = typer.Option(None, "--hp", help="hyperparameter override NAME=VALUE (repeatable)"),
    env: list[str] = typer.Option(None, "--env", help="task parameter NAME=VALUE (repeatable)"),
    out: Path = typer.Option(Path("results"), help="results folder"),
    force: bool = typer.Option(False, help="retrain even if this run is already finished"),
) -> None:
    """Train one run (resuming it if it was interrupted); writes <out>/runs/<run_id>/."""
    from .experiment.config import RunConfig
    from .experiment.plan import check_writable
    from .experiment.runner import run_one

    try:
        config = RunConfig(
            task=task, method=method, seed=seed, velocity=velocity, algo=algo, epochs=epochs,
            episodes_per_epoch=episodes_per_epoch, test_episodes=test_episodes,
            hyperparameters=_parse_overrides(hp, "hyperparameter"), env_kwargs=_parse_overrides(env, "task"),
        ).resolved()
        check_writable(out)
    except ValueError as error:
        _fail(str(error))
    console.print(f"run {config.run_id}: {config.task} / {config.method} ({config.algo}), velocity "
                  f"{config.velocity}, seed {config.seed}, {config.epochs} epochs -> {out}/runs/{config.run_id}")
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total} epochs"),
                  TimeElapsedColumn(), TimeRemainingColumn(), console=console, transient=True) as bar:
        job = bar.add_task("training", total=config.epochs)

        def report(row: dict) -> None:
            rate = row["epoch_env_steps"] / row["wall_s"]
            bar.console.print(
                f"epoch {row['epoch']:3d}  test success {row['test_success_rate']:.3f}  "
                f"train success {row['train_success_rate']:.3f}  final dist {row['test_final_distance']:.3f}  "
                f"dher matches {row['dher_matches']}  assembled {row['dher_assembled_fraction']:.2f}  "
                f"{rate:.0f} steps/s")
            bar.advance(job)

        result = run_one(config.to_dict(), str(out), force=force, on_epoch=report)
    if result["status"] == "skipped":
        console.print("already finished; nothing to do (--force retrains it)")
    elif result["status"] != "done":
        console.print(f"[red]{result['status']}[/red]: {result['error']} "
                      f"(traceback in {out}/runs/{config.run_id}/failed.json)" if result["error"] else result["status"])
        raise typer.Exit(1)


def _grid_runs(grid_name: str, seeds: int | None, epochs: int | None, smoke: bool):
    from .experiment.grid import expand, load_grid

    try:
        grid = load_grid(grid_name)
        runs, skipped = expand(grid, seeds=seeds, epochs=epochs, smoke=smoke)
    except ValueError as error:
        _fail(str(error))
    return grid, runs, skipped


def _hours(seconds: float) -> str:
    return f"{seconds / 3600:.1f} CPU-hours" if seconds >= 360 else f"{seconds / 60:.1f} CPU-minutes"


def _execute(name: str, runs, skipped, out: Path, jobs: int | None, launcher: str, dry_run: bool, force: bool,
             address: str | None) -> None:
    """The body shared by `run` and `sweep`: plan, then launch what is missing."""
    from .experiment.launchers import LAUNCHERS, launch
    from .experiment.plan import check_writable, plan

    try:
        if launcher not in LAUNCHERS:
            raise ValueError(f"unknown launcher {launcher!r}; choose one of {', '.join(LAUNCHERS)}")
        if jobs is not None and jobs < 1:
            raise ValueError(f"jobs must be an integer >= 1, got {jobs}")
        check_writable(out)
    except ValueError as error:
        _fail(str(error))
    states, counts, left = plan(runs, out)
    for line in skipped:
        console.print(f"[yellow]skipped[/yellow] {line}")
    todo = [r for r, s in zip(runs, states) if force or s.state not in ("done", "running")]
    summary = ", ".join(f"{n} {state}" for state, n in sorted(counts.items()))
    console.print(f"{name}: {len(runs)} runs ({summary}); {len(todo)} to run; about {_hours(left)} left")
    corrupt = [s for s in states if s.state == "corrupt"]
    for s in corrupt:
        console.print(f"[red]corrupt[/red] {s.detail} (left in place; --force retrains it)")
    if dry_run or not todo:
        return
    jobs = jobs or os.cpu_count() or 1
    from rich.live import Live

    from .experiment.runner import run_state

    started = time.monotonic()

    def render(update: dict) -> Table:
        finished = update["finished"]
        ids = {r["run_id"] for r in finished}
        failed = sum(r["status"] == "failed" for r in finished)
        running = []
        for config in todo:
            if config.run_id not in ids and len(running) < jobs:
                state = run_state(config, out)
                if state.state == "running":
                    running.append((config, state))
        elapsed = time.monotonic() - started
        share = len(finished) / len(todo)
        eta = f"{(elapsed / share - elapsed) / 60:.0f} min" if share > 0 else f"~{left / jobs / 60:.0f} min"
        table = Table(title=f"{name}: done {len(finished) - failed}/{len(todo)}, running {len(running)}, "
                            f"failed {failed}, ETA {eta}", show_edge=False)
        for column in ("running run", "task", "method", "velocity", "seed", "epoch"):
            table.add_column(column)
        for config, state in running:
            table.add_row(config.run_id, config.task, config.method, f"{config.velocity:g}", str(config.seed),
                          f"{state.epochs_done}/{state.epochs}")
        return table

    with Live(render({"finished": []}), console=console, transient=False, refresh_per_second=1) as live:
        try:
            results = launch(todo, out, jobs, launcher, force=force, ray_address=address,
                             on_update=lambda u: live.update(render(u)))
        except ValueError as error:
            _fail(str(error))
    failed = [r for r in results if r["status"] in ("failed", "corrupt")]
    for r in failed:
        console.print(f"[red]{r['status']}[/red] {r['run_id']}: {r['error']}")
    console.print(f"{name}: {len(results) - len(failed)} of {len(results)} runs finished; {len(failed)} failed")
    if failed:
        raise typer.Exit(min(len(failed), 125))  # the exit status says how many failed


@app.command()
def run(
    grid: str = typer.Argument(..., help="a grid in sweeps/ (fig3, velocity, snake, herplus, full) or a .toml path"),
    seeds: int = typer.Option(None, help="seeds per cell (default: the grid's; 1 with --smoke)"),
    epochs: int = typer.Option(None, help="epochs per run (default: the grid's schedule)"),
    jobs: int = typer.Option(None, help="parallel runs (default: the number of cores)"),
    launcher: str = typer.Option("local", help="local, ray or slurm"),
    address: str = typer.Option(None, help="Ray cluster address to join (ray launcher)"),
    out: Path = typer.Option(Path("results"), help="results folder"),
    smoke: bool = typer.Option(False, help="1 seed, 2 tiny epochs: every method and task in minutes"),
    dry_run: bool = typer.Option(False, help="print the plan only"),
    force: bool = typer.Option(False, help="retrain finished runs too"),
) -> None:
    """Run every missing or incomplete run of a grid; finished runs are skipped."""
    spec, runs, skipped = _grid_runs(grid, seeds, epochs, smoke)
    _execute(spec.name + (" (smoke)" if smoke else ""), runs, skipped, out, jobs, launcher, dry_run, force, address)


@app.command()
def sweep(
    factor: str = typer.Argument(..., help="the factor to sweep: velocity"),
    task: str = typer.Option(None, help="default: dy-reaching"),
    values: str = typer.Option(None, help="comma-separated values (default: the paper's 0.001,0.011,0.016)"),
    methods: str = typer.Option(None, help="comma-separated methods (default: plain,her,herplus,dher)"),
    seeds: int = typer.Option(5, help="seeds per cell"),
    epochs: int = typer.Option(None, help="epochs per run (default: the algorithm's)"),
    jobs: int = typer.Option(None),
    launcher: str = typer.Option("local"),
    address: str = typer.Option(None),
    out: Path = typer.Option(Path("results")),
    smoke: bool = typer.Option(False),
    dry_run: bool = typer.Option(False),
    force: bool = typer.Option(False),
) -> None:
    """A one-factor sweep built on the fly; the same path as `run`."""
    from .experiment.grid import expand, sweep_grid

    try:
        grid = sweep_grid(factor, task, values, methods, seeds)
        runs, skipped = expand(grid, seeds=1 if smoke else seeds, epochs=epochs, smoke=smoke)
    except ValueError as error:
        _fail(str(error))
    _execute(grid.name, runs, skipped, out, jobs, launcher, dry_run, force, address)


@app.command()
def status(
    grid: str = typer.Argument(None, help="a grid name or path; default: every run stored under --out"),
    out: Path = typer.Option(Path("results")),
    seeds: int = typer.Option(None),
    epochs: int = typer.Option(None),
    smoke: bool = typer.Option(False),
) -> None:
    """Per run: done / running / partial (epoch k of E) / failed / missing / corrupt, and CPU time."""
    from .experiment.config import StoredRun
    from .experiment.plan import plan

    if grid is None:
        import json

        runs = [StoredRun.from_stored(json.loads(p.read_text()), p.parent.name)
                for p in sorted(out.glob("runs/*/config.json"))]
        name = str(out)
    else:
        spec, runs, _ = _grid_runs(grid, seeds, epochs, smoke)
        name = spec.name + (" (smoke)" if smoke else "")
    states, counts, left = plan(runs, out)
    table = Table(title=f"{name}: {len(runs)} runs")
    for column in ("run_id", "task", "method", "velocity", "seed", "state", "epochs", "CPU time"):
        table.add_column(column)
    colours = {"done": "green", "running": "cyan", "partial": "yellow", "failed": "red", "corrupt": "red"}
    for config, s in zip(runs, states):
        label = s.state if s.state != "partial" else f"partial (epoch {s.epochs_done} of {s.epochs})"
        if s.detail:
            label += f": {s.detail[:80]}"
        colour = colours.get(s.state, "white")
        table.add_row(s.run_id, config.task, config.method, f"{config.velocity:g}", str(config.seed),
                      f"[{colour}]{label}[/{colour}]", f"{s.epochs_done}/{s.epochs}", f"{s.cpu_s / 60:.1f} min")
    console.print(table)
    spent = sum(s.cpu_s for s in states)
    console.print(", ".join(f"{n} {k}" for k, n in sorted(counts.items())) +
                  f"; {_hours(spent)} spent, about {_hours(left)} left")


@app.command()
def migrate(
    results: list[Path] = typer.Option(None, "--results", help="results folder(s) to re-key (repeatable); default: "
                                       "results/ and every benchmarks/results/*/ here"),
    dry_run: bool = typer.Option(False, help="say what would be done, change nothing"),
) -> None:
    """Re-key stored runs under the current run-id rule, from their own config.json; says what it did per run."""
    from .experiment.migrate import migrate_folder

    folders = results or [Path("results"), *sorted(Path("benchmarks/results").glob("*/"))]
    folders = [f for f in folders if (f / "runs").is_dir()]
    if not folders:
        _fail("no results folder with runs/ found; give one with --results")
    counts: dict[str, int] = {}
    for folder in folders:
        for migration in migrate_folder(folder, dry_run=dry_run):
            typer.echo(migration.line())
            counts[migration.action] = counts.get(migration.action, 0) + 1
    typer.echo(", ".join(f"{n} {action}" for action, n in sorted(counts.items())) or "no runs")
    if counts.get("refused"):
        raise typer.Exit(1)


# --- analysis commands: plot, report, render (dherbench.analysis) -------------------------------------------


@app.command()
def plot(
    figures: list[str] = typer.Argument(None, help="figure ids: 3a 3b 3c 4 5 6 7 overview (default: all)"),
    results: Path = typer.Option(Path("results"), help="results folder (reads runs/, writes figures/)"),
    format: str = typer.Option("png", "--format", help="png, pdf or svg"),
) -> None:
    """Draw the paper's figures from stored metrics into <results>/figures/fig<id>.<format>."""
    from .analysis.figures import make_figures

    try:
        drawn = make_figures(results, figures or None, format)
    except ValueError as error:
        _fail(str(error))
    for figure in drawn:
        state = "no data" if figure.empty else "partial" if figure.partial else "complete"
        console.print(f"fig {figure.id}: {figure.path} ({state})")
        for line in figure.missing + figure.notes:
            console.print(f"  [yellow]{line}[/yellow]")


@app.command()
def report(results: Path = typer.Option(Path("results"), help="results folder")) -> None:
    """Write <results>/REPORT.md: per figure a score table, and a verdict on each of the paper's claims."""
    from .analysis.report import write_report

    try:
        written = write_report(results)
    except ValueError as error:
        _fail(str(error))
    for claim in written.claims:
        console.print(f"claim {claim.claim.number}: {claim.headline}")
    console.print(f"report: {written.path}")


@app.command()
def render(
    run: str = typer.Argument(..., help="a run_id or a unique prefix of one (see `dherbench status`)"),
    results: Path = typer.Option(Path("results"), help="results folder"),
    episodes: int = typer.Option(3, min=1, help="deterministic episodes to record"),
    out: Path = typer.Option(None, help="GIF path (default: <results>/runs/<run_id>/policy.gif)"),
) -> None:
    """Record a finished run's deterministic policy as a GIF."""
    from .analysis.render import render_run

    try:
        result = render_run(results, run, episodes=episodes, out=out)
    except ValueError as error:
        _fail(str(error))
    console.print(f"{result.path}: {result.episodes} episode(s), {result.successes} successful, {result.frames} "
                  f"frames (every {result.stride}. step), {result.bytes / 1024:.0f} KB")


# --- end of analysis commands ---------------------------------------------------------------------------------


def main() -> None:  # pragma: no cover
    app()
