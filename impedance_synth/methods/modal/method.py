"""``method: modal`` as a method module: solve a spec, solve a file, verify a stored result.

`solve` maps K_C, C_C to joint space (Saldarriaga et al. (17)–(19)), analyses the modes of
A (23), runs the study and checks them; `verify` recomputes a stored document and compares
every field, beside the independent claims of `checks.independent_checks`.
"""

from __future__ import annotations

import copy
import time
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment

from impedance_synth.core.claims import Claim, Report, Value
from impedance_synth.core.documents import compare_documents
from impedance_synth.core.errors import InputError, SpecError
from impedance_synth.design.mapping import cartesian_to_joint, joint_to_cartesian, nullspace_basis, with_nullspace
from impedance_synth.design.modal import ModalAnalysis, cartesian_element_study, modal_analysis
from impedance_synth.methods.base import check_options
from impedance_synth.methods.common import (
    PROVENANCE,
    compare_modes,
    first_order_matrix,
    in_document_order,
    matrix_of,
    matrix_tolerances,
    residual_value,
    root_value,
    settle_kind,
    verify_document,
)
from impedance_synth.methods.modal.checks import (
    SPECLESS_FIELDS,
    SPECLESS_MAPPING,
    SPECLESS_STUDY,
    eig_error_value,
    eig_tol,
    independent_checks,
)
from impedance_synth.methods.modal.model import build_system, study_elements
from impedance_synth.methods.modal.result import ModalResult
from impedance_synth.methods.modal.schema import ModalSpec, load_spec, parse_spec
from impedance_synth.methods.modal.tolerances import EIG_RTOL, ROUND_TRIP_RTOL
from impedance_synth.opspace.plant import state_matrix

__all__ = ["solve", "solve_file", "verify", "modal_mismatches"]


# --------------------------------------------------------------------------- solve
def _eig_check(an: ModalAnalysis) -> tuple[bool, Value]:
    """Mode eigenvalues vs numpy's eigenvalues of the full A (23), matched one to one.

    Returns whether they agree within `eig_tol`, and the largest difference as a claim's value
    (`eig_error_value`).
    """
    lam_full = np.linalg.eigvals(an.A)
    lam = an.eigenvalues
    cost = np.abs(lam[:, None] - lam_full[None, :])
    r, c = linear_sum_assignment(cost)
    err = float(np.max(cost[r, c])) if lam.size else 0.0
    # a defective zero eigenvalue (ZP mode) is computed by numpy only to ~√ε·‖A‖
    tol = eig_tol(an.A, lam_full, EIG_RTOL)
    return err <= tol, eig_error_value(err, an.A, lam_full)


