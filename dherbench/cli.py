"""The `dherbench` command line: thin wrappers, one library call per command.

It reads top down: the plumbing every command shares, then the commands in the order ``dherbench --help``
lists them, each group after the helpers it uses. What a command prints is built by the library (``Status``,
``Verdict``, ``LaunchOptions`` are checked and worded there); here it is only laid out.
"""

from __future__ import annotations

import os
import textwrap
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table
from typer.core import TyperCommand

from . import __version__
from .baselines.methods import ALGOS, METHODS
from .checks import check_integer
from .environments import TASKS
from .experiment import store
from .experiment.grid import available_grids
from .experiment.interrupt import sigterm_as_interrupt
from .experiment.verify import DEFAULT_EPOCHS as VERIFY_EPOCHS
from .textout import cpu_hours, keep_words_whole_in_help, pack, to_json

# Plain click help (no rich panels): at 80 columns and in a pipe it wraps instead of cutting option names.
app = typer.Typer(add_completion=False, no_args_is_help=True, rich_markup_mode=None,
                  help="Reproduce DHER (Fang et al., ICLR 2019).")
keep_words_whole_in_help()
console = Console(soft_wrap=True)  # long lines are not hard-wrapped into a pipe or a log

DEFAULT_RESULTS = Path("results")  # reference runs (committed metrics)
SMOKE_RESULTS = Path("results-smoke")  # --smoke runs, kept apart so they never mix with the reference ones
RESULTS_HELP = "results folder [default: results, or results-smoke with --smoke]"


# --- what every command shares --------------------------------------------------------------------------------


def _results(results: Path | None, smoke: bool = False) -> Path:
    return results if results is not None else SMOKE_RESULTS if smoke else DEFAULT_RESULTS


def _say(line: str) -> None:
    """A line as it is: no rich markup, no highlighting (run ids, paths and brackets print unchanged)."""
    console.print(line, markup=False, highlight=False)


def _fail(message: str) -> None:
    """A one-line error on stderr and exit status 2; nothing stored is touched."""
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(2)


def _fail_output(error: OSError, what: str) -> None:
    """An output problem (read-only, a file in the way, a full disk) in one line; stored runs are untouched."""
    reason = error.strerror or str(error)
    if isinstance(error, (FileExistsError, NotADirectoryError)):
        reason = "a file is in the way where a folder should be"
    where = f" to {error.filename}" if error.filename else ""
    _fail(f"cannot write {what}{where}: {reason}")


def _print_table(table: Table) -> None:
    """A terminal gets its own width; a pipe or a log the table's whole width, never an ellipsis."""
    natural = console.measure(table, options=console.options.update_width(10_000)).maximum
    (console if console.is_terminal else Console(width=natural)).print(table)


def _print_figures(drawn) -> None:
    """A line per figure and its state, then what it lacks; "no data" alone says that every cell is missing."""
    for figure in drawn:
        _say(f"fig {figure.id}: {figure.path} ({figure.state or 'complete'})")
        for line in ([] if figure.empty else figure.missing) + figure.notes:
            console.print(f"  {line}", style="yellow", markup=False, highlight=False)


def _print_version(value: bool) -> None:
    if value:
        typer.echo(f"dherbench {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(False, "--version", callback=_print_version, is_eager=True,
                                 help="print dherbench's version and exit"),
) -> None:
    """Reproduce DHER (Fang et al., ICLR 2019) on a current stack."""


# --- what there is: envs, algos -------------------------------------------------------------------------------


@app.command(short_help="the four tasks, their parameters and defaults")
def envs(as_json: bool = typer.Option(False, "--json", help="machine-readable output")) -> None:
    """List the four dynamic-goal tasks with their parameters and defaults."""
    rows = [{"name": spec.name, "gymnasium_id": spec.env_id, "paper_name": spec.paper_name,
             "algorithm": spec.default_algo, "max_velocity": spec.velocity_limit(),  # with the default goal_start
             "parameters": spec.parameters(), "named_settings": spec.named_settings} for spec in TASKS.values()]
    if as_json:
        typer.echo(to_json(rows))
        return
    width = console.width
    for row in rows:
        vmax = "any velocity" if row["max_velocity"] is None else f"velocity up to {row['max_velocity']:.4f}"
        head = [row["name"], row["gymnasium_id"], f"{row['paper_name']}, {row['algorithm'].upper()}, {vmax}"]
        typer.echo("\n".join(pack(head, width, separator="   ", hanging="  ")))
        params = [f"{k}={v!r}" for k, v in row["parameters"].items()]
        typer.echo("\n".join(pack(params, width, indent="    ")))
        for name, choices in row["named_settings"].items():  # e.g. Dy-Snake's geometry
            meaning = [f"{name}={choice!r}: " + ", ".join(f"{k}={v!r}" for k, v in values.items())
                       for choice, values in choices.items()]
            typer.echo("\n".join(pack(meaning, width, separator="; ", indent="    ")))


