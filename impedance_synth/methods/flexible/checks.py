"""What `verify` of a ``method: flexible`` result does: recompute, compare, and check the stored numbers.

`recompute` runs `solve`'s own pipeline on the stored ``spec``; `compare_with_recomputation`
compares the stored document with it field by field (tolerances of `document_tolerances`);
`independent_claims` checks the stored matrices without that code path.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from impedance_synth.analysis.admittance import passivity_margin, passivity_region
from impedance_synth.analysis.positive_real import KYP_P_ATOL, KYP_RTOL, positive_real
from impedance_synth.core.claims import Claim, Report, Value
from impedance_synth.core.documents import RTOL, Mismatch, compare_documents
from impedance_synth.core.errors import SpecError
from impedance_synth.core.expr import evaluate
from impedance_synth.core.noise import noise_atol
from impedance_synth.design.flexible import JOINT_UNITS, ROUND_OFF_REL, FlexibleDesign
from impedance_synth.design.flexible.gains import eigenvalue_value, residual_value
from impedance_synth.methods.flexible.model import (MARGIN_ATOL, NOISE_ATOL_REL, Problem, round_trip_claim,
                                                    state_matrix_claim)
from impedance_synth.methods.flexible.pipeline import solve_problem
from impedance_synth.methods.flexible.schema import FlexibleSpec, parse_spec

__all__ = ["PROVENANCE", "FlexibleReport", "Recomputation", "compare_with_recomputation", "document_tolerances",
           "independent_claims", "origin_of", "recompute", "require_spec"]


#: Fields of a result that `verify` does not compare with its recomputation.  Only ``timing``:
#: wall-clock seconds (the whole solve, its analysis, each nonlinear simulation run) depend on
#: the machine and its load, so no recomputation can reproduce them, and nothing is derived
#: from them.  Every other field, ``spec`` and ``spec_dir`` included, is recomputed and compared.
PROVENANCE: tuple[str, ...] = ("timing",)


#: Absolute floor of a design matrix entry (K_F … D_e, M, J, K, D), relative to the largest
#: entry of the matrices it is computed with: entries that vanish in exact arithmetic (the
#: off-diagonal terms of K_F = −J M(q*)⁻¹, of K_G = K_H − K_F − I) are round-off of that size.
#: The same level as the claims' noise-level values of the design
#: (`impedance_synth.design.flexible.ROUND_OFF_REL`).  `MARGIN_ATOL` (a passivity margin) and
#: `NOISE_ATOL_REL` (poles, zeros, the frequency test's minimum, the first samples of a step
#: response) are defined with the model (`impedance_synth.methods.flexible.model`).
MATRIX_ATOL_REL = ROUND_OFF_REL


#: Absolute floor of the KYP re-check's ``max_eig`` and ``min_eig_P``, as a fraction of the
#: threshold KYP_RTOL they are tested against: a difference below it cannot change the verdict.
KYP_ATOL_FRACTION = 1e-2


#: Absolute tolerance of the KYP certificate's ``min_eig_P``: the positive-real check's own
#: (`impedance_synth.analysis.positive_real.KYP_P_ATOL`, where it is justified), 0.05.
KYP_CERTIFICATE_ATOL = KYP_P_ATOL


#: The nonlinear simulation's samples agree with a re-run to the integrator's own error control
#: (``|e| ≲ rtol·|q| + atol`` per step, the spec's ``simulation.rtol``/``atol``), which a change
#: of BLAS or thread count may exercise; this factor is the margin over it.
SIMULATION_TOL_FACTOR = 10.0


# the matrices each design matrix is computed from, for the scale of its round-off (J, K and D
# are the spec's numbers, compared exactly)
_MATRIX_GROUPS = {"K_F": ("K_F", "K_G", "K_H"), "K_G": ("K_F", "K_G", "K_H"), "K_H": ("K_F", "K_G", "K_H"),
                  "J_e": ("J_e",), "K_e": ("K_e",), "D_e": ("D_e",), "M": ("M",)}


def _abs_max(*trees) -> float:
    """Largest |number| in nested lists and dicts (0 if there is none)."""
    best = 0.0
    stack = list(trees)
    while stack:
        x = stack.pop()
        if isinstance(x, dict):
            stack.extend(x.values())
        elif isinstance(x, list):
            stack.extend(x)
        elif isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x):
            best = max(best, abs(float(x)))
    return best


def document_tolerances(recomputed: dict) -> dict[str, tuple[float, float]]:
    """Tolerances ``(rtol, atol)`` by field of a recomputed result document.

    Every number is compared with ``rtol`` = :data:`impedance_synth.core.documents.RTOL`
    (the recomputation repeats the same floating-point operations; on one installation it is
    exact).  The absolute floors below are for quantities whose exact value is zero or noise
    (see :data:`MATRIX_ATOL_REL`, :data:`MARGIN_ATOL`, :data:`NOISE_ATOL_REL`,
    :data:`KYP_ATOL_FRACTION`), for the KYP certificate that a solver chose among many
    (:data:`KYP_CERTIFICATE_ATOL`) and for the nonlinear simulation (:data:`SIMULATION_TOL_FACTOR`);
    their scales are taken from ``recomputed``, never from the stored document.

    Parameters
    ----------
    recomputed : dict
        The document recomputed from the spec (`recompute`).

    Returns
    -------
    dict of str to (float, float)
        Keyed by normalised path prefix (``cases[].K_F``), as `compare_documents` takes them.
    """
    tol: dict[str, tuple[float, float]] = {}
    cases = recomputed.get("cases") or []
    runs = (recomputed.get("time_response") or {}).get("runs") or []
    for key, group in _MATRIX_GROUPS.items():
        floor = 1.0 if key in ("K_F", "K_G", "K_H") else 0.0  # K_G = K_H − K_F − I: the I counts too
        tol[key] = (RTOL, MATRIX_ATOL_REL * max(_abs_max(*(recomputed.get(g) for g in group)), floor))
        if key != "M":
            scale = max(_abs_max(*(c.get(g) for c in cases for g in group)), floor)
            tol[f"cases[].{key}"] = (RTOL, MATRIX_ATOL_REL * scale)
    tol["time_response.runs[].J_e"] = (RTOL, MATRIX_ATOL_REL * _abs_max(*(r.get("J_e") for r in runs)))
    tol["passivity_margin"] = tol["cases[].passivity_margin"] = (RTOL, MARGIN_ATOL)
    for where, parts in (("admittance", [recomputed.get("admittance") or {}]), ("cases[]", cases),
                         ("target", [recomputed.get("target") or {}])):
        for key in ("poles", "zeros"):
            tol[f"{where}.{key}"] = (RTOL, NOISE_ATOL_REL * _abs_max(*(p.get(key) for p in parts)))
    pas = (recomputed.get("admittance") or {}).get("passivity") or {}
    freq = pas.get("frequency") or {}
    scale = float(freq.get("scale") or 0.0)
    for key in ("min_eig", "residue_min_eig"):
        tol[f"admittance.passivity.frequency.{key}"] = (RTOL, NOISE_ATOL_REL * scale)
    tol["admittance.passivity.kyp.max_eig"] = (RTOL, KYP_ATOL_FRACTION * KYP_RTOL)
    tol["admittance.passivity.kyp.min_eig_P"] = (RTOL, KYP_CERTIFICATE_ATOL)
    # the equality residual is tested against 1e-6 (`kyp_test`): a floor of 1 % of that
    tol["admittance.passivity.kyp.equality_residual"] = (RTOL, KYP_ATOL_FRACTION * 1e-6)
    tr = recomputed.get("time_response") or {}
    if tr.get("runs") is not None:
        traces = [r.get("trace", {}).get("y") for r in runs] + [(tr.get("target") or {}).get("trace", {}).get("y")]
        q_scale = _abs_max(*traces)
        if tr.get("kind", "").startswith("nonlinear"):
            sim = (recomputed.get("spec") or {}).get("simulation") or {}
            s_rtol, s_atol = float(evaluate(sim.get("rtol", 1e-6))), float(evaluate(sim.get("atol", 1e-8)))
            q_tol = (max(RTOL, SIMULATION_TOL_FACTOR * s_rtol), SIMULATION_TOL_FACTOR * (s_rtol * q_scale + s_atol))
            tau_scale = _abs_max(*(r.get("tau_range") for r in runs))
            tol["time_response.runs[].tau_range"] = (q_tol[0], SIMULATION_TOL_FACTOR * s_rtol * tau_scale)
        else:
            q_tol = (RTOL, NOISE_ATOL_REL * q_scale)
        for key in ("trace.y", "q_final", "q_peak", "rms_error", "max_error"):
            tol[f"time_response.runs[].{key}"] = q_tol
            tol[f"time_response.target.{key}"] = q_tol
    return tol


def compare_with_recomputation(doc: dict, recomputed: dict) -> list[Mismatch]:
    """Every field where a stored document differs from its recomputation (empty: they agree).

    `compare_documents` with :data:`PROVENANCE` skipped and the tolerances of
    `document_tolerances`, one top-level field at a time (each with only the tolerances under
    it, which keeps the long time-response traces cheap to compare).

    Parameters
    ----------
    doc, recomputed : dict
        The stored and the recomputed result documents.

    Returns
    -------
    list of Mismatch
        In the order of the stored fields, then the missing ones.
    """
    tol = document_tolerances(recomputed)
    out: list[Mismatch] = []
    for key in [*doc, *(k for k in recomputed if k not in doc)]:
        sub = {p: t for p, t in tol.items() if re.split(r"[.\[]", p, maxsplit=1)[0] == key}
        out += compare_documents({key: doc[key]} if key in doc else {},
                                 {key: recomputed[key]} if key in recomputed else {},
                                 skip=frozenset(PROVENANCE), tolerances=sub)
    return out


@dataclass(frozen=True)
class Recomputation:
    """A result document recomputed from the spec of a stored one.

    Attributes
    ----------
    origin : str
        What it was computed from: the stored ``spec`` and ``spec_dir`` and whether the stored
        result has a time response (canonical JSON).  `verify` uses a given recomputation only
        for a document of the same origin.
    document : dict
        The recomputed result document (``FlexibleResult.to_dict``).
    problem : Problem
        The problem built from the spec.
    """

    origin: str
    document: dict
    problem: Problem = field(repr=False)


def origin_of(doc: dict) -> str:
    return json.dumps({"spec": doc.get("spec"), "spec_dir": doc.get("spec_dir"),
                       "simulated": doc.get("time_response") is not None}, sort_keys=True, default=repr)


def require_spec(doc: Any) -> tuple[FlexibleSpec, Path | None]:
    if not isinstance(doc, dict):
        raise SpecError(f"result: expected a mapping of fields, got {type(doc).__name__}")
    if "spec" not in doc:
        raise SpecError("result: verify needs the spec the result was made from (field 'spec', written by solve)")
    base = doc.get("spec_dir")
    if base is not None and not isinstance(base, str):
        raise SpecError(f"result: spec_dir must be a folder path (a string) or null, got {base!r}")
    return parse_spec(doc["spec"], source="result spec"), (Path(base) if base else None)


def recompute(doc: dict) -> Recomputation:
    """Recompute a result document from its stored ``spec`` (and ``spec_dir``) with `solve`'s pipeline.

    The gains (13)–(15) or (25)–(27), the passivity margin, the admittance, its positive-realness
    tests (the KYP LMI with the solver the spec names), the compared cases, the target and its
    error are computed again; so is the time response when the stored result has one (the
    exact step response for one DoF, the nonlinear simulation for a robot: deterministic, so a
    re-run reproduces it, at the cost of one more simulation).

    Parameters
    ----------
    doc : dict
        A stored result document (JSON).

    Returns
    -------
    Recomputation

    Raises
    ------
    SpecError
        No ``spec``, a malformed one, or a ``spec_dir`` that is not a path.
    """
    spec, base = require_spec(doc)
    result, problem = solve_problem(spec, base, simulate=doc.get("time_response") is not None, solver=None)
    return Recomputation(origin_of(doc), result.to_dict(), problem)


@dataclass
class FlexibleReport(Report):
    """Re-check of a result document: its claims, and the recomputation it was compared with.

    Attributes
    ----------
    claims : list of Claim
        The independent checks of the stored numbers; the required ones decide ``passed``.
    recomputation : Recomputation, optional
        The document recomputed from the spec; pass it as ``reference`` to `verify` other
        documents made from the same spec without recomputing.
    """

    recomputation: Recomputation | None = field(default=None, repr=False)


def _stored_matrix(doc: dict, key: str, n: int) -> np.ndarray:
    try:
        X = np.asarray(doc[key], dtype=float).reshape(n, n)
    except (KeyError, TypeError, ValueError):
        raise SpecError(f"result: {key} must be an {n}×{n} matrix (list of lists)") from None
    return X


def _proposition1_claim(J_e: np.ndarray, K_e: np.ndarray, D_e: np.ndarray, joints: str) -> Claim:
    """J_e, K_e symmetric positive definite, D_e symmetric PSD (Proposition 1), by eigenvalues.

    The numbers are values: the smallest eigenvalue of each matrix in its unit, held to
    `ROUND_OFF_REL` of the decade of the matrix's largest |eigenvalue| (D_e = 0 for D = 0), and
    the largest relative asymmetry, a residual held to `ROUND_OFF_REL` absolutely.
    """
    units = JOINT_UNITS[joints]
    worst_asym, values, good = 0.0, {}, []
    for name, X, strict, unit in (("J_e", J_e, True, units["inertia"]), ("K_e", K_e, True, units["stiffness"]),
                                  ("D_e", D_e, False, units["damping"])):
        scale = float(np.max(np.abs(X)))
        asym = float(np.max(np.abs(X - X.T))) / scale if scale > 0 else 0.0
        worst_asym = max(worst_asym, asym)
        lam = np.linalg.eigvalsh(0.5 * (X + X.T))
        lo = float(lam[0])
        floor = 1e-12 * scale
        good.append(lo > floor if strict else lo >= -floor)
        values[name] = eigenvalue_value(lo, max(abs(lo), abs(float(lam[-1]))), unit)
    values["asym"] = residual_value(worst_asym)
    ok = worst_asym <= 1e-9 and all(good)
    unit_text = {k: "" if joints == "mixed" else f" {units[u]}"
                 for k, u in (("J_e", "inertia"), ("K_e", "stiffness"), ("D_e", "damping"))}
    return Claim("stored J_e, K_e ≻ 0 and D_e ⪰ 0, symmetric (Proposition 1)", bool(ok),
                 "λ_min: " + ", ".join(f"{k} {{{k}:.6g}}{unit_text[k]}" for k in ("J_e", "K_e", "D_e"))
                 + "; max asymmetry {asym:.3g}", values=values)


def _storage_claim(model) -> Claim:
    """ℛ ⪰ 0 and 𝒬 ⪰ 0 of the linearised loop (16)–(17) with (44): ½xᵀ𝒬x is a storage (information).

    ℛ is singular wherever a state is not damped (a joint without D): its smallest eigenvalue is
    a value held to `ROUND_OFF_REL` of the decade of max |ℛ| absolutely, and likewise 𝒬.  Their
    entries have the mixed units of the state (positions and momenta).
    """
    R, Q = model.dissipation, model.hessian
    lo_R = float(np.linalg.eigvalsh(0.5 * (R + R.T))[0])
    lo_Q = float(np.linalg.eigvalsh(0.5 * (Q + Q.T))[0])
    sR, sQ = max(float(np.max(np.abs(R))), 1e-300), max(float(np.max(np.abs(Q))), 1e-300)
    ok = lo_R >= -1e-12 * sR and lo_Q >= -1e-12 * sQ
    mixed = JOINT_UNITS["mixed"]["inertia"]
    return Claim("port-Hamiltonian loop (16)–(17) with (44): ℛ ⪰ 0, 𝒬 ⪰ 0 (H a storage)", bool(ok),
                 "λ_min(ℛ) = {lo_R:.4g}, λ_min(𝒬) = {lo_Q:.4g}",
                 values={"lo_R": Value(lo_R, mixed, atol=noise_atol(ROUND_OFF_REL, sR)),
                         "lo_Q": Value(lo_Q, mixed, atol=noise_atol(ROUND_OFF_REL, sQ))}, required=False)


def _margin_value(v) -> Value:
    """A passivity margin as a claim's value (`MARGIN_ATOL`); a stored one as it is (it may not be a number)."""
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return Value(float(v), atol=MARGIN_ATOL)
    return Value(v)


