"""The solve paths of :func:`impedance_synth.design.hinf.synthesize`.

* `solve_direct`: one SDP (fixed γ, or min γ with γ a variable), solved again with a margin
  relative to ‖M̄‖ when the answer certifies γ only to round-off;
* `min_gamma`: the direct min-γ SDP, or a geometric bisection on γ when a solver stops on it;
* `compliant`: the geometric bisection on the compliance scale s (objective "compliant");
* `geometric_search`: the one bracket-and-bisect both bisections use.
"""

from __future__ import annotations

import math
import warnings

import cvxpy as cp
import numpy as np

from impedance_synth.core.errors import InfeasibleError, SolverFailedError
from impedance_synth.design.hinf.certificate import HinfDesign, make_design
from impedance_synth.design.hinf.limits import Bounds
from impedance_synth.design.hinf.lmi import certified_robustly, robust_margin
from impedance_synth.design.hinf.sdp import INFEASIBLE, SOLVED, build_sdp, run_sdp, sdp_values

__all__ = ["COMPLIANT_RTOL", "GAMMA_BISECTION_RTOL", "compliant", "geometric_search", "min_gamma", "rate_text",
           "solve_direct"]


#: How many times the SDP may be solved again with a relative margin.
CERTIFICATE_RETRIES = 2


#: Relative tolerance of the bisection on the compliance scale s (objective "compliant").
COMPLIANT_RTOL = 1e-3


#: Relative accuracy of the γ bisection that replaces the direct min-γ SDP when a solver stops on it.
GAMMA_BISECTION_RTOL = 1e-3


def gamma_text(gamma) -> str:
    return "γ minimised" if gamma is None else f"γ = {gamma:g}"


def rate_text(h) -> str:
    return "" if h is None else f", sampled at {1.0 / h:g} Hz"


def solve_direct(plants, structure, obj, g_req, bounds, limits, margin, name, options, h) -> HinfDesign:
    """One SDP (fixed γ or min γ), solved again with a relative margin if round-off needs it."""
    what = (f"{'LMI 2' if structure == 'diagonal' else 'LMI 1'} with {len(plants)} pose(s), "
            f"{gamma_text(g_req)}{rate_text(h)}")
    lmi_margin = margin
    solve_time = setup_time = 0.0
    for n_solves in range(1, 2 + CERTIFICATE_RETRIES):
        sdp = build_sdp(plants, structure, g_req, bounds, margin, lmi_margin=lmi_margin, sample_time=h)
        out = run_sdp(sdp, name, options, what)
        solve_time += out.solve_time
        setup_time += sdp.build_time + out.compile_time
        if out.status in INFEASIBLE:
            raise InfeasibleError(
                f"{what} is infeasible ({name} status {out.status!r}).", status="infeasible", solver=name
            )
        if out.status not in SOLVED:
            raise SolverFailedError(f"{name} returned status {out.status!r} on {what}")
        Q, L, g = sdp_values(sdp)
        if certified_robustly(plants, g, Q, L, h):
            break
        # The certificate is within round-off: solve again with a margin relative to ‖M̄‖.
        lmi_margin = 2.0 * robust_margin(plants, g, Q, L, h)
    if out.status == cp.OPTIMAL_INACCURATE:
        warnings.warn(f"{name} returned 'optimal_inaccurate' on {what}; re-check the design", RuntimeWarning,
                      stacklevel=2)
    design = make_design(
        plants, structure, obj, Q, L, g, g_req, out.status, name, solve_time,
        setup_time, lmi_margin, bounds, limits, n_solves=n_solves, sample_time=h,
    )
    if not design.certified:
        warnings.warn(
            f"{name} returned status {out.status!r} on {what}, but the re-assembled M̄ has eigenvalue "
            f"{np.max(design.lmi_max_eig):.3g} >= 0: the numbers do not certify γ = {g:.6g}; "
            "try another solver", RuntimeWarning, stacklevel=2,
        )
    return design