@app.command(short_help="the learning algorithms, their hyperparameters and defaults")
def algos(as_json: bool = typer.Option(False, "--json", help="machine-readable output")) -> None:
    """List the algorithms with every hyperparameter a run is built with (``--hp NAME=VALUE``) and its default,
    the named choices and why each is a setting, and the run-level learner settings."""
    from .baselines import learner
    from .baselines.methods import algorithm_arguments

    rows = []
    for algo in ALGOS.values():
        settings = {name: {"values": list(s.choices), "default": s.default} for name, s in learner.SETTINGS.items()} \
            if learner.applies(algo) else {}
        rows.append({"name": algo.name, "label": algo.label, "discrete": algo.discrete,
                     "hyperparameters": algorithm_arguments(algo, {}),
                     "choices": {name: {"values": list(c.values), "why": c.why} for name, c in algo.choices.items()},
                     "learner_settings": settings})
    if as_json:
        typer.echo(to_json(rows))
        return
    width = console.width
    for row in rows:
        kind = "discrete actions" if row["discrete"] else "continuous actions"
        typer.echo("\n".join(pack([row["name"], f"{row['label']}, {kind}"], width, separator="   ", hanging="  ")))
        params = [f"{k}={v!r}" for k, v in row["hyperparameters"].items()]
        typer.echo("\n".join(pack(params, width, indent="    ")))
        lines = [f"{name}: {' | '.join(c['values'])} (first: the default): {c['why']}" for name, c in
                 row["choices"].items()]
        if row["learner_settings"]:
            lines.append("learner settings: " + "; ".join(f"{k}={' | '.join(v['values'])} (default {v['default']})"
                                                          for k, v in row["learner_settings"].items()))
        for line in lines:
            typer.echo(textwrap.fill(line, width, initial_indent="    ", subsequent_indent="      ",
                                     break_on_hyphens=False))


# --- one run: train -------------------------------------------------------------------------------------------


_BOOLEANS = {"true": True, "false": False}  # --hp/--env values spelled as in a grid's TOML


def _parse_overrides(items: list[str] | None, what: str) -> tuple:
    """NAME=VALUE pairs, values read as Python literals where they parse, true/false as booleans (as in a
    grid's TOML), else strings."""
    import ast

    pairs = []
    for item in items or []:
        if "=" not in item:
            _fail(f"{what} override {item!r} is not NAME=VALUE")
        name, raw = item.split("=", 1)
        try:
            value = _BOOLEANS[raw.strip()] if raw.strip() in _BOOLEANS else ast.literal_eval(raw)
        except (ValueError, SyntaxError):
            value = raw
        pairs.append((name.strip(), value))
    return tuple(sorted(pairs))


def _epoch_line(row: dict, method: str) -> str:
    """An epoch's metrics row in one line: what every method has, plus DHER's own columns for DHER."""
    line = (f"epoch {row['epoch']:3d}  test success {row['test_success_rate']:.3f}  "
            f"train success {row['train_success_rate']:.3f}  final dist {row['test_final_distance']:.3f}  ")
    if METHODS[method].replay == "dher":  # the other buffers report no matches: their columns hold zeros
        line += f"dher matches {row['dher_matches']}  assembled {row['dher_assembled_fraction']:.2f}  "
    return line + f"{row['epoch_env_steps'] / row['wall_s']:.0f} steps/s"


def _resume_epoch(config, out: Path) -> int:
    """The epoch the same command resumes from: what resume itself reads (the checkpoint, not the metrics)."""
    from .experiment.checkpoint import resume_epoch

    return resume_epoch(store.run_dir(out, config.run_id))


def _say_resuming(config, out: Path, force: bool) -> None:
    """Where an interrupted run picks up, before its bar starts; nothing for a run that starts from epoch 0."""
    from .experiment.runner import safe_state

    if safe_state(config, out).state == "partial" and not force:
        try:
            first = _resume_epoch(config, out)
        except Exception:  # an unreadable checkpoint: the run fails below and records why
            first = None
        if first is not None:
            console.print(f"resuming from epoch {first} ({first} of {config.epochs} epochs already done)")


def _say_train_interrupted(config, out: Path, code: int) -> None:
    """One line on what the interruption left, then exit 130 (Ctrl-C) or 143 (SIGTERM), as a shell would."""
    from .experiment.runner import safe_state

    first = _resume_epoch(config, out)
    if first:
        typer.echo(f"interrupted: run {config.run_id} is resumable, {first} of {config.epochs} epochs "
                   f"stored; the same command resumes it from epoch {first}", err=True)
    elif safe_state(config, out).state == "done":  # stopped while the finished run dropped its checkpoint
        typer.echo(f"interrupted: run {config.run_id} had finished; the same command has nothing left to do",
                   err=True)
    else:
        typer.echo(f"interrupted: run {config.run_id} finished no epoch yet; the same command starts it again",
                   err=True)
    raise typer.Exit(code)


