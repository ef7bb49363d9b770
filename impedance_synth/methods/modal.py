"""``method: modal``: Cartesian → joint impedance, modal analysis and parameter studies (Saldarriaga et al.).

A spec reads::

    name: saldarriaga_panda_modal
    method: modal
    M: [[...], ...]               # joint inertia at the pose, kg·m² (n×n), and
    J: [[...], ...]               # the Jacobian (m×n, rows x, y, z, rx, ry, rz), for a user's own
                                  # identified model; or instead: robot, q (rad) and frame
    K_C: [3000, 5000, 12000, 100, 150, 100]   # a diagonal or a full m×m matrix
    C_C: [20, 30, 40, 12, 22, 0.75]
    wrench: [0, 0, -10, 0, 0, 0]  # optional f (N, N·m) → K_G (17); needs a robot (or give K_G)
    qd: [...]                     # optional q̇ (rad/s) → K_B = JᵀC_C J̇; needs a robot (or give J_dot)
    mapping: complete             # complete (18) | classical (JᵀK_C J only)
    study:                        # optional parameter study (Fig. 7)
      matrix: C_C                 # C_C | K_C
      element: [3, 5]             # (row, col) from 1, or axis names [z, ry]; or a list of elements
      values: {start: 0, stop: 100, num: 101}   # or a list of numbers

Matrix elements are numbered from 1, as in the papers, or named by the
Cartesian axes of J's rows: x, y, z (translation), rx, ry, rz (rotation), for
m = 6.  Several elements in ``element`` all take the same value (e.g.
``[[3, 5], [5, 3]]`` for a symmetric change).  Every number may be an
expression (``pi/4``).

The result holds K_q, C_q (and K_J, K_G, K_B), the modes of
A = [[0, I], [-M⁻¹K_q, -M⁻¹C_q]] (eq. 23) with ζ, ω_n and kind, the ZP modes
set apart, and the study: ζ and ω_n per mode per value, flags where a mode
crosses into the right half plane or the varied matrix loses positive
definiteness.

Result JSON: the keys ``method`` ("modal"), ``K_q``, ``C_q``, ``modes`` (each
``zeta`` (None for a zero mode), ``omega_n`` in rad/s, ``kind`` ∈ {underdamped,
overdamped, zero}, ``eigenvalues`` as [re, im] pairs in 1/s, ``stable``) and
``study`` (``matrix``, ``element`` as a list of 1-based [row, col] pairs,
``values``, ``zeta`` and ``omega_n`` per mode per value, ``kind``, ``stable``
and ``positive_definite`` per value, ``flags``; None without a study) are a
contract.  Also: ``K_J``, ``K_G``, ``K_B``, ``M``, ``J``, ``J_dot`` (None
without a joint velocity), ``K_C``, ``C_C``, ``n_zero_modes``, ``pairing``,
``verification``, the validated ``spec`` and ``spec_dir``.

`verify` recomputes the whole document from its stored spec and compares every
field (but `PROVENANCE`), and re-checks the stored matrices, modes and study
without the modal analysis code (`independent_checks`): see its notes.  `ModalResult.plot` and
`ModalStudy.plot` draw the study (`impedance_synth.plotting.modal`).
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Union

import numpy as np
from pydantic import (
    Field,
    field_validator,
    model_validator,
)
from scipy.optimize import linear_sum_assignment

from impedance_synth.core.validate import check_spd
from impedance_synth.core.claims import Claim
from impedance_synth.core.documents import compare_documents
from impedance_synth.design.mapping import (
    JointImpedance,
    cartesian_to_joint,
    geometric_stiffness,
    jacobian_derivatives,
    joint_to_cartesian,
)
from impedance_synth.design.modal import (
    ModalAnalysis,
    ModalStudy,
    cartesian_element_study,
    modal_analysis,
)
from impedance_synth.core.errors import DimensionError, InputError, SpecError, UnknownFrameError
from impedance_synth.core.jsonio import plain
from impedance_synth.methods.damping import (
    PROVENANCE,
    MatrixIn,
    VerifyReport,
    compare_modes,
    design_checks_claim,
    disagreement_error,
    doc_array,
    in_document_order,
    matrix_of,
    matrix_tolerances,
    no_options,
    recomputed_document,
    reject_unchecked,
    rel_diff,
    settle_kind,
)
from impedance_synth.core.expr import numbers
from impedance_synth.methods.schema import Num, RobotSpec, StrictModel, read_yaml, validate_spec

__all__ = ["ModalSpec", "ModalResult", "AXIS_NAMES", "parse_spec", "load_spec", "solve", "solve_file", "verify",
           "independent_checks", "PROVENANCE", "print_result"]

#: Cartesian axis names of the rows of a 6×n Jacobian, numbered 1..6.
AXIS_NAMES = ("x", "y", "z", "rx", "ry", "rz")
#: Tolerance of the independent eigenvalue check, relative to max(1, max |λ|).
EIG_RTOL = 1e-6
#: Tolerance of the mapping round trip, relative to the largest entry.
ROUND_TRIP_RTOL = 1e-9


class RangeSpec(StrictModel):
    """``num`` values from ``start`` to ``stop`` (both included)."""

    start: Num
    stop: Num
    num: int = Field(ge=2, le=100000)

    @field_validator("start", "stop", mode="before")
    @classmethod
    def _num(cls, v, info):
        return numbers(v, info.field_name)


class StudySpec(StrictModel):
    """A parameter study of elements of C_C or K_C (Saldarriaga et al. Fig. 7)."""

    matrix: Literal["C_C", "K_C"] = "C_C"
    element: list[Any] = Field(min_length=1)
    values: Union[RangeSpec, list[Num]]

    @field_validator("values", mode="before")
    @classmethod
    def _values(cls, v):
        if isinstance(v, list):
            if not v:
                raise InputError("expected at least one value")
            return numbers(v, "values")
        return v

    def value_array(self) -> np.ndarray:
        if isinstance(self.values, RangeSpec):
            return np.linspace(float(self.values.start), float(self.values.stop), self.values.num)
        return np.asarray(self.values, dtype=float)


class ModalSpec(StrictModel):
    """A joint-based impedance task for modal analysis (``method: modal``)."""

    name: str = Field(min_length=1, pattern=r"^[A-Za-z0-9_.\-]+$")
    method: Literal["modal"] = "modal"
    description: str = ""
    robot: RobotSpec | None = None
    q: list[Num] | None = None
    frame: str | None = None
    M: list[list[Num]] | None = None
    J: list[list[Num]] | None = None
    J_dot: list[list[Num]] | None = None
    K_G: list[list[Num]] | None = None
    K_C: MatrixIn
    C_C: MatrixIn
    wrench: list[Num] | None = None
    qd: list[Num] | None = None
    mapping: Literal["complete", "classical"] = "complete"
    study: StudySpec | None = None
    zero_tol: float | None = Field(default=None, gt=0)
    #: Time-domain scenario; validated by the simulation layer, not here.
    simulation: dict[str, Any] | None = None

    @field_validator("q", "M", "J", "J_dot", "K_G", "K_C", "C_C", "wrench", "qd", mode="before")
    @classmethod
    def _num(cls, v, info):
        return None if v is None else numbers(v, info.field_name)

    @model_validator(mode="after")
    def _consistent(self) -> ModalSpec:
        explicit = self.M is not None or self.J is not None
        if self.robot is not None and explicit:
            raise InputError("give either robot (with q and frame) or explicit M and J, not both")
        if self.robot is None:
            if self.M is None or self.J is None:
                raise InputError("give robot (with q and frame), or both M and J")
            if self.wrench is not None:
                raise InputError("wrench: K_G needs ∂J/∂q, i.e. a robot; with explicit matrices give K_G instead")
            if self.qd is not None:
                raise InputError("qd: K_B needs J̇(q, q̇), i.e. a robot; with explicit matrices give J_dot instead")
        else:
            missing = [f for f in ("q", "frame") if getattr(self, f) is None]
            if missing:
                raise InputError(f"robot needs {' and '.join(missing)} (the pose, rad, and the frame of the impedance)")
            for f in ("J_dot", "K_G"):
                if getattr(self, f) is not None:
                    raise InputError(f"{f}: computed from the robot; give wrench or qd instead")
        if self.mapping == "classical":
            given = [f for f in ("wrench", "qd", "J_dot", "K_G") if getattr(self, f) is not None]
            if given:
                raise InputError(f"mapping: classical is JᵀK_C J only; remove {', '.join(given)} or use complete")
        return self


def parse_spec(data: Any, source: str = "spec") -> ModalSpec:
    """Validate a ``method: modal`` spec given as a dict."""
    return validate_spec(ModalSpec, data, "modal", source)


def load_spec(path: str | Path) -> tuple[ModalSpec, Path]:
    """Read and validate a YAML spec; return it with its folder."""
    data, base = read_yaml(path)
    return parse_spec(data, source=Path(path).name), base


# --------------------------------------------------------------------------- result
@dataclass
class ModalResult:
    """Joint impedance, its modes and an optional study."""

    name: str
    M: np.ndarray
    J: np.ndarray
    K_C: np.ndarray
    C_C: np.ndarray
    impedance: JointImpedance
    analysis: ModalAnalysis
    mapping: str
    study: ModalStudy | None
    study_matrix: str | None
    study_elements: list[tuple[int, int]] | None
    claims: list[Claim]
    spec: dict
    robot: str | None = None
    q: list[float] | None = None
    frame: str | None = None
    timing: dict = field(default_factory=dict)
    J_dot: np.ndarray | None = None
    spec_dir: str | None = None
    method: str = "modal"

    @property
    def passed(self) -> bool:
        return all(c.holds for c in self.claims if c.required)

    def plot(self, axes=None, **kwargs):
        """The study's ζ_i(v) and ω_n,i(v) (`plotting.modal.plot_study`), or without a study the eigenvalues of A."""
        from impedance_synth.plotting import modal as plots_modal

        if self.study is not None:
            return plots_modal.plot_study(self.study, axes=axes, **kwargs)
        return plots_modal.plot_poles(self.analysis, ax=axes, **kwargs)

    @property
    def n_zero(self) -> int:
        return self.analysis.n_zero

    def study_dict(self) -> dict | None:
        st = self.study
        if st is None:
            return None
        return {
            "matrix": self.study_matrix,
            "element": [[i + 1, j + 1] for i, j in self.study_elements],
            "label": st.label,
            "values": st.values,
            "zeta": [[None if not math.isfinite(z) else float(z) for z in row] for row in st.zeta],
            "omega_n": st.omega_n,
            "kind": st.kinds,
            "stable": st.stable,
            "positive_definite": st.positive_definite,
            "flags": st.flags,
        }

    def to_dict(self) -> dict:
        """JSON: ``method``, ``K_q``, ``C_q``, ``modes`` and ``study`` are a contract."""
        imp = self.impedance
        doc = {
            "method": self.method,
            "name": self.name,
            "K_q": imp.K_q,
            "C_q": imp.C_q,
            "modes": self.analysis.to_dict(),
            "study": self.study_dict(),
            "n_zero_modes": self.n_zero,
            "stable": self.analysis.stable,
            "pairing": self.analysis.pairing,
            "mapping": self.mapping,
            "K_J": imp.K_J, "K_G": imp.K_G, "K_B": imp.K_B,
            "M": self.M, "J": self.J, "K_C": self.K_C, "C_C": self.C_C,
            "J_dot": self.J_dot,
            "robot": self.robot, "q": self.q, "frame": self.frame,
            "verification": {"passed": self.passed, "claims": [c.to_dict() for c in self.claims]},
            "timing": self.timing,
            "spec": self.spec,
            "spec_dir": self.spec_dir,
        }
        return plain(doc)


