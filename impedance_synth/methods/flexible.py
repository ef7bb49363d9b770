"""``method: flexible``: force and state feedback for flexible-joint robots (Donaire et al.).

A spec reads::

    name: donaire_1dof
    method: flexible
    robot:
      link: {name: point_mass, mass: 3.0}   # or iiwa14, panda, planar_2link, {urdf: ...}
      J: 3.0                   # motor inertia: a number, a diagonal or a full matrix (kg, kg·m²)
      K: 1.0e6                 # joint stiffness (N/m, N·m/rad)
      D: 1.0                   # joint damping (N·s/m, N·m·s/rad); 0 allowed
    pose: [0, 0.5, 0, -1.2, 0, 0.8, 0]      # q* (rad), where M(q*) is taken; not for a point mass
    design:                    # either the gains of law (11) ...
      K_F: 0.9
      K_G: 4.0
    #  ... or the shaped closed loop: J_e (or J_e_over_J) and K_e (or K_e_over_K)
    outer_loop: {K_phi: 100.0, D_phi: 10.0}  # eq. (44); gravity compensation ḡ on by default
    target: {M_d: 3.0, D_d: 10.0, K_d: 100.0} # eq. (3)–(4): M_d q̈ + D_d q̇ + K_d q = τ_e
    cases: [{K_F: -0.9, K_G: 0.0}, ...]       # other designs to compare (Figs 4–7)
    analysis: {kyp: true, solver: CLARABEL}
    simulation: {t_final: 0.6, step: {joint: 2, value: 10.0}, J_e_over_J: [1.0, 0.3, 0.1]}

Target naming: D_d is the damping and K_d the stiffness (the paper's (3) swaps the names, see
`impedance_synth.analysis.admittance.desired_admittance`).  Joints are numbered from 1.  Every
number may be an expression (``1e6``, ``2*pi``); a bare ``1e6`` is a string to YAML 1.1, which is
why expressions are accepted everywhere.

The result holds the contract keys ``method``, ``K_F``, ``K_G``, ``K_H``, ``J_e``, ``K_e``,
``D_e`` (lists of lists), ``passive`` and ``passivity_margin``, and the independent checks:
the round trip (13)–(15) ↔ (25)–(27), the controlled plant (7)–(12) against (16) in the
coordinates (18)–(19), the conditions of Proposition 1, and the frequency-domain and KYP
positive-realness tests of the admittance τ_e → q̇ (with the outer loop (44) when given).

`verify` holds a result to every number it stores: it recomputes the whole document from the
stored ``spec`` with `solve`'s own pipeline (the closed-form gains, the analysis, the compared
cases and, when the result has one, the time response) and compares it field by field; only the
wall-clock ``timing`` (:data:`PROVENANCE`) is left out.  Then it runs the independent checks on
the stored matrices themselves.
"""

from __future__ import annotations

import json
import math
import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import numpy as np
from pydantic import (
    Discriminator,
    Field,
    Tag,
    ValidationError,
    field_validator,
    model_validator,
)

from impedance_synth.analysis.admittance import (
    KYP_RTOL,
    admittance_error,
    desired_admittance,
    passivity_margin,
    passivity_region,
    positive_real,
)
from impedance_synth.core.claims import Claim
from impedance_synth.core.documents import RTOL, Mismatch, compare_documents, mismatch_text
from impedance_synth.design.flexible import (
    FlexibleDesign,
    closed_loop_model,
    closed_loop_ph,
    controlled_plant,
    coordinate_change,
    gains_from_shaped,
    shaped_from_gains,
)
from impedance_synth.core.errors import DimensionError, InputError, SpecError, UnknownFrameError
from impedance_synth.core.jsonio import plain
from impedance_synth.robots.flexible import FlexibleJointRobot, point_mass
from impedance_synth.robots.robot import Robot
from impedance_synth.methods.common import matrix_of
from impedance_synth.core.expr import ExpressionError, evaluate, numbers
from impedance_synth.methods.schema import RobotSpec, StrictModel, read_yaml, spec_error_from_validation, validate_spec

__all__ = ["FlexibleSpec", "FlexibleResult", "parse_spec", "load_spec", "build", "solve", "solve_file", "verify",
           "recompute", "Recomputation", "VerifyReport", "document_tolerances", "compare_with_recomputation",
           "print_result", "PROVENANCE",
           "ROUND_TRIP_RTOL", "STATE_MATRIX_RTOL"]

#: Relative tolerance of the round trip (13)–(15) ↔ (25)–(27).
ROUND_TRIP_RTOL = 1e-9
#: Relative tolerance of ``T A T⁻¹ = (𝒥 − ℛ)𝒬`` and ``T B = 𝒢``.
STATE_MATRIX_RTOL = 1e-9


# --------------------------------------------------------------------------- schema
MatrixIn = Union[float, list[float], list[list[float]]]


class PointMassLink(StrictModel):
    """A single prismatic joint moving a mass horizontally (the constant M of §IV-A)."""

    name: Literal["point_mass"]
    mass: float

    @field_validator("mass", mode="before")
    @classmethod
    def _mass(cls, v):
        m = numbers(v, "mass")
        if not (isinstance(m, float) and m > 0):
            raise InputError(f"mass must be a positive number (kg), got {v!r}")
        return m


def _link_tag(v: Any) -> str:
    if isinstance(v, PointMassLink) or v == "point_mass" or (isinstance(v, dict) and v.get("name") == "point_mass"):
        return "point_mass"
    return "rigid"


LinkSpec = Annotated[
    Annotated[PointMassLink, Tag("point_mass")] | Annotated[RobotSpec, Tag("rigid")],
    Discriminator(_link_tag),
]


class FlexibleRobotSpec(StrictModel):
    """The link side and the joints: motor inertia J, stiffness K, damping D (SI)."""

    link: LinkSpec
    J: MatrixIn
    K: MatrixIn
    D: MatrixIn = 0.0

    @field_validator("link", mode="before")
    @classmethod
    def _link_string(cls, v):
        return {"name": "point_mass", "mass": None} if v == "point_mass" else v

    @field_validator("J", "K", "D", mode="before")
    @classmethod
    def _num(cls, v, info):
        return numbers(v, info.field_name)