def _train_with_bar(config, out: Path, force: bool, stop_after: int | None, last: int) -> dict:
    """``run_one`` under a progress bar of its ``last`` epochs, a line per finished epoch above it."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    from .experiment.runner import run_one

    with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total} epochs"),
                  TimeElapsedColumn(), TimeRemainingColumn(), console=console, transient=True) as bar:
        job = bar.add_task("training", total=last)

        def report(row: dict) -> None:
            bar.console.print(_epoch_line(row, config.method), markup=False, highlight=False)
            bar.advance(job)

        try:
            with sigterm_as_interrupt():
                return run_one(config.to_dict(), str(out), force=force, on_epoch=report, stop_after=stop_after)
        except KeyboardInterrupt as interrupt:
            bar.stop()
            _say_train_interrupted(config, out, getattr(interrupt, "exit_code", 130))


def _say_trained(config, result: dict, last: int, out: Path) -> None:
    """What the run's training came to; exit status 1 where it failed."""
    if result["status"] == "skipped":
        console.print("already finished; nothing to do (--force retrains it)")
    elif result["status"] == "done" and last < config.epochs:
        console.print(f"stopped after epoch {last - 1} as asked: run {config.run_id} is resumable; the same command "
                      "without --stop-after trains the rest")
    elif result["status"] != "done":
        console.print(f"[red]{result['status']}[/red]: {result['error']} "
                      f"(traceback in {out}/runs/{config.run_id}/failed.json)" if result["error"] else result["status"])
        raise typer.Exit(1)


@app.command(short_help="train one run (or resume it)")
def train(
    task: str = typer.Option("dy-reaching", help=f"one of {', '.join(TASKS)}"),
    method: str = typer.Option("dher", help=f"one of {', '.join(METHODS)}"),
    velocity: float = typer.Option(None, help="goal speed (m/step; cells/step on dy-snake); default: the task's"),
    seed: int = typer.Option(0, min=0),
    epochs: int = typer.Option(None, help="default: the algorithm's (50 for DDPG, 200 for DQN)"),
    episodes_per_epoch: int = typer.Option(None, help="default: 100 (DDPG), 20 (DQN)"),
    test_episodes: int = typer.Option(None, help="default: 20 (DDPG), 10 (DQN)"),
    algo: str = typer.Option(None, help=f"one of {', '.join(ALGOS)}; default: ddpg, or dqn on dy-snake"),
    hp: list[str] = typer.Option(None, "--hp", help="hyperparameter override NAME=VALUE (repeatable), e.g. "
                                 "td_loss=squared (DQN: a squared TD loss, which keeps Dy-Snake's Q bounded; the "
                                 "companion's is huber) or goal_view=initial (DDPG: stock Baselines HER); "
                                 "`dherbench algos` lists every name, default and choice"),
    env: list[str] = typer.Option(None, "--env", help="task parameter NAME=VALUE (repeatable)"),
    results: Path = typer.Option(DEFAULT_RESULTS, "--results", help="results folder"),
    force: bool = typer.Option(False, help="retrain even if this run is already finished"),
    stop_after: int = typer.Option(None, "--stop-after", help="train only the run's first N epochs, on the "
                                   "schedule of all its --epochs (DQN's epsilon spans them all): the full run's "
                                   "first N bit for bit; the same command without it resumes the run"),
) -> None:
    """Train one run (resuming it if it was interrupted); writes <results>/runs/<run_id>/."""
    from .experiment.config import RunConfig
    from .experiment.plan import check_writable
    from .experiment.preflight import check_buildable

    try:
        config = RunConfig(
            task=task, method=method, seed=seed, velocity=velocity, algo=algo, epochs=epochs,
            episodes_per_epoch=episodes_per_epoch, test_episodes=test_episodes,
            hyperparameters=_parse_overrides(hp, "hyperparameter"), env_kwargs=_parse_overrides(env, "task"),
        ).resolved()
        if stop_after is not None:
            check_integer("--stop-after", stop_after)
        check_writable(results)
        check_buildable([config])
    except ValueError as error:
        _fail(str(error))
    last = config.epochs if stop_after is None else min(stop_after, config.epochs)
    console.print(f"run {config.run_id}: {config.task} / {config.method} ({config.algo}), velocity "
                  f"{config.velocity}, seed {config.seed}, {config.epochs} epochs -> {results}/runs/{config.run_id}")
    _say_resuming(config, results, force)
    result = _train_with_bar(config, results, force, stop_after, last)
    _say_trained(config, result, last, results)