# --------------------------------------------------------------------------- solve
def _element(e, m: int, where: str) -> tuple[int, int]:
    if not isinstance(e, list) or len(e) != 2:
        raise SpecError(f"{where}: expected [row, col], got {e!r}")
    out = []
    for x in e:
        if isinstance(x, bool):
            raise SpecError(f"{where}: {x!r} is not a row or column")
        if isinstance(x, int):
            if not 1 <= x <= m:
                raise SpecError(f"{where}: index {x} out of range, expected 1..{m}")
            out.append(x - 1)
        elif isinstance(x, str):
            if m != 6:
                raise SpecError(f"{where}: axis names need a 6-row J (x, y, z, rx, ry, rz); J has {m} rows")
            if x not in AXIS_NAMES:
                raise SpecError(f"{where}: unknown axis {x!r}; expected one of {', '.join(AXIS_NAMES)}")
            out.append(AXIS_NAMES.index(x))
        else:
            raise SpecError(f"{where}: expected a number from 1 or an axis name, got {x!r}")
    return out[0], out[1]


def _elements(study: StudySpec, m: int) -> list[tuple[int, int]]:
    el = study.element
    if all(not isinstance(x, list) for x in el):
        return [_element(el, m, "study.element")]
    return [_element(e, m, f"study.element[{k}]") for k, e in enumerate(el, start=1)]


