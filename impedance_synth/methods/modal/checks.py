"""The independent checks of a stored ``method: modal`` result (the second opinion of `verify`).

They read the stored matrices, modes and study and recompute what they claim with numpy alone
(the eigenvalues of the full 2n×2n A (23), the mapping (18)–(19)); with a stored spec they also
rebuild M, J, K_C, C_C, K_G and J̇ from it.  None uses the modal analysis code.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment

from impedance_synth.core.claims import Claim, Report, Value
from impedance_synth.core.clusters import clusters
from impedance_synth.core.errors import SpecError
from impedance_synth.core.noise import noise_atol
from impedance_synth.methods.common import (KIND_TOL, MATRIX_ATOL_REL, REBUILD_RTOL, doc_array, doc_square,
                                            eigenvalue_value, joined_parts, matrix_of, rel_diff, residual_value,
                                            root_value, stored_method)
from impedance_synth.methods.modal.model import build_system
from impedance_synth.methods.modal.schema import parse_spec
from impedance_synth.methods.modal.tolerances import EIG_RTOL, MODE_TOL, STUDY_RTOL
from impedance_synth.opspace.plant import state_matrix

__all__ = ["independent_checks", "eig_tol", "eig_error_value", "SPECLESS_FIELDS", "SPECLESS_MAPPING",
           "SPECLESS_STUDY"]

#: The fields a ``method: modal`` document without a spec may hold: each is checked by a claim of
#: `independent_checks` (``name`` is a label).  J, K_C, C_C, K_G go together (the mapping claim);
#: K_B goes with J_dot (K_B = JᵀC_C J̇).
SPECLESS_FIELDS = {"method": None, "name": None, "M": None, "K_q": None, "C_q": None,
                   "modes": {"kind": None, "zeta": None, "omega_n": None, "eigenvalues": None}}
SPECLESS_MAPPING = {"J": None, "K_C": None, "C_C": None, "K_G": None}
SPECLESS_STUDY = {"study": {"matrix": None, "element": None, "values": None, "zeta": None, "omega_n": None,
                             "kind": None, "stable": None, "positive_definite": None}}


def independent_checks(doc: dict) -> Report:
    """Re-check a ``method: modal`` result from its stored matrices (and spec), without the modal analysis.

    Independently of the modal analysis that produced it:

    * the eigenvalues of A = [[0, I], [-M⁻¹K_q, -M⁻¹C_q]] (numpy, the full 2n×2n
      matrix, no null-space reduction) are the stored modes' eigenvalues, one to one;
    * each stored mode's ζ, ω_n and kind follow from the recomputed eigenvalues it
      is matched to (ζ and ω_n from the sum and product of the pair; which two real
      roots form an overdamped mode is the document's pairing); modes whose roots are
      within `CLUSTER_GAP_RTOL` of each other (a double root, equal modes) form a
      cluster whose split into modes is rounding: it is compared by its invariants
      (Σ ζω_n = -Σ Re λ / 2, Π ω_n² = Π |λ|), and each of its modes against its own
      stored eigenvalues;
    * with J, K_C and C_C stored: K_q = JᵀK_C J + K_G + K_B and C_q = JᵀC_C J (18)–(19);
    * with a study: at every value the stored ζ_i, ω_n,i, kinds are the eigenvalues of
      A rebuilt with the element(s) set to that value, and ``stable`` and
      ``positive_definite`` are recomputed;
    * with a stored ``spec``: M, J (from the robot at q, or as given), K_C, C_C, K_G
      and J̇ rebuilt from it equal the stored ones within `REBUILD_RTOL`.

    These are the second opinion of `verify`, which also compares every field with
    the recomputed document.

    Raises
    ------
    SpecError
        The document is malformed (a missing field or a matrix of the wrong shape).
    """
    stored_method(doc, "modal")
    M = doc_square(doc, "M")
    n = M.shape[0]
    K_q = doc_array(doc, "K_q", (n, n))
    C_q = doc_array(doc, "C_q", (n, n))
    modes = _stored_mode_list(doc, n)
    spec = parse_spec(doc["spec"], source="result spec") if doc.get("spec") is not None else None

    claims = []
    lam_M = np.linalg.eigvalsh(0.5 * (M + M.T))
    ok_m = rel_diff(M, M.T) <= 1e-12 and lam_M[0] > 0
    claims.append(Claim("M symmetric positive definite", bool(ok_m), "smallest eigenvalue {lam:.6g} kg·m²",
                        values={"lam": eigenvalue_value(lam_M[0], lam_M, "kg·m²")}))
    if ok_m:
        claims += _verify_modes(M, K_q, C_q, modes)
    mats = {}
    if all(doc.get(k) is not None for k in ("J", "K_C", "C_C")):
        J = doc_array(doc, "J", (None, n))
        m = J.shape[0]
        mats = {"J": J, "K_C": doc_array(doc, "K_C", (m, m)), "C_C": doc_array(doc, "C_C", (m, m))}
        for key in ("K_G", "K_B"):
            mats[key] = doc_array(doc, key, (n, n)) if doc.get(key) is not None else np.zeros((n, n))
        mats["J_dot"] = doc_array(doc, "J_dot", (m, n)) if doc.get("J_dot") is not None else None
        mats["K_N"] = mats["C_N"] = np.zeros((n, n))
        ns = doc.get("nullspace")
        if ns is not None:
            nsm = _stored_nullspace(ns, n)
            claims.append(_check_nullspace(M, J, nsm))
            mats["K_N"], mats["C_N"] = nsm["K_N"], nsm["C_N"]
        K_ref = J.T @ mats["K_C"] @ J + mats["K_G"] + mats["K_B"] + mats["K_N"]
        err = max(rel_diff(K_q, K_ref), rel_diff(C_q, J.T @ mats["C_C"] @ J + mats["C_N"]))
        plus = ("" if ns is None else " + K_N", "" if ns is None else " + C_N")
        claims.append(Claim("mapping (18)–(19)", err <= REBUILD_RTOL,
                            f"stored K_q, C_q vs JᵀK_C J + K_G + K_B{plus[0]}, JᵀC_C J{plus[1]}: "
                            "relative difference {err:.2e}", values={"err": residual_value(err)}))
        if mats["J_dot"] is not None:
            err = rel_diff(mats["K_B"], J.T @ mats["C_C"] @ mats["J_dot"])
            claims.append(Claim("K_B = JᵀC_C J̇", err <= REBUILD_RTOL, "relative difference {err:.2e}",
                                values={"err": residual_value(err)}))
    if doc.get("nullspace") is not None and not mats:
        raise SpecError("result: nullspace needs J, K_C and C_C to be re-checked")
    if doc.get("nullspace") is not None and ok_m:
        claims.append(_no_undamped_mode(M, K_q, C_q))
    if doc.get("study") is not None:
        if not mats:
            raise SpecError("result: a study needs J, K_C and C_C to be re-checked")
        if ok_m:
            claims += _verify_study(doc["study"], M, mats)
    if spec is not None:
        base = doc.get("spec_dir")
        _, M_s, J_s, Jdot_s, K_G_s = build_system(spec, Path(base) if base else None)
        m_s = J_s.shape[0]
        pairs = [("M", M, M_s), ("J", mats.get("J"), J_s),
                 ("K_C", mats.get("K_C"), matrix_of("K_C", spec.K_C, m_s)),
                 ("C_C", mats.get("C_C"), matrix_of("C_C", spec.C_C, m_s)),
                 ("K_G", mats.get("K_G"), np.zeros((n, n)) if K_G_s is None else K_G_s)]
        if Jdot_s is not None:
            pairs.append(("J_dot", mats.get("J_dot"), Jdot_s))
        stored_ns = doc.get("nullspace")
        if spec.nullspace is not None or stored_ns is not None:
            if spec.nullspace is None or stored_ns is None:
                raise SpecError("result: nullspace is stored without one in the spec, or the other way round")
            nsm = _stored_nullspace(stored_ns, n)
            pairs += [("nullspace.K_n", nsm["K_n"], matrix_of("nullspace.stiffness", spec.nullspace.stiffness, n)),
                      ("nullspace.D_n", nsm["D_n"], matrix_of("nullspace.damping", spec.nullspace.damping, n))]
        errs = {k: (float("inf") if a is None else rel_diff(a, b)) for k, a, b in pairs}
        # the robot's name is a label (a value: it may hold digits)
        where, robot = ("{robot} at q", {"robot": spec.robot.name}) if spec.robot is not None \
            else ("the spec's matrices", {})
        claims.append(Claim("matrices of the spec", max(errs.values()) <= REBUILD_RTOL,
                            f"stored vs rebuilt from {where}: "
                            + ", ".join(f"{k} {{{k.replace('.', '_')}:.2e}}" for k in errs),
                            values={**robot, **{k.replace(".", "_"): residual_value(e) for k, e in errs.items()}}))
    return Report(claims)


def _verify_modes(M: np.ndarray, K_q: np.ndarray, C_q: np.ndarray, modes: list[dict]) -> list[Claim]:
    """Stored modes against numpy's eigenvalues of the full A (23)."""
    n = M.shape[0]
    A = state_matrix(M, K_q, C_q)
    lam = np.linalg.eigvals(A)
    stored = np.concatenate([md["eigenvalues"] for md in modes])
    cost = np.abs(stored[:, None] - lam[None, :])
    r, c = linear_sum_assignment(cost)
    err = float(np.max(cost[r, c]))
    tol = eig_tol(A, lam, EIG_RTOL)
    claims = [Claim("eigenvalues of A (23)", err <= tol,
                    "stored eigenvalues vs numpy's eigenvalues of the full 2n×2n A, one to one: max |Δλ| = "
                    "{err:.2e} 1/s (≤ {tol:.2e})",
                    values={"err": eig_error_value(err, A, lam), "tol": Value(tol, "1/s")})]
    mine = np.empty(2 * n, dtype=complex)
    mine[r] = lam[c]
    zeta_err = omega_err = 0.0
    wrong = []
    live = [i for i, md in enumerate(modes) if md["kind"] != "zero"]
    # modes whose roots are within CLUSTER_GAP_RTOL of each other (or a mode's own double root):
    # their split into modes is rounding, so they are compared by the invariants of the cluster
    grouped = [[live[k] for k in g] for g in clusters([modes[i]["eigenvalues"] for i in live])]
    in_cluster = {i for g in grouped for i in g}
    for i, md in enumerate(modes):
        a, b = mine[2 * i], mine[2 * i + 1]
        if md["kind"] == "zero":
            if max(abs(a), abs(b)) > tol or md["omega_n"] != 0.0 or md["zeta"] is not None:
                wrong.append(("mode {i} is not a zero mode", {"i": i + 1}))
            continue
        if max(abs(a), abs(b)) <= tol:
            wrong.append(("mode {i} is a zero mode", {"i": i + 1}))
            continue
        if i in in_cluster:
            z = md["zeta"] if md["zeta"] is not None else math.nan   # its kind against its own ζ
        else:
            z, w = _pair_values(a, b)
            omega_err = max(omega_err, abs(md["omega_n"] - w) / w)
            if md["zeta"] is None or not math.isfinite(z):
                if (md["zeta"] is None) != (not math.isfinite(z)):
                    wrong.append(("mode {i}: ζ {stored:.6g} vs {z:.6g}",
                                  {"i": i + 1, "stored": md["zeta"], "z": Value(z, atol=MODE_TOL)}))
                continue
            zeta_err = max(zeta_err, abs(md["zeta"] - z))
        if math.isfinite(z) and abs(abs(z) - 1.0) > KIND_TOL and \
                md["kind"] != ("underdamped" if abs(z) < 1.0 else "overdamped"):
            wrong.append(("mode {i}: kind {kind} but ζ = {z:.6g}", {"i": i + 1, "kind": md["kind"],
                                                                   "z": Value(z, atol=MODE_TOL)}))
    for g in grouped:
        roots = np.concatenate([mine[2 * i:2 * i + 2] for i in g])
        if any(modes[i]["zeta"] is None for i in g) or np.any(roots == 0):
            which, idx = joined_parts([("{i}", {"i": i + 1}) for i in g], "m")
            wrong.append((f"modes {which}: a cluster with a mode without ζ", idx))
            continue
        zs = np.array([modes[i]["zeta"] for i in g])
        ws = np.array([modes[i]["omega_n"] for i in g])
        # Σ ζω_n = -Σ Re λ / 2 and Π ω_n² = Π |λ| of the cluster's eigenvalues, whatever the split
        zeta_err = max(zeta_err, abs(float(-np.sum(roots.real) / 2) - float(np.sum(zs * ws))) / float(np.sum(ws)))
        w_a = float(np.exp(np.sum(np.log(np.abs(roots))) / (2 * len(g))))
        omega_err = max(omega_err, abs(w_a - float(np.exp(np.mean(np.log(ws))))) / w_a)
        # each stored mode's ζ and ω_n are those of its own two stored eigenvalues
        for i, z, w in zip(g, zs, ws):
            zi, wi = _pair_values(*modes[i]["eigenvalues"])
            if not (abs(zi - z) <= MODE_TOL and abs(wi - w) <= MODE_TOL * w):
                wrong.append(("mode {i}: ζ, ω_n {z:.6g}, {w:.6g} are not those of its eigenvalues",
                              {"i": i + 1, "z": float(z), "w": Value(float(w), "rad/s")}))
    ok = zeta_err <= MODE_TOL and omega_err <= MODE_TOL and not wrong
    wrong_text, wrong_values = joined_parts(wrong, "w", "; ")
    # an eigenvalue's round-off is MATRIX_ATOL_REL of max |λ| (`mode_tolerances`), so ζ and ω_n of the
    # slowest mode carry it relative to that mode: the spread max |λ| / min |λ| of the live modes
    live_abs = [abs(x) for i in live for x in mine[2 * i:2 * i + 2] if abs(x) > tol]
    spread = float(np.max(np.abs(lam))) / min(live_abs) if live_abs else 1.0
    atol = noise_atol(MATRIX_ATOL_REL, max(1.0, spread))
    claims.append(Claim("ζ, ω_n and kind of each mode", ok,
                        "from the sum and product of the recomputed eigenvalues of each mode: max |Δζ| = "
                        "{zeta_err:.2e}, max |Δω_n| / ω_n = {omega_err:.2e} (≤ {tol:g})"
                        + ("; " + wrong_text if wrong else ""),
                        values={"zeta_err": Value(zeta_err, atol=atol), "omega_err": Value(omega_err, atol=atol),
                                "tol": MODE_TOL, **wrong_values}))
    return claims


#: Unit of a study's values, elements of C_C or K_C: the task's mixed SI units (forces and moments).
_STUDY_UNIT = "SI"


def _study_elements(st: dict, m: int) -> list[tuple[int, int]]:
    el = st.get("element")
    if not isinstance(el, list) or not el or not all(
            isinstance(e, list) and len(e) == 2 and all(isinstance(x, int) and 1 <= x <= m for x in e) for e in el):
        raise SpecError(f"result: study.element must be a list of [row, col] pairs numbered 1..{m}")
    return [(e[0] - 1, e[1] - 1) for e in el]


def _verify_study(st: dict, M: np.ndarray, mats: dict) -> list[Claim]:
    """Every value of a study: the stored modes are the eigenvalues of A(v); stable, positive definite."""
    if not isinstance(st, dict):
        raise SpecError("result: study must be an object (matrix, element, values, zeta, omega_n, kind, ...)")
    J = mats["J"]
    m, n = J.shape
    matrix = st.get("matrix")
    if matrix not in ("C_C", "K_C"):
        raise SpecError(f"result: study.matrix must be C_C or K_C, got {matrix!r}")
    elements = _study_elements(st, m)
    values = doc_array(st, "values", (None,), where="result study")
    nv = values.size
    omega = doc_array(st, "omega_n", (n, nv), where="result study")
    z_raw = st.get("zeta")
    if not isinstance(z_raw, list) or len(z_raw) != n or not all(isinstance(r, list) and len(r) == nv for r in z_raw):
        raise SpecError(f"result: study.zeta must be {n} lists of {nv} numbers (null for zero modes)")
    try:
        zeta = np.array([[np.nan if z is None else float(z) for z in row] for row in z_raw])
    except (TypeError, ValueError):
        raise SpecError("result: study.zeta must hold numbers (null for zero modes)") from None
    kinds = st.get("kind")
    if not isinstance(kinds, list) or len(kinds) != n or not all(
            isinstance(r, list) and len(r) == nv and all(k in ("underdamped", "overdamped", "zero") for k in r)
            for r in kinds):
        raise SpecError(f"result: study.kind must be {n} lists of {nv} kinds")
    flags = {}
    for key in ("stable", "positive_definite"):
        v = st.get(key)
        if not isinstance(v, list) or len(v) != nv or not all(isinstance(x, bool) for x in v):
            raise SpecError(f"result: study.{key} must be a list of {nv} booleans")
        flags[key] = v
    if matrix == "C_C" and np.any(mats["K_B"]) and mats["J_dot"] is None:
        return [Claim("study", False, "K_B(v) = JᵀC_C(v)J̇ cannot be rebuilt without J_dot", required=False)]
    worst, bad_values, skipped = 0.0, [], 0
    stable_wrong, pd_wrong = [], []
    for k, v in enumerate(values):
        X = (mats["C_C"] if matrix == "C_C" else mats["K_C"]).copy()
        for i, j in elements:
            X[i, j] = v
        K_C, C_C = (mats["K_C"], X) if matrix == "C_C" else (X, mats["C_C"])
        K_B = np.zeros((n, n)) if mats["J_dot"] is None else J.T @ C_C @ mats["J_dot"]
        if mats["J_dot"] is None and matrix == "K_C":
            K_B = mats["K_B"]
        K_q = J.T @ K_C @ J + mats["K_G"] + K_B + mats["K_N"]
        C_q = J.T @ C_C @ J + mats["C_N"]
        A = state_matrix(M, K_q, C_q)
        lam = np.linalg.eigvals(A)
        tol = eig_tol(A, lam, STUDY_RTOL)
        expected, ok = [], True
        for i in range(n):
            if kinds[i][k] == "zero":
                expected += [0.0, 0.0]
            elif not math.isfinite(zeta[i, k]):
                ok = False  # a saddle (real roots of opposite signs): ζ undefined, roots not recoverable
                break
            else:
                d = np.sqrt(complex(zeta[i, k] ** 2 - 1.0))
                expected += [omega[i, k] * (-zeta[i, k] + d), omega[i, k] * (-zeta[i, k] - d)]
        if not ok:
            skipped += 1
            continue
        expected = np.array(expected, dtype=complex)
        cost = np.abs(expected[:, None] - lam[None, :])
        r, c = linear_sum_assignment(cost)
        err = float(np.max(cost[r, c]))
        worst = max(worst, err / tol)
        at = Value(float(v), _STUDY_UNIT)
        if err > tol:
            bad_values.append(("{v:.6g}", {"v": at}))
        for i in range(n):
            if kinds[i][k] != "zero" and abs(abs(zeta[i, k]) - 1.0) > KIND_TOL and \
                    kinds[i][k] != ("underdamped" if abs(zeta[i, k]) < 1.0 else "overdamped"):
                bad_values.append(("{v:.6g} (kind of mode {i})", {"v": at, "i": i + 1}))
        live = lam[np.abs(lam) > tol]
        max_re = float(np.max(live.real / np.abs(live), initial=-np.inf))
        if abs(max_re) > 1e-9 and flags["stable"][k] != (max_re < 0):
            stable_wrong.append(("{v:.6g}", {"v": at}))
        sym = np.linalg.eigvalsh(0.5 * (X + X.T))[0]
        if abs(sym) > 1e-12 * max(1.0, float(np.max(np.abs(X)))) and flags["positive_definite"][k] != (sym > 0):
            pd_wrong.append(("{v:.6g}", {"v": at}))
    bad_text, bad = joined_parts(bad_values[:5], "bad")
    stable_text, stable = joined_parts(stable_wrong[:5], "stable")
    pd_text, pd = joined_parts(pd_wrong[:5], "pd")
    # the worst eigenvalue error in units of its tolerance STUDY_RTOL·max|λ|: the eigenvalues' own
    # round-off, EIG_RTOL·max|λ| (`eig_error_value`), is EIG_RTOL / STUDY_RTOL of it
    claims = [Claim("study: modes at every value", not bad_values and skipped < nv,
                    "roots of the stored (ζ_i, ω_n,i) vs the eigenvalues of A with {matrix} element(s) = v, "
                    "{checked} of {nv} values: worst error {worst:.2e} of its tolerance "
                    "({tol:g} · max |λ|)"
                    + (f"; wrong at {bad_text}" if bad_values else "")
                    + ("; {skipped} value(s) with a saddle mode not checked" if skipped else ""),
                    values={"matrix": matrix, "checked": int(nv - skipped), "nv": int(nv),
                            "worst": Value(worst, atol=EIG_RTOL / STUDY_RTOL), "tol": STUDY_RTOL, **bad,
                            **({"skipped": int(skipped)} if skipped else {})}),
              Claim("study: stable and positive definite", not stable_wrong and not pd_wrong,
                    "recomputed per value (largest Re λ of the non-zero eigenvalues; smallest eigenvalue of the "
                    "symmetric part of {matrix})"
                    + (f"; stable wrong at {stable_text}" if stable_wrong else "")
                    + (f"; positive definite wrong at {pd_text}" if pd_wrong else ""),
                    values={"matrix": matrix, **stable, **pd})]
    return claims


def _stored_nullspace(ns, n: int) -> dict:
    """The stored ``nullspace`` block: its projector name and four n×n matrices."""
    if not isinstance(ns, dict):
        raise SpecError("result: nullspace must be an object (projector, K_n, D_n, K_N, C_N)")
    if ns.get("projector") != "dynamically_consistent":
        raise SpecError(f"result: nullspace.projector must be 'dynamically_consistent', got {ns.get('projector')!r}")
    return {k: doc_array(ns, k, (n, n), where="result nullspace") for k in ("K_n", "D_n", "K_N", "C_N")}


def _check_nullspace(M: np.ndarray, J: np.ndarray, nsm: dict) -> Claim:
    """K_N = NᵀK_n N and C_N = NᵀD_n N with N the M-orthogonal projector on the null space of J.

    N is built here as Z(ZᵀMZ)⁻¹ZᵀM from scipy's null-space basis Z, not as I − J̄J with
    J̄ = M⁻¹Jᵀ(JM⁻¹Jᵀ)⁻¹ as the design does: the same projector by another formula.
    """
    from scipy.linalg import null_space

    Z = null_space(J)
    if Z.shape[1] == 0:
        return Claim("null-space terms", False, "J ({rows}×{cols}) has no null space",
                     values={"rows": int(J.shape[0]), "cols": int(J.shape[1])})
    N = Z @ np.linalg.solve(Z.T @ M @ Z, Z.T @ M)
    err = max(rel_diff(nsm["K_N"], N.T @ nsm["K_n"] @ N), rel_diff(nsm["C_N"], N.T @ nsm["D_n"] @ N))
    return Claim("null-space terms", err <= REBUILD_RTOL,
                 "stored K_N, C_N vs NᵀK_n N, NᵀD_n N with N = Z(ZᵀMZ)⁻¹ZᵀM ({r} null-space "
                 "direction(s) of J): relative difference {err:.2e}",
                 values={"r": int(Z.shape[1]), "err": residual_value(err)})


def _no_undamped_mode(M: np.ndarray, K_q: np.ndarray, C_q: np.ndarray) -> Claim:
    """Every eigenvalue of A (23) in the open left half plane: no zero, undamped or unstable mode."""
    A = state_matrix(M, K_q, C_q)
    lam = np.linalg.eigvals(A)
    worst = lam[np.argmax(lam.real)]
    margin = -float(worst.real) / max(1.0, float(np.max(np.abs(lam))))
    return Claim("no undamped mode", margin > EIG_RTOL,
                 "with the null-space terms every eigenvalue of A has Re λ < 0 (ζ > 0, ω_n > 0): the largest "
                 "Re λ is {re:.6g} 1/s (at |λ| = {abs:.6g} 1/s)",
                 values={"re": root_value(float(worst.real)), "abs": root_value(float(abs(worst)))})


def eig_tol(A: np.ndarray, lam: np.ndarray, rtol: float) -> float:
    """Tolerance for eigenvalues of A: rtol · max(1, max |λ|), and a defective zero's √(ε‖A‖)."""
    return max(rtol * max(1.0, float(np.max(np.abs(lam), initial=0.0))),
               10 * math.sqrt(np.finfo(float).eps * np.linalg.norm(A, 2)))


def eig_error_value(err: float, A: np.ndarray, lam: np.ndarray) -> Value:
    """A difference of matched eigenvalues of A (23) as a claim's value, in 1/s.

    It is round-off below the accuracy of the eigenvalue solver (`eig_tol`): `EIG_RTOL` of
    max(1, max |λ|), or √(ε‖A‖₂) for a defective zero (the ZP mode), whichever is larger; held to
    the decade of that level absolutely (`impedance_synth.core.noise.noise_atol`).
    """
    level = max(EIG_RTOL * max(1.0, float(np.max(np.abs(lam), initial=0.0))),
                math.sqrt(np.finfo(float).eps * float(np.linalg.norm(A, 2))))
    return Value(float(err), "1/s", atol=noise_atol(1.0, level))


def _stored_mode_list(doc: dict, n: int) -> list[dict]:
    modes = doc.get("modes")
    if not isinstance(modes, list) or len(modes) != n or not all(isinstance(m, dict) for m in modes):
        raise SpecError(f"result: modes must be a list of {n} modes (each with kind, zeta, omega_n, eigenvalues)")
    out = []
    for i, m in enumerate(modes, start=1):
        kind = m.get("kind")
        if kind not in ("underdamped", "overdamped", "zero"):
            raise SpecError(f"result: modes[{i}].kind must be underdamped, overdamped or zero, got {kind!r}")
        lam = doc_array(m, "eigenvalues", (2, 2), where=f"result modes[{i}]")
        z, w = m.get("zeta"), m.get("omega_n")
        if z is not None and (isinstance(z, bool) or not isinstance(z, (int, float))):
            raise SpecError(f"result: modes[{i}].zeta must be a number or null, got {z!r}")
        if isinstance(w, bool) or not isinstance(w, (int, float)):
            raise SpecError(f"result: modes[{i}].omega_n must be a number, got {w!r}")
        out.append({"kind": kind, "zeta": None if z is None else float(z), "omega_n": float(w),
                    "eigenvalues": lam[:, 0] + 1j * lam[:, 1]})
    return out


def _pair_values(a: complex, b: complex) -> tuple[float, float]:
    """ζ and ω_n of (λ - a)(λ - b) = λ² + 2ζω_nλ + ω_n² from its coefficients."""
    p = float((a * b).real)
    w = math.sqrt(abs(p))
    z = float(-(a + b).real / (2 * w)) if p > 0 else float("nan")
    return z, w
