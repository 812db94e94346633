"""The `dherbench` command line: thin wrappers, one library call per command."""

from __future__ import annotations

import typer
from rich.console import Console
from rich.table import Table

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


def main() -> None:  # pragma: no cover
    app()
