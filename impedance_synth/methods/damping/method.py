"""``method: damping`` as a method module: solve a spec, solve a file, verify a stored result.

`solve` designs D for the spec (`model.design_of`), linearises the closed loop independently
of the design where a robot is given (`model.linearise_robot`), matches its modes to the
designed ones and checks them; `verify` recomputes a stored document and compares every
field, beside the independent claims of `checks.independent_checks`.
"""

from __future__ import annotations

import copy
import math
import time
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment

from impedance_synth.core.claims import Claim, Report, Value
from impedance_synth.core.documents import RTOL, Mismatch, compare_documents
from impedance_synth.design.damping import DampingDesign, design_damping, naive_design
from impedance_synth.design.mapping import cartesian_to_joint
from impedance_synth.design.modal import ModalAnalysis, modal_analysis
from impedance_synth.methods.base import check_options
from impedance_synth.methods.common import (
    PROVENANCE,
    compare_modes,
    eigenvalue_value,
    escaped,
    first_order_matrix,
    in_document_order,
    matrix_tolerances,
    root_value,
    verify_document,
)
from impedance_synth.methods.damping.checks import SPECLESS_FIELDS, independent_checks
from impedance_synth.methods.damping.model import NullspaceTerms, build_system, design_of, linearise_robot, nullspace_of
from impedance_synth.methods.damping.result import DampingResult
from impedance_synth.methods.damping.schema import DampingSpec, load_spec, parse_spec
from impedance_synth.methods.damping.tolerances import (
    CLUSTER_RTOL,
    FD_ATOL_REL,
    FD_RANK_RTOL,
    LINEARISATION_RTOL,
    ZETA_ATOL,
    ZETA_TOL,
)
from impedance_synth.opspace.plant import state_matrix

__all__ = ["solve", "solve_file", "verify", "damping_mismatches", "match_modes", "cluster_errors"]


# --------------------------------------------------------------------------- solve
def match_modes(design: DampingDesign, an: ModalAnalysis, xi: np.ndarray | None = None) -> list[int]:
    """Closed-loop mode matched to each designed mode (by ω_n and ζ; a multiset comparison).

    The cost of a pair is (ln(ω_n / ω_p))² + (ζ - ζ_p)²: strictly convex, so that where
    no closed-loop mode is near its prediction (the naive design, which assumes M = I,
    has every ω_n above √K_ii) the optimum is still one assignment (ordered by ω_n),
    not any of many of equal cost.  Designed modes that are the same (equal predicted ω_n within `CLUSTER_RTOL`, equal
    predicted ζ and ξ: the naive design's ω_n = √K_ii of equal diagonal entries, or a
    repeated Σ_K) are interchangeable, and the assignment alone would order their
    closed-loop modes by round-off.  Within such a group the closed-loop modes are listed
    by decreasing ω_n (then ζ), so that a recomputation gives the same order.
    """
    w_p, z_p = design.predicted_omega_n, design.predicted_zeta
    xi = z_p if xi is None else xi
    cost = np.empty((w_p.size, len(an.modes)))
    for i in range(w_p.size):
        for j, m in enumerate(an.modes):
            if m.kind == "zero" or not np.isfinite(m.zeta):
                cost[i, j] = 1e6
            else:
                cost[i, j] = math.log(m.omega_n / w_p[i]) ** 2 + (m.zeta - z_p[i]) ** 2
    r, c = linear_sum_assignment(cost)
    matched = [int(j) for j in c[np.argsort(r)]]
    left = list(range(w_p.size))
    while left:
        i = left[0]
        group = [k for k in left if abs(w_p[k] - w_p[i]) <= CLUSTER_RTOL * w_p[i]
                 and abs(z_p[k] - z_p[i]) <= 1e-9 and xi[k] == xi[i]]
        left = [k for k in left if k not in group]
        if len(group) > 1:
            modes = sorted((matched[k] for k in group),
                           key=lambda j: (-an.modes[j].omega_n, np.nan_to_num(an.modes[j].zeta)))
            for k, j in zip(group, modes):
                matched[k] = j
    return matched


