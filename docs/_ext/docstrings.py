"""Read the package's plain-text docstrings as they are meant: ``|x|`` is an absolute value.

The docstrings write norms and absolute values the mathematical way (``|ζ − ξ|``, ``|λ|``);
reStructuredText would read ``|...|`` as a substitution reference.  This hook, run after numpydoc
(priority 600), escapes every ``|`` of a docstring line outside inline literals (````...````),
literal blocks (after ``::``) and grid tables, so it prints as written.
"""

from __future__ import annotations

import re

_LITERAL = re.compile(r"(``.+?``)")


def _escape(line: str) -> str:
    parts = _LITERAL.split(line)
    return "".join(p if p.startswith("``") else re.sub(r"(?<!\\)\|", r"\\|", p) for p in parts)


def escape_bars(app, what, name, obj, options, lines: list[str]) -> None:
    literal_indent: int | None = None
    expect_literal = False
    for i, line in enumerate(lines):
        stripped = line.strip()
        indent = len(line) - len(line.lstrip())
        if literal_indent is not None:
            if not stripped or indent > literal_indent:
                continue
            literal_indent = None
        if expect_literal and stripped:
            expect_literal = False
        if stripped.endswith("::"):
            literal_indent, expect_literal = indent, True
        if stripped.startswith(("+-", "+=")) or (stripped.startswith("|") and stripped.endswith("|")
                                                  and stripped.count("|") > 2):
            continue
        if "|" in line:
            lines[i] = _escape(line)


def setup(app):
    app.connect("autodoc-process-docstring", escape_bars, priority=600)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