class DesignSpec(StrictModel):
    """Either the gains (K_F, K_G) of law (11) or the shaped (J_e, K_e) of Proposition 1."""

    K_F: MatrixIn | None = None
    K_G: MatrixIn | None = None
    J_e: MatrixIn | None = None
    K_e: MatrixIn | None = None
    J_e_over_J: float | None = Field(default=None, gt=0)
    K_e_over_K: float | None = Field(default=None, gt=0)

    @field_validator("K_F", "K_G", "J_e", "K_e", "J_e_over_J", "K_e_over_K", mode="before")
    @classmethod
    def _num(cls, v, info):
        return None if v is None else numbers(v, info.field_name)

    @model_validator(mode="after")
    def _one_kind(self) -> DesignSpec:
        gains = self.K_F is not None or self.K_G is not None
        shaped = [f for f in ("J_e", "K_e", "J_e_over_J", "K_e_over_K") if getattr(self, f) is not None]
        if gains and shaped:
            raise InputError(f"give either the gains K_F, K_G or the shaped matrices, not both (got K_F/K_G and "
                             f"{', '.join(shaped)})")
        if gains:
            if self.K_F is None:
                raise InputError("K_F: missing field (K_G without K_F)")
            return self
        if (self.J_e is None) == (self.J_e_over_J is None):
            raise InputError("give exactly one of J_e and J_e_over_J (or the gains K_F, K_G)")
        if (self.K_e is None) == (self.K_e_over_K is None):
            raise InputError("give exactly one of K_e and K_e_over_K (or the gains K_F, K_G)")
        return self

    @property
    def kind(self) -> str:
        return "gains" if self.K_F is not None else "shaped"


class OuterLoopSpec(StrictModel):
    """The outer loop (44): ``τ_u = −K_φ(φ − φ_d) − D_φ φ̇ + ḡ(φ)``."""

    K_phi: MatrixIn = 0.0
    D_phi: MatrixIn = 0.0
    gravity_compensation: bool = True

    @field_validator("K_phi", "D_phi", mode="before")
    @classmethod
    def _num(cls, v, info):
        return numbers(v, info.field_name)


class TargetSpec(StrictModel):
    """Target dynamics ``M_d q̈ + D_d q̇ + K_d q = τ_e`` (3)–(4), or (45) when M_d is left out."""

    M_d: MatrixIn | None = None
    D_d: MatrixIn
    K_d: MatrixIn

    @field_validator("M_d", "D_d", "K_d", mode="before")
    @classmethod
    def _num(cls, v, info):
        return None if v is None else numbers(v, info.field_name)


class AnalysisSpec(StrictModel):
    """Options of the positive-realness test."""

    kyp: bool = True
    solver: str | None = None
    n_omega: int = Field(default=400, ge=50, le=20000)


class FlexibleSpec(StrictModel):
    """A flexible-joint design task (``method: flexible``)."""

    name: str = Field(min_length=1, pattern=r"^[A-Za-z0-9_.\-]+$")
    method: Literal["flexible"] = "flexible"
    description: str = ""
    robot: FlexibleRobotSpec
    pose: list[float] | None = None
    gravity: bool = True
    design: DesignSpec
    outer_loop: OuterLoopSpec | None = None
    target: TargetSpec | None = None
    cases: list[DesignSpec] = Field(default_factory=list)
    analysis: AnalysisSpec = Field(default_factory=AnalysisSpec)
    #: Time-response scenario (t_final, step, J_e_over_J, ...); read by `solve`, not validated here.
    simulation: dict[str, Any] | None = None

    @field_validator("pose", mode="before")
    @classmethod
    def _pose(cls, v):
        if v is None:
            return None
        if not isinstance(v, list):
            raise InputError("pose must be a list of joint values (rad or m)")
        return numbers(v, "pose")


def _spec_error(e: ValidationError, source: str) -> SpecError:
    msg = str(spec_error_from_validation(e, source))
    for tag in ("point_mass", "rigid"):
        msg = msg.replace(f"link.{tag}.", "link.").replace(f"link.{tag}:", "link:")
    return SpecError(msg)


def parse_spec(data: Any, source: str = "spec") -> FlexibleSpec:
    """Validate a ``method: flexible`` spec given as a dict."""
    return validate_spec(FlexibleSpec, data, "flexible", source, to_error=_spec_error)


def load_spec(path: str | Path) -> tuple[FlexibleSpec, Path]:
    """Read and validate a YAML spec; return it with its folder."""
    data, base = read_yaml(path)
    return parse_spec(data, source=Path(path).name), base


# --------------------------------------------------------------------------- building
def _matrix(field_name: str, value, n: int) -> np.ndarray:
    return matrix_of(field_name, value, n, mention_scalar=True)


@dataclass
class Problem:
    """A spec made concrete: the flexible-joint robot, the pose, M(q*), the design and the models."""

    spec: FlexibleSpec
    arm: FlexibleJointRobot
    pose: np.ndarray
    M: np.ndarray
    design: FlexibleDesign
    K_phi: np.ndarray | None
    D_phi: np.ndarray | None
    K_link: np.ndarray | None
    G_motor: np.ndarray | None
    notes: list[str] = field(default_factory=list)

    def model(self, design: FlexibleDesign | None = None):
        """The linear closed loop at the pose (port τ_e → q̇) for ``design`` (default the spec's)."""
        d = design or self.design
        G_motor = self.G_motor
        if G_motor is not None and d is not self.design:
            G_motor = _g_motor(self.K_link, d.K_e)
        return closed_loop_model(d, K_phi=self.K_phi, D_phi=self.D_phi, K_link=self.K_link, G_motor=G_motor)


