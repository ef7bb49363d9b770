"""Numbers, cells, tables and lines on the terminal (rich): the one place they are formatted.

Every method's ``report.py`` and the command line format with these.  Text that comes from
specs, results or messages (names, labels, units, claims, reasons) is never read as rich
markup: every cell made here is escaped, and `literal` prints a line with markup off.  The
only markup is the package's own colour tags (`verdict`, `holds_tag`, `claims_verdict`,
`status_cell`).  Poses and modes are numbered from 1.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Collection, Iterable, Sequence

from rich.markup import escape
from rich.table import Table

__all__ = [
    "MISSING", "fmt", "fmt_vec", "pct", "cell", "text", "new_table", "verdict", "holds_tag", "claims_verdict",
    "status_cell", "literal", "print_claims",
]

#: Shown for a number that does not exist (None) or is not a number (NaN).
MISSING = "—"


def fmt(x, digits: int = 4) -> str:
    """A number as text: ``digits`` significant digits for a real, integers in full.

    None and NaN are `MISSING`, ±inf are ``∞`` / ``-∞``; any other value is ``str(x)``.
    """
    if x is None:
        return MISSING
    if isinstance(x, bool) or not isinstance(x, numbers.Real):
        return str(x)
    if isinstance(x, numbers.Integral):
        return str(int(x))
    if math.isnan(x):
        return MISSING
    if math.isinf(x):
        return "∞" if x > 0 else "-∞"
    return f"{x:.{digits}g}"


def fmt_vec(xs: Iterable, digits: int = 4, *, brackets: bool = True) -> str:
    """A vector (a pose, gains) as ``[x1, x2, …]``, ``digits`` significant digits each (not escaped).

    Every entry is shown as the number it is, ``nan`` and ``inf`` included; ``brackets=False``
    leaves the brackets out.
    """
    body = ", ".join(f"{float(x):.{digits}g}" for x in (xs if xs is not None else ()))
    return f"[{body}]" if brackets else body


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


def holds_tag(holds: bool | None, required: bool = True) -> str:
    """The tag of a claim: ``yes`` / ``NO`` (required), ``info: yes`` / ``info: no`` (for information).

    None (not checked) is `MISSING`.
    """
    if holds is None:
        return MISSING
    if required:
        return "[green]yes[/]" if holds else "[red]NO[/]"
    return "info: yes" if holds else "[yellow]info: no[/]"  # does not decide the verdict


def claims_verdict(passed: bool) -> str:
    """``every claim holds`` (green) or ``a claim fails`` (red): the last word of a result's tables."""
    return "[green]every claim holds[/]" if passed else "[red]a claim fails[/]"


def status_cell(status, ok: str = "solved") -> str:
    """A status as an escaped cell, red unless it is ``ok``."""
    s = text(status)
    return s if status == ok else f"[red]{s}[/]"


def literal(console, line: str, *, wrap: bool = True) -> None:
    """Print ``line`` as it is (no markup, no highlighting); ``wrap=False``: on one line, for grep."""
    console.print(line, highlight=False, markup=False, soft_wrap=not wrap)


def print_claims(report, console, *, title: str) -> None:
    """A table of a report's claims (name, holds, detail); ``title`` is escaped."""
    t = new_table(title, ("claim", "holds", "detail"), left={"claim", "holds", "detail"})
    for c in report.claims:
        t.add_row(text(c.name), holds_tag(c.holds, c.required), text(c.detail))
    console.print(t)