# --- a grid's runs: run, sweep, status ------------------------------------------------------------------------


def _grid_name(grid, smoke: bool) -> str:
    return grid.name + (" (smoke)" if smoke else "")


def _expanded(grid_name: str, expansion, seeds: int | None, epochs: int | None, smoke: bool):
    """``expansion`` of the named grid, a bad name or option a one-line error."""
    from .experiment.grid import load_grid

    try:
        grid = load_grid(grid_name)
        found, skipped = expansion(grid, seeds=seeds, epochs=epochs, smoke=smoke)
    except ValueError as error:
        _fail(str(error))
    return grid, found, skipped


def _grid_runs(grid_name: str, seeds: int | None, epochs: int | None, smoke: bool):
    """The grid and its (cell, run) pairs, resolved with the training stack (as `run` launches them)."""
    from .experiment.grid import expand_cells

    return _expanded(grid_name, expand_cells, seeds, epochs, smoke)


def _grid_cells(grid_name: str, seeds: int | None, epochs: int | None, smoke: bool):
    """The grid and its (cell, run) pairs, the ids from an earlier resolution where one is recorded (no torch)."""
    from .experiment.run_ids import expand_recorded_cells

    return _expanded(grid_name, expand_recorded_cells, seeds, epochs, smoke)


def _readings(grid, cells) -> dict[str, str]:
    """run_id -> which of its method's cells the run is, as the figures' legends say it ("as published, goal at
    reset"; "" where the method has one cell): two runs of one task, method, velocity and seed are told apart."""
    return {run.run_id: grid.reading(cell.method, cell.variant) for cell, run in cells}


def _launch_options(jobs: int | None, launcher: str, address: str | None, force: bool):
    """The launch options, a bad one a one-line error."""
    from .experiment.launchers import LaunchOptions

    try:
        return LaunchOptions(jobs=jobs, launcher=launcher, force=force, ray_address=address)
    except ValueError as error:
        _fail(str(error))


def _print_plan(runs, states, costs, force: bool, readings: dict[str, str]) -> None:
    """--dry-run: each run not yet done (every run with --force), in launch order, with its cell, its state and
    the CPU time it has left."""
    from .progress import cell_name

    for run, state, cost in zip(runs, states, costs):
        if force or state.state != "done":
            lost = " (no checkpoint: trains again from epoch 0)" if state.resumable < state.epochs_done else ""
            _say(f"  {run.run_id}  {cell_name(run, readings)}  {state.state} {state.epochs_done}/"
                 f"{run.epochs}{lost}  about {cost / 60:.0f} CPU-min")


def _say_grid_interrupted(name: str, todo, out: Path, stopped) -> None:
    """One line: what finished, what resumes, what never started; exit 130 / 143 (1: a lost worker)."""
    import signal as signals

    from .experiment.plan import plan

    _, counts, _ = plan(todo, out)
    done = counts.get("done", 0)
    resumable = counts.get("partial", 0)
    rest = len(todo) - done - resumable
    cause = (f"stopped by {signals.Signals(stopped.signum).name}" if hasattr(stopped, "signum") else
             "stopped: a worker process died (the OOM killer? see dmesg)")
    console.print()
    typer.echo(f"{name}: {cause}: {done} of {len(todo)} runs finished, {resumable} resumable from their last "
               f"finished epoch, {rest} not started; the same command resumes", err=True)
    raise typer.Exit(stopped.exit_code)


def _launch(todo, out: Path, name: str, options, readings: dict[str, str]) -> None:
    """Train ``todo`` with the grid's progress on the console, then say how many finished; exit status: how many
    failed."""
    from .experiment.interrupt import Interrupted, WorkerLost
    from .experiment.launchers import launch
    from .experiment.preflight import check_buildable
    from .progress import GridProgress

    try:
        check_buildable(todo)
    except ValueError as error:
        _fail(str(error))
    progress = GridProgress(console, name, todo, out, options.workers, readings)
    try:
        with progress:
            results = launch(todo, out, options, on_update=progress.update)
    except ValueError as error:
        _fail(str(error))
    except (Interrupted, WorkerLost) as stopped:
        _say_grid_interrupted(name, todo, out, stopped)
    failed = [r for r in results if r["status"] in ("failed", "corrupt")]
    console.print()
    for r in failed:
        console.print(f"[red]{r['status']}[/red] {r['run_id']}: {r['error']}")
    console.print(f"{name}: {len(results) - len(failed)} of {len(results)} runs finished; {len(failed)} failed")
    if failed:
        raise typer.Exit(min(len(failed), 125))  # the exit status says how many failed


