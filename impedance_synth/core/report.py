"""Terminal tables for results (rich).  Only the CLI and notebooks import this.

Text from specs and results (names, labels, units, claims) is escaped: rich shows it
literally instead of reading ``[...]`` in it as markup.  Poses are numbered from 1.
"""

from __future__ import annotations

from rich.markup import escape
from rich.table import Table

__all__ = ["print_claims"]


def _fmt(x, digits: int = 5) -> str:
    return "—" if x is None else f"{x:.{digits}g}"


def print_claims(report, console, *, title: str) -> None:
    """A table of a report's claims (name, holds, detail)."""
    t = Table(title=title)
    t.add_column("claim")
    t.add_column("holds")
    t.add_column("detail")
    for c in report.claims:
        if c.required:
            holds = "[green]yes[/]" if c.holds else "[red]NO[/]"
        else:  # reported for information: does not decide the verdict
            holds = "info: yes" if c.holds else "[yellow]info: no[/]"
        t.add_row(escape(c.name), holds, escape(c.detail))
    console.print(t)
