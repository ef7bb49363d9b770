"""Terminal tables of a ``method: damping`` result (rich); text from specs and results is escaped."""

from __future__ import annotations

import math

import numpy as np
from rich.markup import escape
from rich.table import Table

from impedance_synth.core.report import print_claims
from impedance_synth.methods.damping.result import DampingResult

__all__ = ["print_result"]


def _f(x, digits: int = 5) -> str:
    return "—" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{digits}g}"


def print_result(result: DampingResult, console) -> None:
    """Tables: modes predicted vs closed loop, the comparison design, the checks."""
    where = f"{result.robot} at q* = [" + ", ".join(f"{v:.4g}" for v in result.poses[0]["q"]) + "] rad" \
        if result.robot else "explicit M"
    if result.space == "task":
        where += "; task space " + ", ".join(result.task["labels"]) + ", M = Λ(q*)"
    t = Table(title=escape(f"{result.name}: damping design ({result.approach}; {where})"))
    for col in ("mode", "ξ prescribed", "ζ closed loop", "ω_n predicted (rad/s)", "ω_n closed loop (rad/s)", "kind"):
        t.add_column(col, justify="right" if col != "kind" else "left")
    for i, m in enumerate(result.modes()):
        t.add_row(str(i + 1), _f(m["xi"], 4), _f(m["zeta"], 6), _f(m["predicted_omega_n"], 6),
                  _f(m["omega_n"], 6), m["kind"])
    console.print(t)
    c = result.comparison
    ct = Table(title=f"for comparison: the {c['approach']} design with the same M, K and ξ")
    for col in ("mode", "ξ", "ζ closed loop", "ω_n (rad/s)", "kind"):
        ct.add_column(col, justify="right" if col != "kind" else "left")
    for i, m in enumerate(c["modes"]):
        ct.add_row(str(i + 1), _f(m["xi"], 4), _f(m["zeta"], 6), _f(m["omega_n"], 6), m["kind"])
    console.print(ct)
    console.print(f"max |ζ - ξ|: {result.approach} {max(abs(m['zeta'] - m['xi']) for m in result.modes()):.3g}, "
                  f"{c['approach']} {c['max_zeta_error']:.3g}")
    D = np.asarray(result.D)
    unit = "N·m·s/rad" if result.space == "joint" else "(N·s/m, N·m·s/rad by coordinate)"
    console.print(f"D: {D.shape[0]}×{D.shape[1]}, eigenvalues "
                  + ", ".join(f"{v:.4g}" for v in np.linalg.eigvalsh(D)) + f" {unit}")
    if result.space == "task":
        console.print(f"joint torque -Jᵀ D J q̇: D_q = Jᵀ D J is {result.task['D_q'].shape[0]}×"
                      f"{result.task['D_q'].shape[1]}; {result.task['n_zero_modes']} zero mode(s) of the redundancy")

    print_claims(result.report, console, title="independent checks")
    verdict = "[green]every claim holds[/]" if result.passed else "[red]a claim fails[/]"
    console.print(f"verification: {verdict}; time {result.timing.get('total_s', float('nan')):.3f} s")
