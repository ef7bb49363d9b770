"""``method: damping``: damping for prescribed damping ratios (Coleman, Franzese & Borja).

A spec reads::

    name: coleman_panda_C1
    method: damping
    robot: panda                  # or an explicit inertia  M: [[...], ...]  (kg·m²)
    q_star: [1/4, 1/4, 1/4, 1/4, 1/4, 1/4, 1/4]    # rad; expressions allowed
    K: [80, 40, 80, 40, 80, 80, 20]  # N·m/rad: a diagonal, or a full matrix
    #   or  potential: {terms: [...]}  (see below)
    #   or  sigma_K: [...]            (approach: inertia_shaped)
    xi: 1                         # one ratio for every mode, or one per mode
    approach: proposed            # proposed | naive | inertia_shaped
    space: joint                  # joint (default) | task

In task space (Coleman et al. Remark 2) the design coordinates are task
coordinates x = h(q) instead of the joints: Proposition 1 is applied with the
operational-space inertia Λ(q*) = (J M(q*)⁻¹ Jᵀ)⁻¹ = J⁻ᵀ M J⁻¹ (square J) in place
of M, and K (or the potential, or sigma_K) and ξ are those of the m task
coordinates.  The controller is τ = g(q) - J(q)ᵀ(∂V_d/∂x + D J(q) q̇), i.e. the
joint stiffness and damping Jᵀ K J and Jᵀ D J at q*::

    space: task
    robot: planar_2link
    q_star: [0.3, 1.2]
    task:                         # operation-space components, as in method: hinf
      - {type: frame_position, frame: ee, axes: [x, y]}
    K: [[400, 50], [50, 900]]     # N/m, in the task coordinates
    xi: [0.4, 1.7]

With an explicit inertia ``M`` give the task Jacobian ``J`` (m×n) at q* instead
of ``task``.  A redundant task (m < n) leaves n - m joint directions without
stiffness or damping: the joint-space closed loop has the m designed modes and
n - m zero modes.

``potential`` is a sum of terms, each in q̃ = q - q*:

* ``{type: quadratic, K: ...}``: ½ q̃ᵀKq̃ (eq. 7);
* ``{type: log_cosh, alpha: [...], beta: 10}``: Σ α_i ln cosh(β q̃_i);
* ``{type: power, joint: 2, coefficient: 1/4, exponent: 4}``: c q̃_j^p.

Joints are numbered from 1, as in the papers, or named (``panda_joint2``); in
task space the ``joint`` of a power term is a task coordinate, numbered from 1
or named by its label (``ee.x``).  Modes are numbered by decreasing natural
frequency (the order of the singular values in eq. 10); a list ``xi`` gives ξ_i
to mode i in that order.  Every number may be an expression (``sqrt(2)/2``,
``80/4``, ``pi/4``).

The result holds D, the modes the design predicts and the modes of the
linearised closed loop.  With a robot the closed loop is linearised
independently of the design: central differences of the forward dynamics
(Pinocchio's ABA) under τ = g(q) - ∂V_d/∂q - D q̇ at (q*, 0), eq. (2).  It also
holds the other design for comparison (the naive D = 2ξ√K, eq. 19, beside the
proposed one, or the proposed one beside the naive one).

Result JSON: the keys ``method`` ("damping"), ``M``, ``K`` (the Hessian of V_d
at q* actually used), ``D`` (lists of lists, SI units), ``xi`` and ``modes``
are a contract.  ``modes`` lists the closed-loop modes in the design's order,
each with ``zeta``, ``omega_n`` (rad/s), ``kind``, ``eigenvalues`` ([re, im]
pairs, 1/s), ``stable``, and the design's ``predicted_zeta``,
``predicted_omega_n`` and ``xi``.  Also: ``W``, ``sigma_mk``, ``sigma_D``,
``phi`` (eqs 9–12), ``comparison``, ``linearisation`` (the method and A),
``verification`` (``passed``, ``claims``), the validated ``spec`` and
``spec_dir``.  ``space`` is joint or task; in task space ``M``, ``K``, ``D``
are Λ(q*), K_x and D_x, and ``task`` holds the coordinate ``labels``,
``x_star``, ``J``, the joint inertia ``M_q`` and the joint matrices ``K_q`` =
JᵀKJ, ``D_q`` = JᵀDJ the torque law applies, and ``n_zero_modes``.

`verify` recomputes the whole document from its stored spec and compares every
field (but `PROVENANCE`), and re-checks the stored matrices and modes without the
design code (`independent_checks`): see its notes.
"""

from __future__ import annotations

import copy
import json
import math
import re
import time
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import numpy as np
from pydantic import (
    Field,
    field_validator,
    model_validator,
)
from scipy.optimize import linear_sum_assignment

from impedance_synth.core.validate import check_spd
from impedance_synth.core.claims import Claim
from impedance_synth.core.documents import RTOL, Mismatch, compare_documents, mismatch_text
from impedance_synth.design.damping import (
    DampingDesign,
    LogCoshPotential,
    PowerPotential,
    QuadraticPotential,
    SumPotential,
    design_damping,
    inertia_shaped_design,
    naive_design,
    operational_space_inertia,
)
from impedance_synth.design.mapping import cartesian_to_joint
from impedance_synth.design.modal import ModalAnalysis, modal_analysis
from impedance_synth.core.errors import DimensionError, InputError, SingularPoseError, SpecError, UnknownFrameError
from impedance_synth.core.jsonio import plain
from impedance_synth.core.expr import numbers
from impedance_synth.methods.common import matrix_of
from impedance_synth.methods.schema import Component, Num, RobotSpec, StrictModel, read_yaml, validate_spec

__all__ = ["DampingSpec", "DampingResult", "Claim", "VerifyReport", "parse_spec", "load_spec", "build_model",
           "independent_checks", "PROVENANCE",
           "solve", "solve_file", "verify", "print_result", "numbers", "matrix_of", "ZETA_TOL", "LINEARISATION_RTOL",
           "MODES_TOL", "REBUILD_RTOL"]

#: Largest |ζ - ξ| accepted by the check of the proposed and inertia-shaped designs.
ZETA_TOL = 1e-6
#: Largest relative difference between the independently linearised closed loop and the model.
LINEARISATION_RTOL = 1e-5
#: Designed modes whose ω_n agree to this (relative) and whose ξ are equal are checked as one cluster.
CLUSTER_RTOL = 1e-4
#: Step of the central differences of the forward dynamics (rad, rad/s).
FD_STEP = 1e-6
#: Relative rank tolerance of the zero (null-space) modes of a redundant task in a finite-difference A.
FD_RANK_RTOL = 1e-7


MatrixIn = Union[float, str, list[Num], list[list[Num]]]


class QuadraticTerm(StrictModel):
    """½ q̃ᵀ K q̃ (Coleman et al. eq. 7)."""

    type: Literal["quadratic"]
    K: MatrixIn

    @field_validator("K", mode="before")
    @classmethod
    def _num(cls, v):
        return numbers(v, "K")


class LogCoshTerm(StrictModel):
    """Σ α_i ln cosh(β q̃_i) (the saturating spring of case C11)."""

    type: Literal["log_cosh"]
    alpha: Union[Num, list[Num]]
    beta: Num = 10.0

    @field_validator("alpha", "beta", mode="before")
    @classmethod
    def _num(cls, v, info):
        return numbers(v, info.field_name)


