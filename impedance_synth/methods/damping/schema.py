"""The ``method: damping`` spec (Coleman, Franzese & Borja), as pydantic models.

See `impedance_synth.methods.damping` for the fields; every number may be an expression.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal, Union

from pydantic import Field, field_validator, model_validator

from impedance_synth.core.errors import InputError
from impedance_synth.core.expr import numbers
from impedance_synth.methods.common import MatrixIn, number_fields
from impedance_synth.methods.schema import Component, Num, RobotSpec, StrictModel, read_yaml, validate_spec

__all__ = ["QuadraticTerm", "LogCoshTerm", "PowerTerm", "PotentialSpec", "TaskNullspaceSpec", "DampingSpec",
           "parse_spec", "load_spec"]


class QuadraticTerm(StrictModel):
    """½ q̃ᵀ K q̃ (Coleman et al. eq. 7)."""

    #: ½ q̃ᵀ K q̃.
    type: Literal["quadratic"]
    #: Stiffness, N·m/rad: a number (× I), a diagonal or a full matrix.
    K: MatrixIn

    _num = number_fields("K")


class LogCoshTerm(StrictModel):
    """Σ α_i ln cosh(β q̃_i) (the saturating spring of case C11)."""

    #: Σ α_i ln cosh(β q̃_i).
    type: Literal["log_cosh"]
    #: α_i, N·m (one number or one per joint).
    alpha: Union[Num, list[Num]]
    #: β, 1/rad.
    beta: Num = 10.0

    _num = number_fields("alpha", "beta")


class PowerTerm(StrictModel):
    """c q̃_j^p on one joint (the ¼ q̃_2⁴ of case C11)."""

    #: c q̃_j^p.
    type: Literal["power"]
    #: The joint j, numbered from 1, or its name.
    joint: Union[int, str]
    #: c, N·m/rad^p.
    coefficient: Num
    #: p (an even integer keeps V_d convex).
    exponent: int = 4

    _num = number_fields("coefficient")


Term = Annotated[Union[QuadraticTerm, LogCoshTerm, PowerTerm], Field(discriminator="type")]


class PotentialSpec(StrictModel):
    """V_d as a sum of terms in q̃ = q - q*."""

    #: The terms, summed; the design uses V_d's exact Hessian at q*.
    terms: list[Term] = Field(min_length=1)


class TaskNullspaceSpec(StrictModel):
    """Stiffness and damping of a redundant arm's self-motion in a task-space design (``space: task``).

    K_q and D_q gain NᵀK_n N and NᵀD_n N, N = I − J̄J with the dynamically consistent
    J̄ = M⁻¹Jᵀ(JM⁻¹Jᵀ)⁻¹; the posture is q*.  Give ``damping`` (D_n) or ``xi``: with ``xi``,
    D_n is designed by Proposition 1 on the self-motion (inertia ZᵀMZ, stiffness ZᵀK_nZ, Z
    the null space of J(q*)), so that every null-space mode has the damping ratio ξ, as the
    task modes have theirs (`impedance_synth.design.damping.design_nullspace_damping`).
    """

    #: K_n, N·m/rad: one number (× I), a diagonal (n numbers) or an n×n matrix.
    stiffness: MatrixIn
    #: D_n, N·m·s/rad (instead of xi): one number (× I), a diagonal or an n×n matrix.
    damping: MatrixIn | None = None
    #: Damping ratio of the null-space modes (instead of damping): one, or one per mode (by decreasing ω_n).
    xi: Union[Num, list[Num], None] = None

    _num = number_fields("stiffness", "damping", "xi", optional=True)

    @model_validator(mode="after")
    def _one(self) -> TaskNullspaceSpec:
        if (self.damping is None) == (self.xi is None):
            raise InputError("give exactly one of damping (D_n, N·m·s/rad) or xi (the null-space modes' damping ratio)")
        if self.xi is not None:
            vals = self.xi if isinstance(self.xi, list) else [self.xi]
            if not vals or any(not (v > 0) for v in vals):
                raise InputError(f"xi: damping ratios must be positive, got {self.xi}")
        return self


class DampingSpec(StrictModel):
    """A damping-ratio design task (``method: damping``)."""

    #: The result is written to DIR/<name>.json.
    name: str = Field(min_length=1, pattern=r"^[A-Za-z0-9_.\-]+$")
    #: The design method.
    method: Literal["damping"] = "damping"
    #: Free text, kept in the result.
    description: str = ""
    #: The arm whose M(q*) is used (or give an explicit ``M``).
    robot: RobotSpec | None = None
    #: The pose q*, rad: one number for every joint, or one per joint.
    q_star: Union[Num, list[Num], None] = None
    #: Explicit inertia M(q*), kg·m², n×n (instead of a robot).
    M: list[list[Num]] | None = None
    #: Stiffness of V_d = ½ q̃ᵀ K q̃ (eq. 7), N·m/rad: a number, a diagonal or a full matrix.
    K: MatrixIn | None = None
    #: A non-quadratic V_d (instead of K), e.g. case C11.
    potential: PotentialSpec | None = None
    #: Σ_K of the inertia-shaped stiffness K = φ⁻¹ Σ_K φ⁻ᵀ (with ``approach: inertia_shaped``).
    sigma_K: Union[Num, list[Num], None] = None
    #: Damping ratio: one for all modes, or one per mode (by decreasing ω_n).
    xi: Union[Num, list[Num]]
    #: ``proposed`` (Prop. 1, eqs 9–13), ``naive`` (D = 2ξ√K, eq. 19) or ``inertia_shaped``.
    approach: Literal["proposed", "naive", "inertia_shaped"] = "proposed"
    #: ``joint``: design with M(q*); ``task``: with Λ(q*) = (J M⁻¹ Jᵀ)⁻¹ of ``task`` (or ``J``), Remark 2.
    space: Literal["joint", "task"] = "joint"
    #: Task coordinates x = h(q) (operation-space components, as in ``method: hinf``); with a robot.
    task: list[Component] | None = None
    #: Explicit task Jacobian J(q*), m×n; with an explicit M.
    J: list[list[Num]] | None = None
    #: ``space: task`` on a redundant arm: stiffness and damping (or ξ) of the self-motion.
    nullspace: TaskNullspaceSpec | None = None
    #: Time-domain scenario; validated by the simulation layer, not here.
    simulation: dict[str, Any] | None = None

    _num = number_fields("q_star", "M", "K", "sigma_K", "J", optional=True)

    @field_validator("xi", mode="before")
    @classmethod
    def _xi(cls, v):
        x = numbers(v, None)
        vals = x if isinstance(x, list) else [x]
        if any(isinstance(val, list) for val in vals):
            raise InputError(f"expected one damping ratio or a list of them, got {x}")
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
            given = [f for f in ("task", "J", "nullspace") if getattr(self, f) is not None]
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
