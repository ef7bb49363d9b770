"""Why no design meets a requested γ: the smallest γ reachable, and what binds there."""

from __future__ import annotations

import numpy as np

from impedance_synth.core.errors import InfeasibleError, SolverFailedError
from impedance_synth.core.rounding import round_up
from impedance_synth.design.hinf.limits import Bounds
from impedance_synth.design.hinf.lmi import max_eigs
from impedance_synth.design.hinf.solve import min_gamma, rate_text
from impedance_synth.design.hinf.working_set import WorkingSet

__all__ = ["BOUNDARY_DIGITS", "BOUNDARY_RTOL", "DIAGNOSIS_POSES", "boundary_gamma", "diagnose"]


#: How many poses an infeasibility diagnosis names.
DIAGNOSIS_POSES = 3
#: Relative safety of a printed boundary γ* (`boundary_gamma`) above the γ* a min-γ SDP returned.
#: A fixed-γ SDP at γ* itself is at the edge of its feasible set, where the interior-point
#: solvers stop without an answer (measured on the 2-link min-γ problem, γ* = 0.0081792828183:
#: CVXOPT stops at γ*, and at γ*·(1 + 1e-9); it solves from γ*·(1 + 1e-8) on, with either
#: objective).  1e-6 is the relative accuracy the solvers stop at (CVXOPT's ``reltol``, SDPA's
#: ``epsilonStar``), a hundred times the gap measured.
BOUNDARY_RTOL = 1e-6
#: Significant digits of a printed boundary γ*.
BOUNDARY_DIGITS = 6


def boundary_gamma(gamma: float, digits: int = BOUNDARY_DIGITS) -> float:
    """The boundary γ* as printed: rounded *up* at ``digits`` significant digits from
    γ*·(1 + `BOUNDARY_RTOL`), so that a task asking for the printed γ solves.

    γ* = 0.0081792828183 (the 2-link min-γ problem) prints as 0.0081793 (``{:.6g}`` would print
    0.00817928, below γ*: infeasible).  The printed value exceeds γ* by 1e-6 to 1e-6 + 10^(1 − digits) relative.
    """
    return round_up(gamma, digits, BOUNDARY_RTOL)


def diagnose(plants, structure, gamma, bounds: Bounds, margin, solver, options, h, *,
             working_set: bool = True) -> dict:
    """Why no design meets ``gamma``: what binds at the smallest γ reachable (see synthesize).

    Relaxing γ is the natural relaxation of the problem: γ* = min γ under the same structure,
    limits and rate.  If it exists, γ* > γ is the best γ achievable; at its optimum (Q*, L*),
    the poses whose M̄ evaluated at the requested γ has the largest eigenvalue are those that
    bind most, and the limits the gains sit on are the ones that keep γ from going lower.  If
    even min γ is infeasible, no gains within the limits make every pose's (sampled) loop
    satisfy the LMI at any γ.  ``working_set`` as in synthesize (constraint generation over the
    poses for the min γ).  Without limits in continuous time the relaxation is unbounded
    (γ → 0 with infinite gains) and nothing is reported.
    """
    out: dict = {"best_gamma": None, "worst_poses": [], "active_limits": [], "limits_alone": False, "text": ""}
    bounded = bounds.norm_max is not None or (structure == "diagonal" and bounds.k_max is not None)
    if not bounded and h is None:
        return out
    try:
        best = min_gamma(plants, structure, bounds, None, margin, solver, options, h, start=gamma,
                         ws=WorkingSet.start(plants, working_set))
    except InfeasibleError:
        out["limits_alone"] = True
        out["text"] = ("Even with γ free no gains within the limits satisfy the LMI at every pose"
                       + (" at this rate" if h is not None else "") + ": relax the gain limits"
                       + (" or raise the control rate" if h is not None else "") + ".")
        return out
    except SolverFailedError:
        return out
    out["best_gamma"] = float(best.gamma)
    lam = max_eigs(plants, gamma, best.Q, best.L, h)
    order = [int(i) for i in np.argsort(-lam)[:DIAGNOSIS_POSES]]
    out["worst_poses"] = [{"pose": i + 1, "label": plants[i].label, "max_eig": float(lam[i])} for i in order]
    out["active_limits"] = list(best.active_limits)
    poses = ", ".join(f"pose {w['pose']}" + (f" ({w['label']})" if w["label"] else "") + f" λ_max {w['max_eig']:.3g}"
                      for w in out["worst_poses"])
    lim = f"; limits active there: {', '.join(best.active_limits)}" if best.active_limits else ""
    # A pose is violated only where λ_max(M̄_i) > −ε at the requested γ; at or below −ε it holds.
    where = ("is violated most at" if lam[order[0]] > -margin else
             f"holds at every pose with the margin {margin:g} (tightest at")
    tail = "" if lam[order[0]] > -margin else ")"
    out["text"] = (f"The best γ achievable with these limits{rate_text(h)} is {boundary_gamma(best.gamma):.6g} "
                   f"(rounded up: a solve at this γ succeeds); at that design "
                   f"the LMI at γ = {gamma:g} {where} {poses}{lim}{tail}.")
    return out