def _g_motor(G_q: np.ndarray, K_e: np.ndarray) -> np.ndarray:
    """∂ḡ/∂φ at the equilibrium: ḡ = g(q̄(φ)), K_e(φ − q̄) = g(q̄) ⇒ G_q (I + K_e⁻¹G_q)⁻¹."""
    n = G_q.shape[0]
    return G_q @ np.linalg.inv(np.eye(n) + np.linalg.solve(K_e, G_q))


def _link(spec: FlexibleSpec, base_dir: Path | None) -> Robot:
    link = spec.robot.link
    if isinstance(link, PointMassLink):
        return point_mass(link.mass)
    from impedance_synth.methods.build import build_robot

    try:
        return build_robot(link, base_dir)
    except UnknownFrameError as e:
        raise SpecError(f"robot.link: {e}") from None


def _design(where: str, d: DesignSpec, M, J, K, D) -> FlexibleDesign:
    n = M.shape[0]
    try:
        if d.kind == "gains":
            K_G = 0.0 if d.K_G is None else d.K_G
            return shaped_from_gains(M, J, K, D, _matrix(f"{where}.K_F", d.K_F, n), _matrix(f"{where}.K_G", K_G, n))
        J_e = d.J_e_over_J * J if d.J_e is None else _matrix(f"{where}.J_e", d.J_e, n)
        K_e = d.K_e_over_K * K if d.K_e is None else _matrix(f"{where}.K_e", d.K_e, n)
        return gains_from_shaped(M, J, K, D, J_e, K_e)
    except (ValueError, DimensionError) as e:
        if isinstance(e, SpecError):
            raise
        raise SpecError(f"{where}: {e}") from None


def build(spec: FlexibleSpec, base_dir: Path | None = None) -> Problem:
    """Build the robot, M(q*), the design and the data of the linear model from a spec.

    Raises
    ------
    SpecError
        A field does not fit (matrix size, pose length) or a matrix is not SPD / D_e not
        symmetric; the message names the field.
    """
    link = _link(spec, base_dir)
    n = link.n
    if spec.pose is None:
        if not isinstance(spec.robot.link, PointMassLink):
            raise SpecError(f"pose: missing field (the joint values q* of {link.name} where M(q*) is taken, rad)")
        pose = np.zeros(n)
    else:
        if len(spec.pose) != n:
            raise SpecError(f"pose: expected {n} joint values for {link.name}, got {len(spec.pose)}")
        pose = np.array(spec.pose, dtype=float)
    J = _matrix("robot.J", spec.robot.J, n)
    K = _matrix("robot.K", spec.robot.K, n)
    D = _matrix("robot.D", spec.robot.D, n)
    try:
        arm = FlexibleJointRobot(link, J, K, D, source="spec")
    except (ValueError, DimensionError) as e:
        raise SpecError(f"robot: {e}") from None
    M = arm.mass_matrix(pose)
    design = _design("design", spec.design, M, arm.J, arm.K, arm.D)
    notes = []
    K_phi = D_phi = K_link = G_motor = None
    if spec.outer_loop is not None:
        K_phi = _matrix("outer_loop.K_phi", spec.outer_loop.K_phi, n)
        D_phi = _matrix("outer_loop.D_phi", spec.outer_loop.D_phi, n)
        for nm, X in (("outer_loop.K_phi", K_phi), ("outer_loop.D_phi", D_phi)):
            if np.max(np.abs(X - X.T)) > 1e-9 * max(1.0, float(np.max(np.abs(X)))) or np.linalg.eigvalsh(0.5 * (X + X.T))[0] < 0:
                raise SpecError(f"{nm}: must be symmetric positive semidefinite")
    has_gravity = bool(np.max(np.abs(arm.gravity(pose))) > 0 or np.max(np.abs(arm.gravity_jacobian(pose))) > 0)
    if spec.gravity and has_gravity:
        if spec.outer_loop is not None and spec.outer_loop.gravity_compensation:
            K_link = arm.gravity_jacobian(pose)
            G_motor = _g_motor(K_link, design.K_e)
            notes.append("admittance linearised about the equilibrium q = q*, φ = φ_d of (39)+(44) with ḡ: "
                         "∂g/∂q and ∂ḡ/∂φ included")
        else:
            notes.append("gravity left out of the admittance: without the gravity compensation of (44) the pose "
                         "is not an equilibrium (Proposition 2's storage keeps V(q), bounded below)")
    return Problem(spec=spec, arm=arm, pose=pose, M=M, design=design, K_phi=K_phi, D_phi=D_phi, K_link=K_link,
                   G_motor=G_motor, notes=notes)


# --------------------------------------------------------------------------- checks
def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b))) / max(float(np.max(np.abs(b))), 1e-300)


def round_trip_claim(design: FlexibleDesign) -> Claim:
    """(13)–(15) and (25)–(27) are inverse maps: recompute the other side and compare."""
    M, J, K, D = design.M, design.J, design.K, design.D
    if design.source == "shaped":
        back = shaped_from_gains(M, J, K, D, design.K_F, design.K_G)
        err = max(_rel(back.J_e, design.J_e), _rel(back.K_e, design.K_e), _rel(back.D_e, design.D_e),
                  _rel(back.K_H, design.K_H))
        return Claim("round trip (13)–(15) → (25)–(27)", err <= ROUND_TRIP_RTOL,
                     f"max relative difference of J_e, K_e, D_e, K_H = {err:.3g}")
    try:
        fwd = gains_from_shaped(M, J, K, D, design.J_e, design.K_e, check=False)
    except ValueError as e:
        return Claim("round trip (25)–(27) → (13)–(15)", False, f"(13)–(15) do not apply: {e}")
    err = max(_rel(fwd.K_F, design.K_F), _rel(fwd.K_G + np.eye(design.n), design.K_G + np.eye(design.n)),
              _rel(fwd.K_H, design.K_H))
    return Claim("round trip (25)–(27) → (13)–(15)", err <= ROUND_TRIP_RTOL,
                 f"max relative difference of K_F, K_G + I, K_H = {err:.3g}")