def solve(spec: ModalSpec | dict, base_dir: Path | None = None, **options) -> ModalResult:
    """Map K_C, C_C to joint space, analyse the modes, run the study.

    Parameters
    ----------
    spec : ModalSpec or dict
        A validated spec, or a mapping to validate (`parse_spec`).
    base_dir : Path, optional
        The folder a ``urdf`` path of the spec is relative to.
    **options
        None: the method takes no option (`SpecError` naming one given).

    Returns
    -------
    ModalResult

    Raises
    ------
    SpecError
        A field is wrong (the message names it).
    """
    check_options("modal", options, (), what="solve")
    t0 = time.perf_counter()
    if isinstance(spec, dict):
        spec = parse_spec(spec)
    robot, M, J, Jdot, K_G = build_system(spec, base_dir)
    n = M.shape[0]
    m = J.shape[0]
    K_C = matrix_of("K_C", spec.K_C, m)
    C_C = matrix_of("C_C", spec.C_C, m)
    imp = cartesian_to_joint(J, K_C, C_C, Jdot=Jdot, K_G=K_G)
    K_n = D_n = None
    if spec.nullspace is not None:
        if m >= n:
            raise SpecError(f"nullspace: J is {m}×{n}, it has no null space (needs fewer task rows than joints)")
        K_n = matrix_of("nullspace.stiffness", spec.nullspace.stiffness, n)
        D_n = matrix_of("nullspace.damping", spec.nullspace.damping, n)
        try:
            imp = with_nullspace(imp, J, M, K_n, D_n)
        except InputError as e:
            raise SpecError(f"nullspace: {e}") from None
    an = modal_analysis(M, imp.K_q, imp.C_q, zero_tol=spec.zero_tol)

    study = elements = None
    if spec.study is not None:
        elements = study_elements(spec.study, m)
        values = spec.study.value_array()
        study = cartesian_element_study(M, J, K_C, C_C, elements, values, matrix=spec.study.matrix,
                                        Jdot=Jdot, K_G=K_G, zero_tol=spec.zero_tol,
                                        nullspace=None if imp.K_N is None else (imp.K_N, imp.C_N))

    # independent checks
    ok_eig, eig_err = _eig_check(an)
    claims = [Claim("eigenvalues of A (23)", ok_eig,
                    "modes vs numpy's eigenvalues of the full 2n×2n A, matched one to one: max |Δλ| = {err:.2e} 1/s",
                    values={"err": eig_err})]
    worst = 0.0
    for md in an.modes:
        if md.kind == "underdamped":
            l0 = md.eigenvalues[0]
            worst = max(worst, abs(-l0.real / abs(l0) - md.zeta), abs(abs(l0) - md.omega_n) / abs(l0))
    # the same eigenvalue two ways: a relative residual at round-off (MATRIX_ATOL_REL)
    claims.append(Claim("ζ and ω_n of each underdamped pair", worst <= 1e-9,
                        "ζ = -Re λ/|λ|, ω_n = |λ| recomputed: max difference {err:.2e}",
                        values={"err": residual_value(worst)}))
    rank_J = int(np.linalg.matrix_rank(J))
    exact_zp = not np.any(imp.K_G) and not np.any(imp.K_B)
    if imp.K_N is None:
        claims.append(Claim("ZP modes = redundancy", an.n_zero == n - rank_J,
                            "{n_zero} zero mode(s); n - rank J = {n} - {rank} = {diff}"
                            + ("" if exact_zp else " (K_G or K_B present: ZP modes need not stay at zero)"),
                            values={"n_zero": int(an.n_zero), "n": int(n), "rank": rank_J, "diff": int(n - rank_J)},
                            required=exact_zp))
    else:
        claims.append(_nullspace_claim(an, M, J, K_n, D_n))
    if rank_J == min(m, n) and m <= n:
        K_task = imp.K_q if imp.K_N is None else imp.K_q - imp.K_N
        C_task = imp.C_q if imp.C_N is None else imp.C_q - imp.C_N
        K_back, C_back = joint_to_cartesian(J, K_task, C_task, K_G=imp.K_G, K_B=imp.K_B)
        rt = max(float(np.max(np.abs(K_back - K_C))) / max(1.0, float(np.max(np.abs(K_C)))),
                 float(np.max(np.abs(C_back - C_C))) / max(1.0, float(np.max(np.abs(C_C)))))
        # K_C, C_C mapped there and back: a relative residual at round-off (MATRIX_ATOL_REL)
        claims.append(Claim("mapping round trip", rt <= ROUND_TRIP_RTOL,
                            "(Jᵀ)*(K_q - K_G - K_B)J* and (Jᵀ)*C_q J* give back K_C, C_C (eqs 20–21): "
                            "relative error {err:.2e}", values={"err": residual_value(rt)}))
    t1 = time.perf_counter()
    return ModalResult(
        name=spec.name, M=M, J=J, K_C=K_C, C_C=C_C, impedance=imp, analysis=an, mapping=spec.mapping,
        study=study, study_matrix=None if spec.study is None else spec.study.matrix, study_elements=elements,
        checks=claims, spec=spec.model_dump(mode="json"), robot=None if robot is None else robot.name,
        poses=[] if spec.q is None else [{"q": [float(v) for v in spec.q]}], frame=spec.frame,
        timing={"total_s": t1 - t0}, J_dot=Jdot, spec_dir=None if base_dir is None else str(base_dir),
        K_n=K_n, D_n=D_n,
    )


def _nullspace_claim(an: ModalAnalysis, M, J, K_n, D_n) -> Claim:
    """No zero mode and every null-space mode damped: the modes of ZᵀMZ s̈ + ZᵀD_nZ ṡ + ZᵀK_nZ s = 0 are modes of A.

    With the dynamically consistent N the self-motion q = Z s decouples from the task at
    rest (J M⁻¹Nᵀ = 0), so its eigenvalues, from the (n−m)-dimensional system alone, must
    be eigenvalues of the full A (23); required: no zero mode and Re λ < 0 for them.
    """
    Z = nullspace_basis(J)
    r = Z.shape[1]
    lam_ns = np.linalg.eigvals(state_matrix(Z.T @ M @ Z, Z.T @ K_n @ Z, Z.T @ D_n @ Z))
    lam = an.eigenvalues
    err = float(max(np.min(np.abs(lam - l)) for l in lam_ns))
    tol = eig_tol(an.A, lam, EIG_RTOL)
    damped = bool(np.all(lam_ns.real < 0))
    return Claim("null-space modes", an.n_zero == 0 and damped and err <= tol,
                 "{n_zero} zero mode(s); the {r} null-space mode(s) of (ZᵀMZ, ZᵀK_nZ, ZᵀD_nZ) have "
                 "max Re λ = {max_re:.4g} 1/s and are eigenvalues of A to {err:.2e} 1/s",
                 values={"n_zero": int(an.n_zero), "r": int(r), "max_re": root_value(float(np.max(lam_ns.real))),
                         "err": eig_error_value(err, an.A, lam)})