class PowerTerm(StrictModel):
    """c q̃_j^p on one joint (the ¼ q̃_2⁴ of case C11)."""

    type: Literal["power"]
    joint: Union[int, str]
    coefficient: Num
    exponent: int = 4

    @field_validator("coefficient", mode="before")
    @classmethod
    def _num(cls, v):
        return numbers(v, "coefficient")


Term = Annotated[Union[QuadraticTerm, LogCoshTerm, PowerTerm], Field(discriminator="type")]


class PotentialSpec(StrictModel):
    """V_d as a sum of terms in q̃ = q - q*."""

    terms: list[Term] = Field(min_length=1)


class DampingSpec(StrictModel):
    """A damping-ratio design task (``method: damping``)."""

    name: str = Field(min_length=1, pattern=r"^[A-Za-z0-9_.\-]+$")
    method: Literal["damping"] = "damping"
    description: str = ""
    robot: RobotSpec | None = None
    q_star: Union[Num, list[Num], None] = None
    M: list[list[Num]] | None = None
    K: MatrixIn | None = None
    potential: PotentialSpec | None = None
    sigma_K: Union[Num, list[Num], None] = None
    xi: Union[Num, list[Num]]
    approach: Literal["proposed", "naive", "inertia_shaped"] = "proposed"
    #: ``joint``: design with M(q*); ``task``: with Λ(q*) = (J M⁻¹ Jᵀ)⁻¹ of ``task`` (or ``J``), Remark 2.
    space: Literal["joint", "task"] = "joint"
    #: Task coordinates x = h(q) (operation-space components, as in ``method: hinf``); with a robot.
    task: list[Component] | None = None
    #: Explicit task Jacobian J(q*), m×n; with an explicit M.
    J: list[list[Num]] | None = None
    #: Time-domain scenario; validated by the simulation layer, not here.
    simulation: dict[str, Any] | None = None

    @field_validator("q_star", "M", "K", "sigma_K", "J", mode="before")
    @classmethod
    def _num(cls, v, info):
        return None if v is None else numbers(v, info.field_name)

    @field_validator("xi", mode="before")
    @classmethod
    def _xi(cls, v):
        x = numbers(v, "xi")
        vals = x if isinstance(x, list) else [x]
        if not vals:
            raise InputError("expected one damping ratio or one per mode")
        if any(not (val > 0) for val in vals):
            raise InputError(f"damping ratios must be positive, got {x}")
        return x

    @model_validator(mode="after")
    def _consistent(self) -> DampingSpec:
        if (self.robot is None) == (self.M is None):
            raise InputError("give either robot (with q_star) or an explicit inertia M, not both or neither")
        if self.robot is not None and self.q_star is None:
            raise InputError("q_star: missing field (the pose at which M(q*) is evaluated, rad)")
        given = [f for f in ("K", "potential", "sigma_K") if getattr(self, f) is not None]
        if len(given) != 1:
            raise InputError("give exactly one of K, potential or sigma_K"
                             + (f" (got {', '.join(given)})" if given else ""))
        if (self.approach == "inertia_shaped") != (self.sigma_K is not None):
            raise InputError("approach: inertia_shaped goes with sigma_K (K = φ⁻¹ Σ_K φ⁻ᵀ), and sigma_K "
                             "with approach: inertia_shaped")
        if self.space == "joint":
            given = [f for f in ("task", "J") if getattr(self, f) is not None]
            if given:
                raise InputError(f"{' and '.join(given)} apply only to space: task")
        elif self.robot is not None:
            if self.task is None or self.J is not None:
                raise InputError("space: task with a robot needs task (the task coordinates, e.g. "
                                 "[{type: frame_position, frame: ..., axes: [x, y, z]}]) and no J")
        elif self.J is None or self.task is not None:
            raise InputError("space: task with an explicit M needs J (the task Jacobian at q*, m×n) and no task")
        return self


def parse_spec(data: Any, source: str = "spec") -> DampingSpec:
    """Validate a ``method: damping`` spec given as a dict."""
    return validate_spec(DampingSpec, data, "damping", source)


def load_spec(path: str | Path) -> tuple[DampingSpec, Path]:
    """Read and validate a YAML spec; return it with its folder."""
    data, base = read_yaml(path)
    return parse_spec(data, source=Path(path).name), base


# --------------------------------------------------------------------------- result
@dataclass
class DampingResult:
    """A damping design with the modes it predicts and the modes of the linearised closed loop."""

    name: str
    approach: str
    robot: str | None
    q_star: list[float] | None
    M: np.ndarray
    K: np.ndarray
    D: np.ndarray
    xi: np.ndarray
    stiffness_source: str
    design: DampingDesign
    closed_loop: ModalAnalysis
    matched: list[int]
    comparison: dict
    linearisation: dict
    claims: list[Claim]
    spec: dict
    timing: dict = field(default_factory=dict)
    space: str = "joint"
    #: Task space only: ``labels``, ``x_star``, ``J``, ``M_q``, ``K_q`` = JᵀK_xJ, ``D_q`` = JᵀD_xJ, ``n_zero_modes``.
    task: dict | None = None
    spec_dir: str | None = None
    method: str = "damping"

    @property
    def passed(self) -> bool:
        """True if every required claim holds."""
        return all(c.holds for c in self.claims if c.required)

    def plot(self, ax=None):
        """Closed-loop eigenvalues against the rays of constant ζ = ξ; see `plots_modal.plot_damping_poles`."""
        from impedance_synth.plotting.modal import plot_damping_poles

        return plot_damping_poles(self, ax=ax)

    def modes(self) -> list[dict]:
        """Closed-loop modes in the design's order, each beside its prediction."""
        out = []
        for i, j in enumerate(self.matched):
            m = self.closed_loop.modes[j].to_dict()
            m["predicted_zeta"] = float(self.design.predicted_zeta[i])
            m["predicted_omega_n"] = float(self.design.predicted_omega_n[i])
            m["xi"] = float(self.xi[i])
            out.append(m)
        return out

    def to_dict(self) -> dict:
        """The JSON document; ``method``, ``M``, ``K``, ``D``, ``xi``, ``modes`` are a contract."""
        d = self.design
        doc = {
            "method": self.method,
            "name": self.name,
            "approach": self.approach,
            "M": self.M,
            "K": self.K,
            "D": self.D,
            "xi": self.xi,
            "modes": self.modes(),
            "predicted_modes": [{"zeta": float(z), "omega_n": float(w)}
                                for z, w in zip(d.predicted_zeta, d.predicted_omega_n)],
            "robot": self.robot,
            "q_star": self.q_star,
            "space": self.space,
            "task": self.task,
            "stiffness_source": self.stiffness_source,
            "W": d.W, "sigma_mk": d.sigma_mk, "sigma_D": d.sigma_D, "phi": d.phi,
            "comparison": self.comparison,
            "linearisation": self.linearisation,
            "verification": {"passed": self.passed, "claims": [c.to_dict() for c in self.claims]},
            "timing": self.timing,
            "spec": self.spec,
            "spec_dir": self.spec_dir,
        }
        return plain(doc)


