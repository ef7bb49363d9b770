"""Numbers, tables and lines on the console, shown literally.

Text that comes from specs, results or messages (names, labels, details) is never read as rich
markup: every cell made here is escaped, and `literal` prints a line with markup off.  The only
markup is the package's own colour tags (`verdict`).
"""

from __future__ import annotations

import math
from collections.abc import Collection, Sequence

from rich.markup import escape
from rich.table import Table

__all__ = ["fmt", "pct", "cell", "text", "new_table", "verdict", "literal"]

#: Shown for a number that does not exist (None) or is not finite.
MISSING = "—"


def fmt(x, digits: int = 4) -> str:
    """A number with ``digits`` significant digits; `MISSING` for None or a non-finite number; other values as text."""
    if x is None:
        return MISSING
    if isinstance(x, (int, float)) and not isinstance(x, bool):
        return f"{x:.{digits}g}" if math.isfinite(x) else MISSING
    return str(x)


def pct(x, digits: int = 3) -> str:
    """A fraction as a percentage (`fmt` of 100 x)."""
    return MISSING if x is None else fmt(100 * x, digits)


def cell(x, digits: int = 4) -> str:
    """`fmt` for a table cell, escaped."""
    return escape(fmt(x, digits))


def text(x) -> str:
    """Any value as an escaped cell."""
    return escape(str(x))


def new_table(title: str | None, columns: Sequence[str], *, left: Collection[str] = ()) -> Table:
    """A table with an escaped ``title`` and ``columns``, right-aligned but those in ``left``."""
    t = Table(title=None if title is None else escape(title))
    for col in columns:
        t.add_column(escape(col), justify="left" if col in left else "right")
    return t


def verdict(holds: bool, required: bool = True) -> str:
    """The tag of a check: ``ok`` / ``FAIL`` (required), ``info: yes`` / ``info: no`` (for information)."""
    if required:
        return "[green]ok[/]" if holds else "[red]FAIL[/]"
    return "info: yes" if holds else "info: no"


def literal(console, line: str, *, wrap: bool = True) -> None:
    """Print ``line`` as it is (no markup, no highlighting); ``wrap=False``: on one line, for grep."""
    console.print(line, highlight=False, markup=False, soft_wrap=not wrap)
