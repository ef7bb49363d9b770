"""``impedance-synth compare-bounds SPEC``: LMI 2 and the exact per-pose design side by side.

Named apart from ``impedance-synth compare`` (several designs on one simulated disturbance).
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from impedance_synth.cli.common import console, fail


def compare(
    spec: Path = typer.Argument(..., help="YAML task spec (method: hinf, structure: diagonal)"),
    solver: Optional[str] = typer.Option(None, help="LMI solver: CVXOPT, CLARABEL, SCS or MOSEK (overrides the spec)"),
    objective: Optional[str] = typer.Option(None, help="feasibility or compliant (overrides synthesis.objective)"),
) -> None:
    """Solve a spec with synthesis.bound lmi and exact; print k, b, LMI bound, true worst norm, scale s, time."""
    from impedance_synth.methods.hinf.compare import compare_file, print_comparison

    comp = compare_file(spec, solver=solver, objective=objective)
    print_comparison(comp, console)
    if not comp.passed:
        fail("the independent verification of a design failed (see the table)", 1)


def register(app: typer.Typer) -> None:
    """Add ``compare-bounds`` to ``app``."""
    app.command("compare-bounds")(compare)