# --------------------------------------------------------------------------- solve
def _joint_index(joint, n: int, robot, where: str, labels: list[str] | None = None) -> int:
    """0-based index of a joint (or, with ``labels``, of a task coordinate) numbered from 1 or named."""
    what = "joint" if labels is None else "task coordinate"
    if isinstance(joint, bool):
        raise SpecError(f"{where}: {what} must be a 1-based number or a name, got {joint!r}")
    if isinstance(joint, int):
        if not 1 <= joint <= n:
            raise SpecError(f"{where}: {what} number {joint} out of range, expected 1..{n}")
        return joint - 1
    if labels is not None:
        if joint not in labels:
            raise SpecError(f"{where}: unknown task coordinate {joint!r}; coordinates: {', '.join(labels)}")
        return labels.index(joint)
    if robot is None:
        raise SpecError(f"{where}: joint names need a robot; number the joints from 1 instead")
    try:
        return robot.joint_index(joint)
    except UnknownFrameError as e:
        raise SpecError(f"{where}: {e}") from None


def _potential(spec: DampingSpec, n: int, q_star: np.ndarray, robot, labels: list[str] | None = None):
    """V_d of the spec in the design's coordinates: joints (q - q*), or task coordinates (x - x*)."""
    terms = []
    for k, t in enumerate(spec.potential.terms, start=1):
        where = f"potential.terms[{k}]"
        try:
            if t.type == "quadratic":
                terms.append(QuadraticPotential(matrix_of(f"{where}.K", t.K, n), q_star))
            elif t.type == "log_cosh":
                alpha = np.atleast_1d(np.asarray(t.alpha, dtype=float))
                if alpha.size == 1:
                    alpha = np.full(n, alpha[0])
                if alpha.size != n:
                    raise SpecError(f"{where}.alpha: expected one number or {n}, got {alpha.size}")
                terms.append(LogCoshPotential(alpha, float(t.beta), q_star))
            else:
                j = _joint_index(t.joint, n, robot, f"{where}.joint", labels)
                terms.append(PowerPotential(n, j, float(t.coefficient), t.exponent, q_star))
        except SpecError:
            raise
        except ValueError as e:
            raise SpecError(f"{where}: {e}") from None
    return SumPotential(terms)


@dataclass
class _Model:
    """What a spec fixes before any design: the robot, q*, the inertia, the task and the stiffness.

    In joint space the design coordinates are q (``M = M_q``, V_d in q - q*); in
    task space they are x = h(q) (``M = Λ(q*)``, V_d in x - x*, x* = h(q*)).
    """

    space: str
    robot: object | None
    q_star: np.ndarray | None
    M_q: np.ndarray
    J: np.ndarray | None
    task_map: object | None
    labels: list[str]
    M: np.ndarray
    x_star: np.ndarray
    xi: np.ndarray
    potential: object | None
    source: str

    @property
    def n(self) -> int:
        """Size of the design (joints, or task coordinates)."""
        return self.M.shape[0]

    def joint_gradient(self, q) -> np.ndarray:
        """∂V_d(h(q))/∂q = J(q)ᵀ ∂V_d/∂x in task space, ∂V_d/∂q in joint space, N·m."""
        if self.task_map is None:
            return np.real(self.potential.gradient(q))
        return self.task_map.jacobian(q).T @ np.real(self.potential.gradient(self.task_map.value(q)))


def build_model(spec: DampingSpec, base_dir: Path | None = None) -> _Model:
    """M(q*) (or Λ(q*)), the task Jacobian, ξ and V_d of a spec, checked (`SpecError` names the field)."""
    from impedance_synth.opspace import build_map
    from impedance_synth.methods.build import build_robot

    robot = None
    if spec.robot is not None:
        robot = build_robot(spec.robot, base_dir)
        n_q = robot.n
    else:
        n_q = len(spec.M)
    q_star = None
    if spec.q_star is not None:
        qs = np.atleast_1d(np.asarray(spec.q_star, dtype=float))
        if qs.size == 1:
            qs = np.full(n_q, qs[0])
        if qs.size != n_q:
            raise SpecError(f"q_star: expected one value or {n_q} joint values, got {qs.size}")
        q_star = qs
    if robot is not None:
        M_q = robot.mass_matrix(q_star)
    else:
        try:
            M_q = check_spd("M", np.asarray(spec.M, dtype=float))
        except (DimensionError, ValueError) as e:
            raise SpecError(f"M: {e}") from None
    task_map, J = None, None
    if spec.space == "joint":
        M, labels = M_q, (robot.joint_names if robot is not None else [f"q{i + 1}" for i in range(n_q)])
        x_star = q_star if q_star is not None else np.zeros(n_q)
    else:
        if robot is not None:
            try:
                task_map = build_map(robot, [c.model_dump() for c in spec.task])
            except UnknownFrameError as e:
                raise SpecError(f"task: {e}") from None
            except SpecError as e:
                raise SpecError(f"task: {e}") from None
            J, labels = task_map.jacobian(q_star), list(task_map.labels)
            x_star = task_map.value(q_star)
        else:
            J = np.asarray(spec.J, dtype=float)
            if J.ndim != 2 or J.shape[1] != n_q:
                raise SpecError(f"J: expected m×{n_q} (one column per joint of M), got shape {J.shape}")
            labels = [f"x{i + 1}" for i in range(J.shape[0])]
            x_star = np.zeros(J.shape[0])
        if J.shape[0] > n_q:
            raise SpecError(f"task: {J.shape[0]} task coordinates for {n_q} joints; expected at most {n_q}")
        try:
            M = operational_space_inertia(M_q, J)
        except ValueError as e:
            where = "" if q_star is None else " at q* = [" + ", ".join(f"{v:.4g}" for v in q_star) + "] rad"
            raise SingularPoseError(f"task: the task Jacobian is singular{where}: {e}",
                                    q=q_star, condition_number=float(np.linalg.cond(J))) from None
    n = M.shape[0]
    xi = np.atleast_1d(np.asarray(spec.xi, dtype=float))
    if xi.size not in (1, n):
        per = "mode" if spec.space == "joint" else "task mode"
        raise SpecError(f"xi: expected one damping ratio or {n} (one per {per}), got {xi.size}")
    xi = np.full(n, xi[0]) if xi.size == 1 else xi

    names = None if spec.space == "joint" else labels
    if spec.K is not None:
        K_in = matrix_of("K", spec.K, n)
        try:
            K_in = check_spd("K", K_in)
        except ValueError as e:
            raise SpecError(f"K: {e}") from None
        potential, source = QuadraticPotential(K_in, x_star), "K"
    elif spec.potential is not None:
        potential, source = _potential(spec, n, x_star, robot, names), "potential"
    else:
        potential, source = None, "sigma_K"
    return _Model(space=spec.space, robot=robot, q_star=q_star, M_q=M_q, J=J, task_map=task_map,
                  labels=labels, M=M, x_star=x_star, xi=xi, potential=potential, source=source)


