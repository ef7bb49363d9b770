"""The cvxpy problem of LMI 1 / LMI 2 and its solve.

`build_sdp` declares the variables (Q, L with the structure of LMI 2 or free for LMI 1), the
gain limits as linear or norm conditions, and one M̄ block per pose
(:func:`impedance_synth.design.hinf.lmi.lmi_constraints`, the same blocks that
:func:`impedance_synth.design.hinf.lmi.lmi_matrix` assembles with numpy); `run_sdp` solves it and
maps a solver's stop to `SolverFailedError` (the status is data otherwise).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import cvxpy as cp
import numpy as np

from impedance_synth.core.errors import InputError, InputTypeError, SolverFailedError
from impedance_synth.design.hinf.limits import Bounds
from impedance_synth.design.hinf.lmi import lmi_constraints

__all__ = ["DEFAULT_SOLVER", "INFEASIBLE", "SOLVED", "SOLVERS", "Outcome", "Sdp", "build_sdp", "resolve_solver",
           "run_sdp", "sdp_values"]


#: Solvers that :func:`impedance_synth.design.hinf.synthesize` accepts (MOSEK only when installed and licensed).
SOLVERS = ("CLARABEL", "CVXOPT", "SCS", "MOSEK")


# Measured on random well-conditioned 7-DoF plants (N = 7, m = 6, p = 12; Λ with eigenvalues
# in [0.5, 5] kg, T near a selection), LMI 2 with k_max = 2000, b_max = 1000, two CPU cores.
# Seconds in the solver / setup (problem build + cvxpy compilation):
#                         CVXOPT          CLARABEL (default chordal decomposition)
#   fixed γ,  10 poses:   0.14 / 0.03     0.91 / 0.08
#   min γ,    10 poses:   0.57 / 0.05     3.5  / 0.07   γ* +4.6 % above CVXOPT's
#   fixed γ, 100 poses:   1.9  / 0.27     12.6 / 0.53
#   min γ,   100 poses:   8.5  / 0.52     34   / 0.65   γ* +29 % above CVXOPT's
# CVXOPT's γ* is certified (numpy re-check) and CVXOPT certifies infeasibility 0.1 % below it;
# Clarabel stops with "Solved" above the optimum (without chordal decomposition: +0.9 % and
# 6.8 s at 10 poses; with tolerances 1e-11: +0.3 % and 15 s), and near the boundary raises
# NumericalError rather than certifying infeasibility.  On the 2-link arm both agree to 1e-8.
# SCS, min γ at 10 poses: 22 s, "optimal" at +4.5 % with M̄ not negative definite.
DEFAULT_SOLVER = "CVXOPT"


SOLVED = (cp.OPTIMAL, cp.OPTIMAL_INACCURATE)


INFEASIBLE = (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE)


def resolve_solver(solver) -> str:
    if solver is None:
        name = DEFAULT_SOLVER
    elif isinstance(solver, str):
        name = solver.upper()
    else:
        raise InputTypeError(f"solver must be a string, one of {SOLVERS}, got {solver!r}")
    if name not in SOLVERS:
        raise InputError(f"Unknown solver {solver!r}: expected one of {SOLVERS} (case-insensitive)")
    installed = cp.installed_solvers()
    if name not in installed:
        raise InputError(f"solver {name!r} is not installed; cvxpy.installed_solvers() = {installed}")
    return name


@dataclass
class Sdp:
    """A built cvxpy problem and handles on its variables."""

    problem: cp.Problem
    Q: cp.Expression
    L: cp.Expression
    gamma: cp.Expression | float
    scale: cp.Parameter | None
    build_time: float


def build_sdp(plants, structure, gamma, bounds: Bounds, margin, *, compliant_ref=None, lmi_margin=None,
           sample_time=None) -> Sdp:
    """Build LMI 1 or LMI 2 for every plant; ``gamma=None`` makes γ a variable to minimise.

    ``lmi_margin`` (default ``margin``) is the margin of the M̄ blocks alone; with
    ``sample_time`` the M̄ blocks are the sampled-data ones (:func:`impedance_synth.design.hinf.lmi.lmi_blocks`).
    """
    t0 = time.perf_counter()
    n = plants[0].n
    eps = float(margin)
    cons: list[cp.Constraint] = []

    if structure == "diagonal":
        q11, q12, q22 = cp.Variable(n, name="q11"), cp.Variable(n, name="q12"), cp.Variable(n, name="q22")
        l1, l2 = cp.Variable(n, name="l1"), cp.Variable(n, name="l2")
        Q = cp.bmat([[cp.diag(q11), cp.diag(q12)], [cp.diag(q12), cp.diag(q22)]])
        L = cp.hstack([cp.diag(l1), cp.diag(l2)])
        # Q ≻ 0 is, after a permutation, N blocks [[q11_j, q12_j], [q12_j, q22_j]] ≻ 0.
        cons += [Q >> eps * np.eye(2 * n), q12 <= -eps, l1 >= eps, l2 >= eps]
        if bounds.k_max is not None:
            # [k_max_j, b_max_j] Q_j − [l1_j, l2_j] ≥ 0  ⇒  k_j ≤ k_max_j, b_j ≤ b_max_j.
            cons += [
                cp.multiply(bounds.k_max, q11) + cp.multiply(bounds.b_max, q12) - l1 >= 0,
                cp.multiply(bounds.k_max, q12) + cp.multiply(bounds.b_max, q22) - l2 >= 0,
            ]
        if bounds.has_lower:
            # [l1_j, l2_j] − [k_min_j, b_min_j] Q_j ≥ 0  ⇒  k_j ≥ k_min_j, b_j ≥ b_min_j.
            cons += [
                l1 - cp.multiply(bounds.k_min, q11) - cp.multiply(bounds.b_min, q12) >= 0,
                l2 - cp.multiply(bounds.k_min, q12) - cp.multiply(bounds.b_min, q22) >= 0,
            ]
        scale = None
        if compliant_ref is not None:
            k_ref, b_ref = compliant_ref
            scale = cp.Parameter(nonneg=True, name="s")
            cons += [
                scale * (cp.multiply(k_ref, q11) + cp.multiply(b_ref, q12)) - l1 >= 0,
                scale * (cp.multiply(k_ref, q12) + cp.multiply(b_ref, q22)) - l2 >= 0,
            ]
    else:
        Q = cp.Variable((2 * n, 2 * n), symmetric=True, name="Q")
        L = cp.Variable((n, 2 * n), name="L")
        cons += [Q >> eps * np.eye(2 * n)]
        scale = None

    if bounds.norm_max is not None:
        # Q ⪰ αI and ‖L‖₂ ≤ norm_max·α  ⇒  ‖K‖₂ = ‖L Q⁻¹‖₂ ≤ ‖L‖₂ / λ_min(Q) ≤ norm_max;
        # ‖L‖₂ ≤ t  ⇔  [[t I, L], [Lᵀ, t I]] ⪰ 0.
        alpha = cp.Variable(nonneg=True, name="alpha")
        t = bounds.norm_max * alpha
        cons += [
            Q >> alpha * np.eye(2 * n),
            cp.bmat([[t * np.eye(n), L], [L.T, t * np.eye(2 * n)]]) >> 0,
        ]

    if gamma is None:
        g = cp.Variable(nonneg=True, name="gamma")
        objective = cp.Minimize(g)
    else:
        g = float(gamma)
        objective = cp.Minimize(0)

    cons += lmi_constraints(plants, Q, L, g, eps if lmi_margin is None else float(lmi_margin),
                            sample_time=sample_time)
    problem = cp.Problem(objective, cons)
    return Sdp(problem, Q, L, g, scale, time.perf_counter() - t0)


@dataclass
class Outcome:
    status: str
    solve_time: float
    compile_time: float


def _solve_once(sdp: Sdp, solver: str, options: dict) -> tuple[float, float]:
    """Call ``Problem.solve``; return (solve_time, compile_time) in seconds."""
    t0 = time.perf_counter()
    sdp.problem.solve(solver=solver, **options)
    wall = time.perf_counter() - t0
    compile_time = sdp.problem.compilation_time
    compile_time = 0.0 if compile_time is None else float(compile_time)
    st = sdp.problem.solver_stats
    solve_time = st.solve_time if st is not None and st.solve_time is not None else max(wall - compile_time, 0.0)
    return float(solve_time), compile_time


def run_sdp(sdp: Sdp, solver: str, options: dict, what: str) -> Outcome:
    """Solve; map cvxpy's SolverError to SolverFailedError (the status is data otherwise).

    CVXOPT's default KKT solver (Cholesky) sometimes stops with "singular KKT matrix" on
    LMI 1, whose constraint map is nearly rank-deficient (with one pose, ``L2 → L2 + Λ S``
    with S skew leaves M̄ unchanged); when the caller did not choose a ``kktsolver``, the solve
    is repeated once with CVXOPT's QR-based one, about 1.3× slower on LMI 2 at 7 DoF.
    """
    solve_time = compile_time = 0.0
    try:
        try:
            solve_time, compile_time = _solve_once(sdp, solver, options)
        except cp.error.SolverError:
            if solver != "CVXOPT" or "kktsolver" in options:
                raise
            solve_time, compile_time = _solve_once(sdp, solver, {**options, "kktsolver": "qr"})
    except cp.error.SolverError as e:
        raise SolverFailedError(
            f"{solver} stopped without an answer on {what}: {e} Near the feasibility boundary this is "
            "usually numerical trouble rather than a certificate of infeasibility; try another solver "
            f"(one of {SOLVERS}) or a γ further from the boundary"
        ) from e
    return Outcome(str(sdp.problem.status), solve_time, compile_time)


def sdp_values(sdp: Sdp) -> tuple[np.ndarray, np.ndarray, float]:
    Q = np.asarray(sdp.Q.value, dtype=float)
    L = np.asarray(sdp.L.value, dtype=float)
    Q = 0.5 * (Q + Q.T)
    g = float(sdp.gamma.value) if isinstance(sdp.gamma, cp.Expression) else float(sdp.gamma)
    return Q, L, g
