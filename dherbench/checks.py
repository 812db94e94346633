"""The value checks every layer shares: what counts as a number and as an integer, written once.

A bool is never a number here (Python counts ``True`` as 1, but ``epochs=True``
is a mistake, not one epoch). A whole float is the integer it holds (``20.0``
is 20: TOML, JSON and a ``--hp`` literal may spell a count either way), and
numpy's scalars count as Python's do. Every integer check fails with the one
wording ``NAME must be an integer >= MINIMUM, got VALUE``.
"""

from __future__ import annotations

import math
import numbers


def is_number(value) -> bool:
    """A real number (int, float, numpy scalar), not a bool."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def as_integer(value) -> int | None:
    """The integer a whole number holds (``20.0``: 20); None for anything else (a bool, 2.5, NaN, "3")."""
    if not is_number(value):
        return None
    if isinstance(value, numbers.Integral):
        return int(value)
    return int(value) if math.isfinite(value) and value == int(value) else None


def is_integer(value, minimum: int = 1) -> bool:
    """Whether ``value`` is a whole number >= ``minimum`` (``check_integer`` without the error)."""
    number = as_integer(value)
    return number is not None and number >= minimum


def check_integer(name: str, value, minimum: int = 1) -> int:
    """``value`` as an int where it is a whole number >= ``minimum``, else a one-line ``ValueError`` naming it."""
    if not is_integer(value, minimum):
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return as_integer(value)