def _design(spec: DampingSpec, model: _Model) -> DampingDesign:
    """The design of the spec's approach with the model's M (or Λ) and V_d; sets the model's V_d for sigma_K."""
    try:
        if spec.approach == "inertia_shaped":
            sK = np.atleast_1d(np.asarray(spec.sigma_K, dtype=float))
            if sK.size not in (1, model.n):
                raise SpecError(f"sigma_K: expected one value or {model.n}, got {sK.size}")
            design = inertia_shaped_design(model.M, sK, model.xi)
            model.potential = QuadraticPotential(design.K, model.x_star)
            return design
        g0 = np.real(model.potential.gradient(model.x_star))
        if np.max(np.abs(g0)) > 1e-9:
            raise SpecError(f"potential: its gradient at q* must vanish (Assumption 1), got {g0.tolist()}")
        Kh = model.potential.hessian()
        what = "K" if model.source == "K" else "potential"
        try:
            check_spd("Hessian of V_d at q*", Kh)
        except ValueError as e:
            raise SpecError(f"{what}: {e} (Assumption 2)") from None
        if spec.approach == "proposed":
            return design_damping(model.M, Kh, model.xi)
        return naive_design(model.M, Kh, model.xi)
    except SpecError:
        raise
    except ValueError as e:
        raise SpecError(f"{spec.approach}: {e}") from None


def _linearise_robot(robot, q_star: np.ndarray, gradient, damping, h: float = FD_STEP) -> np.ndarray:
    """A = ∂(q̇, q̈)/∂(q, q̇) at (q*, 0) of the nonlinear closed loop (2), by central differences.

    q̈ = ABA(q, q̇, τ) with τ = g(q) - ∂V_d/∂q - τ_D(q, q̇): the forward dynamics, the
    gravity torque and the potential's gradient only (no Hessian, no M).  ``damping``
    is D (τ_D = D q̇) or a callable τ_D(q, q̇) (J(q)ᵀ D_x J(q) q̇ in task space).
    """
    n = robot.n
    tau_d = damping if callable(damping) else (lambda q, qd: damping @ qd)

    def f(x):
        q, qd = x[:n], x[n:]
        tau = robot.gravity(q) - np.real(gradient(q)) - tau_d(q, qd)
        return np.concatenate([qd, robot.forward_dynamics(q, qd, tau)])

    x0 = np.concatenate([q_star, np.zeros(n)])
    A = np.empty((2 * n, 2 * n))
    for j in range(2 * n):
        e = np.zeros(2 * n)
        e[j] = h
        A[:, j] = (f(x0 + e) - f(x0 - e)) / (2 * h)
    return A


def _match(design: DampingDesign, an: ModalAnalysis, xi: np.ndarray | None = None) -> list[int]:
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


def _cluster_errors(design: DampingDesign, an: ModalAnalysis, matched: list[int]) -> tuple[float, float]:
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


def solve(spec: DampingSpec | dict, base_dir: Path | None = None) -> DampingResult:
    """Design D for the spec and check it on the linearised closed loop.

    Raises
    ------
    SpecError
        A field is wrong (the message names it): sizes, non-SPD M or K, ξ ≤ 0.
    SingularPoseError
        ``space: task`` at a pose where the task Jacobian loses rank.
    """
    t0 = time.perf_counter()
    if isinstance(spec, dict):
        spec = parse_spec(spec)
    model = build_model(spec, base_dir)
    robot, q_star, M, xi, n = model.robot, model.q_star, model.M, model.xi, model.n
    design = _design(spec, model)
    t_design = time.perf_counter()

    # the closed loop in joint space, linearised independently of the design where a robot is given
    M_q, n_q = model.M_q, model.M_q.shape[0]
    if model.space == "task":
        joint = cartesian_to_joint(model.J, design.K, design.D)  # Jᵀ K_x J, Jᵀ D_x J
        K_q, D_q = joint.K_q, joint.C_q
    else:
        K_q, D_q = design.K, design.D
    model_A = np.block([[np.zeros((n_q, n_q)), np.eye(n_q)],
                        [-np.linalg.solve(M_q, K_q), -np.linalg.solve(M_q, D_q)]])
    if robot is not None:
        if model.task_map is None:
            damping = design.D
        else:
            h = model.task_map

            def damping(q, qd):
                Jq = h.jacobian(q)
                return Jq.T @ (design.D @ (Jq @ qd))

        A = _linearise_robot(robot, q_star, model.joint_gradient, damping)
        lin_method = "central differences of the forward dynamics (ABA) of the nonlinear closed loop (2)"
        if model.task_map is not None:
            lin_method += " with τ = g - J(q)ᵀ(∂V_d/∂x + D_x J(q) q̇)"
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
    matched = _match(design, closed, xi)

    # the other design, for comparison
    if spec.approach == "naive":
        other = design_damping(M, design.K, xi)
    else:
        other = naive_design(M, design.K, xi)
    other_modes = modal_analysis(M, design.K, other.D)
    other_match = _match(other, other_modes, xi)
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
        zeta_err, omega_err = _cluster_errors(design, closed, matched)
    else:  # informational: the naive design's claim, mode by mode
        zeta_err = float(np.nanmax([abs(closed.modes[j].zeta - xi[i]) for i, j in enumerate(matched)]))
        omega_err = float(max(abs(closed.modes[j].omega_n - design.predicted_omega_n[i]) / design.predicted_omega_n[i]
                              for i, j in enumerate(matched)))
    lam_D = np.linalg.eigvalsh(design.D)
    nonzero = [m for m in closed.modes if m.kind != "zero"]
    max_re = float(max(np.max(m.eigenvalues.real) for m in nonzero)) if nonzero else -np.inf
    where = "" if model.space == "joint" else " (task modes in the joint-space closed loop)"
    claims = [
        Claim("linearisation", lin_err <= LINEARISATION_RTOL,
              f"{lin_method}: max |A - A_model| / max |A_model| = {lin_err:.2e} (≤ {LINEARISATION_RTOL:g})"),
        Claim("damping ratios" if exact else "damping ratios (not claimed: the naive design assumes M = I)",
              zeta_err <= ZETA_TOL,
              f"closed-loop ζ vs prescribed ξ{where}: max |ζ - ξ| = {zeta_err:.2e} (≤ {ZETA_TOL:g}; modes with "
              "equal ω_n and ξ compared as a cluster)", required=exact),
        Claim("natural frequencies" if exact else "natural frequencies (not claimed: the naive design assumes M = I)",
              omega_err <= ZETA_TOL,
              f"closed-loop ω_n vs predicted: max relative error {omega_err:.2e} (≤ {ZETA_TOL:g})",
              required=exact),
        Claim("D symmetric positive definite", bool(lam_D[0] > 0 and np.allclose(design.D, design.D.T)),
              f"smallest eigenvalue of D {lam_D[0]:.6g} " + ("N·m·s/rad" if model.space == "joint" else "(SI)")),
        # 4 digits: a critically damped mode is a double root, whose two roots split by √ of A's round-off
        Claim("stable", max_re < 0.0, f"largest real part of the closed-loop eigenvalues {max_re:.4g} 1/s"
              + (f" ({closed.n_zero} zero mode(s) of the redundancy left out)" if closed.n_zero else "")),
    ]
    if model.space == "task":
        claims.append(Claim("zero modes = redundancy", closed.n_zero == n_q - n,
                            f"{closed.n_zero} zero mode(s) in the joint-space closed loop; n - m = {n_q} - {n}"))
    task = None
    if model.space == "task":
        task = {"labels": model.labels, "x_star": model.x_star, "J": model.J, "M_q": M_q, "K_q": K_q, "D_q": D_q,
                "n_zero_modes": closed.n_zero}
    t1 = time.perf_counter()
    return DampingResult(
        name=spec.name, approach=spec.approach, robot=None if robot is None else robot.name,
        q_star=None if q_star is None else q_star.tolist(), M=M, K=design.K, D=design.D, xi=xi,
        stiffness_source=model.source, design=design, closed_loop=closed, matched=matched,
        comparison=comparison,
        linearisation={"method": lin_method, "relative_error": lin_err, "A": A},
        claims=claims, spec=spec.model_dump(mode="json"),
        timing={"total_s": t1 - t0, "design_s": t_design - t0},
        space=model.space, task=task, spec_dir=None if base_dir is None else str(base_dir),
    )