def min_gamma(plants, structure, bounds, limits, margin, name, options, h, *, start: float = 1.0) -> HinfDesign:
    """min γ in one SDP; if the solver stops on it, a geometric bisection on γ instead.

    Sampled at a fixed rate without gain limits, the smallest γ sits where the gains are at the
    edge of the held loop's stability, and the γ-minimising SDP is badly scaled there (measured:
    CVXOPT and Clarabel both stop on the iiwa 14 problem at 1 kHz).  Feasibility SDPs at fixed γ
    are well posed and CVXOPT certifies their infeasibility, so γ is then bracketed by factors
    of 10 from ``start`` and bisected to ``GAMMA_BISECTION_RTOL``; the design returned is the
    one at the smallest feasible γ found, so it is certified.
    """
    try:
        return solve_direct(plants, structure, "min_gamma", None, bounds, limits, margin, name, options, h)
    except SolverFailedError:
        pass
    n_solves = 0
    best: HinfDesign | None = None

    def feasible(g: float) -> bool:
        nonlocal best, n_solves
        n_solves += 1
        try:
            d = solve_direct(plants, structure, "feasibility", g, bounds, limits, margin, name, options, h)
        except (InfeasibleError, SolverFailedError):
            return False
        if not d.certified:
            return False
        if best is None or g < best.gamma:
            best = d
        return True

    if not geometric_search(feasible, float(start), GAMMA_BISECTION_RTOL, cap=1e12):
        raise InfeasibleError(f"no γ below 1e12 is certified{rate_text(h)} ({name})", solver=name)
    best.objective = "min_gamma"
    best.gamma_requested = None
    best.n_solves = n_solves
    return best


def geometric_search(feasible, start: float, rtol: float, *, cap: float, floor: float = 1e-12) -> bool:
    """Bracket the threshold of a monotone test by factors of 10 from ``start``, then bisect it.

    ``feasible(x)`` is True above a threshold and False below it; the caller records the
    best feasible point it sees.  Downward the bracket stops below ``floor``; upward, past
    ``cap`` the search gives up and returns False (nothing feasible up to ``cap``).  The
    bisection is geometric and stops when ``hi / lo − 1 ≤ rtol``.
    """
    lo = hi = start
    if feasible(hi):
        lo = hi / 10.0
        while feasible(lo):
            hi, lo = lo, lo / 10.0
            if lo < floor:
                break
    else:
        lo, hi = hi, hi * 10.0
        while hi <= cap and not feasible(hi):
            lo, hi = hi, hi * 10.0
        if hi > cap:
            return False
    while hi / lo - 1.0 > rtol:
        mid = math.sqrt(hi * lo)
        if feasible(mid):
            hi = mid
        else:
            lo = mid
    return True


def compliant(plants, gamma, bounds: Bounds, limits, margin, solver, options, h=None) -> HinfDesign:
    """Bisection on the compliance scale s (objective "compliant"); see synthesize's notes."""
    n = plants[0].n
    if bounds.k_max is not None:
        k_ref, b_ref = bounds.k_max, bounds.b_max
        s_cap = 1.0
    else:
        k_ref, b_ref = np.ones(n), np.ones(n)
        s_cap = 1e12
    sdp = build_sdp(plants, "diagonal", gamma, bounds, margin, compliant_ref=(k_ref, b_ref), sample_time=h)
    setup_time = sdp.build_time
    solve_time = 0.0
    n_solves = 0
    what = f"LMI 2 with {len(plants)} pose(s), γ = {gamma:g}{rate_text(h)}, compliance scale"
    best = None  # (s, Q, L, status)

    def feasible(s: float) -> bool:
        nonlocal setup_time, solve_time, n_solves, best
        sdp.scale.value = s
        n_solves += 1
        try:
            out = run_sdp(sdp, solver, options, f"{what} s = {s:g}")
        except SolverFailedError:
            return False
        setup_time += out.compile_time
        solve_time += out.solve_time
        if out.status not in SOLVED:
            return False
        Q, L, _ = sdp_values(sdp)
        if not certified_robustly(plants, gamma, Q, L, h) or np.linalg.eigvalsh(Q)[0] <= 0.0:
            return False  # not certified robustly against round-off (see CERTIFICATE_RTOL)
        if best is None or s < best[0]:
            best = (s, Q, L, out.status)
        return True

    # Bracket [s_lo infeasible, s_hi feasible] by factors of 10 from 1 (up to the cap), then bisect.
    if not geometric_search(feasible, 1.0, COMPLIANT_RTOL, cap=s_cap):
        hint = "within the gain limits" if bounds.k_max is not None else "with gains below 1e12"
        raise InfeasibleError(
            f"{what}: no certified design {hint} ({solver}); γ = {gamma:g} is too small.",
            status="infeasible", solver=solver,
        )
    s_best, Q, L, status = best
    if status == cp.OPTIMAL_INACCURATE:
        warnings.warn(
            f"{solver} returned 'optimal_inaccurate' at the chosen compliance scale; re-check the design",
            RuntimeWarning, stacklevel=3,
        )
    return make_design(
        plants, "diagonal", "compliant", Q, L, gamma, gamma, status, solver, solve_time, setup_time, margin,
        bounds, limits, n_solves=n_solves, scale=s_best, sample_time=h,
    )
