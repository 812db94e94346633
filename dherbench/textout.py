"""Plain-text layout that reads the same in a terminal, a pipe and a log file.

Lines are packed from whole items (a parameter, a run id, a name), never cut
inside one, to the console's width (80 in a pipe unless COLUMNS says
otherwise). Click's help wrapper is told not to break names at hyphens
("dy-\\nsnake").
"""

from __future__ import annotations

import json

import click.formatting
from click._textwrap import TextWrapper


def pack(items: list[str], width: int, indent: str = "", separator: str = ", ", hanging: str | None = None
         ) -> list[str]:
    """``items`` joined by ``separator`` into lines of at most ``width`` characters.

    An item is never split (one longer than ``width`` gets a line of its own).
    ``indent`` starts the first line, ``hanging`` (default: ``indent``) the others.
    """
    mark, glue = separator.rstrip(), separator[len(separator.rstrip()):]
    hanging = indent if hanging is None else hanging
    lines, line = [], ""
    for k, item in enumerate(items):
        piece = item + (mark if k + 1 < len(items) else "")
        prefix = hanging if lines else indent
        if line and len(prefix) + len(line) + len(glue) + len(piece) > width:
            lines.append(prefix + line)
            line = piece
        else:
            line = f"{line}{glue}{piece}" if line else piece
    if line:
        lines.append((hanging if lines else indent) + line)
    return lines


def cpu_hours(seconds: float) -> str:
    """CPU time as a person reads it: in CPU-minutes below a tenth of an hour, in CPU-hours from there."""
    return f"{seconds / 3600:.1f} CPU-hours" if seconds >= 360 else f"{seconds / 60:.1f} CPU-minutes"


def to_json(data) -> str:
    """Machine-readable output: tuples as lists, anything else JSON lacks as its repr."""
    return json.dumps(data, indent=2, default=repr)


class _WholeWordWrapper(TextWrapper):
    """Click's wrapper with ``break_on_hyphens=False``: option names and task names stay whole."""

    def __init__(self, *args, **kwargs):
        kwargs["break_on_hyphens"] = False
        kwargs.setdefault("break_long_words", False)
        super().__init__(*args, **kwargs)


def keep_words_whole_in_help() -> None:
    click.formatting.TextWrapper = _WholeWordWrapper