def solve_file(path: str | Path, **options) -> DampingResult:
    """`solve` for a YAML spec file (``options`` such as ``solver`` do not apply and are ignored)."""
    spec, base_dir = load_spec(path)
    return solve(spec, base_dir)


# --------------------------------------------------------------------------- verify
#: Stored modes vs the eigenvalues of A recomputed from the stored matrices: |Δζ| and |Δω_n| / ω_n.
MODES_TOL = 1e-6
#: Stored matrices vs the same matrices rebuilt from the stored spec, relative to the largest entry.
REBUILD_RTOL = 1e-9
#: Stored modes with equal ξ whose ζ (absolute) and ω_n (relative) differ by less are checked as one
#: cluster (a repeated designed mode is a defective multiple root of A, see `_cluster_errors`).
GROUP_TOL = 1e-3
#: Eigenvalues of the joint-space loop vs those of the task-space loop, relative to max |λ|.
TASK_EIG_RTOL = 1e-6


@dataclass
class VerifyReport:
    """The re-check of a result document: ``claims``, and ``passed`` if every required claim holds."""

    claims: list[Claim]

    @property
    def passed(self) -> bool:
        return all(c.holds for c in self.claims if c.required)


def no_options(options: dict, method: str) -> None:
    """`SpecError` if a ``verify`` option (e.g. ``gamma`` of ``method: hinf``) is given for ``method``."""
    given = sorted(k for k, v in options.items() if v is not None)
    if given:
        raise SpecError(f"verify: option {', '.join(given)} does not apply to method {method!r}")


def doc_array(doc: dict, key: str, shape: tuple, *, where: str = "result") -> np.ndarray:
    """``doc[key]`` as a finite float array of ``shape`` (None in ``shape``: any size); `SpecError` otherwise."""
    if not isinstance(doc, dict) or doc.get(key) is None:
        raise SpecError(f"{where}: missing field {key!r}")
    try:
        a = np.asarray(doc[key], dtype=float)
    except (TypeError, ValueError):
        raise SpecError(f"{where}: {key} must be " + ("a list of numbers" if len(shape) == 1 else
                                                     "a matrix of numbers (list of lists)")) from None
    if a.ndim != len(shape) or any(s is not None and s != t for s, t in zip(shape, a.shape)):
        want = "×".join("m" if s is None else str(s) for s in shape)
        raise SpecError(f"{where}: {key}: expected shape {want}, got {'×'.join(map(str, a.shape)) or 'a number'}")
    if not np.all(np.isfinite(a)):
        raise SpecError(f"{where}: {key} must hold finite numbers")
    return a