def state_matrix_claim(design: FlexibleDesign, K_link=None) -> Claim:
    """The plant (7)–(12) under (11), in the coordinates (18)–(19), has the state matrix of (16)."""
    plant = controlled_plant(design, K_link=K_link)
    ph = closed_loop_ph(design, K_link=K_link)
    T = coordinate_change(design)
    A_new = T @ plant.A @ np.linalg.inv(T)
    err = max(_rel(A_new, ph.A), _rel(T @ plant.B, ph.B))
    return Claim("controlled plant (7)–(12) in coordinates (18)–(19) = (16)", err <= STATE_MATRIX_RTOL,
                 f"max relative difference of T A T⁻¹ vs (𝒥 − ℛ)𝒬 and T B vs 𝒢 = {err:.3g}")


# --------------------------------------------------------------------------- result
@dataclass
class FlexibleResult:
    """A flexible-joint design with its passivity verdict and independent checks.

    Attributes
    ----------
    name : str
    design : FlexibleDesign
    passive : bool
        Verdict of the positive-realness tests of the admittance τ_e → q̇.
    passivity_margin : float
        :func:`impedance_synth.analysis.admittance.passivity_margin`.
    claims : list of Claim
        The independent checks; the required ones decide `passed`.
    """

    name: str
    design: FlexibleDesign
    passive: bool
    passivity_margin: float
    claims: list[Claim]
    admittance: dict
    cases: list[dict]
    target: dict | None
    robot: dict
    pose: list[float]
    notes: list[str]
    spec: dict
    spec_dir: str | None = None
    time_response: dict | None = None
    timing: dict = field(default_factory=dict)
    method: str = "flexible"

    @property
    def passed(self) -> bool:
        """Every required claim holds (the design is passive and independently verified)."""
        return all(c.holds for c in self.claims if c.required)

    def to_dict(self) -> dict:
        """The JSON document; ``method``, ``K_F`` … ``D_e``, ``passive``, ``passivity_margin`` are a contract."""
        d = self.design
        doc = {
            "method": self.method,
            "name": self.name,
            "K_F": d.K_F, "K_G": d.K_G, "K_H": d.K_H,
            "J_e": d.J_e, "K_e": d.K_e, "D_e": d.D_e,
            "passive": bool(self.passive),
            "passivity_margin": self.passivity_margin,
            "design_source": d.source,
            "conditions": [c.to_dict() for c in d.conditions],
            "M": d.M, "J": d.J, "K": d.K, "D": d.D,
            "robot": self.robot,
            "pose": self.pose,
            "admittance": self.admittance,
            "target": self.target,
            "cases": self.cases,
            "time_response": self.time_response,
            "notes": self.notes,
            "verification": {"passed": self.passed, "claims": [c.to_dict() for c in self.claims]},
            "timing": self.timing,
            "spec": self.spec,
            "spec_dir": self.spec_dir,
        }
        return plain(doc)


def _target_tf(problem: Problem):
    t = problem.spec.target
    if t is None:
        return None, None
    n = problem.arm.n
    M_d = problem.M if t.M_d is None else _matrix("target.M_d", t.M_d, n)
    D_d = _matrix("target.D_d", t.D_d, n)
    K_d = _matrix("target.K_d", t.K_d, n)
    try:
        Y_d = desired_admittance(M_d[0, 0], D_d[0, 0], K_d[0, 0]) if n == 1 else desired_admittance(M_d, D_d, K_d)
    except (ValueError, DimensionError) as e:
        raise SpecError(f"target: {e}") from None
    lam = np.linalg.eigvals(np.linalg.solve(M_d, K_d)).real
    lam = lam[lam > 0]
    w = np.sqrt(lam) if lam.size else np.array([1.0])
    omega = np.logspace(np.log10(w.min()) - 2, np.log10(w.max()) + 2, 400)
    return Y_d, omega


def _design_summary(problem: Problem, design: FlexibleDesign, Y_d, omega, analysis: AnalysisSpec) -> dict:
    model = problem.model(design)
    pr = positive_real(model, kyp=analysis.kyp, solver=analysis.solver, n_omega=analysis.n_omega)
    out = {
        "K_F": design.K_F, "K_G": design.K_G, "K_H": design.K_H,
        "J_e": design.J_e, "K_e": design.K_e, "D_e": design.D_e,
        "admissible": design.admissible,
        "passive": pr.passive, "passivity_margin": passivity_margin(design),
        "frequency_passive": pr.frequency.passive, "kyp_passive": None if pr.kyp is None else pr.kyp.passive,
        "agree": pr.agree,
    }
    if Y_d is not None and pr.frequency.rhp_poles == 0:
        out["target_error"] = admittance_error(model, Y_d, omega)
    elif Y_d is not None:
        out["target_error"] = None
    return out, pr, model


def _poles_zeros(model) -> dict:
    import control

    sys = control.ss(model.A, model.B, model.C, np.zeros((model.B.shape[1], model.B.shape[1])))
    try:
        red = control.minreal(sys, verbose=False)
    except Exception:  # noqa: BLE001 - slycot failures: report the full realization
        red = sys
    poles = np.linalg.eigvals(red.A) if red.nstates else np.zeros(0)
    zeros = control.zeros(red) if red.ninputs == 1 else np.zeros(0)
    return {"poles": [[float(p.real), float(p.imag)] for p in np.sort_complex(poles)],
            "zeros": [[float(z.real), float(z.imag)] for z in np.sort_complex(np.asarray(zeros, complex))]}