def _eig_check(an: ModalAnalysis) -> tuple[bool, float]:
    """Mode eigenvalues vs numpy's eigenvalues of the full A (23), matched one to one."""
    lam_full = np.linalg.eigvals(an.A)
    lam = an.eigenvalues
    cost = np.abs(lam[:, None] - lam_full[None, :])
    r, c = linear_sum_assignment(cost)
    err = float(np.max(cost[r, c])) if lam.size else 0.0
    scale = max(1.0, float(np.max(np.abs(lam_full))))
    # a defective zero eigenvalue (ZP mode) is computed by numpy only to ~√ε·‖A‖
    tol = max(EIG_RTOL * scale, 10 * math.sqrt(np.finfo(float).eps * np.linalg.norm(an.A, 2)))
    return err <= tol, err


def build_model(spec: ModalSpec, base_dir: Path | None = None):
    """M, J, J̇ (or None) and K_G (or None) of a spec: from the robot at q, or the explicit matrices.

    Returns
    -------
    robot : Robot or None
    M : ndarray, shape (n, n)
    J : ndarray, shape (m, n)
    Jdot, K_G : ndarray or None
    """
    from impedance_synth.methods.build import build_robot

    robot = None
    Jdot = None
    K_G = None
    if spec.robot is not None:
        robot = build_robot(spec.robot, base_dir)
        n = robot.n
        q = np.asarray(spec.q, dtype=float)
        if q.size != n:
            raise SpecError(f"q: expected {n} joint values for {robot.name}, got {q.size}")
        try:
            J = robot.frame_jacobian(q, spec.frame)
        except UnknownFrameError as e:
            raise SpecError(f"frame: {e}") from None
        M = robot.mass_matrix(q)
        if spec.qd is not None:
            qd = np.asarray(spec.qd, dtype=float)
            if qd.size != n:
                raise SpecError(f"qd: expected {n} joint velocities, got {qd.size}")
            Jdot = robot.frame_jacobian_dot(q, qd, spec.frame)
        if spec.wrench is not None:
            f = np.asarray(spec.wrench, dtype=float)
            if f.size != J.shape[0]:
                raise SpecError(f"wrench: expected {J.shape[0]} numbers (force N, torque N·m), got {f.size}")
            K_G = geometric_stiffness(jacobian_derivatives(robot, q, spec.frame), f)
    else:
        try:
            M = check_spd("M", np.asarray(spec.M, dtype=float))
        except (DimensionError, ValueError) as e:
            raise SpecError(f"M: {e}") from None
        n = M.shape[0]
        J = np.asarray(spec.J, dtype=float)
        if J.ndim != 2 or J.shape[1] != n:
            raise SpecError(f"J: expected m×{n} (one column per joint of M), got shape {J.shape}")
        if spec.J_dot is not None:
            Jdot = np.asarray(spec.J_dot, dtype=float)
            if Jdot.shape != J.shape:
                raise SpecError(f"J_dot: expected the shape of J {J.shape}, got {Jdot.shape}")
        if spec.K_G is not None:
            K_G = np.asarray(spec.K_G, dtype=float)
            if K_G.shape != (n, n):
                raise SpecError(f"K_G: expected {n}×{n}, got {K_G.shape}")
    if spec.mapping == "classical":
        Jdot, K_G = None, None
    return robot, M, J, Jdot, K_G