def cluster_errors(design: DampingDesign, an: ModalAnalysis, matched: list[int]) -> tuple[float, float]:
    """Largest |ζ - ξ| and relative ω_n error, mode by mode or by cluster of equal designed modes.

    Designed modes with the same ω_n and ξ (e.g. the inertia-shaped C8, whose
    Σ_K repeats 2500) make a defective multiple eigenvalue of A: each root is
    then only known to about the square root of the error in A, and so is the
    split of the roots into pairs.  The sum and the product of all roots of a
    cluster are as accurate as A, whatever the pairing, so a cluster of k modes
    is checked by ω̄ = (Π λ)^(1/2k) and ζ̄ = -Σλ / (2k ω̄) against its ω_n and ξ.
    """
    w, z = design.predicted_omega_n, design.predicted_zeta
    left = list(range(w.size))
    zeta_err = omega_err = 0.0
    while left:
        i = left[0]
        group = [j for j in left if abs(w[j] - w[i]) <= CLUSTER_RTOL * w[i] and abs(z[j] - z[i]) <= 1e-9]
        left = [j for j in left if j not in group]
        roots = np.concatenate([an.modes[matched[j]].eigenvalues for j in group])
        k = len(group)
        prod = np.prod(roots.astype(complex) / w[i]).real  # scaled to avoid overflow
        if prod <= 0:
            return float("inf"), float("inf")
        w_bar = w[i] * prod ** (1.0 / (2 * k))
        z_bar = float(-np.sum(roots).real / (2 * k * w_bar))
        zeta_err = max(zeta_err, abs(z_bar - z[i]))
        omega_err = max(omega_err, abs(w_bar - w[i]) / w[i])
    return float(zeta_err), float(omega_err)


def _modes_brief(an: ModalAnalysis) -> list[dict]:
    return [{"zeta": m.to_dict()["zeta"], "omega_n": m.omega_n, "kind": m.kind} for m in an.modes]