def solve(spec: FlexibleSpec | dict, base_dir: Path | None = None, *, simulate: bool | None = None,
          solver: str | None = None) -> FlexibleResult:
    """Design, analyse and verify a flexible-joint task.

    Parameters
    ----------
    spec : FlexibleSpec or dict
    base_dir : Path, optional
        Folder that a URDF path is relative to.  The result stores it as ``spec_dir`` only when
        the spec reads a file relative to it (a ``urdf`` link with a relative path).
    simulate : bool, optional
        Run the spec's ``simulation`` scenario (default: whenever the spec has one).
    solver : str, optional
        cvxpy solver of the KYP LMI (overrides ``analysis.solver``; the stored ``spec`` records
        the solver used, so that `verify` repeats the same computation).

    Raises
    ------
    SpecError
        Bad spec (exit code 2 in the CLI).
    """
    return _solve(spec, base_dir, simulate=simulate, solver=solver)[0]


def _uses_spec_dir(spec: FlexibleSpec) -> bool:
    """Does building the spec read a file relative to its folder (a relative URDF path)?"""
    link = spec.robot.link
    return isinstance(link, RobotSpec) and link.name == "urdf" and not Path(link.urdf).is_absolute()


def _solve(spec: FlexibleSpec | dict, base_dir: Path | None, *, simulate: bool | None,
           solver: str | None) -> tuple[FlexibleResult, Problem]:
    """`solve`, also returning the `Problem` it built (which `verify` reuses for its own checks)."""
    t0 = time.perf_counter()
    if isinstance(spec, dict):
        spec = parse_spec(spec)
    if solver is not None:
        spec = spec.model_copy(update={"analysis": spec.analysis.model_copy(update={"solver": solver})})
    problem = build(spec, base_dir)
    analysis = spec.analysis
    Y_d, omega = _target_tf(problem)
    main, pr, model = _design_summary(problem, problem.design, Y_d, omega, analysis)
    t_analysis = time.perf_counter()
    margin = main["passivity_margin"]
    claims = [c for c in problem.design.conditions]
    claims.append(round_trip_claim(problem.design))
    claims.append(state_matrix_claim(problem.design, K_link=problem.K_link))
    claims += pr.claims
    claims.append(Claim("passive ⇔ margin > 0", bool(pr.passive == (margin > 0)),
                        f"passive {pr.passive}, margin {margin:.4g}", required=False))
    cases = []
    for i, c in enumerate(spec.cases):
        d = _design(f"cases[{i + 1}]", c, problem.M, problem.arm.J, problem.arm.K, problem.arm.D)
        summary, _, m = _design_summary(problem, d, Y_d, omega, analysis)
        summary.update(_poles_zeros(m))
        cases.append(summary)
    admittance = {"n_states": pr.n_states, **_poles_zeros(model), "passivity": pr.to_dict()}
    target = None
    if Y_d is not None:
        target = {"error": main.get("target_error"), "omega_range": [float(omega[0]), float(omega[-1])]}
        if problem.arm.n == 1:
            target.update(_poles_zeros(Y_d if hasattr(Y_d, "A") else _ss(Y_d)))
    time_response, run_times = None, []
    if spec.simulation and (simulate or (simulate is None and spec.simulation.get("run", True))):
        if pr.frequency.rhp_poles:
            time_response = {"skipped": f"the closed loop is unstable ({pr.frequency.rhp_poles} pole(s) in Re s > 0)"}
        else:
            time_response, run_times = _run_simulation(problem)
    t1 = time.perf_counter()
    timing = {"total_s": t1 - t0, "analysis_s": t_analysis - t0}
    if run_times:
        timing["simulation_runs_s"] = run_times
    result = FlexibleResult(
        name=spec.name, design=problem.design, passive=pr.passive, passivity_margin=margin, claims=claims,
        admittance=admittance, cases=cases, target=target, robot=problem.arm.describe(),
        pose=problem.pose.tolist(), notes=problem.notes, spec=spec.model_dump(mode="json"),
        spec_dir=str(base_dir) if base_dir is not None and _uses_spec_dir(spec) else None,
        time_response=time_response, timing=timing,
    )
    return result, problem


def _ss(tf):
    import control

    return control.ss(tf)


def solve_file(path: str | Path, **options) -> FlexibleResult:
    """`solve` for a YAML spec file; options other than ``simulate`` and ``solver`` are ignored."""
    spec, base_dir = load_spec(path)
    known = {k: v for k, v in options.items() if k in ("simulate", "solver")}
    return solve(spec, base_dir, **known)


# --------------------------------------------------------------------------- simulation
def _sim_options(problem: Problem) -> dict:
    sim = dict(problem.spec.simulation or {})
    allowed = {"run", "t_final", "step", "J_e_over_J", "n_samples", "rtol", "atol"}
    unknown = sorted(set(sim) - allowed)
    if unknown:
        raise SpecError(f"simulation: unknown field(s) {', '.join(unknown)}; expected {', '.join(sorted(allowed))}")
    try:
        t_final = evaluate(sim.get("t_final", 1.0))
        step = dict(sim.get("step") or {})
        value = evaluate(step.get("value", 1.0))
        t_on = evaluate(step.get("t_on", 0.0))
        rtol = evaluate(sim.get("rtol", 1e-6))
        atol = evaluate(sim.get("atol", 1e-8))
        factors = [evaluate(f) for f in sim.get("J_e_over_J", [])]
    except (ExpressionError, TypeError, AttributeError) as e:
        raise SpecError(f"simulation: {e}") from None
    if not t_final > 0:
        raise SpecError(f"simulation.t_final: must be positive (s), got {t_final}")
    if any(not f > 0 for f in factors):
        raise SpecError("simulation.J_e_over_J: factors must be positive")
    joint = step.get("joint", 1)
    try:
        j = problem.arm.link.joint_index(joint)
    except UnknownFrameError as e:
        raise SpecError(f"simulation.step.joint: {e}") from None
    n_samples = int(sim.get("n_samples", 301))
    return {"t_final": t_final, "joint": j, "value": value, "t_on": t_on, "rtol": rtol, "atol": atol,
            "factors": factors, "n_samples": n_samples}


def _trace(t, y, n_max: int = 201) -> dict:
    idx = np.unique(np.linspace(0, len(t) - 1, min(n_max, len(t))).astype(int))
    return {"t": np.asarray(t)[idx], "y": np.asarray(y)[idx]}


