"""Terminal table of an H∞ result (rich); text from specs and results is escaped."""

from __future__ import annotations

import numpy as np
from rich.markup import escape
from rich.table import Table

from impedance_synth.core.report import _fmt

__all__ = ["print_hinf_result"]


def print_hinf_result(result, console, *, title: str | None = None) -> None:
    """Gains per coordinate with units, the γ bound beside the true H∞ norm per pose, status, time."""
    t = Table(title=title or escape(f"{result.name}: H∞ impedance design ({result.structure}, {result.objective})"))
    t.add_column("coordinate")
    t.add_column("stiffness k", justify="right")
    t.add_column("damping b", justify="right")
    if result.k is not None:
        for i, lab in enumerate(result.labels):
            t.add_row(escape(lab), escape(f"{result.k[i]:.5g} {result.units['k'][i]}"),
                      escape(f"{result.b[i]:.5g} {result.units['b'][i]}"))
    else:
        t.add_row("(full K, LMI 1)", f"‖K‖₂ = {np.linalg.norm(np.asarray(result.K), 2):.5g}", "")
    console.print(t)
    rate = getattr(result, "control_rate", None)
    p = Table(title="L2 gain F_d → y: LMI bound and true H∞ norm per pose"
              + (f" (controller at {rate:g} Hz, zero-order hold)" if rate else ""))
    p.add_column("pose")
    p.add_column("q* (rad)")
    p.add_column("H∞ norm" + (" (continuous)" if rate else ""), justify="right")
    if rate:
        p.add_column("sampled ℓ2 gain", justify="right")
        p.add_column("spectral radius", justify="right")
    p.add_column("γ bound", justify="right")
    p.add_column("max eig M̄", justify="right")
    for i, pose in enumerate(result.poses):
        sampled = [_fmt(pose.discrete_hinf_norm), _fmt(pose.spectral_radius, 7)] if rate else []
        p.add_row(escape(pose.label or str(i + 1)), escape("[" + ", ".join(f"{v:.4g}" for v in pose.q) + "]"),
                  _fmt(pose.hinf_norm), *sampled, _fmt(result.gamma), _fmt(pose.lmi_max_eig, 3))
    console.print(p)
    if not rate:
        console.print("[yellow]warning:[/] no synthesis.control_rate: certified for a continuous-time controller "
                      "only; a digital controller at a fixed rate can lose stability")
    for w in getattr(result, "warnings", []) or []:
        console.print(f"[yellow]warning:[/] {escape(w)}")
    verdict = "[green]every claim holds[/]" if result.passed else "[red]a claim fails[/]"
    limits = escape(", ".join(result.active_limits) or "none")
    console.print(
        f"status [bold]{escape(str(result.status))}[/] ({escape(str(result.solver))}); γ bound {result.gamma:.6g}, "
        f"worst H∞ norm {result.worst_hinf_norm:.6g}; active limits: {limits}; verification: {verdict}"
    )
    tm = result.timing
    console.print(f"time: {tm['total_s']:.3f} s total, {tm['solver_s']:.3f} s in the solver ({tm['n_solves']} solve(s))")