def _execute(grid, cells, skipped, out: Path, name: str, options, dry_run: bool) -> None:
    """The body shared by `run` and `sweep`: plan, then launch what is missing of ``cells`` ((cell, run) pairs)."""
    from .experiment.plan import check_writable, plan_runs

    runs = [run for _, run in cells]
    try:
        options.check_cluster(connect=not dry_run)
        check_writable(out)
    except ValueError as error:
        _fail(str(error))
    states, counts, costs = plan_runs(runs, out)
    for line in skipped:
        console.print(f"[yellow]skipped[/yellow] {line}")
    todo = [r for r, s in zip(runs, states) if options.force or s.state not in ("done", "running")]
    summary = ", ".join(f"{n} {state}" for state, n in sorted(counts.items()))
    console.print(f"{name}: {len(runs)} runs ({summary}); {len(todo)} to run; about {cpu_hours(sum(costs))} left "
                  f"-> {out}")
    for s in states:
        if s.state == "corrupt":
            console.print(f"[red]corrupt[/red] {s.detail} (left in place; --force retrains it)")
    if dry_run:
        _print_plan(runs, states, costs, options.force, _readings(grid, cells))
    elif todo:
        _launch(todo, out, name, options, _readings(grid, cells))


# The options `run` and `sweep` share, defined once.
Jobs = Annotated[int | None, typer.Option(help="parallel runs (default: the number of cores)")]
Launcher = Annotated[str, typer.Option(help="local, ray or slurm")]
Address = Annotated[str | None, typer.Option(help="Ray cluster address to join (ray launcher)")]
Results = Annotated[Path | None, typer.Option("--results", help=RESULTS_HELP, show_default=False)]
DryRun = Annotated[bool, typer.Option(help="print the plan only")]
Force = Annotated[bool, typer.Option(help="retrain finished runs too")]


@app.command(short_help="every missing or unfinished run of a grid")
def run(
    grid: str = typer.Argument(..., help=f"a shipped grid ({', '.join(available_grids())}) or a .toml path"),
    seeds: int = typer.Option(None, help="seeds per cell (default: the grid's; 1 with --smoke)"),
    epochs: int = typer.Option(None, help="epochs per run (default: the grid's schedule)"),
    jobs: Jobs = None,
    launcher: Launcher = "local",
    address: Address = None,
    results: Results = None,
    smoke: bool = typer.Option(False, help="1 seed, 2 tiny epochs: every method and task in minutes"),
    dry_run: DryRun = False,
    force: Force = False,
) -> None:
    """Run every missing or incomplete run of a grid; finished runs are skipped."""
    spec, cells, skipped = _grid_runs(grid, seeds, epochs, smoke)
    options = _launch_options(jobs, launcher, address, force)
    _execute(spec, cells, skipped, _results(results, smoke), _grid_name(spec, smoke), options, dry_run)


@app.command(short_help="a one-factor sweep built on the fly")
def sweep(
    factor: str = typer.Argument(..., help="the factor to sweep: velocity"),
    task: str = typer.Option(None, help="default: dy-reaching"),
    values: str = typer.Option(None, help="comma-separated values (default: the paper's 0.001,0.011,0.016)"),
    methods: str = typer.Option(None, help="comma-separated methods (default: plain,her,herplus,dher)"),
    seeds: int = typer.Option(None, help="seeds per cell (default: the shipped grid's, 5)"),
    epochs: int = typer.Option(None, help="epochs per run (default: the shipped grid's schedule)"),
    jobs: Jobs = None,
    launcher: Launcher = "local",
    address: Address = None,
    results: Results = None,
    smoke: bool = typer.Option(False, help="1 seed (unless --seeds), 2 tiny epochs"),
    dry_run: DryRun = False,
    force: Force = False,
) -> None:
    """A one-factor sweep: the shipped grid of the factor (`velocity`: its cells, the baselines as published among
    them), with what the options change; the same path as `run`, then the sweep's own figure (final success and
    AUC against the factor) into <results>/figures."""
    from .experiment.grid import expand_cells, sweep_grid

    try:
        grid = sweep_grid(factor, task, values, methods, 1 if smoke and seeds is None else seeds)
        cells, skipped = expand_cells(grid, seeds=grid.seeds, epochs=epochs, smoke=smoke)
    except ValueError as error:
        _fail(str(error))
    options = _launch_options(jobs, launcher, address, force)
    _execute(grid, cells, skipped, _results(results, smoke), _grid_name(grid, smoke), options, dry_run)
    if not dry_run:
        from .analysis.drawing import make_figures
        from .analysis.sweep_figure import sweep_figure_spec

        try:
            _print_figures(make_figures(_results(results, smoke), [sweep_figure_spec(grid)]))
        except OSError as error:
            _fail_output(error, "the sweep's figure")