def run_simulation(problem: Problem) -> dict:
    """The spec's time response: a torque step on one joint, the design (and the ``J_e_over_J``
    variants) against the target.

    One DoF with a constant mass: the exact step response of the linear closed loop (28)–(29)
    with (44) (python-control, matrix exponential) against the target (4).  A robot: the
    nonlinear simulation of (1)–(2) under (39) + (44) (`impedance_synth.sim.flexible`) against
    the target (45) with ``K_θ = K_d`` and ``D_θ = D_d``.

    Both are deterministic functions of the spec (fixed grids, fixed integrator tolerances), so
    `verify` re-runs them; the wall-clock time of each run goes to the result's ``timing``.
    """
    return _run_simulation(problem)[0]


def _run_simulation(problem: Problem) -> tuple[dict, list[float]]:
    """`run_simulation` and the wall-clock time of each nonlinear run, s (empty for one DoF)."""
    import control

    opt = _sim_options(problem)
    spec = problem.spec
    designs = [("design", problem.design)]
    for f in opt["factors"]:
        d = gains_from_shaped(problem.M, problem.arm.J, problem.arm.K, problem.arm.D, f * problem.arm.J,
                              problem.design.K_e, check=True)
        designs.append((f"J_e = {f:g} J", d))
    runs, target = [], None
    j, value, T = opt["joint"], opt["value"], opt["t_final"]
    if isinstance(spec.robot.link, PointMassLink):
        t = np.linspace(0.0, T, opt["n_samples"])
        for label, d in designs:
            m = problem.model(d)
            sys = control.ss(m.A, m.B, np.hstack([np.eye(1), np.zeros((1, 3))]), 0)
            y = value * control.step_response(sys, T=t).outputs.ravel()
            runs.append({"label": label, "J_e": d.J_e, "q_final": float(y[-1]), "q_peak": float(np.max(np.abs(y))),
                         "trace": _trace(t, y)})
        Y_d, _ = _target_tf(problem)
        if Y_d is not None:
            pos = control.tf([1.0], [1.0, 0.0]) * Y_d
            y = value * control.step_response(pos, T=t).outputs.ravel()
            target = {"label": "target (4)", "q_final": float(y[-1]), "q_peak": float(np.max(np.abs(y))),
                      "trace": _trace(t, y)}
            for r in runs:
                e = np.interp(t, r["trace"]["t"], r["trace"]["y"]) - y
                r["rms_error"] = float(np.sqrt(np.mean(e ** 2)))
        return {"kind": "linear step response", "joint": j + 1, "value": value, "t_final": T, "runs": runs,
                "target": target}, []
    from impedance_synth.sim.flexible import FlexibleController, StepTorque, simulate, simulate_target

    if spec.outer_loop is None:
        raise SpecError("simulation: needs outer_loop (44) to hold the arm against gravity")
    tau_e = StepTorque(problem.arm.n, j, value, opt["t_on"])
    tg = None
    if spec.target is not None:
        n = problem.arm.n
        tg = simulate_target(problem.arm.link, _matrix("target.K_d", spec.target.K_d, n),
                             _matrix("target.D_d", spec.target.D_d, n), problem.pose, T, tau_e=tau_e,
                             n_samples=opt["n_samples"])
        target = {"label": "target (45)", "q_final": float(tg.q[-1, j]), "q_peak": float(np.max(tg.q[:, j])),
                  "trace": _trace(tg.t, tg.q[:, j])}
    run_times = []
    for label, d in designs:
        ctrl = FlexibleController(problem.arm, d.J_e, d.K_e, K_phi=problem.K_phi, D_phi=problem.D_phi,
                                  q_d=problem.pose, gravity_compensation=spec.outer_loop.gravity_compensation)
        r = simulate(problem.arm, ctrl, T, tau_e=tau_e, n_samples=opt["n_samples"], rtol=opt["rtol"],
                     atol=opt["atol"], label=label)
        run = {"label": label, "J_e": d.J_e, "q_final": float(r.q[-1, j]), "q_peak": float(np.max(r.q[:, j])),
               "tau_range": [float(r.tau[:, j].min()), float(r.tau[:, j].max())],
               "trace": _trace(r.t, r.q[:, j])}
        run_times.append(r.wall_time_s)
        if tg is not None:
            e = r.q[:, j] - tg.q[:, j]
            run["rms_error"] = float(np.sqrt(np.mean(e ** 2)))
            run["max_error"] = float(np.max(np.abs(e)))
        runs.append(run)
    return {"kind": "nonlinear simulation (39)+(44)", "joint": j + 1, "value": value, "t_final": T, "runs": runs,
            "target": target}, run_times


# --------------------------------------------------------------------------- verify
#: Fields of a result that `verify` does not compare with its recomputation.  Only ``timing``:
#: wall-clock seconds (the whole solve, its analysis, each nonlinear simulation run) depend on
#: the machine and its load, so no recomputation can reproduce them, and nothing is derived
#: from them.  Every other field, ``spec`` and ``spec_dir`` included, is recomputed and compared.
PROVENANCE: tuple[str, ...] = ("timing",)