def solve(spec: ModalSpec | dict, base_dir: Path | None = None) -> ModalResult:
    """Map K_C, C_C to joint space, analyse the modes, run the study.

    Raises
    ------
    SpecError
        A field is wrong (the message names it).
    """
    t0 = time.perf_counter()
    if isinstance(spec, dict):
        spec = parse_spec(spec)
    robot, M, J, Jdot, K_G = build_model(spec, base_dir)
    n = M.shape[0]
    m = J.shape[0]
    K_C = matrix_of("K_C", spec.K_C, m)
    C_C = matrix_of("C_C", spec.C_C, m)
    imp = cartesian_to_joint(J, K_C, C_C, Jdot=Jdot, K_G=K_G)
    an = modal_analysis(M, imp.K_q, imp.C_q, zero_tol=spec.zero_tol)

    study = elements = None
    if spec.study is not None:
        elements = _elements(spec.study, m)
        values = spec.study.value_array()
        study = cartesian_element_study(M, J, K_C, C_C, elements, values, matrix=spec.study.matrix,
                                        Jdot=Jdot, K_G=K_G, zero_tol=spec.zero_tol)

    # independent checks
    ok_eig, eig_err = _eig_check(an)
    claims = [Claim("eigenvalues of A (23)", ok_eig,
                    f"modes vs numpy's eigenvalues of the full 2n×2n A, matched one to one: max |Δλ| = {eig_err:.2e} 1/s")]
    worst = 0.0
    for md in an.modes:
        if md.kind == "underdamped":
            l0 = md.eigenvalues[0]
            worst = max(worst, abs(-l0.real / abs(l0) - md.zeta), abs(abs(l0) - md.omega_n) / abs(l0))
    claims.append(Claim("ζ and ω_n of each underdamped pair", worst <= 1e-9,
                        f"ζ = -Re λ/|λ|, ω_n = |λ| recomputed: max difference {worst:.2e}"))
    rank_J = int(np.linalg.matrix_rank(J))
    exact_zp = not np.any(imp.K_G) and not np.any(imp.K_B)
    claims.append(Claim("ZP modes = redundancy", an.n_zero == n - rank_J,
                        f"{an.n_zero} zero mode(s); n - rank J = {n} - {rank_J} = {n - rank_J}"
                        + ("" if exact_zp else " (K_G or K_B present: ZP modes need not stay at zero)"),
                        required=exact_zp))
    if rank_J == min(m, n) and m <= n:
        K_back, C_back = joint_to_cartesian(J, imp.K_q, imp.C_q, K_G=imp.K_G, K_B=imp.K_B)
        rt = max(float(np.max(np.abs(K_back - K_C))) / max(1.0, float(np.max(np.abs(K_C)))),
                 float(np.max(np.abs(C_back - C_C))) / max(1.0, float(np.max(np.abs(C_C)))))
        claims.append(Claim("mapping round trip", rt <= ROUND_TRIP_RTOL,
                            f"(Jᵀ)*(K_q - K_G - K_B)J* and (Jᵀ)*C_q J* give back K_C, C_C (eqs 20–21): "
                            f"relative error {rt:.2e}"))
    t1 = time.perf_counter()
    return ModalResult(
        name=spec.name, M=M, J=J, K_C=K_C, C_C=C_C, impedance=imp, analysis=an, mapping=spec.mapping,
        study=study, study_matrix=None if spec.study is None else spec.study.matrix, study_elements=elements,
        claims=claims, spec=spec.model_dump(mode="json"), robot=None if robot is None else robot.name,
        q=None if spec.q is None else [float(v) for v in spec.q], frame=spec.frame,
        timing={"total_s": t1 - t0}, J_dot=Jdot, spec_dir=None if base_dir is None else str(base_dir),
    )