def rel_diff(a: np.ndarray, b: np.ndarray) -> float:
    """max |a - b| / max(1, max |b|) (inf for different shapes)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape:
        return float("inf")
    return float(np.max(np.abs(a - b), initial=0.0) / max(1.0, float(np.max(np.abs(b), initial=0.0))))


# --------------------------------------------------------------------------- the recomputation
#: Fields of a result that are not claims and are not compared with the recomputation.
#: ``timing``: the wall-clock times of the run that wrote the file; no recomputation repeats them.
#: ``spec_dir``: an input beside ``spec``, not a claim: the folder the spec's relative paths (a
#: ``urdf``) resolve from.  verify rebuilds from it: where it matters, a wrong folder changes or
#: breaks the rebuild and is caught; where it does not (a named robot), no number depends on it.
PROVENANCE = ("timing", "spec_dir")
#: Entries of a stored matrix are compared with an absolute tolerance of this times the matrix's
#: largest |entry| (beside `RTOL`): an entry that is zero up to round-off (K_q[5][7] ≈ 1e-14 beside
#: entries of 10⁴) carries the round-off of the largest entries, not of its own size.
MATRIX_ATOL_REL = 1e-12
#: The linearised A is by central differences (step `FD_STEP`): its round-off is ε·|f| / h ≈ 1e-10
#: of its largest entry, so its entries (and ``relative_error``) get this absolute tolerance.
FD_ATOL_REL = 1e-8
#: A critically damped mode (ξ = 1) or one of a cluster of equal modes is a multiple root of A: its
#: roots split by about the square root of A's error (≈ 1e-5 of ω_n for A by central differences).
#: Its eigenvalues (and, in a cluster, its ζ and ω_n) get this absolute tolerance, times ω_n for
#: eigenvalues and ω_n.  The ζ and ω_n of a critically damped mode alone come from the sum and the
#: product of its two roots, which are as accurate as A: they keep `RTOL`.
ROOT_ATOL_REL = 1e-4
#: |ζ - 1| below which a mode's roots count as a double root (for `ROOT_ATOL_REL`).
CRITICAL_BAND = 1e-3
#: Absolute tolerance of a stored |ζ - ξ| (``comparison.max_zeta_error``): ζ of the proposed design
#: meets ξ to round-off, and a relative tolerance of a number at round-off level means nothing.
ZETA_ATOL = 1e-9
#: |ζ - 1| below which a mode may be called underdamped or overdamped (both are right).
KIND_TOL = 1e-6
#: Recomputed documents kept, by spec: repeated checks of results of one spec solve it once.
RECOMPUTED_CACHE_SIZE = 8

_OSCILLATORY = ("underdamped", "overdamped")
_recomputed: OrderedDict[str, dict] = OrderedDict()


def recomputed_document(doc: dict, method: str, parse, solve_spec) -> dict:
    """The document a fresh solve of the stored ``spec`` (with ``spec_dir``) writes, in JSON form.

    Parameters
    ----------
    doc : dict
        A result document with a ``spec``.
    method : str
        Its method (part of the cache key).
    parse, solve_spec : callable
        The method's ``parse_spec(data, source)`` and ``solve(spec, base_dir)``.

    Returns
    -------
    dict
        ``solve(...).to_dict()`` after a JSON round trip.  Kept for the last
        `RECOMPUTED_CACHE_SIZE` specs (not for a ``urdf`` robot, whose file may change);
        the caller must not modify it.

    Raises
    ------
    SpecError
        The stored spec is not valid or cannot be solved (the message names the field).
    """
    base = doc.get("spec_dir")
    if base is not None and not isinstance(base, str):
        raise SpecError(f"result: spec_dir must be a folder (a string) or null, got {base!r}")
    spec = parse(doc["spec"], source="result spec")
    robot = getattr(spec, "robot", None)
    cacheable = robot is None or robot.name != "urdf"
    key = json.dumps([method, doc["spec"], base], sort_keys=True, default=str)
    if cacheable and key in _recomputed:
        _recomputed.move_to_end(key)
        return _recomputed[key]
    try:
        result = solve_spec(spec, None if base is None else Path(base))
    except SpecError as e:
        raise SpecError(f"result spec: {e}") from None
    rec = json.loads(json.dumps(result.to_dict()))
    if cacheable:
        _recomputed[key] = rec
        while len(_recomputed) > RECOMPUTED_CACHE_SIZE:
            _recomputed.popitem(last=False)
    return rec


def matrix_tolerances(doc: dict, paths) -> dict[str, tuple[float, float]]:
    """(`RTOL`, `MATRIX_ATOL_REL` · max |X|) for each array field ``paths`` (dotted) of ``doc``."""
    out = {}
    for path in paths:
        node = doc
        for key in path.split("."):
            node = node.get(key) if isinstance(node, dict) else None
        try:
            a = np.asarray(node, dtype=float)
        except (TypeError, ValueError):
            continue
        if a.size and np.all(np.isfinite(a)):
            out[path] = (RTOL, MATRIX_ATOL_REL * float(np.max(np.abs(a))))
    return out


def settle_kind(stored: Any, recomputed: Any, zeta=None) -> None:
    """Where the recomputed ζ is within `KIND_TOL` of 1, take its kind into ``stored`` (a copy).

    ``stored`` and ``recomputed`` are modes (dicts with ``kind`` and ``zeta``), or with ``zeta``
    given, lists of kinds beside the recomputed ζ.  A critically damped mode is underdamped or
    overdamped by round-off: either name is right, every number of it is still compared.
    """
    if zeta is not None:
        if isinstance(stored, list) and isinstance(recomputed, list) and len(stored) == len(recomputed):
            for k, (a, b, z) in enumerate(zip(stored, recomputed, zeta)):
                if a in _OSCILLATORY and b in _OSCILLATORY and _is_num(z) and abs(z - 1.0) <= KIND_TOL:
                    stored[k] = b
        return
    if isinstance(stored, dict) and isinstance(recomputed, dict):
        z = recomputed.get("zeta")
        if stored.get("kind") in _OSCILLATORY and recomputed.get("kind") in _OSCILLATORY and _is_num(z) \
                and abs(z - 1.0) <= KIND_TOL:
            stored["kind"] = recomputed["kind"]


def _is_num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def mode_tolerances(path: str, mode: dict, clustered: bool = False) -> dict[str, tuple[float, float]]:
    """Tolerances of one recomputed mode at ``path`` (normalised, e.g. ``modes[]``), see `ROOT_ATOL_REL`."""
    w = mode.get("omega_n") if isinstance(mode, dict) else None
    z = mode.get("zeta") if isinstance(mode, dict) else None
    if not _is_num(w):
        return {}
    double = clustered or (_is_num(z) and abs(z - 1.0) <= CRITICAL_BAND)
    lam = np.asarray(mode.get("eigenvalues") or [[0.0, 0.0]], dtype=float)
    out = {f"{path}.eigenvalues": (RTOL, (ROOT_ATOL_REL * w) if double
                                   else MATRIX_ATOL_REL * float(np.max(np.abs(lam))))}
    if clustered:
        out[f"{path}.zeta"] = (RTOL, ROOT_ATOL_REL)
        out[f"{path}.omega_n"] = (RTOL, ROOT_ATOL_REL * w)
    return out


def compare_modes(stored: Any, recomputed: list, path: str, clustered=()) -> list[Mismatch]:
    """A stored list of modes against the recomputed one, each mode with its own `mode_tolerances`."""
    if not isinstance(stored, list) or len(stored) != len(recomputed):
        return compare_documents(stored, recomputed, path=path)
    out = []
    for i, (a, b) in enumerate(zip(stored, recomputed)):
        a = copy.deepcopy(a)
        settle_kind(a, b)
        tol = mode_tolerances(_norm(path) + "[]", b, i in clustered)
        out += compare_documents(a, b, path=f"{path}[{i + 1}]", tolerances=tol)
    return out


def _norm(path: str) -> str:
    return re.sub(r"\[\d+\]", "[]", path)


def in_document_order(mismatches: list[Mismatch], doc: dict) -> list[Mismatch]:
    """``mismatches`` sorted by the position of their top-level field in ``doc`` (stable within one)."""
    order = {k: i for i, k in enumerate(doc)}
    return sorted(mismatches, key=lambda m: order.get(re.split(r"[.\[]", m.path, maxsplit=1)[0], len(order)))


def disagreement_error(mismatches: list[Mismatch], report: VerifyReport) -> SpecError:
    """The `SpecError` for a document that differs from its recomputation (fields named)."""
    failing = [c.name for c in report.claims if c.required and not c.holds]
    return SpecError("result disagrees with its spec: " + mismatch_text(mismatches)
                     + (f" (independent checks that fail as well: {', '.join(failing)})" if failing else ""))


def design_checks_claim(recomputed: dict) -> Claim:
    """The design's own checks, rerun by the recomputation: a claim of the report."""
    ver = recomputed.get("verification") or {}
    claims = ver.get("claims") or []
    failing = [c["name"] for c in claims if c.get("required", True) and not c.get("holds")]
    return Claim("the design's own checks, rerun from the spec", bool(ver.get("passed")) and not failing,
                 f"{len(claims)} checks of the solve recomputed ({', '.join(c['name'] for c in claims)}): "
                 + (f"failing: {', '.join(failing)}" if failing else "every required one holds")
                 + "; every stored field agrees with the recomputed document")


def only_checked_fields(doc: dict, allowed: dict, where: str = "") -> list[str]:
    """Fields of ``doc`` outside ``allowed`` (a tree of names; None: a leaf, a dict: its fields,
    applied to each entry of a list), as paths."""
    extra = []
    for key, value in doc.items():
        path = f"{where}.{key}" if where else key
        if key not in allowed:
            extra.append(path)
            continue
        sub = allowed[key]
        if sub is None:
            continue
        items = value if isinstance(value, list) else [value]
        for i, item in enumerate(items):
            if isinstance(item, dict):
                extra += only_checked_fields(item, sub, f"{path}[{i + 1}]" if isinstance(value, list) else path)
    return extra


def reject_unchecked(doc: dict, allowed: dict) -> None:
    """`SpecError` if a document without ``spec`` holds a field that no independent claim checks."""
    extra = only_checked_fields({k: v for k, v in doc.items() if not (k in ("spec", "spec_dir") and v is None)},
                                allowed)
    if extra:
        shown = ", ".join(extra[:6]) + (f" and {len(extra) - 6} more" if len(extra) > 6 else "")
        raise SpecError(f"result: no spec, and {shown} cannot be checked without one: verify needs the spec the "
                        f"result was made from (a hand-written result may hold only {', '.join(allowed)})")


def _spd_detail(name: str, X: np.ndarray) -> tuple[bool, str]:
    asym = rel_diff(X, X.T)
    lam = np.linalg.eigvalsh(0.5 * (X + X.T))
    ok = asym <= 1e-12 and lam[0] > 0
    return bool(ok), f"{name}: max |{name} - {name}ᵀ| / max |{name}| = {asym:.2e}, smallest eigenvalue {lam[0]:.6g}"


def _first_order(M: np.ndarray, K: np.ndarray, D: np.ndarray) -> np.ndarray:
    n = M.shape[0]
    return np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, D)]])


