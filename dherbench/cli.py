"""The `dherbench` command line: thin wrappers, one library call per command."""

from __future__ import annotations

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
        vmax = "-" if spec.max_velocity is None else f"{spec.max_velocity:.4f}"
        table.add_row(spec.name, spec.env_id, spec.paper_name, "DQN" if spec.discrete else "DDPG", vmax, params)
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
) -> None:
    """Train one run; writes <out>/runs/<run_id>/{config.json, metrics.parquet}."""
    from .experiment.config import RunConfig
    from .experiment.train import train as train_run

    try:
        config = RunConfig(
            task=task, method=method, seed=seed, velocity=velocity, algo=algo, epochs=epochs,
            episodes_per_epoch=episodes_per_epoch, test_episodes=test_episodes,
            hyperparameters=_parse_overrides(hp, "hyperparameter"), env_kwargs=_parse_overrides(env, "task"),
        ).resolved()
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

        try:
            train_run(config, out=out, on_epoch=report)
        except ValueError as error:
            _fail(str(error))


def main() -> None:  # pragma: no cover
    app()
