"""The solve paths of :func:`impedance_synth.design.hinf.synthesize`.

* `solve_direct`: one SDP (fixed γ, or min γ with γ a variable) by constraint generation over
  the poses (`impedance_synth.design.hinf.working_set`), solved again with a margin relative to
  ‖M̄‖ when the answer certifies γ only to round-off;
* `min_gamma`: the direct min-γ SDP, or a geometric bisection on γ when a solver stops on it;
* `compliant`: the geometric bisection on the compliance scale s (objective "compliant");
* `geometric_search`: the one bracket-and-bisect both bisections use.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from impedance_synth.core.errors import InfeasibleError, SolverFailedError
from impedance_synth.design.hinf.certificate import HinfDesign, gains_of, make_design
from impedance_synth.design.hinf.limits import Bounds, within_limits
from impedance_synth.design.hinf.lmi import certified_robustly, robust_margin
from impedance_synth.design.hinf.sdp import INFEASIBLE, OPTIMAL_INACCURATE, SOLVED, LmiProgram
from impedance_synth.design.hinf.working_set import WorkingSet, generate

__all__ = ["COMPLIANT_RTOL", "GAMMA_BISECTION_RTOL", "LIMIT_RETRIES", "compliant", "gains_within", "geometric_search", "min_gamma", "rate_text",
           "solve_direct"]


#: How many times the SDP may be solved again with a relative margin.
CERTIFICATE_RETRIES = 2


#: How many times the SDP may be solved again with tighter gain limits when an answer's gains are
#: outside the limits (`impedance_synth.design.hinf.sdp.LIMIT_TIGHTENING`, ×10 each time).
LIMIT_RETRIES = 3


def gains_within(K: np.ndarray, bounds: Bounds, structure: str) -> bool:
    """Whether gains K (shape (N, 2N); structure "diagonal": ``[diag(k) diag(b)]``) meet the limits exactly."""
    n = K.shape[0]
    if structure == "diagonal":
        return within_limits(np.diag(K[:, :n]), np.diag(K[:, n:]), K, bounds)
    return within_limits(None, None, K, bounds)


def _gains_within(Q, L, bounds: Bounds, structure: str) -> bool:
    """Whether the gains K = L Q⁻¹ of an answer meet the limits exactly."""
    return gains_within(gains_of(Q, L), bounds, structure)


#: Relative tolerance of the bisection on the compliance scale s (objective "compliant").
COMPLIANT_RTOL = 1e-3


#: Relative accuracy of the γ bisection that replaces the direct min-γ SDP when a solver stops on it.
GAMMA_BISECTION_RTOL = 1e-3


def gamma_text(gamma) -> str:
    return "γ minimised" if gamma is None else f"γ = {gamma:g}"


def rate_text(h) -> str:
    return "" if h is None else f", sampled at {1.0 / h:g} Hz"


def solve_direct(plants, structure, obj, g_req, bounds, limits, margin, name, options, h,
                 ws: WorkingSet | None = None, program: LmiProgram | None = None,
                 scaled: bool | None = None) -> HinfDesign:
    """One SDP (fixed γ or min γ) by constraint generation over the poses of ``ws``
    (`impedance_synth.design.hinf.working_set`; default: a fresh working set), solved again with
    a relative margin if round-off needs it.  Infeasible on the working set is infeasible.
    ``program`` (default: a new one, scaled unless the objective is "feasibility", see
    `impedance_synth.design.hinf.synthesize`) keeps every pose's conic data from solve to solve."""
    ws = WorkingSet.start(plants) if ws is None else ws
    if program is None:
        scaled = obj != "feasibility" if scaled is None else scaled
        program = LmiProgram(plants, structure, bounds, margin, sample_time=h, scaled=scaled)
    what = (f"{'LMI 2' if structure == 'diagonal' else 'LMI 1'} with {len(plants)} pose(s), "
            f"{gamma_text(g_req)}{rate_text(h)}")
    lmi_margin = margin
    solve_time = setup_time = 0.0
    status = None

    def solve_on(active):
        nonlocal solve_time, setup_time, status
        ws.solves += 1
        out = program.solve(active, name, options, gamma=g_req, lmi_margin=lmi_margin, what=what)
        solve_time += out.solve_time
        setup_time += out.setup_time
        status = out.status
        if out.status in INFEASIBLE:
            raise InfeasibleError(
                f"{what} is infeasible{ws.proof_text()} ({name} status {out.status!r}).", status="infeasible",
                solver=name,
            )
        if out.status not in SOLVED:
            raise SolverFailedError(f"{name} returned status {out.status!r} on {what}")
        return out.Q, out.L, out.gamma

    cert_retries, limit_retries = CERTIFICATE_RETRIES, LIMIT_RETRIES
    while True:
        Q, L, g = generate(ws, plants, solve_on, lmi_margin, h, decay=program.decay)
        if not certified_robustly(plants, g, Q, L, h) and cert_retries:
            # The certificate is within round-off: solve again with a margin relative to ‖M̄‖.
            cert_retries -= 1
            lmi_margin = 2.0 * robust_margin(plants, g, Q, L, h)
            continue
        if not _gains_within(Q, L, bounds, structure) and limit_retries:
            # The solver met the tightened limits only to its tolerance: tighten them further.
            limit_retries -= 1
            program.tighten()
            continue
        break
    if status == OPTIMAL_INACCURATE:
        warnings.warn(f"{name} returned 'optimal_inaccurate' on {what}; re-check the design", RuntimeWarning,
                      stacklevel=2)
    if not _gains_within(Q, L, bounds, structure):
        warnings.warn(f"{name}'s answer on {what} has gains outside the limits even with the limits tightened by "
                      f"{program.tightening:g}; try another solver", RuntimeWarning, stacklevel=2)
    design = make_design(
        plants, structure, obj, Q, L, g, g_req, status, name, solve_time,
        setup_time, lmi_margin, bounds, limits, n_solves=ws.solves, sample_time=h, working_set=ws,
    )
    if not design.certified:
        warnings.warn(
            f"{name} returned status {status!r} on {what}, but the re-assembled M̄ has eigenvalue "
            f"{np.max(design.lmi_max_eig):.3g} >= 0: the numbers do not certify γ = {g:.6g}; "
            "try another solver", RuntimeWarning, stacklevel=2,
        )
    return design


