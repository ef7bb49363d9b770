"""Terminal tables of a ``method: flexible`` result (rich); text from specs and results is escaped."""

from __future__ import annotations

import numpy as np

__all__ = ["print_flexible_result"]


def _mat(X) -> str:
    X = np.asarray(X, dtype=float)
    if X.shape == (1, 1):
        return f"{X[0, 0]:.6g}"
    if np.allclose(X, np.diag(np.diag(X)), rtol=0, atol=1e-12 * max(1.0, float(np.max(np.abs(X))))):
        return "diag(" + ", ".join(f"{v:.4g}" for v in np.diag(X)) + ")"
    return "full, ‖·‖₂ = " + f"{np.linalg.norm(X, 2):.4g}"


def print_flexible_result(result, console) -> None:
    """Tables: gains, shaped matrices, passivity verdict, compared cases, checks."""
    from rich.markup import escape
    from rich.table import Table

    from impedance_synth.core.report import print_claims

    d = result.design
    t = Table(title=escape(f"{result.name}: flexible-joint design ({d.source}; {result.robot['link']}, n = {d.n})"))
    t.add_column("quantity")
    t.add_column("value", justify="right")
    t.add_column("from")
    rows = [("K_F", d.K_F, "(13)"), ("K_G", d.K_G, "(14)"), ("K_H", d.K_H, "(15)"), ("J_e", d.J_e, "(25)"),
            ("K_e", d.K_e, "(26)"), ("D_e", d.D_e, "(27), D K⁻¹ K_e")]
    for name, X, src in rows:
        t.add_row(name, _mat(X), src)
    console.print(t)
    verdict = "[green]passive[/]" if result.passive else "[red]not passive[/]"
    console.print(f"port τ_e → q̇: {verdict}, passivity margin {result.passivity_margin:.4g} "
                  f"(minimal realization of order {result.admittance['n_states']})")
    if result.target and result.target.get("error") is not None:
        console.print(f"distance to the target admittance: max relative error {result.target['error']:.4g}")
    if result.cases:
        c = Table(title="compared designs")
        for col in ("K_F", "K_G", "J_e", "K_e", "passive", "margin", "target error"):
            c.add_column(col, justify="right")
        for case in result.cases:
            err = case.get("target_error")
            c.add_row(_mat(case["K_F"]), _mat(case["K_G"]), _mat(case["J_e"]), _mat(case["K_e"]),
                      "yes" if case["passive"] else "no", f"{case['passivity_margin']:.4g}",
                      "—" if err is None else f"{err:.4g}")
        console.print(c)
    if result.time_response and "skipped" in result.time_response:
        console.print(f"time response not run: {result.time_response['skipped']}")
    elif result.time_response:
        tr = result.time_response
        s = Table(title=f"time response: {tr['kind']}, {tr['value']:g} step on joint {tr['joint']}")
        for col in ("run", "q final", "q peak", "rms error vs target"):
            s.add_column(col, justify="right")
        for r in tr["runs"]:
            s.add_row(escape(r["label"]), f"{r['q_final']:.5g}", f"{r['q_peak']:.5g}",
                      "—" if r.get("rms_error") is None else f"{r['rms_error']:.3g}")
        if tr.get("target"):
            s.add_row(tr["target"]["label"], f"{tr['target']['q_final']:.5g}", f"{tr['target']['q_peak']:.5g}", "")
        console.print(s)
    for note in result.notes:
        console.print(f"note: {escape(note)}")
    print_claims(result.report, console, title="checks")
