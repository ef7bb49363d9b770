"""The design commands: ``solve``, ``verify``, ``demo`` and ``problems``."""

from __future__ import annotations

import importlib.resources
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Optional

import typer
from rich.markup import escape

from impedance_synth.cli.common import console, fail
from impedance_synth.core.report import claims_verdict, literal, new_table, print_claims, text
from impedance_synth.core.errors import SpecError

_COMMANDS: list = []


def _command(f):
    _COMMANDS.append(f)
    return f


DEMO_PROBLEM = "larby_two_link_gamma10.yaml"

#: Larby & Forni §V-A, the table after Fig. 4: the paper's own 2-link gains at γ = 10.
PAPER_TWO_LINK_GAMMA10 = ([35.38, 293.61], [31.2, 14.32])


#: Seconds a solve runs before its progress line appears (a quick solve prints none).
PROGRESS_DELAY_S = 1.0


def round_text(r) -> str:
    """One progress line of the constraint generation over poses (a ``Round``)."""
    parts = [f"round {r.rounds}: working set {r.size} of {r.n_poses} poses, {r.solves} SDP(s)"]
    if r.gamma is not None:
        parts.append(f"γ = {r.gamma:.6g}")
    if r.worst is not None:
        parts.append(f"largest λ_max(M̄) over the poses {r.worst:.3g}")
    return ", ".join(parts)


@contextmanager
def progress_line(delay_s: float = PROGRESS_DELAY_S):
    """A callback that shows each round on one transient rich status line, from ``delay_s`` on."""
    t0 = time.monotonic()
    status = None

    def report(r) -> None:
        nonlocal status
        if status is None:
            if time.monotonic() - t0 < delay_s:
                return
            status = console.status("")
            status.start()
        status.update(escape(round_text(r)))

    try:
        yield report
    finally:
        if status is not None:
            status.stop()


def _solve(path: Path, options: dict, *, quiet: bool = False):
    from impedance_synth.methods.registry import method_module, method_of_file

    module = method_module(method_of_file(path))
    options = {k: v for k, v in options.items() if v is not None}
    if quiet or "progress" not in getattr(module, "SOLVE_OPTIONS", ()):
        return module, module.solve_file(path, **options)
    with progress_line() as report:
        return module, module.solve_file(path, progress=report, **options)


@_command
def solve(
    spec: Path = typer.Argument(..., help="YAML task spec"),
    out: Path = typer.Option(Path("results"), "-o", "--out", help="folder for <name>.json"),
    solver: Optional[str] = typer.Option(None, help="LMI solver: CVXOPT, CLARABEL, SCS or MOSEK (overrides the spec)"),
    quiet: bool = typer.Option(False, "-q", "--quiet", help="print only the path of the result (no table, no progress line)"),
) -> None:
    """Solve a task spec (any method) and write DIR/<name>.json."""
    from impedance_synth.core.jsonio import write_json

    module, result = _solve(spec, {"solver": solver}, quiet=quiet)
    path = write_json(out / f"{result.name}.json", result.to_dict())
    if not quiet:
        module.print_result(result, console)
    literal(console, f"wrote {path}")
    if not result.passed:
        fail("the independent verification of the design failed (see the claims in the result)", 1)


@_command
def verify(
    result: Path = typer.Argument(..., help="result JSON (or YAML with spec, gains and gamma)"),
    gamma: Optional[float] = typer.Option(None, help="check the L2 gain against this γ instead of the file's"),
) -> None:
    """Re-check a result, or hand-written gains, against plants rebuilt from its spec."""
    from impedance_synth.core.jsonio import read_json
    from impedance_synth.methods.registry import method_module

    doc = read_json(result)
    method = doc.get("method", "hinf")
    if not isinstance(method, str):
        raise SpecError(f"{result.name}: method must be a string, got {method!r}")
    module = method_module(method)
    if not hasattr(module, "verify"):
        raise SpecError(f"method {doc.get('method')!r} has no verify; its checks run in solve")
    report = module.verify(doc, **({} if gamma is None else {"gamma": gamma}))
    print_claims(report, console, title=f"verification of {result.name}")
    if not report.passed:
        fail("a claim does not hold", 1)
    console.print(claims_verdict(True))


@_command
def demo(solver: Optional[str] = typer.Option(None, help="LMI solver (default: the package default)")) -> None:
    """Solve the embedded default problem (Larby & Forni §V-A, 2-link arm, γ = 10) and print it."""
    ref = importlib.resources.files("impedance_synth") / "problems" / DEMO_PROBLEM
    with importlib.resources.as_file(ref) as path:
        module, result = _solve(path, {"solver": solver})
    module.print_result(result, console)
    k, b = PAPER_TWO_LINK_GAMMA10
    literal(console, f"paper (Larby & Forni §V-A, γ = 10): k = {k} N/m, b = {b} N·s/m — one feasible point among many")
    if not result.passed:
        fail("the independent verification of the design failed", 1)


@_command
def problems() -> None:
    """List the problems shipped with the package (the papers' examples)."""
    from impedance_synth.core.jsonio import load_yaml

    t = new_table("problems (impedance_synth/problems; ./problems in a clone)", ("file", "method", "description"),
                  left={"file", "method", "description"})
    root = importlib.resources.files("impedance_synth") / "problems"
    for f in sorted(root.iterdir(), key=lambda p: p.name):
        if f.name.endswith(".yaml"):
            doc = load_yaml(f.read_text(encoding="utf-8"), f.name)
            t.add_row(text(f.name), text(doc.get("method", "hinf")), text(doc.get("description", "")))
    console.print(t)


def register(app: typer.Typer) -> None:
    """Add the design commands to ``app``."""
    for f in _COMMANDS:
        app.command()(f)