_STATE_COLOURS = {"done": "green", "running": "cyan", "partial": "yellow", "failed": "red", "corrupt": "red"}


def _print_status(listing) -> None:
    """A ``Status`` as a table, a line per run, then each run's detail and the tally."""
    _say(f"{listing.name}: {len(listing.rows)} runs")
    table = Table(box=None, pad_edge=False)
    columns = listing.columns()
    for column in columns:
        # a long variant wraps in a narrow terminal rather than lose its end to an ellipsis
        table.add_column(column, no_wrap=column != "variant", justify="right" if column in (
            "velocity", "seed", "epochs", "CPU time") else "left")
    for row in listing.rows:
        colour = _STATE_COLOURS.get(row.state.state, "default")
        table.add_row(*(f"[{colour}]{cell}[/{colour}]" if column == "state" else cell
                        for column, cell in zip(columns, row.cells(listing.has_variants))))
    _print_table(table)
    for line in listing.notes():
        _say(line)
    console.print(listing.tally())


@app.command(short_help="where each stored or planned run stands")
def status(
    grid: str = typer.Argument(None, help="a grid name or path; default: every run stored under --results"),
    results: Path = typer.Option(None, "--results", help=RESULTS_HELP, show_default=False),
    seeds: int = typer.Option(None, help="seeds per cell (default: the grid's)"),
    epochs: int = typer.Option(None, help="epochs per run (default: the grid's)"),
    smoke: bool = typer.Option(False, help="the grid's smoke form"),
    as_json: bool = typer.Option(False, "--json", help="machine-readable output"),
) -> None:
    """Per run: done / running / partial / failed / missing / corrupt, epochs and CPU time.

    A run's variant names what it sets apart from its method's and task's defaults (goal_view=initial,
    td_loss=squared, speed_unit=arc); with a grid, the grid's variant and the settings the grid gives every
    cell. Without a grid the runs come by task, method, velocity, variant and seed.

    Reads only: works on read-only storage; an unreadable run folder is named and skipped. A grid's run ids
    are resolved once (which loads torch) and then read from a record in the user's cache folder.
    """
    from .experiment.inventory import grid_status, stored_status

    out = _results(results, smoke)
    if not out.is_dir() and not as_json:  # a mistyped --results reads as "nothing stored": say so
        console.print(f"[yellow]warning[/yellow]: no results folder {out}: nothing is stored there; give --results "
                      "the folder the runs went to", highlight=False)
    if grid is None:
        listing = stored_status(out)
    else:
        spec, cells, _ = _grid_cells(grid, seeds, epochs, smoke)
        listing = grid_status(spec, cells, out, _grid_name(spec, smoke))
    if as_json:
        typer.echo(to_json(listing.json()))
    else:
        _print_status(listing)


# --- stored runs: migrate, verify -----------------------------------------------------------------------------


@app.command()
def migrate(
    results: list[Path] = typer.Option(None, "--results", help="results folder(s) to re-key (repeatable); default: "
                                       "results/ and every benchmarks/results/*/ here"),
    dry_run: bool = typer.Option(False, help="say what would be done, change nothing"),
) -> None:
    """Re-key stored runs under the current run-id rule, from their own config.json; says what it did per run."""
    from .experiment.migrate import migrate_folder

    folders = results or [Path("results"), *sorted(Path("benchmarks/results").glob("*/"))]
    folders = [f for f in folders if (f / store.RUNS).is_dir()]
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


def _verify_targets(runs: list[str], grid: str | None, sample: int | None, results: Path, here: dict):
    """(the stored runs to check: those named, or ``sample`` of the grid's; "skipped ..." for each of the grid's
    that cannot be), each checked up front to be one today's code trains again under its id."""
    from .experiment import verify as checks

    skipped = []
    try:
        if grid is None:
            targets = checks.named_runs(results, runs, here)
        else:
            spec, cells, _ = _grid_runs(grid, None, None, False)
            targets, skipped = checks.grid_runs(results, [run.run_id for _, run in cells], here)
            if not targets:
                raise ValueError(f"grid {spec.name} has no stored runs under {results / store.RUNS}; "
                                 f"`dherbench run {grid}` trains them (or give the right --results)")
            if sample is not None:
                targets = checks.sample(targets, sample)
        for target in targets:
            checks.request(target)
    except ValueError as error:
        _fail(str(error))
    return targets, skipped