def min_gamma(plants, structure, bounds, limits, margin, name, options, h, *, start: float = 1.0,
              ws: WorkingSet | None = None, scaled: bool | None = None) -> HinfDesign:
    """min γ in one SDP (scaled unless ``scaled=False``); if the solver stops on it, a geometric
    bisection on γ instead.

    Sampled at a fixed rate without gain limits, the smallest γ sits where the gains are at the
    edge of the held loop's stability, and the γ-minimising SDP is badly scaled there (measured:
    CVXOPT and Clarabel both stop on the iiwa 14 problem at 1 kHz).  Feasibility SDPs at fixed γ
    are well posed and CVXOPT certifies their infeasibility, so γ is then bracketed by factors
    of 10 from ``start`` and bisected to ``GAMMA_BISECTION_RTOL``; the design returned is the
    one at the smallest feasible γ found, so it is certified.  Both paths share the working set
    ``ws`` (default: a fresh one), which carries over from step to step.
    """
    ws = WorkingSet.start(plants) if ws is None else ws
    program = LmiProgram(plants, structure, bounds, margin, sample_time=h, scaled=scaled is not False)
    try:
        return solve_direct(plants, structure, "min_gamma", None, bounds, limits, margin, name, options, h, ws,
                            program)
    except SolverFailedError:
        pass
    best: HinfDesign | None = None

    def feasible(g: float) -> bool:
        nonlocal best
        try:
            d = solve_direct(plants, structure, "feasibility", g, bounds, limits, margin, name, options, h, ws,
                             program)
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
    best.n_solves = ws.solves
    best.rounds = ws.rounds
    best.working_set = list(ws.active)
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