#: Absolute floor of a design matrix entry (K_F … D_e, M, J, K, D), relative to the largest
#: entry of the matrices it is computed with: entries that vanish in exact arithmetic (the
#: off-diagonal terms of K_F = −J M(q*)⁻¹, of K_G = K_H − K_F − I) are round-off of that size.
MATRIX_ATOL_REL = 1e-10
#: Absolute floor of a passivity margin (dimensionless, 1 without force feedback): near the
#: boundary of the region the relative error of a margin means nothing; 1e-9 is far above the
#: round-off of the eigenvalues of K⁻¹K_e and J J_e⁻¹ and far below any meaningful change.
MARGIN_ATOL = 1e-9
#: Absolute floor of noise-level quantities, relative to the scale they are computed at: the
#: frequency test's ``min_eig`` (0 up to round-off for a lossless-at-ω → 0, ∞ admittance),
#: relative to its ``scale``; the real parts of imaginary-axis poles and the imaginary parts of
#: real poles, relative to the largest pole modulus; the first samples of a step response
#: (0 at t = 0), relative to the largest sample.
NOISE_ATOL_REL = 1e-9
#: Absolute floor of the KYP re-check's ``max_eig`` and ``min_eig_P``, as a fraction of the
#: threshold KYP_RTOL they are tested against: a difference below it cannot change the verdict.
KYP_ATOL_FRACTION = 1e-2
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
    :data:`KYP_ATOL_FRACTION`) and for the nonlinear simulation (:data:`SIMULATION_TOL_FACTOR`);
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
    for key in ("max_eig", "min_eig_P"):
        tol[f"admittance.passivity.kyp.{key}"] = (RTOL, KYP_ATOL_FRACTION * KYP_RTOL)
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


def _origin(doc: dict) -> str:
    return json.dumps({"spec": doc.get("spec"), "spec_dir": doc.get("spec_dir"),
                       "simulated": doc.get("time_response") is not None}, sort_keys=True, default=repr)


def _require_spec(doc: Any) -> tuple[FlexibleSpec, Path | None]:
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
    spec, base = _require_spec(doc)
    result, problem = _solve(spec, base, simulate=doc.get("time_response") is not None, solver=None)
    return Recomputation(_origin(doc), result.to_dict(), problem)


@dataclass
class VerifyReport:
    """Re-check of a result document: ``passed``, ``claims`` and the recomputation compared with.

    Attributes
    ----------
    passed : bool
        Every required claim holds.
    claims : list of Claim
        The independent checks of the stored numbers.
    recomputation : Recomputation, optional
        The document recomputed from the spec; pass it as ``reference`` to `verify` other
        documents made from the same spec without recomputing.
    """

    passed: bool
    claims: list[Claim]
    recomputation: Recomputation | None = field(default=None, repr=False)


def _stored_matrix(doc: dict, key: str, n: int) -> np.ndarray:
    try:
        X = np.asarray(doc[key], dtype=float).reshape(n, n)
    except (KeyError, TypeError, ValueError):
        raise SpecError(f"result: {key} must be an {n}×{n} matrix (list of lists)") from None
    return X


def _proposition1_claim(J_e: np.ndarray, K_e: np.ndarray, D_e: np.ndarray) -> Claim:
    """J_e, K_e symmetric positive definite, D_e symmetric PSD (Proposition 1), by eigenvalues."""
    worst_asym, lows = 0.0, []
    for name, X, strict in (("J_e", J_e, True), ("K_e", K_e, True), ("D_e", D_e, False)):
        scale = float(np.max(np.abs(X)))
        asym = float(np.max(np.abs(X - X.T))) / scale if scale > 0 else 0.0
        worst_asym = max(worst_asym, asym)
        lo = float(np.linalg.eigvalsh(0.5 * (X + X.T))[0])
        floor = 1e-12 * scale
        lows.append((name, lo, lo > floor if strict else lo >= -floor))
    ok = worst_asym <= 1e-9 and all(good for _, _, good in lows)
    return Claim("stored J_e, K_e ≻ 0 and D_e ⪰ 0, symmetric (Proposition 1)", bool(ok),
                 "λ_min: " + ", ".join(f"{nm} {lo:.6g}" for nm, lo, _ in lows) + f"; max asymmetry {worst_asym:.3g}")


def _storage_claim(model) -> Claim:
    """ℛ ⪰ 0 and 𝒬 ⪰ 0 of the linearised loop (16)–(17) with (44): ½xᵀ𝒬x is a storage (information)."""
    R, Q = model.dissipation, model.hessian
    lo_R = float(np.linalg.eigvalsh(0.5 * (R + R.T))[0])
    lo_Q = float(np.linalg.eigvalsh(0.5 * (Q + Q.T))[0])
    sR, sQ = max(float(np.max(np.abs(R))), 1e-300), max(float(np.max(np.abs(Q))), 1e-300)
    ok = lo_R >= -1e-12 * sR and lo_Q >= -1e-12 * sQ
    return Claim("port-Hamiltonian loop (16)–(17) with (44): ℛ ⪰ 0, 𝒬 ⪰ 0 (H a storage)", bool(ok),
                 f"λ_min(ℛ) = {lo_R:.4g}, λ_min(𝒬) = {lo_Q:.4g}", required=False)


def _independent_claims(doc: dict, problem: Problem) -> list[Claim]:
    """Checks of the stored numbers that do not go through the recomputation's code path."""
    spec = problem.spec
    n = problem.arm.n
    mats = {k: _stored_matrix(doc, k, n) for k in ("K_F", "K_G", "K_H", "J_e", "K_e", "D_e", "M", "J", "K", "D")}
    stored = FlexibleDesign(K_F=mats["K_F"], K_G=mats["K_G"], K_H=mats["K_H"], J_e=mats["J_e"], K_e=mats["K_e"],
                            D_e=mats["D_e"], M=mats["M"], J=mats["J"], K=mats["K"], D=mats["D"],
                            conditions=[], source=str(doc.get("design_source", problem.design.source)))
    claims = [_proposition1_claim(stored.J_e, stored.K_e, stored.D_e), round_trip_claim(stored)]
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
                        f"result {passive}, re-check of the stored matrices {pr.passive}"))
    margin = doc.get("passivity_margin")
    mine = passivity_margin(stored)
    if n == 1:
        # Remark 2 in closed form from the stored gains: min(1 − K_F M/J, 1 + K_F + K_G)
        closed = float(passivity_region(stored.M[0, 0], stored.J[0, 0]).margin(stored.K_F[0, 0], stored.K_G[0, 0]))
        how = f"min(μ_K, μ_K μ_J) = {mine:.6g}, min(1 − K_F M/J, 1 + K_F + K_G) = {closed:.6g}"
    else:
        closed = mine
        how = f"min(μ_K, μ_K μ_J) of the stored K_e, J_e = {mine:.6g}"
    ok = isinstance(margin, (int, float)) and not isinstance(margin, bool) and all(
        abs(float(margin) - v) <= MARGIN_ATOL + RTOL * abs(v) for v in (mine, closed))
    claims.append(Claim("passivity margin of the stored J_e, K_e as the result says", bool(ok),
                        f"result {margin}, {how}"))
    return claims