def solve(spec: DampingSpec | dict, base_dir: Path | None = None, **options) -> DampingResult:
    """Design D for the spec and check it on the linearised closed loop.

    Parameters
    ----------
    spec : DampingSpec or dict
        A validated spec, or a mapping to validate (`parse_spec`).
    base_dir : Path, optional
        The folder a ``urdf`` path of the spec is relative to.
    **options
        None: the method takes no option (`SpecError` naming one given).

    Returns
    -------
    DampingResult

    Raises
    ------
    SpecError
        A field is wrong (the message names it): sizes, non-SPD M or K, ξ ≤ 0.
    SingularPoseError
        ``space: task`` at a pose where the task Jacobian loses rank.
    """
    check_options("damping", options, (), what="solve")
    t0 = time.perf_counter()
    if isinstance(spec, dict):
        spec = parse_spec(spec)
    model = build_system(spec, base_dir)
    robot, q_star, M, xi, n = model.robot, model.q_star, model.M, model.xi, model.n
    design = design_of(spec, model)
    ns = nullspace_of(spec, model)
    t_design = time.perf_counter()

    # the closed loop in joint space, linearised independently of the design where a robot is given
    M_q, n_q = model.M_q, model.M_q.shape[0]
    if model.space == "task":
        joint = cartesian_to_joint(model.J, design.K, design.D)  # Jᵀ K_x J, Jᵀ D_x J
        K_q, D_q = joint.K_q, joint.C_q
        if ns is not None:  # + NᵀK_nN, NᵀD_nN
            K_q, D_q = K_q + ns.K_N, D_q + ns.C_N
    else:
        K_q, D_q = design.K, design.D
    model_A = state_matrix(M_q, K_q, D_q)
    if robot is not None:
        gradient = model.joint_gradient
        if model.task_map is None:
            damping = design.D
        else:
            h = model.task_map

            def damping(q, qd):
                Jq = h.jacobian(q)
                tau = Jq.T @ (design.D @ (Jq @ qd))
                if ns is not None:
                    N = ns.projector(robot.mass_matrix(q), Jq)
                    tau = tau + N.T @ (ns.D_n @ (N @ qd))
                return tau

            if ns is not None:
                def with_nullspace_spring(q):
                    N = ns.projector(robot.mass_matrix(q), h.jacobian(q))
                    return model.joint_gradient(q) + N.T @ (ns.K_n @ (N @ (q - q_star)))

                gradient = with_nullspace_spring

        A = linearise_robot(robot, q_star, gradient, damping)
        lin_method = "central differences of the forward dynamics (ABA) of the nonlinear closed loop (2)"
        if model.task_map is not None:
            lin_method += " with τ = g - J(q)ᵀ(∂V_d/∂x + D_x J(q) q̇)"
            if ns is not None:
                lin_method += " - N(q)ᵀ(K_n N(q)(q - q*) + D_n N(q) q̇)"
    else:
        A = model_A
        lin_method = ("eq. (14) with the given M (no robot: the model is the linearisation)" if model.space == "joint"
                      else "the joint-space model (M, Jᵀ K_x J, Jᵀ D_x J) with the given M and J")
    lin_err = float(np.max(np.abs(A - model_A)) / max(1.0, np.max(np.abs(model_A))))
    # a redundant task leaves n - m joint directions without stiffness or damping (zero modes);
    # finite differences blur them, so their null space is found with a looser rank tolerance
    redundant = n < n_q
    rank_rtol = FD_RANK_RTOL if (redundant and robot is not None) else 1e-9
    closed = modal_analysis(np.eye(n_q), -A[n_q:, :n_q], -A[n_q:, n_q:], rank_rtol=rank_rtol)
    matched = match_modes(design, closed, xi)

    # the other design, for comparison
    if spec.approach == "naive":
        other = design_damping(M, design.K, xi)
    else:
        other = naive_design(M, design.K, xi)
    other_modes = modal_analysis(M, design.K, other.D)
    other_match = match_modes(other, other_modes, xi)
    comparison = {
        "approach": other.approach,
        "D": other.D,
        "modes": [dict(_modes_brief(other_modes)[j], xi=float(xi[i])) for i, j in enumerate(other_match)],
        "max_zeta_error": float(np.nanmax(np.abs([other_modes.modes[j].zeta - xi[i]
                                                  for i, j in enumerate(other_match)]))),
    }

    # independent checks
    exact = spec.approach != "naive"
    if exact:
        zeta_err, omega_err = cluster_errors(design, closed, matched)
    else:  # informational: the naive design's claim, mode by mode
        zeta_err = float(np.nanmax([abs(closed.modes[j].zeta - xi[i]) for i, j in enumerate(matched)]))
        omega_err = float(max(abs(closed.modes[j].omega_n - design.predicted_omega_n[i]) / design.predicted_omega_n[i]
                              for i, j in enumerate(matched)))
    lam_D = np.linalg.eigvalsh(design.D)
    nonzero = [m for m in closed.modes if m.kind != "zero"]
    max_re = float(max(np.max(m.eigenvalues.real) for m in nonzero)) if nonzero else -np.inf
    where = "" if model.space == "joint" else " (task modes in the joint-space closed loop)"
    # ζ and ω_n errors of the linearised loop: at the round-off of the finite-difference A where a
    # robot is linearised (FD_ATOL_REL), of A formed from the matrices otherwise (ZETA_ATOL)
    err_atol = FD_ATOL_REL if robot is not None else ZETA_ATOL
    d_unit = "N·m·s/rad" if model.space == "joint" else "SI"
    claims = [
        # the relative error of the finite-difference A is held to its round-off, FD_ATOL_REL (scale 1)
        Claim("linearisation", lin_err <= LINEARISATION_RTOL,
              escaped(lin_method) + ": max |A - A_model| / max |A_model| = {err:.2e} (≤ {tol:g})",
              values={"err": Value(lin_err, atol=FD_ATOL_REL), "tol": LINEARISATION_RTOL}),
        Claim("damping ratios" if exact else "damping ratios (not claimed: the naive design assumes M = I)",
              zeta_err <= ZETA_TOL,
              f"closed-loop ζ vs prescribed ξ{escaped(where)}: max |ζ - ξ| = "
              "{err:.2e} (≤ {tol:g}; modes with equal ω_n and ξ compared as a cluster)",
              values={"err": Value(zeta_err, atol=err_atol), "tol": ZETA_TOL}, required=exact),
        Claim("natural frequencies" if exact else "natural frequencies (not claimed: the naive design assumes M = I)",
              omega_err <= ZETA_TOL,
              "closed-loop ω_n vs predicted: max relative error {err:.2e} (≤ {tol:g})",
              values={"err": Value(omega_err, atol=err_atol), "tol": ZETA_TOL}, required=exact),
        # D's smallest eigenvalue carries the round-off of D's largest entries (MATRIX_ATOL_REL)
        Claim("D symmetric positive definite", bool(lam_D[0] > 0 and np.allclose(design.D, design.D.T)),
              "smallest eigenvalue of D {lam:.6g} " + ("N·m·s/rad" if model.space == "joint" else "(SI)"),
              values={"lam": eigenvalue_value(lam_D[0], lam_D, d_unit)}),
        # 4 digits: a critically damped mode is a double root, whose two roots split by √ of A's round-off
        Claim("stable", max_re < 0.0, "largest real part of the closed-loop eigenvalues {max_re:.4g} 1/s"
              + (" ({n_zero} zero mode(s) of the redundancy left out)" if closed.n_zero else ""),
              values={"max_re": root_value(max_re), **({"n_zero": int(closed.n_zero)} if closed.n_zero else {})}),
    ]
    ns_modes = None
    if model.space == "task" and ns is None:
        claims.append(Claim("zero modes = redundancy", closed.n_zero == n_q - n,
                            "{n_zero} zero mode(s) in the joint-space closed loop; n - m = {n_q} - {m}",
                            values={"n_zero": int(closed.n_zero), "n_q": int(n_q), "m": int(n)}))
    elif ns is not None:
        ns_matched = _match_nullspace(ns, closed, matched)
        ns_modes = []
        for i, j in enumerate(ns_matched):
            md = closed.modes[j].to_dict()
            md.update(predicted_zeta=float(ns.predicted_zeta[i]), predicted_omega_n=float(ns.predicted_omega_n[i]),
                      xi=None if ns.xi is None else float(ns.xi[i]))
            ns_modes.append(md)
        z_err = max(abs(closed.modes[j].zeta - ns.predicted_zeta[i]) for i, j in enumerate(ns_matched))
        w_err = max(abs(closed.modes[j].omega_n - ns.predicted_omega_n[i]) / ns.predicted_omega_n[i]
                    for i, j in enumerate(ns_matched))
        what = "ξ of nullspace.xi" if ns.xi is not None else "ζ of (ZᵀMZ, ZᵀK_nZ, ZᵀD_nZ)"
        claims.append(Claim("null-space modes", closed.n_zero == 0 and z_err <= ZETA_TOL and w_err <= ZETA_TOL,
                            "{n_zero} zero mode(s) in the joint-space closed loop; its {k} "
                            f"null-space mode(s) vs the {escaped(what)}: "
                            "max |ζ - ζ_pred| = {z_err:.2e}, max relative ω_n error {w_err:.2e} (≤ {tol:g})",
                            values={"n_zero": int(closed.n_zero), "k": len(ns_matched),
                                    "z_err": Value(float(z_err), atol=err_atol),
                                    "w_err": Value(float(w_err), atol=err_atol), "tol": ZETA_TOL}))
    task = None
    if model.space == "task":
        task = {"labels": model.labels, "x_star": model.x_star, "J": model.J, "M_q": M_q, "K_q": K_q, "D_q": D_q,
                "n_zero_modes": closed.n_zero}
    t1 = time.perf_counter()
    return DampingResult(
        name=spec.name, approach=spec.approach, robot=None if robot is None else robot.name,
        poses=[] if q_star is None else [{"q": q_star.tolist()}], M=M, K=design.K, D=design.D, xi=xi,
        stiffness_source=model.source, design=design, closed_loop=closed, matched=matched,
        comparison=comparison,
        linearisation={"method": lin_method, "relative_error": lin_err, "A": A},
        checks=claims, spec=spec.model_dump(mode="json"),
        timing={"total_s": t1 - t0, "design_s": t_design - t0},
        space=model.space, task=task, spec_dir=None if base_dir is None else str(base_dir),
        nullspace=None if ns is None else {
            "projector": "dynamically_consistent", "K_n": ns.K_n, "D_n": ns.D_n,
            "xi": None if ns.xi is None else ns.xi, "K_N": ns.K_N, "C_N": ns.C_N, "modes": ns_modes},
    )


