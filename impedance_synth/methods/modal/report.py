"""Terminal tables of a ``method: modal`` result (rich); text from specs and results is escaped."""

from __future__ import annotations

import math

import numpy as np
from rich.markup import escape
from rich.table import Table

from impedance_synth.core.report import print_claims
from impedance_synth.methods.modal.result import ModalResult

__all__ = ["print_result"]


def _f(x, digits: int = 4) -> str:
    return "—" if x is None or not math.isfinite(x) else f"{x:.{digits}g}"


def print_result(result: ModalResult, console) -> None:
    """Tables: modes (ζ, ω_n, kind), the study's ζ per mode at a few values, flags, checks."""
    t = Table(title=escape(f"{result.name}: modes of A = [[0, I], [-M⁻¹K_q, -M⁻¹C_q]] ({result.mapping} mapping)"))
    for col in ("mode", "kind", "ζ", "ω_n (rad/s)", "eigenvalues (1/s)"):
        t.add_column(col, justify="left" if col in ("kind", "eigenvalues (1/s)") else "right")
    for i, md in enumerate(result.analysis.modes):
        zeta = "1+" if md.kind == "overdamped" and md.zeta >= 1 else _f(md.zeta)
        lam = ", ".join(f"{l.real:.4g}{l.imag:+.4g}j" for l in md.eigenvalues)
        style = "red" if md.unstable else None
        t.add_row(str(i + 1), md.kind, zeta, _f(md.omega_n), lam, style=style)
    console.print(t)
    st = result.study
    if st is not None:
        picks = sorted(set(np.linspace(0, st.values.size - 1, min(6, st.values.size)).round().astype(int)))
        s = Table(title=escape(f"study of {st.label}: ζ per mode (rows) at selected values"))
        s.add_column("mode")
        for k in picks:
            s.add_column(f"{st.values[k]:.4g}", justify="right")
        for i in range(st.n_modes):
            if all(kind == "zero" for kind in st.kinds[i]):
                continue
            s.add_row(str(i + 1), *[_f(st.zeta[i, k]) for k in picks])
        console.print(s)
        for flag in st.flags:
            console.print(f"[yellow]flag:[/] {escape(flag)}")
        if not st.flags:
            console.print("no flags: every value stable and positive definite")

    print_claims(result.report, console, title="independent checks")
    verdict = "[green]every claim holds[/]" if result.passed else "[red]a claim fails[/]"
    if result.impedance.K_N is not None:
        console.print("null space: K_q and C_q include NᵀK_n N and NᵀD_n N (N = I − J̄J, J̄ = M⁻¹Jᵀ(JM⁻¹Jᵀ)⁻¹)")
    console.print(f"{result.n_zero} zero (ZP) mode(s); stable: {result.analysis.stable}; verification: {verdict}")
