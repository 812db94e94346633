"""What every figure's drawing shares: matplotlib loaded on first use, each method's colour and line style, the
footnote, and the file written atomically and the same for the same runs.

The figure kinds' own drawing (``curve_plots``, ``final_plots``, ``sweep_figure``) builds on these, so a method
looks the same in every figure.
"""

from __future__ import annotations

from pathlib import Path

from .figure_data import MethodData

FORMATS = ("png", "pdf", "svg")
# One colour per method in every figure (matplotlib's tab10 entries).
METHOD_COLORS = {
    "plain": "#1f77b4",
    "her": "#ff7f0e",
    "dense": "#2ca02c",
    "dense2": "#9467bd",
    "herplus": "#8c564b",
    "dher": "#d62728",
}
# Line style and marker per method: identical curves (DDPG+HER under DHER at 1.0) stay distinguishable.
METHOD_STYLES = {
    "plain": ("-", "o"),
    "her": ("--", "s"),
    "dense": ("-.", "^"),
    "dense2": (":", "v"),
    "herplus": ((0, (5, 1, 1, 1)), "D"),
    "dher": ((0, (1, 1.5)), "*"),
}
# A variant's curve: its method's colour and marker (hollow), with one of these line styles.
VARIANT_LINESTYLES = ((0, (6, 2)), (0, (2, 2)), (0, (8, 2, 2, 2)))


def check_format(fmt: str) -> str:
    if fmt not in FORMATS:
        raise ValueError(f"unknown format {fmt!r}; choose one of {', '.join(FORMATS)}")
    return fmt


def pyplot():
    """matplotlib.pyplot on the file-only Agg backend (imported here, on first use: reading runs needs none)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def cell_style(m: MethodData) -> tuple:
    """(linestyle, marker, marker face) of a cell: the method's own, or its variant's (hollow markers); in a
    ``line_by`` figure a variant that sets only that setting is drawn as its method (its panel tells it)."""
    linestyle, marker = METHOD_STYLES.get(m.method, ("-", "o"))
    if m.variant is None or m.variant_index < 0:
        return linestyle, marker, None
    return VARIANT_LINESTYLES[m.variant_index % len(VARIANT_LINESTYLES)], marker, "white"


def footnote(parts: list[str], width: int = 120, limit: int = 4) -> str:
    """The text under a figure: its parts wrapped at ``width``, at most ``limit`` lines."""
    import textwrap

    lines = [line for part in parts if part for line in textwrap.wrap(part, width)]
    if len(lines) > limit:
        lines = lines[: limit - 1] + ["... (the full list: `dherbench plot` output and REPORT.md)"]
    return "\n".join(lines)


def save_figure(fig, path: Path) -> None:
    """Atomically (a full disk leaves the old figure, never half a new one)."""
    from ..experiment import store

    fmt = path.suffix.lstrip(".")
    # no creation date in the file: the same runs draw the same bytes
    metadata = {"pdf": {"CreationDate": None}, "svg": {"Date": None}}.get(fmt)
    store.atomic_write(path, lambda tmp: fig.savefig(tmp, format=fmt, metadata=metadata))