def verify(doc: dict, *, reference: Recomputation | None = None, **_options) -> VerifyReport:
    """Re-check a result: every stored field against its recomputation, then independent claims.

    1. The document is recomputed from its ``spec`` (and ``spec_dir``) by `recompute` and compared
       field by field (`impedance_synth.core.documents.compare_documents`, tolerances of
       `document_tolerances`); only :data:`PROVENANCE` is left out.  A field that differs, is
       missing or is not produced by the recomputation rejects the file.
    2. The stored numbers are checked on their own: Proposition 1 for the stored J_e, K_e, D_e;
       the round trip (13)–(15) ↔ (25)–(27) between the stored gains and shaped matrices; the
       controlled plant (7)–(12) in the coordinates (18)–(19) against (16); the storage of the
       port-Hamiltonian loop (information); the frequency-domain and KYP positive-realness tests
       of the admittance τ_e → q̇ built from the stored matrices; the stored verdict ``passive``
       and ``passivity_margin`` against them.

    Parameters
    ----------
    doc : dict
        A result document (`FlexibleResult.to_dict`, read from JSON).
    reference : Recomputation, optional
        A recomputation of a document with the same ``spec``, ``spec_dir`` and presence of a
        time response (e.g. ``verify(first).recomputation``), to check many documents of one
        spec without recomputing each; one of another origin is ignored and the document is
        recomputed.

    Returns
    -------
    VerifyReport
        ``passed`` is False when a claim of step 2 fails (exit code 1 in the CLI).

    Raises
    ------
    SpecError
        No spec ("verify needs the spec the result was made from"), a malformed spec, or a
        stored field that disagrees with the recomputation: "result disagrees with its spec:
        <field>: stored …, recomputed …" (exit code 2 in the CLI).
    """
    _require_spec(doc)
    rec = reference if reference is not None and reference.origin == _origin(doc) else recompute(doc)
    mismatches = compare_with_recomputation(doc, rec.document)
    if mismatches:
        raise SpecError(f"result disagrees with its spec: {mismatch_text(mismatches)}")
    claims = _independent_claims(doc, rec.problem)
    return VerifyReport(all(c.holds for c in claims if c.required), claims, rec)


# --------------------------------------------------------------------------- printing
def _mat(X) -> str:
    X = np.asarray(X, dtype=float)
    if X.shape == (1, 1):
        return f"{X[0, 0]:.6g}"
    if np.allclose(X, np.diag(np.diag(X)), rtol=0, atol=1e-12 * max(1.0, float(np.max(np.abs(X))))):
        return "diag(" + ", ".join(f"{v:.4g}" for v in np.diag(X)) + ")"
    return "full, ‖·‖₂ = " + f"{np.linalg.norm(X, 2):.4g}"


def print_result(result: FlexibleResult, console) -> None:
    """Tables: gains, shaped matrices, passivity verdict, compared cases, checks."""
    from rich.table import Table

    from impedance_synth.core.report import print_claims

    d = result.design
    t = Table(title=f"{result.name}: flexible-joint design ({d.source}; {result.robot['link']}, n = {d.n})")
    t.add_column("quantity")
    t.add_column("value", justify="right")
    t.add_column("from")
    rows = [("K_F", d.K_F, "(13)"), ("K_G", d.K_G, "(14)"), ("K_H", d.K_H, "(15)"), ("J_e", d.J_e, "(25)"),
            ("K_e", d.K_e, "(26)"), ("D_e", d.D_e, "(27), D K⁻¹ K_e")]
    for name, X, src in rows:
        t.add_row(name, _mat(X), src)
    console.print(t)
    verdict = "[green]passive[/]" if result.passive else "[red]not passive[/]"
    console.print(f"port τ_e → q̇: {verdict}, passivity margin {result.passivity_margin:.4g} "
                  f"(minimal realization of order {result.admittance['n_states']})")
    if result.target and result.target.get("error") is not None:
        console.print(f"distance to the target admittance: max relative error {result.target['error']:.4g}")
    if result.cases:
        c = Table(title="compared designs")
        for col in ("K_F", "K_G", "J_e", "K_e", "passive", "margin", "target error"):
            c.add_column(col, justify="right")
        for case in result.cases:
            err = case.get("target_error")
            c.add_row(_mat(case["K_F"]), _mat(case["K_G"]), _mat(case["J_e"]), _mat(case["K_e"]),
                      "yes" if case["passive"] else "no", f"{case['passivity_margin']:.4g}",
                      "—" if err is None else f"{err:.4g}")
        console.print(c)
    if result.time_response and "skipped" in result.time_response:
        console.print(f"time response not run: {result.time_response['skipped']}")
    elif result.time_response:
        tr = result.time_response
        s = Table(title=f"time response: {tr['kind']}, {tr['value']:g} step on joint {tr['joint']}")
        for col in ("run", "q final", "q peak", "rms error vs target"):
            s.add_column(col, justify="right")
        for r in tr["runs"]:
            s.add_row(r["label"], f"{r['q_final']:.5g}", f"{r['q_peak']:.5g}",
                      "—" if r.get("rms_error") is None else f"{r['rms_error']:.3g}")
        if tr.get("target"):
            s.add_row(tr["target"]["label"], f"{tr['target']['q_final']:.5g}", f"{tr['target']['q_peak']:.5g}", "")
        console.print(s)
    for note in result.notes:
        console.print(f"note: {note}")
    print_claims(VerifyReport(result.passed, result.claims), console, title="checks")