def _match_nullspace(ns: NullspaceTerms, closed: ModalAnalysis, taken: list[int]) -> list[int]:
    """The closed-loop modes (not matched to a task mode) matched to the predicted null-space modes."""
    free = [j for j in range(len(closed.modes)) if j not in taken]
    cost = np.empty((ns.predicted_omega_n.size, len(free)))
    for i in range(cost.shape[0]):
        for k, j in enumerate(free):
            md = closed.modes[j]
            if md.kind == "zero" or not np.isfinite(md.zeta):
                cost[i, k] = 1e6
            else:
                cost[i, k] = math.log(md.omega_n / ns.predicted_omega_n[i]) ** 2 + (md.zeta - ns.predicted_zeta[i]) ** 2
    r, c = linear_sum_assignment(cost)
    return [free[int(k)] for k in c[np.argsort(r)]]


def solve_file(path: str | Path, **options) -> DampingResult:
    """`solve` for a YAML spec file; ``method: damping`` takes no options (`SpecError` naming any given)."""
    check_options("damping", options, ())
    spec, base_dir = load_spec(path)
    return solve(spec, base_dir)


# --------------------------------------------------------------------------- verify
#: Array fields of a damping document compared with `MATRIX_ATOL_REL` (see `matrix_tolerances`).
_DAMPING_ARRAYS = ("M", "K", "D", "W", "phi", "sigma_mk", "sigma_D", "comparison.D", "task.J", "task.M_q",
                   "task.K_q", "task.D_q", "task.x_star", "nullspace.K_n", "nullspace.D_n", "nullspace.K_N",
                   "nullspace.C_N")