def solve_file(path: str | Path, **options) -> ModalResult:
    """`solve` for a YAML spec file; ``method: modal`` takes no options (`SpecError` naming any given)."""
    check_options("modal", options, ())
    spec, base_dir = load_spec(path)
    return solve(spec, base_dir)


# --------------------------------------------------------------------------- verify
#: Array fields of a modal document compared with `MATRIX_ATOL_REL` (see `matrix_tolerances`).
_MODAL_ARRAYS = ("M", "J", "J_dot", "K_C", "C_C", "K_J", "K_G", "K_B", "K_q", "C_q",
                 "nullspace.K_n", "nullspace.D_n", "nullspace.K_N", "nullspace.C_N")




def verify(doc: dict, **options) -> Report:
    """Re-check a ``method: modal`` result: every stored field, and independent claims.

    Two opinions, both required:

    1. The whole document is recomputed from its stored ``spec`` (and ``spec_dir``) by
       `solve` (the mapping (17)–(19) is closed-form; the modal analysis and the study
       are eigenvalue problems) and compared field by field (`compare_documents`) with
       the stored one: every field but `PROVENANCE` (the wall-clock ``timing``, and
       ``spec_dir``, an input), the stored ``verification`` included.  Numbers agree
       within `RTOL`, matrix entries also within `MATRIX_ATOL_REL` of the matrix's
       largest entry, roots of a (nearly) critically damped mode within `ROOT_ATOL_REL`;
       a mode within `KIND_TOL` of ζ = 1 may be stored as underdamped or overdamped.
       A field that differs, is missing or is not recomputed rejects the file.  The
       solve's own checks, rerun, are one claim of the report.
    2. `independent_checks`: the stored matrices, modes and study re-checked without
       the modal analysis code.

    A document without ``spec`` (written by hand) is checked by the independent claims
    alone, and may therefore hold only the fields they check (`SPECLESS_FIELDS`: M,
    K_q, C_q and the modes; with J, K_C and C_C also K_G, J_dot and K_B, and a study).
    Any other field rejects it, since nothing would check it.

    Returns
    -------
    Report
        ``passed`` if every required claim holds (exit 1 otherwise).

    Raises
    ------
    SpecError
        The document is malformed, holds a field that verify does not check, or differs
        from its recomputation (the message names the fields, stored and recomputed values).
    """
    check_options("modal", options, (), what="verify")
    return verify_document(doc, "modal", parse=parse_spec, solve_spec=solve,
                           independent_checks=independent_checks, mismatches=modal_mismatches,
                           specless=_specless_fields)


def _specless_fields(doc: dict) -> dict:
    """The fields a modal document without a spec may hold: the mapping and a study go with J, K_C, C_C."""
    allowed = dict(SPECLESS_FIELDS)
    if all(doc.get(k) is not None for k in ("J", "K_C", "C_C")):
        allowed.update(SPECLESS_MAPPING, **SPECLESS_STUDY,
                       nullspace={"projector": None, "K_n": None, "D_n": None, "K_N": None, "C_N": None})
        if doc.get("J_dot") is not None:
            allowed.update(J_dot=None, K_B=None)
    return allowed


def modal_mismatches(doc: dict, rec: dict) -> list:
    """Fields of ``doc`` that differ from the recomputed ``rec`` (tolerances: see `verify`).

    The modes are compared by `compare_modes` against A (23) of M, K_q and C_q: clusters of
    equal or nearly equal modes as clusters, the others one to one.
    """
    tol = matrix_tolerances(rec, _MODAL_ARRAYS)
    stored = copy.deepcopy(doc)
    st, rt = stored.get("study"), rec.get("study")
    if isinstance(st, dict) and isinstance(rt, dict) and isinstance(st.get("kind"), list):
        for a, b, z in zip(st["kind"], rt.get("kind") or [], rt.get("zeta") or []):
            settle_kind(a, b, zeta=z)
    out = compare_documents(stored, rec, skip=set(PROVENANCE) | {"modes"}, tolerances=tol)
    keys = ("M", "K_q", "C_q")  # A (23)
    modes = compare_modes(doc.get("modes"), rec["modes"], "modes", A=first_order_matrix(rec, *keys),
                          A_stored=first_order_matrix(doc, *keys))
    return in_document_order(modes + out, rec)