def _retrain(checked, epochs: int) -> list:
    """Each run's verdict, a line per run as it is checked (a spinner in a terminal); Ctrl-C or SIGTERM stops
    with exit 130 / 143, the temporary folder going with it."""
    from .experiment import verify as checks

    verdicts = []
    try:
        with sigterm_as_interrupt():
            for k, t in enumerate(checked, 1):
                head, n = f"[{k}/{len(checked)}] {t.run_id} {t.describe()}", min(epochs, t.epochs_stored)
                if console.is_terminal:
                    with console.status(f"{head}: retraining {n} epoch(s)") as spinner:
                        def show(row, head=head, n=n, spinner=spinner):
                            spinner.update(f"{head}: epoch {row['epoch'] + 1}/{n} trained")
                        verdicts.append(checks.verify(t, epochs, on_epoch=show))
                    _say(f"{head}: {verdicts[-1].result()}")  # the spinner leaves no line behind
                else:
                    _say(f"{head}: retraining {n} epoch(s)")
                    verdicts.append(checks.verify(t, epochs))
    except KeyboardInterrupt as interrupt:
        typer.echo("interrupted: nothing stored was written", err=True)
        raise typer.Exit(getattr(interrupt, "exit_code", 130)) from None
    return verdicts


def _print_verdicts(verdicts, epochs: int, skipped: int) -> None:
    """The verdicts as a table, then each one's details and the summary; exit status 1 where one failed."""
    from .experiment import verify as checks

    table = Table(box=None, pad_edge=False)
    for column in checks.ROW_COLUMNS:
        table.add_column(column, no_wrap=True, justify="right" if column in ("seed", "epochs") else "left")
    for v in verdicts:
        colour = "green" if v.identical else "red" if v.failed else "yellow"
        *cells, result = v.row()
        table.add_row(*cells, f"[{colour}]{result}[/{colour}]")
    _print_table(table)
    for line in [line for v in verdicts for line in v.lines()] + [checks.summary(verdicts, epochs, skipped)]:
        _say(line)
    if any(v.failed for v in verdicts):
        raise typer.Exit(1)


@app.command(short_help="retrain stored runs' first epochs, compare metrics")
def verify(
    runs: list[str] = typer.Argument(..., metavar="RUN_ID|GRID", help="run ids (or unique prefixes), or one "
                                     f"grid: a shipped grid ({', '.join(available_grids())}) or a .toml path"),
    epochs: int = typer.Option(VERIFY_EPOCHS, "--epochs", help="epochs to train again and compare, from the first"),
    sample: int = typer.Option(None, "--sample", help="with a grid: check K of its stored runs, those made on "
                               "this machine's CPU type first (default: all)"),
    any_cpu: bool = typer.Option(False, "--any-cpu", help="check runs made on another or no recorded CPU type "
                                 "too; their differences are reported, not failed"),
    results: Path = typer.Option(DEFAULT_RESULTS, "--results", help="results folder (only read)"),
) -> None:
    """Train stored runs' first epochs again from their recipes and compare the metrics, column by column
    (timing aside), with the stored ones.

    Each run is the full run stopped after --epochs: its schedule (DQN's epsilon) stays the full run's. It costs
    the retraining: seconds per Dy-Snake epoch, about a minute of CPU per Fetch epoch, per run. Training goes to
    a temporary folder, removed afterwards; nothing stored is written. Bits hold per CPU type: runs made on
    another are skipped unless --any-cpu. Exit status: 0 all identical, 1 some differ, 2 bad input.
    """
    from .experiment import provenance
    from .experiment import verify as checks

    grid = runs[0] if len(runs) == 1 and (runs[0] in available_grids() or runs[0].endswith(".toml")) else None
    try:
        check_integer("--epochs", epochs)
        if sample is not None and grid is None:
            raise ValueError("--sample picks runs of a grid: give one grid name or .toml path, or leave --sample out")
        if sample is not None:
            check_integer("--sample", sample)
    except ValueError as error:
        _fail(str(error))
    here = provenance.cpu()
    targets, skipped = _verify_targets(runs, grid, sample, results, here)
    for line in skipped + [line for t in targets for line in t.notes(any_cpu)]:
        _say(line)
    checked = [t for t in targets if any_cpu or t.expected_identical]
    if not checked:
        _fail(f"no run made on this machine's CPU type ({checks.cpu_text(here)}) to check; --any-cpu checks the "
              "others anyway (their differences do not fail)")
    _say(f"verify: {len(checked)} run(s), the first {epochs} epoch(s) of each trained again in a temporary folder "
         f"(about {cpu_hours(checks.cpu_seconds(checked, epochs, results))}); nothing stored is written")
    _print_verdicts(_retrain(checked, epochs), epochs, len(targets) - len(checked))


# --- analysis: plot, report, render (dherbench.analysis) ------------------------------------------------------


def _require_runs(results: Path) -> None:
    """Plot and report read stored runs: a mistyped or empty folder is an error, and nothing is created."""
    runs = results / store.RUNS
    if not runs.is_dir() or not any(runs.glob(f"*/{store.METRICS}")):
        _fail(f"no stored runs under {runs} (a mistyped --results? runs are stored by `dherbench train` and "
              "`dherbench run`)")