def verify(doc: dict, **options) -> Report:
    """Re-check a ``method: damping`` result: every stored field, and independent claims.

    Two opinions, both required:

    1. The whole document is recomputed from its stored ``spec`` (and ``spec_dir``)
       by `solve`, which is closed-form (and a linearisation by finite differences),
       and compared field by field (`compare_documents`) with the stored one: every
       field but `PROVENANCE` (the wall-clock ``timing``, and ``spec_dir``, an input),
       the stored ``verification`` included.  Numbers agree within `RTOL`; matrix
       entries also within `MATRIX_ATOL_REL` of the matrix's largest entry, the finite-
       difference A within `FD_ATOL_REL`, roots of multiple modes within `ROOT_ATOL_REL`.
       A field that differs, is missing or is not recomputed rejects the file.  The
       design's own checks, rerun, are one claim of the report.
    2. `independent_checks`: the stored matrices and modes re-checked without the
       design code (eigenvalues of the first-order matrix, SPD, task space, the spec's
       M(q*) and K rebuilt).

    A document without ``spec`` (written by hand) is checked by the independent claims
    alone, and may therefore hold only the fields they check (`SPECLESS_FIELDS`: M, K,
    D, ξ, the modes' ζ and ω_n, in task space J, M_q, K_q, D_q): the claim is then
    that D gives the stored modes for the stored M and K, not that M is a robot's
    inertia.  Any other field rejects it, since nothing would check it.

    Returns
    -------
    Report
        The independent claims, and with a spec the rerun design checks; ``passed``
        if every required claim holds (exit 1 otherwise).

    Raises
    ------
    SpecError
        The document is malformed (a missing field, a matrix of the wrong shape), holds
        a field that verify does not check, or differs from its recomputation (the
        message names the fields, stored and recomputed values).
    """
    check_options("damping", options, (), what="verify")
    return verify_document(doc, "damping", parse=parse_spec, solve_spec=solve,
                           independent_checks=independent_checks, mismatches=damping_mismatches,
                           specless=lambda _doc: SPECLESS_FIELDS)


