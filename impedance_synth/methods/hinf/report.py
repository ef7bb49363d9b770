"""Terminal table of an H∞ result (rich); text from specs and results is escaped."""

from __future__ import annotations

import numpy as np

from impedance_synth.core.report import cell, claims_verdict, fmt, fmt_vec, new_table, text
from impedance_synth.design.hinf.diagnose import BOUNDARY_DIGITS, boundary_gamma

__all__ = ["gamma_text", "print_hinf_result"]


def gamma_text(result, digits: int = BOUNDARY_DIGITS) -> str:
    """The γ bound of a result as printed: the spec's γ as it is; a minimised γ* rounded up so
    that a spec asking for the printed γ solves (`impedance_synth.design.hinf.diagnose.boundary_gamma`)."""
    if result.objective == "min_gamma":
        return fmt(boundary_gamma(result.gamma, digits), digits)
    return fmt(result.gamma, digits)


def _late(result) -> str:
    """", N sample(s) of delay" for a result with a computational delay, else ""."""
    n = getattr(result, "delay_samples", None) or 0
    return f", {n} sample{'s' if n != 1 else ''} of delay" if n else ""


def print_hinf_result(result, console, *, title: str | None = None) -> None:
    """Gains per coordinate with units, the γ bound beside the true H∞ norm per pose, status, time.

    ``title`` (default: the result's name, structure and objective) is shown literally.
    """
    exact = getattr(result, "bound", "lmi") == "exact"
    kind = f"{result.structure}, {result.objective}" + (", exact per-pose bound" if exact else "")
    t = new_table(title or f"{result.name}: H∞ impedance design ({kind})",
                  ("coordinate", "stiffness k", "damping b"), left={"coordinate"})
    if result.k is not None:
        for i, lab in enumerate(result.labels):
            t.add_row(text(lab), text(f"{fmt(result.k[i], 5)} {result.units['k'][i]}"),
                      text(f"{fmt(result.b[i], 5)} {result.units['b'][i]}"))
    else:
        t.add_row("(full K, LMI 1)", f"‖K‖₂ = {fmt(float(np.linalg.norm(np.asarray(result.K), 2)), 5)}", "")
    console.print(t)
    rate = getattr(result, "control_rate", None)
    last = "KYP margin δ" if exact else "max eig M̄"
    columns = ("pose", "q* (rad)", "H∞ norm" + (" (continuous)" if rate else ""),
               *(("sampled ℓ2 gain", "spectral radius") if rate else ()), "γ bound", last)
    p = new_table(("L2 gain F_d → y: γ and true H∞ norm per pose, each pose certified on its own" if exact else
                   "L2 gain F_d → y: LMI bound and true H∞ norm per pose")
                  + (f" (controller at {rate:g} Hz, zero-order hold{_late(result)})" if rate else ""), columns,
                  left={"pose", "q* (rad)"})
    for i, pose in enumerate(result.poses):
        sampled = [cell(pose.discrete_hinf_norm, 5), cell(pose.spectral_radius, 7)] if rate else []
        tail = cell(result.exact["certificates"][i]["delta"], 3) if exact else cell(pose.lmi_max_eig, 3)
        p.add_row(text(pose.label or str(i + 1)), text(fmt_vec(pose.q)), cell(pose.hinf_norm, 5), *sampled,
                  text(gamma_text(result, 5)), tail)
    console.print(p)
    if not rate:
        console.print("[yellow]warning:[/] no synthesis.control_rate: certified for a continuous-time controller "
                      "only; a digital controller at a fixed rate can lose stability")
    for w in getattr(result, "warnings", []) or []:
        console.print(f"[yellow]warning:[/] {text(w)}")
    limits = text(", ".join(result.active_limits) or "none")
    if result.objective != "min_gamma":
        bound = f"γ bound {text(gamma_text(result))}"
    elif exact:  # each pose's own certificate: no LMI 2 design at this γ is promised
        bound = f"min γ {text(gamma_text(result))} (rounded up)"
    else:
        bound = f"min γ {text(gamma_text(result))} (rounded up: a solve at this γ succeeds)"
    console.print(
        f"status [bold]{text(result.status)}[/] ({text(result.solver)}); {bound}, "
        f"worst H∞ norm {result.worst_hinf_norm:.6g}; active limits: {limits}; "
        f"verification: {claims_verdict(result.passed)}"
    )
    proves = getattr(result, "proves", "")
    if proves:
        console.print(f"certificate: {text(proves)}")
    dd = getattr(result, "delay_design", None)
    if dd:
        how = ("the dilated LMI 2" if dd["gains"] == "dilated" else
               f"the LMI 2 design without delay scaled by {dd['scale']:.4g} (the dilated LMI 2 is infeasible at this γ)")
        console.print(f"gains with the delay: {text(how)}")
    if exact:
        ex = result.exact
        seed = ex["seed"]
        line = (f"LMI 2 seed: γ bound {seed['gamma']:.6g}, worst H∞ norm {seed['worst_hinf_norm']:.6g}"
                + (f", scale s {seed['scale']:.6g}" if seed.get("scale") is not None else ""))
        if ex.get("scale") is not None:
            line += f"; exact design: scale s {ex['scale']:.6g} ({seed['scale'] / ex['scale']:.3g} times softer)"
        console.print(text(line + f"; optimisation {ex['status']}"))
        if ex.get("designed_gamma") is not None and result.gamma > ex["designed_gamma"]:
            console.print(f"[yellow]warning:[/] no certificate with margin at the designed γ = {ex['designed_gamma']:.6g}: "
                          f"the certificates prove γ = {result.gamma:.6g}")
    tm = result.timing
    names = ", ".join(pose.label or str(i + 1) for i, pose in enumerate(result.poses) if getattr(pose, "binding", False))
    if "working_set" in tm:
        console.print(f"binding poses: {text(names or 'none')}; working set {len(tm['working_set'])} of "
                      f"{len(result.poses)} poses after {tm.get('rounds', 1)} round(s)")
    if exact:
        console.print(f"time: {tm['total_s']:.3f} s total, {tm['lmi_s']:.3f} s for the LMI 2 seed ({tm['n_solves']} "
                      f"solve(s)), {tm['exact_s']:.3f} s for the exact design ({tm['iterations']} iterations)")
        return
    console.print(f"time: {tm['total_s']:.3f} s total, {tm['solver_s']:.3f} s in the solver ({tm['n_solves']} solve(s))")