def _modes_vs_eigenvalues(lam: np.ndarray, zeta: np.ndarray, omega: np.ndarray, xi: np.ndarray):
    """Stored (ζ_i, ω_n,i) against the eigenvalues ``lam`` of A: (modes error, |ζ - ξ| error).

    Each stored mode stands for the roots ω(-ζ ± √(ζ² - 1)) of λ² + 2ζωλ + ω²; the
    eigenvalues of A are assigned to these roots one to one (Hungarian), and each
    cluster of modes (equal ξ, ζ and ω_n within `GROUP_TOL`; usually one mode) is
    compared through the sum and the product of its assigned eigenvalues, which are
    as accurate as A even where a multiple root splits: ω̄ = |Π λ|^(1/2k),
    ζ̄ = -Σ Re λ / (2k ω̄).
    """
    n = zeta.size
    expected = np.empty(2 * n, dtype=complex)
    for i in range(n):
        d = np.sqrt(complex(zeta[i] ** 2 - 1.0))
        expected[2 * i], expected[2 * i + 1] = omega[i] * (-zeta[i] + d), omega[i] * (-zeta[i] - d)
    cost = np.abs(expected[:, None] - lam[None, :])
    r, c = linear_sum_assignment(cost)
    assigned = np.empty(2 * n, dtype=complex)
    assigned[r] = lam[c]
    modes_err = xi_err = 0.0
    left = list(range(n))
    while left:
        i = left[0]
        group = [j for j in left if xi[j] == xi[i] and abs(zeta[j] - zeta[i]) <= GROUP_TOL
                 and abs(omega[j] - omega[i]) <= GROUP_TOL * omega[i]]
        left = [j for j in left if j not in group]
        k = len(group)
        roots = np.concatenate([assigned[2 * j:2 * j + 2] for j in group])
        if np.any(roots == 0):
            return float("inf"), float("inf")
        w_a = float(np.exp(np.sum(np.log(np.abs(roots))) / (2 * k)))
        z_a = float(-np.sum(roots.real) / (2 * k * w_a))
        w_s = float(np.exp(np.mean(np.log(omega[group]))))
        z_s = float(np.sum(zeta[group] * omega[group]) / (k * w_s))
        modes_err = max(modes_err, abs(z_a - z_s), abs(w_a - w_s) / w_s)
        xi_err = max(xi_err, abs(z_a - xi[i]))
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


#: The fields a ``method: damping`` document without a spec may hold: each is checked by a claim
#: of `independent_checks` (``name`` is a label; ``approach`` and ``space`` say which claims apply).
SPECLESS_FIELDS = {"method": None, "name": None, "approach": None, "space": None, "M": None, "K": None,
                   "D": None, "xi": None, "modes": {"zeta": None, "omega_n": None},
                   "task": {"J": None, "M_q": None, "K_q": None, "D_q": None}}
#: Array fields of a damping document compared with `MATRIX_ATOL_REL` (see `matrix_tolerances`).
_DAMPING_ARRAYS = ("M", "K", "D", "W", "phi", "sigma_mk", "sigma_D", "comparison.D", "task.J", "task.M_q",
                   "task.K_q", "task.D_q", "task.x_star")


def verify(doc: dict, **options) -> VerifyReport:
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
    VerifyReport
        The independent claims, and with a spec the rerun design checks; ``passed``
        if every required claim holds (exit 1 otherwise).

    Raises
    ------
    SpecError
        The document is malformed (a missing field, a matrix of the wrong shape), holds
        a field that verify does not check, or differs from its recomputation (the
        message names the fields, stored and recomputed values).
    """
    no_options(options, "damping")
    if not isinstance(doc, dict) or doc.get("method") != "damping":
        raise SpecError("result: method must be 'damping'")
    if doc.get("spec") is None:
        reject_unchecked(doc, SPECLESS_FIELDS)
        return independent_checks(doc)
    report = independent_checks(doc)
    rec = recomputed_document(doc, "damping", parse_spec, solve)
    mismatches = _damping_mismatches(doc, rec)
    if mismatches:
        raise disagreement_error(mismatches, report)
    report.claims.append(design_checks_claim(rec))
    return report


def _damping_mismatches(doc: dict, rec: dict) -> list[Mismatch]:
    """Fields of ``doc`` that differ from the recomputed ``rec`` (tolerances: see `verify`)."""
    tol = matrix_tolerances(rec, _DAMPING_ARRAYS)
    lin = rec.get("linearisation") or {}
    if lin.get("A"):
        tol["linearisation.A"] = (RTOL, FD_ATOL_REL * float(np.max(np.abs(np.asarray(lin["A"], dtype=float)))))
    tol["linearisation.relative_error"] = (RTOL, FD_ATOL_REL)
    tol["comparison.max_zeta_error"] = (RTOL, ZETA_ATOL)
    stored = copy.deepcopy(doc)
    cs, cr = stored.get("comparison"), rec.get("comparison") or {}
    if isinstance(cs, dict) and isinstance(cs.get("modes"), list):
        for a, b in zip(cs["modes"], cr.get("modes") or []):
            settle_kind(a, b)
    out = compare_documents(stored, rec, skip=set(PROVENANCE) | {"modes"}, tolerances=tol)
    modes = rec["modes"]
    clustered = {i for i, a in enumerate(modes) for j, b in enumerate(modes) if i != j and a["xi"] == b["xi"]
                 and abs(a["predicted_omega_n"] - b["predicted_omega_n"]) <= CLUSTER_RTOL * a["predicted_omega_n"]}
    return in_document_order(compare_modes(doc.get("modes"), modes, "modes", clustered) + out, rec)


def independent_checks(doc: dict) -> VerifyReport:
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
    if not isinstance(doc, dict) or doc.get("method") != "damping":
        raise SpecError("result: method must be 'damping'")
    M = doc_array(doc, "M", (None, None))
    n = M.shape[0]
    if M.shape != (n, n):
        raise SpecError(f"result: M: expected a square matrix, got {M.shape[0]}×{M.shape[1]}")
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
    ok_m, det_m = _spd_detail("M", M)
    ok_k, det_k = _spd_detail("K", K)
    claims.append(Claim("M and K symmetric positive definite", ok_m and ok_k, f"{det_m}; {det_k}"))
    ok_d, det_d = _spd_detail("D", D)
    claims.append(Claim("D symmetric positive definite", ok_d, det_d))
    exact = approach != "naive"
    if ok_m:
        lam = np.linalg.eigvals(_first_order(M, K, D))
        if np.all(np.isfinite(zeta)) and np.all(omega > 0):
            modes_err, xi_err = _modes_vs_eigenvalues(lam, zeta, omega, xi)
            bad = ""
        else:
            modes_err = xi_err = float("inf")
            bad = "; a stored mode has no damping ratio or a non-positive ω_n"
        claims.append(Claim("stored modes are the modes of (M, K, D)", modes_err <= MODES_TOL,
                            f"eigenvalues of A = [[0, I], [-M⁻¹K, -M⁻¹D]] (numpy) vs the roots of the stored "
                            f"(ζ, ω_n): max error {modes_err:.2e} (≤ {MODES_TOL:g}){bad}"))
        claims.append(Claim("damping ratios" if exact else "damping ratios (not claimed: the naive design assumes M = I)",
                            xi_err <= ZETA_TOL,
                            f"ζ of the eigenvalues of A vs the stored ξ, mode by mode (clusters of equal modes by "
                            f"their sum and product): max |ζ - ξ| = {xi_err:.2e} (≤ {ZETA_TOL:g})", required=exact))
        max_re = float(np.max(lam.real))
        claims.append(Claim("stable", max_re < 0.0, f"largest real part of the eigenvalues of A {max_re:.6g} 1/s"))
    if space == "task":
        claims += _verify_task(doc, M, K, D)
    if spec is not None:
        claims += _verify_against_spec(doc, spec, M, K, xi)
    return VerifyReport(claims)


def _verify_task(doc: dict, M: np.ndarray, K: np.ndarray, D: np.ndarray) -> list[Claim]:
    """Task space: Λ from the stored J and M_q, the joint matrices, the joint loop's eigenvalues."""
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
    ok_mq, det = _spd_detail("M_q", M_q)
    if not ok_mq:
        return [Claim("M_q symmetric positive definite", False, det)]
    G = J @ np.linalg.solve(M_q, J.T)
    try:
        Lam = np.linalg.inv(G)
        err = rel_diff(M, Lam)
    except np.linalg.LinAlgError:
        err = float("inf")
    claims.append(Claim("Λ = (J M_q⁻¹ Jᵀ)⁻¹", err <= REBUILD_RTOL,
                        f"stored M vs the inertia of the task seen through J: relative difference {err:.2e}"))
    err = max(rel_diff(K_q, J.T @ K @ J), rel_diff(D_q, J.T @ D @ J))
    claims.append(Claim("joint matrices Jᵀ K J, Jᵀ D J", err <= REBUILD_RTOL,
                        f"stored K_q, D_q vs Jᵀ K J, Jᵀ D J: relative difference {err:.2e}"))
    lam_x = np.linalg.eigvals(_first_order(M, K, D)) if _spd_detail("M", M)[0] else None
    if lam_x is not None:
        A_q = _first_order(M_q, K_q, D_q)
        lam_q = np.linalg.eigvals(A_q)
        cost = np.abs(lam_x[:, None] - lam_q[None, :])
        r, c = linear_sum_assignment(cost)
        scale = max(1.0, float(np.max(np.abs(lam_x))))
        err = float(np.max(cost[r, c])) / scale
        rest = np.delete(lam_q, c)
        zero_tol = 10 * math.sqrt(np.finfo(float).eps * np.linalg.norm(A_q, 2))
        worst_zero = float(np.max(np.abs(rest), initial=0.0))
        claims.append(Claim("joint-space loop has the task modes", err <= TASK_EIG_RTOL and worst_zero <= zero_tol,
                            f"eigenvalues of [[0, I], [-M_q⁻¹K_q, -M_q⁻¹D_q]] vs the task-space ones: max relative "
                            f"difference {err:.2e} (≤ {TASK_EIG_RTOL:g}); the other {rest.size} (the redundancy, "
                            f"n - m = {n_q - m} zero modes) within {worst_zero:.2e} of 0 (≤ {zero_tol:.2e})"))
    return claims