def _max_zeta_error(modes) -> float | None:
    """max |ζ_i - ξ_i| over a list of modes (``zeta``, ``xi``); None if one is malformed."""
    try:
        errs = [abs(float(m["zeta"]) - float(m["xi"])) for m in modes if m.get("zeta") is not None]
    except (TypeError, KeyError, ValueError, AttributeError):
        return None
    return max(errs) if errs else None


def damping_mismatches(doc: dict, rec: dict) -> list[Mismatch]:
    """Fields of ``doc`` that differ from the recomputed ``rec`` (tolerances: see `verify`).

    The three lists of modes (``modes``, ``comparison.modes``, ``nullspace.modes``) are
    compared by `compare_modes`, clusters of equal or nearly equal modes as clusters, against
    the first-order matrix they are the eigenvalues of (``linearisation.A``, or (M, K,
    ``comparison.D``) for the other design).  ``comparison.max_zeta_error`` depends on how the
    other design's real roots split into modes; it is compared with the value of the stored
    modes once they have passed.
    """
    tol = matrix_tolerances(rec, _DAMPING_ARRAYS)
    lin = rec.get("linearisation") or {}
    if lin.get("A"):
        tol["linearisation.A"] = (RTOL, FD_ATOL_REL * float(np.max(np.abs(np.asarray(lin["A"], dtype=float)))))
    tol["linearisation.relative_error"] = (RTOL, FD_ATOL_REL)
    tol["comparison.max_zeta_error"] = (RTOL, ZETA_ATOL)
    stored, order = copy.deepcopy(doc), rec
    rec = copy.deepcopy(rec)
    A, A_doc = first_order_matrix(rec, "linearisation.A"), first_order_matrix(doc, "linearisation.A")
    out = compare_modes(stored.pop("modes", None), rec.pop("modes"), "modes", A=A, A_stored=A_doc)
    cs, cr = stored.get("comparison"), rec.get("comparison") or {}
    if isinstance(cs, dict) and "modes" in cs and "modes" in cr:
        keys = ("M", "K", "comparison.D")
        out += compare_modes(cs.pop("modes"), cr.pop("modes"), "comparison.modes",
                             A=first_order_matrix(rec, *keys), A_stored=first_order_matrix(doc, *keys))
        passed = not any(m.path.startswith("comparison.modes") for m in out)
        mine = _max_zeta_error(doc["comparison"]["modes"]) if passed else None
        if mine is not None and "max_zeta_error" in cr:
            cr["max_zeta_error"] = mine
    if isinstance(stored.get("nullspace"), dict) and isinstance(rec.get("nullspace"), dict):
        out += compare_modes(stored["nullspace"].pop("modes", None), rec["nullspace"].pop("modes"),
                             "nullspace.modes", A=A, A_stored=A_doc)
    out += compare_documents(stored, rec, skip=set(PROVENANCE), tolerances=tol)
    return in_document_order(out, order)