def solve_file(path: str | Path, **options) -> ModalResult:
    """`solve` for a YAML spec file (``options`` such as ``solver`` do not apply and are ignored)."""
    spec, base_dir = load_spec(path)
    return solve(spec, base_dir)


# --------------------------------------------------------------------------- verify
#: Stored ζ (absolute) and ω_n (relative) vs those of the recomputed eigenvalues, mode by mode.
MODE_TOL = 1e-7
#: Roots of the stored study modes vs the eigenvalues of A at each value, relative to max(1, max |λ|).
STUDY_RTOL = 1e-5
#: |ζ - 1| below this: a (nearly) critically damped mode may be stored as underdamped or overdamped.
KIND_TOL = 1e-6


def _eig_tol(A: np.ndarray, lam: np.ndarray, rtol: float) -> float:
    """Tolerance for eigenvalues of A: rtol · max(1, max |λ|), and a defective zero's √(ε‖A‖)."""
    return max(rtol * max(1.0, float(np.max(np.abs(lam), initial=0.0))),
               10 * math.sqrt(np.finfo(float).eps * np.linalg.norm(A, 2)))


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


#: The fields a ``method: modal`` document without a spec may hold: each is checked by a claim of
#: `independent_checks` (``name`` is a label).  J, K_C, C_C, K_G go together (the mapping claim);
#: K_B goes with J_dot (K_B = JᵀC_C J̇).
SPECLESS_FIELDS = {"method": None, "name": None, "M": None, "K_q": None, "C_q": None,
                   "modes": {"kind": None, "zeta": None, "omega_n": None, "eigenvalues": None}}
_SPECLESS_MAPPING = {"J": None, "K_C": None, "C_C": None, "K_G": None}
_SPECLESS_STUDY = {"study": {"matrix": None, "element": None, "values": None, "zeta": None, "omega_n": None,
                             "kind": None, "stable": None, "positive_definite": None}}