def compliant(plants, gamma, bounds: Bounds, limits, margin, solver, options, h=None,
              ws: WorkingSet | None = None, scaled: bool | None = None) -> HinfDesign:
    """Bisection on the compliance scale s (objective "compliant"); see synthesize's notes.

    Each step is constraint generation over the poses at that s; the working set ``ws``
    (default: a fresh one) carries over from step to step, and so does the programme: every
    pose's conic data is computed once, s only rewrites the rows of the compliance condition.
    """
    ws = WorkingSet.start(plants) if ws is None else ws
    n = plants[0].n
    if bounds.k_max is not None:
        k_ref, b_ref = bounds.k_max, bounds.b_max
        s_cap = 1.0
    else:
        k_ref, b_ref = np.ones(n), np.ones(n)
        s_cap = 1e12
    setup_time = solve_time = 0.0
    program = LmiProgram(plants, "diagonal", bounds, margin, compliant_ref=(k_ref, b_ref), sample_time=h,
                         scaled=scaled is not False)
    what = f"LMI 2 with {len(plants)} pose(s), γ = {gamma:g}{rate_text(h)}, compliance scale"
    best = None  # (s, Q, L, status)
    tightened = [0]

    def feasible(s: float) -> bool:
        nonlocal best
        status = None

        def solve_on(active):
            nonlocal setup_time, solve_time, status
            ws.solves += 1
            try:
                out = program.solve(active, solver, options, gamma=gamma, scale=s, what=f"{what} s = {s:g}")
            except SolverFailedError:
                return None
            setup_time += out.setup_time
            solve_time += out.solve_time
            status = out.status
            return (out.Q, out.L, out.gamma) if out.status in SOLVED else None

        vals = generate(ws, plants, solve_on, margin, h, decay=program.decay)
        if vals is None:
            return False
        Q, L, _ = vals
        if not certified_robustly(plants, gamma, Q, L, h) or np.linalg.eigvalsh(Q)[0] <= 0.0:
            return False  # not certified robustly against round-off (see CERTIFICATE_RTOL)
        if not _gains_within(Q, L, bounds, "diagonal"):
            if tightened[0] >= LIMIT_RETRIES:
                return False
            tightened[0] += 1
            program.tighten()  # the solver met the tightened limits only to its tolerance
            return feasible(s)
        if best is None or s < best[0]:
            best = (s, Q, L, status)
        return True

    # Bracket [s_lo infeasible, s_hi feasible] by factors of 10 from 1 (up to the cap), then bisect.
    found = geometric_search(feasible, 1.0, COMPLIANT_RTOL, cap=s_cap)
    if not found and h is not None and bounds.k_max is None:
        # Sampled without limits.  The compliance condition s [k_ref, b_ref] Q_j − l_j ≥ 0 is LMI 2's
        # linear gain bound: sufficient, not necessary (with Q12 ≺ 0 it needs q11 + q12 ≥ 0 for the
        # uniform reference (1, 1) at large s), and near the smallest γ of a rate the storages the
        # held loop needs violate it at every s (measured: the 2-link at 1 kHz, γ = 1.01 γ*).  The
        # gains of the min-γ design at this rate meet it at s = 1 with their own storage whenever
        # γ ≥ γ* (l_j = [k*_j, b*_j] Q*_j), so they become the reference: the most compliant
        # design of that shape.  Below γ* nothing exists and the search stays infeasible.
        try:
            witness = min_gamma(plants, "diagonal", bounds, limits, margin, solver, options, h,
                                ws=WorkingSet.start(plants, ws.n_poses > len(ws.active)), scaled=scaled)
        except (InfeasibleError, SolverFailedError):
            witness = None
        if witness is not None and witness.gamma <= gamma:
            k_ref, b_ref = witness.k, witness.b
            program.set_compliant_ref((k_ref, b_ref))
            tightened[0] = 0
            found = geometric_search(feasible, 1.0, COMPLIANT_RTOL, cap=10.0)
    if not found:
        hint = "within the gain limits" if bounds.k_max is not None else "with gains below 1e12"
        raise InfeasibleError(
            f"{what}: no certified design {hint} ({solver}){ws.proof_text()}; γ = {gamma:g} is too small.",
            status="infeasible", solver=solver,
        )
    s_best, Q, L, status = best
    if status == OPTIMAL_INACCURATE:
        warnings.warn(
            f"{solver} returned 'optimal_inaccurate' at the chosen compliance scale; re-check the design",
            RuntimeWarning, stacklevel=3,
        )
    return make_design(
        plants, "diagonal", "compliant", Q, L, gamma, gamma, status, solver, solve_time, setup_time, margin,
        bounds, limits, n_solves=ws.solves, scale=s_best, sample_time=h, working_set=ws,
    )