class _PlotCommand(TyperCommand):
    """`plot`, whose help lists the figure ids of the registry, read only when the help is shown: the registry's
    package loads pandas and scipy, which the other commands, and the training workers that import this module,
    do without."""

    def format_help(self, ctx, formatter) -> None:
        from .analysis.figures import FIGURES

        [figures] = [param for param in self.params if param.name == "figures"]
        figures.help = f"figure ids: {' '.join(FIGURES)} (default: all)"
        super().format_help(ctx, formatter)


@app.command(cls=_PlotCommand, short_help="the paper's figures from stored metrics")
def plot(
    figures: list[str] = typer.Argument(None),  # its help: ``_PlotCommand``
    results: Path = typer.Option(DEFAULT_RESULTS, "--results", help="results folder (reads runs/, writes figures/)"),
    format: str = typer.Option("png", "--format", help="png, pdf or svg"),
    smooth: int = typer.Option(None, "--smooth", help="curves as the mean of the last N evaluations (1: raw; "
                               "default: the figure's, 5 on Dy-Snake, 1 elsewhere); the caption names it"),
) -> None:
    """Draw the paper's figures from stored metrics into <results>/figures/fig<id>.<format>."""
    from .analysis.curve_plots import check_smooth
    from .analysis.drawing import make_figures
    from .analysis.figures import get_figure
    from .analysis.plotting import check_format

    try:
        for figure_id in figures or []:
            get_figure(figure_id)
        check_format(format)
        if smooth is not None:
            check_smooth(smooth)
    except ValueError as error:
        _fail(str(error))
    _require_runs(results)
    try:
        drawn = make_figures(results, figures or None, format, smooth=smooth)
    except ValueError as error:
        _fail(str(error))
    except OSError as error:
        _fail_output(error, "the figures")
    _print_figures(drawn)


@app.command(short_help="REPORT.md: score tables and claim verdicts")
def report(results: Path = typer.Option(DEFAULT_RESULTS, "--results", help="results folder"),
           readme: Path | None = typer.Option(None, "--readme", help="also rewrite this README's results block "
                                              "(between its two `<!-- results: ... -->` lines) from the same runs")
           ) -> None:
    """Write <results>/REPORT.md: per figure a score table, and a verdict on each of the paper's claims.

    With --readme, the README's results summary (each claim's verdicts, the "why" sections' answers, the
    figures) is generated from the same evaluation, so README and REPORT.md never disagree.
    """
    from .analysis.report import READINGS, write_report
    from .analysis.summary import check_readme, readme_summary, write_readme

    _require_runs(results)
    try:
        if readme is not None:
            check_readme(readme)  # before anything is written
        written = write_report(results)
        if readme is not None:
            relative = os.path.relpath(results.resolve(), readme.resolve().parent).replace(os.sep, "/")
            states = {figure.id: figure.state for figure in written.figures}
            write_readme(readme, readme_summary(written.claims, written.sections, written.complete_runs, relative,
                                                states))
    except ValueError as error:
        _fail(str(error))
    except OSError as error:
        _fail_output(error, "the report")
    for claim in written.claims:
        verdicts = "; ".join(f"{name}: {claim.reading_summary(name)}" for name in READINGS
                             if claim.reading_headline(name) != "-")
        _say(f"claim {claim.claim.number}: {verdicts}")
    _say(f"report: {written.path}")
    if readme is not None:
        _say(f"results summary: {readme}")


@app.command(short_help="a GIF of a finished run's policy")
def render(
    run: str = typer.Argument(..., help="a run_id or a unique prefix of one (see `dherbench status`)"),
    results: Path = typer.Option(DEFAULT_RESULTS, "--results", help="results folder"),
    episodes: int = typer.Option(3, min=1, help="deterministic episodes to record"),
    gif: Path = typer.Option(None, "--gif", help="GIF path (default: <results>/runs/<run_id>/policy.gif)"),
) -> None:
    """Record a finished run's deterministic policy as a GIF."""
    from .analysis.render import render_run

    try:
        result = render_run(results, run, episodes=episodes, out=gif)
    except ValueError as error:
        _fail(str(error))
    except OSError as error:
        _fail_output(error, "the GIF")
    _say(f"{result.path}: {result.episodes} episode(s), {result.successes} successful, {result.frames} "
         f"frames (every {result.stride}. step), {result.bytes / 1024:.0f} KB")


def main() -> None:
    """The console script: the app, with a library that lacks what dherbench relies on as one line."""
    from .seam import SeamError

    try:
        app()
    except SeamError as error:
        typer.echo(f"error: {error}", err=True)
        raise SystemExit(2) from None