#: Array fields of a modal document compared with `MATRIX_ATOL_REL` (see `matrix_tolerances`).
_MODAL_ARRAYS = ("M", "J", "J_dot", "K_C", "C_C", "K_J", "K_G", "K_B", "K_q", "C_q")


def verify(doc: dict, **options) -> VerifyReport:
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
    VerifyReport
        ``passed`` if every required claim holds (exit 1 otherwise).

    Raises
    ------
    SpecError
        The document is malformed, holds a field that verify does not check, or differs
        from its recomputation (the message names the fields, stored and recomputed values).
    """
    no_options(options, "modal")
    if not isinstance(doc, dict) or doc.get("method") != "modal":
        raise SpecError("result: method must be 'modal'")
    if doc.get("spec") is None:
        allowed = dict(SPECLESS_FIELDS)
        if all(doc.get(k) is not None for k in ("J", "K_C", "C_C")):
            allowed.update(_SPECLESS_MAPPING, **_SPECLESS_STUDY)
            if doc.get("J_dot") is not None:
                allowed.update(J_dot=None, K_B=None)
        reject_unchecked(doc, allowed)
        return independent_checks(doc)
    report = independent_checks(doc)
    rec = recomputed_document(doc, "modal", parse_spec, solve)
    mismatches = _modal_mismatches(doc, rec)
    if mismatches:
        raise disagreement_error(mismatches, report)
    report.claims.append(design_checks_claim(rec))
    return report


def _modal_mismatches(doc: dict, rec: dict) -> list:
    """Fields of ``doc`` that differ from the recomputed ``rec`` (tolerances: see `verify`)."""
    tol = matrix_tolerances(rec, _MODAL_ARRAYS)
    stored = copy.deepcopy(doc)
    st, rt = stored.get("study"), rec.get("study")
    if isinstance(st, dict) and isinstance(rt, dict) and isinstance(st.get("kind"), list):
        for a, b, z in zip(st["kind"], rt.get("kind") or [], rt.get("zeta") or []):
            settle_kind(a, b, zeta=z)
    out = compare_documents(stored, rec, skip=set(PROVENANCE) | {"modes"}, tolerances=tol)
    return in_document_order(compare_modes(doc.get("modes"), rec["modes"], "modes") + out, rec)


def independent_checks(doc: dict) -> VerifyReport:
    """Re-check a ``method: modal`` result from its stored matrices (and spec), without the modal analysis.

    Independently of the modal analysis that produced it:

    * the eigenvalues of A = [[0, I], [-M⁻¹K_q, -M⁻¹C_q]] (numpy, the full 2n×2n
      matrix, no null-space reduction) are the stored modes' eigenvalues, one to one;
    * each stored mode's ζ, ω_n and kind follow from the recomputed eigenvalues it
      is matched to (ζ and ω_n from the sum and product of the pair; which two real
      roots form an overdamped mode is the document's pairing);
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
    from impedance_synth.methods.damping import REBUILD_RTOL

    if not isinstance(doc, dict) or doc.get("method") != "modal":
        raise SpecError("result: method must be 'modal'")
    M = doc_array(doc, "M", (None, None))
    n = M.shape[0]
    if M.shape != (n, n):
        raise SpecError(f"result: M: expected a square matrix, got {M.shape[0]}×{M.shape[1]}")
    K_q = doc_array(doc, "K_q", (n, n))
    C_q = doc_array(doc, "C_q", (n, n))
    modes = _stored_mode_list(doc, n)
    spec = parse_spec(doc["spec"], source="result spec") if doc.get("spec") is not None else None

    claims = []
    lam_M = np.linalg.eigvalsh(0.5 * (M + M.T))
    ok_m = rel_diff(M, M.T) <= 1e-12 and lam_M[0] > 0
    claims.append(Claim("M symmetric positive definite", bool(ok_m), f"smallest eigenvalue {lam_M[0]:.6g} kg·m²"))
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
        K_ref = J.T @ mats["K_C"] @ J + mats["K_G"] + mats["K_B"]
        err = max(rel_diff(K_q, K_ref), rel_diff(C_q, J.T @ mats["C_C"] @ J))
        claims.append(Claim("mapping (18)–(19)", err <= REBUILD_RTOL,
                            f"stored K_q, C_q vs JᵀK_C J + K_G + K_B, JᵀC_C J: relative difference {err:.2e}"))
        if mats["J_dot"] is not None:
            err = rel_diff(mats["K_B"], J.T @ mats["C_C"] @ mats["J_dot"])
            claims.append(Claim("K_B = JᵀC_C J̇", err <= REBUILD_RTOL, f"relative difference {err:.2e}"))
    if doc.get("study") is not None:
        if not mats:
            raise SpecError("result: a study needs J, K_C and C_C to be re-checked")
        if ok_m:
            claims += _verify_study(doc["study"], M, mats)
    if spec is not None:
        base = doc.get("spec_dir")
        _, M_s, J_s, Jdot_s, K_G_s = build_model(spec, Path(base) if base else None)
        m_s = J_s.shape[0]
        pairs = [("M", M, M_s), ("J", mats.get("J"), J_s),
                 ("K_C", mats.get("K_C"), matrix_of("K_C", spec.K_C, m_s)),
                 ("C_C", mats.get("C_C"), matrix_of("C_C", spec.C_C, m_s)),
                 ("K_G", mats.get("K_G"), np.zeros((n, n)) if K_G_s is None else K_G_s)]
        if Jdot_s is not None:
            pairs.append(("J_dot", mats.get("J_dot"), Jdot_s))
        errs = {k: (float("inf") if a is None else rel_diff(a, b)) for k, a, b in pairs}
        where = f"{spec.robot.name} at q" if spec.robot is not None else "the spec's matrices"
        claims.append(Claim("matrices of the spec", max(errs.values()) <= REBUILD_RTOL,
                            f"stored vs rebuilt from {where}: "
                            + ", ".join(f"{k} {e:.2e}" for k, e in errs.items())))
    return VerifyReport(claims)


def _verify_modes(M: np.ndarray, K_q: np.ndarray, C_q: np.ndarray, modes: list[dict]) -> list[Claim]:
    """Stored modes against numpy's eigenvalues of the full A (23)."""
    n = M.shape[0]
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K_q), -np.linalg.solve(M, C_q)]])
    lam = np.linalg.eigvals(A)
    stored = np.concatenate([md["eigenvalues"] for md in modes])
    cost = np.abs(stored[:, None] - lam[None, :])
    r, c = linear_sum_assignment(cost)
    err = float(np.max(cost[r, c]))
    tol = _eig_tol(A, lam, EIG_RTOL)
    claims = [Claim("eigenvalues of A (23)", err <= tol,
                    f"stored eigenvalues vs numpy's eigenvalues of the full 2n×2n A, one to one: max |Δλ| = "
                    f"{err:.2e} 1/s (≤ {tol:.2e})")]
    mine = np.empty(2 * n, dtype=complex)
    mine[r] = lam[c]
    zeta_err = omega_err = 0.0
    wrong = []
    for i, md in enumerate(modes):
        a, b = mine[2 * i], mine[2 * i + 1]
        if md["kind"] == "zero":
            if max(abs(a), abs(b)) > tol or md["omega_n"] != 0.0 or md["zeta"] is not None:
                wrong.append(f"mode {i + 1} is not a zero mode")
            continue
        z, w = _pair_values(a, b)
        if max(abs(a), abs(b)) <= tol:
            wrong.append(f"mode {i + 1} is a zero mode")
            continue
        omega_err = max(omega_err, abs(md["omega_n"] - w) / w)
        if md["zeta"] is None or not math.isfinite(z):
            if (md["zeta"] is None) != (not math.isfinite(z)):
                wrong.append(f"mode {i + 1}: ζ {md['zeta']} vs {z:.6g}")
            continue
        zeta_err = max(zeta_err, abs(md["zeta"] - z))
        if abs(abs(z) - 1.0) > KIND_TOL and md["kind"] != ("underdamped" if abs(z) < 1.0 else "overdamped"):
            wrong.append(f"mode {i + 1}: kind {md['kind']} but ζ = {z:.6g}")
    ok = zeta_err <= MODE_TOL and omega_err <= MODE_TOL and not wrong
    claims.append(Claim("ζ, ω_n and kind of each mode", ok,
                        f"from the sum and product of the recomputed eigenvalues of each mode: max |Δζ| = "
                        f"{zeta_err:.2e}, max |Δω_n| / ω_n = {omega_err:.2e} (≤ {MODE_TOL:g})"
                        + ("; " + "; ".join(wrong) if wrong else "")))
    return claims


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
        K_q = J.T @ K_C @ J + mats["K_G"] + K_B
        C_q = J.T @ C_C @ J
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K_q), -np.linalg.solve(M, C_q)]])
        lam = np.linalg.eigvals(A)
        tol = _eig_tol(A, lam, STUDY_RTOL)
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
        if err > tol:
            bad_values.append(f"{v:.6g}")
        for i in range(n):
            if kinds[i][k] != "zero" and abs(abs(zeta[i, k]) - 1.0) > KIND_TOL and \
                    kinds[i][k] != ("underdamped" if abs(zeta[i, k]) < 1.0 else "overdamped"):
                bad_values.append(f"{v:.6g} (kind of mode {i + 1})")
        live = lam[np.abs(lam) > tol]
        max_re = float(np.max(live.real / np.abs(live), initial=-np.inf))
        if abs(max_re) > 1e-9 and flags["stable"][k] != (max_re < 0):
            stable_wrong.append(f"{v:.6g}")
        sym = np.linalg.eigvalsh(0.5 * (X + X.T))[0]
        if abs(sym) > 1e-12 * max(1.0, float(np.max(np.abs(X)))) and flags["positive_definite"][k] != (sym > 0):
            pd_wrong.append(f"{v:.6g}")
    claims = [Claim("study: modes at every value", not bad_values and skipped < nv,
                    f"roots of the stored (ζ_i, ω_n,i) vs the eigenvalues of A with {matrix} element(s) = v, "
                    f"{nv - skipped} of {nv} values: worst error {worst:.2e} of its tolerance "
                    f"({STUDY_RTOL:g} · max |λ|)"
                    + (f"; wrong at {', '.join(bad_values[:5])}" if bad_values else "")
                    + (f"; {skipped} value(s) with a saddle mode not checked" if skipped else "")),
              Claim("study: stable and positive definite", not stable_wrong and not pd_wrong,
                    "recomputed per value (largest Re λ of the non-zero eigenvalues; smallest eigenvalue of the "
                    f"symmetric part of {matrix})"
                    + (f"; stable wrong at {', '.join(stable_wrong[:5])}" if stable_wrong else "")
                    + (f"; positive definite wrong at {', '.join(pd_wrong[:5])}" if pd_wrong else ""))]
    return claims


