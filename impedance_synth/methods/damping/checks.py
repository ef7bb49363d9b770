"""The independent checks of a stored ``method: damping`` result (the second opinion of `verify`).

They read the stored matrices and modes and recompute what they claim with numpy alone (the
eigenvalues of the first-order matrix, definiteness, the task-space relations); with a stored
spec they also rebuild M(q*) (or Λ(q*)), J, K and ξ from it.  None uses the design's formulas.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment

from impedance_synth.core.claims import Claim, Report, Value
from impedance_synth.core.clusters import clusters, mode_roots
from impedance_synth.core.errors import SpecError
from impedance_synth.core.noise import noise_atol
from impedance_synth.methods.common import (REBUILD_RTOL, doc_array, doc_square, matrix_of, rel_diff, residual_value,
                                            root_value, spd_part, stored_method)
from impedance_synth.methods.damping.model import build_system, design_of
from impedance_synth.methods.damping.schema import DampingSpec, parse_spec
from impedance_synth.methods.damping.tolerances import FD_ATOL_REL, MODES_TOL, TASK_EIG_RTOL, ZETA_TOL
from impedance_synth.opspace.plant import state_matrix

__all__ = ["independent_checks", "SPECLESS_FIELDS"]

#: The fields a ``method: damping`` document without a spec may hold: each is checked by a claim
#: of `independent_checks` (``name`` is a label; ``approach`` and ``space`` say which claims apply).
SPECLESS_FIELDS = {"method": None, "name": None, "approach": None, "space": None, "M": None, "K": None,
                   "D": None, "xi": None, "modes": {"zeta": None, "omega_n": None},
                   "task": {"J": None, "M_q": None, "K_q": None, "D_q": None}}

#: Units of the stored M, K and D by space: joint space, or the task's mixed SI units.
_UNITS = {"joint": {"M": "kg·m²", "K": "N·m/rad", "D": "N·m·s/rad"}, "task": {"M": "SI", "K": "SI", "D": "SI"}}


def _eig_diff_value(err: float) -> Value:
    """A relative difference of matched eigenvalues as a claim's value: `TASK_EIG_RTOL` absolutely.

    The double roots of ξ = 1 are computed to √ of A's round-off, up to the check's own tolerance.
    """
    return Value(float(err), atol=TASK_EIG_RTOL)


def independent_checks(doc: dict) -> Report:
    """Re-check a ``method: damping`` result from its stored matrices (and spec), without the design.

    Independently of the design:

    * M and K (the Hessian 𝒦 of V_d) are symmetric positive definite, and so is D;
    * the eigenvalues of the first-order state matrix A = [[0, I], [-M⁻¹K, -M⁻¹D]]
      (numpy) are the roots of the stored modes (ζ_i, ω_n,i), and their damping
      ratios equal the stored ξ_i within `ZETA_TOL` (not claimed by the naive design);
    * every eigenvalue lies in the open left half plane;
    * in task space: M is Λ = (J M_q⁻¹ Jᵀ)⁻¹ of the stored J and M_q, the stored
      joint matrices are JᵀKJ and JᵀDJ, and the joint-space loop (M_q, JᵀKJ, JᵀDJ)
      has the task-space eigenvalues plus n - m zero modes;
    * with a stored ``spec``: M(q*) (or Λ(q*)), J, K and ξ rebuilt from it (the robot
      model, the pose, the potential's Hessian) equal the stored ones within `REBUILD_RTOL`.

    These are the second opinion of `verify`, which also compares every field with
    the recomputed document.

    Raises
    ------
    SpecError
        The document is malformed (a missing field or a matrix of the wrong shape).
    """
    stored_method(doc, "damping")
    M = doc_square(doc, "M")
    n = M.shape[0]
    K = doc_array(doc, "K", (n, n))
    D = doc_array(doc, "D", (n, n))
    xi = doc_array(doc, "xi", (n,))
    zeta, omega = _stored_modes(doc, n)
    spec = None
    if doc.get("spec") is not None:
        spec = parse_spec(doc["spec"], source="result spec")
    approach = spec.approach if spec is not None else doc.get("approach", "proposed")
    if approach not in ("proposed", "naive", "inertia_shaped"):
        raise SpecError(f"result: approach must be proposed, naive or inertia_shaped, got {approach!r}")
    space = spec.space if spec is not None else doc.get("space", "joint")
    if space not in ("joint", "task"):
        raise SpecError(f"result: space must be joint or task, got {space!r}")

    claims = []
    units = _UNITS[space]
    ok_m, t_m, v_m = spd_part("M", M, units["M"])
    ok_k, t_k, v_k = spd_part("K", K, units["K"])
    claims.append(Claim("M and K symmetric positive definite", ok_m and ok_k, f"{t_m}; {t_k}", values={**v_m, **v_k}))
    ok_d, t_d, v_d = spd_part("D", D, units["D"])
    claims.append(Claim("D symmetric positive definite", ok_d, t_d, values=v_d))
    exact = approach != "naive"
    lam = None  # the eigenvalues of A, where M is symmetric positive definite
    if ok_m:
        lam = np.linalg.eigvals(state_matrix(M, K, D))
        if np.all(np.isfinite(zeta)) and np.all(omega > 0):
            modes_err, xi_err = _modes_vs_eigenvalues(lam, zeta, omega, xi)
            bad = ""
        else:
            modes_err = xi_err = float("inf")
            bad = "; a stored mode has no damping ratio or a non-positive ω_n"
        # the stored modes are those of the finite-difference A: equal to FD_ATOL_REL (relative)
        claims.append(Claim("stored modes are the modes of (M, K, D)", modes_err <= MODES_TOL,
                            "eigenvalues of A = [[0, I], [-M⁻¹K, -M⁻¹D]] (numpy) vs the roots of the stored "
                            "(ζ, ω_n): max error {err:.2e} (≤ {tol:g})" + bad,
                            values={"err": Value(modes_err, atol=FD_ATOL_REL), "tol": MODES_TOL}))
        # ζ of A against ξ with the stored ω_n, those of the finite-difference A: FD_ATOL_REL (relative)
        claims.append(Claim("damping ratios" if exact else "damping ratios (not claimed: the naive design assumes M = I)",
                            xi_err <= ZETA_TOL,
                            "ζ of the eigenvalues of A vs the stored ξ, mode by mode (clusters of equal modes by "
                            "their sum and product): max |ζ - ξ| = {err:.2e} (≤ {tol:g})",
                            values={"err": Value(xi_err, atol=FD_ATOL_REL), "tol": ZETA_TOL}, required=exact))
        max_re = float(np.max(lam.real))
        claims.append(Claim("stable", max_re < 0.0, "largest real part of the eigenvalues of A {max_re:.6g} 1/s",
                            values={"max_re": root_value(max_re)}))
    if space == "task":
        claims += _verify_task(doc, M, K, D, lam)
    if spec is not None:
        claims += _verify_against_spec(doc, spec, M, K, xi)
    return Report(claims)


def _verify_task(doc: dict, M: np.ndarray, K: np.ndarray, D: np.ndarray, lam_x: np.ndarray | None) -> list[Claim]:
    """Task space: Λ from the stored J and M_q, the joint matrices, the joint loop's eigenvalues.

    ``lam_x`` are the eigenvalues of the task-space A of (M, K, D), None where M is not symmetric
    positive definite (`independent_checks` has them).
    """
    task = doc.get("task")
    if not isinstance(task, dict):
        raise SpecError("result: space task needs the field 'task' (J, M_q, K_q, D_q)")
    m = M.shape[0]
    J = doc_array(task, "J", (m, None), where="result task")
    n_q = J.shape[1]
    M_q = doc_array(task, "M_q", (n_q, n_q), where="result task")
    K_q = doc_array(task, "K_q", (n_q, n_q), where="result task")
    D_q = doc_array(task, "D_q", (n_q, n_q), where="result task")
    claims = []
    ok_mq, t_mq, v_mq = spd_part("M_q", M_q, "kg·m²")
    if not ok_mq:
        return [Claim("M_q symmetric positive definite", False, t_mq, values=v_mq)]
    G = J @ np.linalg.solve(M_q, J.T)
    try:
        Lam = np.linalg.inv(G)
        err = rel_diff(M, Lam)
    except np.linalg.LinAlgError:
        err = float("inf")
    claims.append(Claim("Λ = (J M_q⁻¹ Jᵀ)⁻¹", err <= REBUILD_RTOL,
                        "stored M vs the inertia of the task seen through J: relative difference {err:.2e}",
                        values={"err": residual_value(err)}))
    ns = doc.get("nullspace")
    K_N = C_N = np.zeros((n_q, n_q))
    null_lam = np.zeros(0, dtype=complex)
    if ns is not None:
        nsm, ns_claims, null_lam = _verify_nullspace(ns, J, M_q)
        claims += ns_claims
        K_N, C_N = nsm["K_N"], nsm["C_N"]
    err = max(rel_diff(K_q, J.T @ K @ J + K_N), rel_diff(D_q, J.T @ D @ J + C_N))
    plus = ("", "") if ns is None else (" + K_N", " + C_N")
    claims.append(Claim("joint matrices Jᵀ K J, Jᵀ D J" + (" + null-space terms" if ns is not None else ""),
                        err <= REBUILD_RTOL,
                        f"stored K_q, D_q vs Jᵀ K J{plus[0]}, Jᵀ D J{plus[1]}: relative difference {{err:.2e}}",
                        values={"err": residual_value(err)}))
    if lam_x is not None:
        A_q = state_matrix(M_q, K_q, D_q)
        lam_q = np.linalg.eigvals(A_q)
        cost = np.abs(lam_x[:, None] - lam_q[None, :])
        r, c = linear_sum_assignment(cost)
        scale = max(1.0, float(np.max(np.abs(lam_x))))
        err = float(np.max(cost[r, c])) / scale
        rest = np.delete(lam_q, c)
        if ns is None:
            zero_tol = 10 * math.sqrt(np.finfo(float).eps * np.linalg.norm(A_q, 2))
            worst_zero = float(np.max(np.abs(rest), initial=0.0))
            # a defective zero eigenvalue is computed to √(ε‖A_q‖): round-off below the decade of zero_tol
            claims.append(Claim("joint-space loop has the task modes", err <= TASK_EIG_RTOL and worst_zero <= zero_tol,
                                "eigenvalues of [[0, I], [-M_q⁻¹K_q, -M_q⁻¹D_q]] vs the task-space ones: max relative "
                                "difference {err:.2e} (≤ {tol:g}); the other {k} (the redundancy, "
                                "n - m = {r} zero modes) within {worst_zero:.2e} of 0 (≤ {zero_tol:.2e})",
                                values={"err": _eig_diff_value(err), "tol": TASK_EIG_RTOL, "k": int(rest.size),
                                        "r": int(n_q - m),
                                        "worst_zero": Value(worst_zero, "1/s", atol=noise_atol(1.0, zero_tol)),
                                        "zero_tol": Value(zero_tol, "1/s")}))
        else:
            if rest.size == null_lam.size and rest.size:
                cost = np.abs(null_lam[:, None] - rest[None, :])
                r2, c2 = linear_sum_assignment(cost)
                err_n = float(np.max(cost[r2, c2])) / max(1.0, float(np.max(np.abs(lam_q))))
            else:
                err_n = float("inf")
            claims.append(Claim("joint-space loop has the task and null-space modes",
                                err <= TASK_EIG_RTOL and err_n <= TASK_EIG_RTOL,
                                "eigenvalues of [[0, I], [-M_q⁻¹K_q, -M_q⁻¹D_q]] vs the task-space ones: max relative "
                                "difference {err:.2e}; the other {k} vs those of the self-motion "
                                "(ZᵀM_qZ, ZᵀK_nZ, ZᵀD_nZ): {err_n:.2e} (≤ {tol:g})",
                                values={"err": _eig_diff_value(err), "k": int(rest.size),
                                        "err_n": _eig_diff_value(err_n), "tol": TASK_EIG_RTOL}))
    return claims


def _verify_nullspace(ns, J: np.ndarray, M_q: np.ndarray):
    """The stored null-space block: K_N = NᵀK_nN, C_N = NᵀD_nN, its modes, and ζ = ξ if it has ξ.

    N is built as Z(ZᵀM_qZ)⁻¹ZᵀM_q from scipy's null-space basis Z of J, not as the design's
    I − J̄J; the self-motion's eigenvalues are those of (ZᵀM_qZ, ZᵀK_nZ, ZᵀD_nZ).

    Returns
    -------
    (matrices, claims, eigenvalues of the self-motion)
    """
    from scipy.linalg import null_space

    if not isinstance(ns, dict):
        raise SpecError("result: nullspace must be an object (projector, K_n, D_n, xi, K_N, C_N, modes)")
    if ns.get("projector") != "dynamically_consistent":
        raise SpecError(f"result: nullspace.projector must be 'dynamically_consistent', got {ns.get('projector')!r}")
    n_q = J.shape[1]
    nsm = {k: doc_array(ns, k, (n_q, n_q), where="result nullspace") for k in ("K_n", "D_n", "K_N", "C_N")}
    Z = null_space(J)
    r = Z.shape[1]
    if r == 0:
        return nsm, [Claim("null-space terms", False, "J ({rows}×{cols}) has no null space",
                           values={"rows": int(J.shape[0]), "cols": int(n_q)})], np.zeros(0)
    N = Z @ np.linalg.solve(Z.T @ M_q @ Z, Z.T @ M_q)
    err = max(rel_diff(nsm["K_N"], N.T @ nsm["K_n"] @ N), rel_diff(nsm["C_N"], N.T @ nsm["D_n"] @ N))
    claims = [Claim("null-space terms", err <= REBUILD_RTOL,
                    "stored K_N, C_N vs NᵀK_n N, NᵀD_n N with N = Z(ZᵀM_qZ)⁻¹ZᵀM_q ({r} null-space direction(s) "
                    "of J): relative difference {err:.2e}", values={"r": int(r), "err": residual_value(err)})]
    M_s, K_s, D_s = Z.T @ M_q @ Z, Z.T @ nsm["K_n"] @ Z, Z.T @ nsm["D_n"] @ Z
    lam = np.linalg.eigvals(state_matrix(M_s, K_s, D_s))
    modes = ns.get("modes")
    if not isinstance(modes, list) or len(modes) != r or not all(isinstance(md, dict) for md in modes):
        raise SpecError(f"result: nullspace.modes must be a list of {r} modes (each with zeta and omega_n)")
    zeta, omega = _stored_modes({"modes": modes}, r)
    xi_raw = ns.get("xi")
    xi = np.full(r, np.nan) if xi_raw is None else doc_array(ns, "xi", (r,), where="result nullspace")
    if np.all(np.isfinite(zeta)) and np.all(omega > 0):
        modes_err, xi_err = _modes_vs_eigenvalues(lam, zeta, omega, np.nan_to_num(xi, nan=-1.0))
    else:
        modes_err = xi_err = float("inf")
    # as for the task modes: the stored modes are those of the finite-difference A (FD_ATOL_REL)
    claims.append(Claim("null-space modes", modes_err <= MODES_TOL and float(np.max(lam.real)) < 0,
                        "eigenvalues of the self-motion (ZᵀM_qZ, ZᵀK_nZ, ZᵀD_nZ) vs the roots of the stored "
                        "nullspace.modes: max error {err:.2e} (≤ {tol:g}); largest real part {max_re:.6g} 1/s",
                        values={"err": Value(modes_err, atol=FD_ATOL_REL), "tol": MODES_TOL,
                                "max_re": root_value(float(np.max(lam.real)))}))
    if xi_raw is not None:
        # as for the task modes: the stored ω_n are those of the finite-difference A (FD_ATOL_REL)
        claims.append(Claim("null-space damping ratios", xi_err <= ZETA_TOL,
                            "ζ of the self-motion's eigenvalues vs the stored nullspace.xi: max |ζ - ξ| = "
                            "{err:.2e} (≤ {tol:g})",
                            values={"err": Value(xi_err, atol=FD_ATOL_REL), "tol": ZETA_TOL}))
    return nsm, claims, lam


def _verify_against_spec(doc: dict, spec: DampingSpec, M: np.ndarray, K: np.ndarray, xi: np.ndarray) -> list[Claim]:
    """Rebuild M(q*) (or Λ(q*)), J, K and ξ from the stored spec and compare with the stored ones."""
    base = doc.get("spec_dir")
    model = build_system(spec, Path(base) if base else None)
    K_spec = design_of(spec, model).K
    # the robot's name is a label (a value: it may hold digits); a spec without a robot gives its M
    where, robot = ("{robot} at q*", {"robot": model.robot.name}) if model.robot is not None else ("the spec's M", {})
    what = "M(q*)" if model.space == "joint" else "Λ(q*)"
    claims = [
        Claim(f"M is {what} of the spec", rel_diff(M, model.M) <= REBUILD_RTOL,
              f"stored M vs {what} rebuilt from {where}: relative difference {{err:.2e}}",
              values={**robot, "err": residual_value(rel_diff(M, model.M))}),
        Claim("K is the spec's stiffness", rel_diff(K, K_spec) <= REBUILD_RTOL,
              "stored K vs the {source} of the spec"
              + (" (the Hessian of V_d at q*)" if model.source == "potential" else "")
              + ": relative difference {err:.2e}",
              values={"source": str(model.source), "err": residual_value(rel_diff(K, K_spec))}),
        Claim("ξ is the spec's", rel_diff(xi, model.xi) == 0.0, "stored ξ {xi}, spec {spec}",
              values={"xi": xi.tolist(), "spec": model.xi.tolist()}),
    ]
    if model.space == "task":
        task = doc.get("task") or {}
        J = doc_array(task, "J", (model.n, None), where="result task")
        M_q = doc_array(task, "M_q", (J.shape[1], J.shape[1]), where="result task")
        err = max(rel_diff(J, model.J), rel_diff(M_q, model.M_q))
        claims.append(Claim("J and M_q of the spec", err <= REBUILD_RTOL,
                            f"stored J, M_q vs J(q*), M(q*) rebuilt from {where}: relative difference {{err:.2e}}",
                            values={**robot, "err": residual_value(err)}))
    ns, stored_ns = spec.nullspace, doc.get("nullspace")
    if ns is not None or stored_ns is not None:
        if ns is None or not isinstance(stored_ns, dict):
            raise SpecError("result: nullspace is stored without one in the spec, or the other way round")
        n_q = model.M_q.shape[0]
        K_n = doc_array(stored_ns, "K_n", (n_q, n_q), where="result nullspace")
        errs = {"K_n": rel_diff(K_n, matrix_of("nullspace.stiffness", ns.stiffness, n_q))}
        if ns.damping is not None:
            D_n = doc_array(stored_ns, "D_n", (n_q, n_q), where="result nullspace")
            errs["D_n"] = rel_diff(D_n, matrix_of("nullspace.damping", ns.damping, n_q))
        else:
            r = n_q - model.J.shape[0]
            xi_s = np.atleast_1d(np.asarray(ns.xi, dtype=float))
            xi_s = np.full(r, xi_s[0]) if xi_s.size == 1 else xi_s
            stored_xi = stored_ns.get("xi")
            errs["xi"] = 0.0 if isinstance(stored_xi, list) and np.array_equal(np.asarray(stored_xi, dtype=float), xi_s) \
                else float("inf")
        claims.append(Claim("null-space terms of the spec", max(errs.values()) <= REBUILD_RTOL,
                            "stored vs the spec's nullspace: " + ", ".join(f"{k} {{{k}:.2e}}" for k in errs),
                            values={k: residual_value(e) for k, e in errs.items()}))
    return claims


def _modes_vs_eigenvalues(lam: np.ndarray, zeta: np.ndarray, omega: np.ndarray, xi: np.ndarray):
    """Stored (ζ_i, ω_n,i) against the eigenvalues ``lam`` of A: (modes error, |ζ - ξ| error).

    Each stored mode stands for the roots ω(-ζ ± √(ζ² - 1)) of λ² + 2ζωλ + ω²; the
    eigenvalues of A are assigned to these roots one to one (Hungarian).  Modes whose roots
    are within `CLUSTER_GAP_RTOL` of each other, and a mode whose two roots are (a double
    root), form clusters (`impedance_synth.core.clusters.clusters`): their roots are only
    known to about the square root of A's error and their split into modes is rounding, so a
    cluster of k modes is compared by the invariants of its assigned eigenvalues, which are
    as accurate as A whatever the split: the sum, -Σ Re λ / 2 = Σ ζ_i ω_n,i (relative to
    Σ ω_n,i), and the product, |Π λ|^(1/k) = Π ω_n,i (relative).  The damping ratios
    are compared the same way, Σ ζ_i ω_n,i against Σ ξ_i ω_n,i.  A mode alone is its own
    cluster of one: ζ and ω_n of its two eigenvalues.
    """
    n = zeta.size
    expected = np.empty(2 * n, dtype=complex)
    for i in range(n):
        expected[2 * i:2 * i + 2] = mode_roots(zeta[i], omega[i])
    cost = np.abs(expected[:, None] - lam[None, :])
    r, c = linear_sum_assignment(cost)
    assigned = np.empty(2 * n, dtype=complex)
    assigned[r] = lam[c]
    grouped = clusters([expected[2 * i:2 * i + 2] for i in range(n)])
    grouped += [[i] for i in range(n) if not any(i in g for g in grouped)]
    modes_err = xi_err = 0.0
    for group in grouped:
        k = len(group)
        roots = np.concatenate([assigned[2 * j:2 * j + 2] for j in group])
        if np.any(roots == 0):
            return float("inf"), float("inf")
        w_sum = float(np.sum(omega[group]))
        s_a = float(-np.sum(roots.real) / 2.0)
        w_a = float(np.exp(np.sum(np.log(np.abs(roots))) / (2 * k)))
        w_s = float(np.exp(np.mean(np.log(omega[group]))))
        modes_err = max(modes_err, abs(s_a - float(np.sum(zeta[group] * omega[group]))) / w_sum,
                        abs(w_a - w_s) / w_s)
        xi_err = max(xi_err, abs(s_a - float(np.sum(xi[group] * omega[group]))) / w_sum)
    return modes_err, xi_err


def _stored_modes(doc: dict, n: int) -> tuple[np.ndarray, np.ndarray]:
    modes = doc.get("modes")
    if not isinstance(modes, list) or len(modes) != n or not all(isinstance(m, dict) for m in modes):
        raise SpecError(f"result: modes must be a list of {n} modes (each with zeta and omega_n)")
    zeta, omega = np.empty(n), np.empty(n)
    for i, m in enumerate(modes):
        for key, out in (("zeta", zeta), ("omega_n", omega)):
            v = m.get(key, "missing")
            if v is None:
                out[i] = np.nan  # no damping ratio: the check fails, the file is well formed
            elif isinstance(v, (int, float)) and not isinstance(v, bool):
                out[i] = float(v)
            else:
                raise SpecError(f"result: modes[{i + 1}].{key} must be a number, got {v!r}")
    return zeta, omega