def independent_claims(doc: dict, problem: Problem) -> list[Claim]:
    """Checks of the stored numbers that do not go through the recomputation's code path."""
    spec = problem.spec
    n = problem.arm.n
    joints = problem.joints
    mats = {k: _stored_matrix(doc, k, n) for k in ("K_F", "K_G", "K_H", "J_e", "K_e", "D_e", "M", "J", "K", "D")}
    stored = FlexibleDesign(K_F=mats["K_F"], K_G=mats["K_G"], K_H=mats["K_H"], J_e=mats["J_e"], K_e=mats["K_e"],
                            D_e=mats["D_e"], M=mats["M"], J=mats["J"], K=mats["K"], D=mats["D"],
                            conditions=[], source=str(doc.get("design_source", problem.design.source)))
    claims = [_proposition1_claim(stored.J_e, stored.K_e, stored.D_e, joints), round_trip_claim(stored, joints)]
    try:
        claims.append(state_matrix_claim(stored, K_link=problem.K_link))
    except (np.linalg.LinAlgError, ValueError) as e:
        claims.append(Claim("controlled plant (7)–(12) in coordinates (18)–(19) = (16)", False, str(e)))
    model = problem.model(stored)
    claims.append(_storage_claim(model))
    pr = positive_real(model, kyp=spec.analysis.kyp, solver=spec.analysis.solver, n_omega=spec.analysis.n_omega)
    claims += pr.claims
    passive = doc.get("passive")
    claims.append(Claim("passive as the result says", bool(passive) == pr.passive,
                        "result {stored}, re-check of the stored matrices {recheck}",
                        values={"stored": Value(passive),
                                "recheck": bool(pr.passive)}))
    margin = doc.get("passivity_margin")
    mine = passivity_margin(stored)
    values = {"margin": _margin_value(margin), "mine": _margin_value(mine)}
    if n == 1:
        # Remark 2 in closed form from the stored gains: min(1 − K_F M/J, 1 + K_F + K_G)
        closed = float(passivity_region(stored.M[0, 0], stored.J[0, 0]).margin(stored.K_F[0, 0], stored.K_G[0, 0]))
        values["closed"] = _margin_value(closed)
        how = "min(μ_K, μ_K μ_J) = {mine:.6g}, min(1 − K_F M/J, 1 + K_F + K_G) = {closed:.6g}"
    else:
        closed = mine
        how = "min(μ_K, μ_K μ_J) of the stored K_e, J_e = {mine:.6g}"
    ok = isinstance(margin, (int, float)) and not isinstance(margin, bool) and all(
        abs(float(margin) - v) <= MARGIN_ATOL + RTOL * abs(v) for v in (mine, closed))
    claims.append(Claim("passivity margin of the stored J_e, K_e as the result says", bool(ok),
                        "result {margin:.6g}, " + how, values=values))
    return claims