# --------------------------------------------------------------------------- output
def _f(x, digits: int = 4) -> str:
    return "—" if x is None or not math.isfinite(x) else f"{x:.{digits}g}"


def print_result(result: ModalResult, console) -> None:
    """Tables: modes (ζ, ω_n, kind), the study's ζ per mode at a few values, flags, checks."""
    from rich.table import Table

    from impedance_synth.core.report import print_claims

    t = Table(title=f"{result.name}: modes of A = [[0, I], [-M⁻¹K_q, -M⁻¹C_q]] ({result.mapping} mapping)")
    for col in ("mode", "kind", "ζ", "ω_n (rad/s)", "eigenvalues (1/s)"):
        t.add_column(col, justify="left" if col in ("kind", "eigenvalues (1/s)") else "right")
    for i, md in enumerate(result.analysis.modes):
        zeta = "1+" if md.kind == "overdamped" and md.zeta >= 1 else _f(md.zeta)
        lam = ", ".join(f"{l.real:.4g}{l.imag:+.4g}j" for l in md.eigenvalues)
        style = "red" if md.unstable else None
        t.add_row(str(i + 1), md.kind, zeta, _f(md.omega_n), lam, style=style)
    console.print(t)
    st = result.study
    if st is not None:
        picks = sorted(set(np.linspace(0, st.values.size - 1, min(6, st.values.size)).round().astype(int)))
        s = Table(title=f"study of {st.label}: ζ per mode (rows) at selected values")
        s.add_column("mode")
        for k in picks:
            s.add_column(f"{st.values[k]:.4g}", justify="right")
        for i in range(st.n_modes):
            if all(kind == "zero" for kind in st.kinds[i]):
                continue
            s.add_row(str(i + 1), *[_f(st.zeta[i, k]) for k in picks])
        console.print(s)
        for flag in st.flags:
            console.print(f"[yellow]flag:[/] {flag}")
        if not st.flags:
            console.print("no flags: every value stable and positive definite")

    class _Report:
        claims = result.claims

    print_claims(_Report, console, title="independent checks")
    verdict = "[green]every claim holds[/]" if result.passed else "[red]a claim fails[/]"
    console.print(f"{result.n_zero} zero (ZP) mode(s); stable: {result.analysis.stable}; verification: {verdict}")