def _verify_against_spec(doc: dict, spec: DampingSpec, M: np.ndarray, K: np.ndarray, xi: np.ndarray) -> list[Claim]:
    """Rebuild M(q*) (or Λ(q*)), J, K and ξ from the stored spec and compare with the stored ones."""
    base = doc.get("spec_dir")
    model = build_model(spec, Path(base) if base else None)
    K_spec = _design(spec, model).K
    where = f"{model.robot.name} at q*" if model.robot is not None else "the spec's M"
    what = "M(q*)" if model.space == "joint" else "Λ(q*)"
    claims = [
        Claim(f"M is {what} of the spec", rel_diff(M, model.M) <= REBUILD_RTOL,
              f"stored M vs {what} rebuilt from {where}: relative difference {rel_diff(M, model.M):.2e}"),
        Claim("K is the spec's stiffness", rel_diff(K, K_spec) <= REBUILD_RTOL,
              f"stored K vs the {model.source} of the spec"
              + (" (the Hessian of V_d at q*)" if model.source == "potential" else "")
              + f": relative difference {rel_diff(K, K_spec):.2e}"),
        Claim("ξ is the spec's", rel_diff(xi, model.xi) == 0.0, f"stored ξ {xi.tolist()}, spec {model.xi.tolist()}"),
    ]
    if model.space == "task":
        task = doc.get("task") or {}
        J = doc_array(task, "J", (model.n, None), where="result task")
        M_q = doc_array(task, "M_q", (J.shape[1], J.shape[1]), where="result task")
        err = max(rel_diff(J, model.J), rel_diff(M_q, model.M_q))
        claims.append(Claim("J and M_q of the spec", err <= REBUILD_RTOL,
                            f"stored J, M_q vs J(q*), M(q*) rebuilt from {where}: relative difference {err:.2e}"))
    return claims


# --------------------------------------------------------------------------- output
def _f(x, digits: int = 5) -> str:
    return "—" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{digits}g}"


def print_result(result: DampingResult, console) -> None:
    """Tables: modes predicted vs closed loop, the comparison design, the checks."""
    from rich.table import Table

    from impedance_synth.core.report import print_claims

    where = f"{result.robot} at q* = [" + ", ".join(f"{v:.4g}" for v in result.q_star) + "] rad" \
        if result.robot else "explicit M"
    if result.space == "task":
        where += "; task space " + ", ".join(result.task["labels"]) + ", M = Λ(q*)"
    t = Table(title=f"{result.name}: damping design ({result.approach}; {where})")
    for col in ("mode", "ξ prescribed", "ζ closed loop", "ω_n predicted (rad/s)", "ω_n closed loop (rad/s)", "kind"):
        t.add_column(col, justify="right" if col != "kind" else "left")
    for i, m in enumerate(result.modes()):
        t.add_row(str(i + 1), _f(m["xi"], 4), _f(m["zeta"], 6), _f(m["predicted_omega_n"], 6),
                  _f(m["omega_n"], 6), m["kind"])
    console.print(t)
    c = result.comparison
    ct = Table(title=f"for comparison: the {c['approach']} design with the same M, K and ξ")
    for col in ("mode", "ξ", "ζ closed loop", "ω_n (rad/s)", "kind"):
        ct.add_column(col, justify="right" if col != "kind" else "left")
    for i, m in enumerate(c["modes"]):
        ct.add_row(str(i + 1), _f(m["xi"], 4), _f(m["zeta"], 6), _f(m["omega_n"], 6), m["kind"])
    console.print(ct)
    console.print(f"max |ζ - ξ|: {result.approach} {max(abs(m['zeta'] - m['xi']) for m in result.modes()):.3g}, "
                  f"{c['approach']} {c['max_zeta_error']:.3g}")
    D = np.asarray(result.D)
    unit = "N·m·s/rad" if result.space == "joint" else "(N·s/m, N·m·s/rad by coordinate)"
    console.print(f"D: {D.shape[0]}×{D.shape[1]}, eigenvalues "
                  + ", ".join(f"{v:.4g}" for v in np.linalg.eigvalsh(D)) + f" {unit}")
    if result.space == "task":
        console.print(f"joint torque -Jᵀ D J q̇: D_q = Jᵀ D J is {result.task['D_q'].shape[0]}×"
                      f"{result.task['D_q'].shape[1]}; {result.task['n_zero_modes']} zero mode(s) of the redundancy")

    class _Report:
        claims = result.claims

    print_claims(_Report, console, title="independent checks")
    verdict = "[green]every claim holds[/]" if result.passed else "[red]a claim fails[/]"
    console.print(f"verification: {verdict}; time {result.timing.get('total_s', float('nan')):.3f} s")
