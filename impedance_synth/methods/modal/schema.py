"""The ``method: modal`` spec (Saldarriaga et al.), as pydantic models.

See `impedance_synth.methods.modal` for the fields; every number may be an expression.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal, Union

import numpy as np
from pydantic import Field, field_validator, model_validator

from impedance_synth.core.errors import InputError
from impedance_synth.core.expr import numbers
from impedance_synth.methods.common import MatrixIn, RangeSpec, number_fields
from impedance_synth.methods.schema import Num, RobotSpec, StrictModel, read_yaml, validate_spec

__all__ = ["StudySpec", "NullspaceSpec", "ModalSpec", "parse_spec", "load_spec", "MAX_STUDY_VALUES"]

#: Most values of a study (one modal analysis each).
MAX_STUDY_VALUES = 100_000


class StudySpec(StrictModel):
    """A parameter study of elements of C_C or K_C (Saldarriaga et al. Fig. 7)."""

    #: Which Cartesian matrix the study varies.
    matrix: Literal["C_C", "K_C"] = "C_C"
    #: (row, col) numbered from 1, or axis names such as [z, ry]; one element or several.
    element: list[Any] = Field(min_length=1)
    #: The values the element takes (SI units of the matrix).
    values: Union[RangeSpec, list[Num]]

    @field_validator("values", mode="before")
    @classmethod
    def _values(cls, v):
        if isinstance(v, list):
            if not v:
                raise InputError("expected at least one value")
            return numbers(v, None)
        return v

    @field_validator("values")
    @classmethod
    def _range(cls, v):
        if isinstance(v, RangeSpec) and not 2 <= v.num <= MAX_STUDY_VALUES:
            raise InputError(f"num: expected 2 to {MAX_STUDY_VALUES} values, got {v.num}")
        return v

    def value_array(self) -> np.ndarray:
        """The values of the study, shape (k,)."""
        if isinstance(self.values, RangeSpec):
            return self.values.points()
        return np.asarray(self.values, dtype=float)


class NullspaceSpec(StrictModel):
    """Joint stiffness and damping of a redundant arm's self-motion, projected on the null space of J.

    K_q gains NᵀK_n N and C_q gains NᵀD_n N, N = I − J̄J with the dynamically consistent
    inverse J̄ = M⁻¹Jᵀ(JM⁻¹Jᵀ)⁻¹ (`impedance_synth.design.mapping.nullspace_projector`).
    The posture the null-space spring pulls to is the joint reference: the pose q of the
    modal analysis, q_d(t) in a tracking simulation.
    """

    #: K_n, N·m/rad: one number (× I), a diagonal (n numbers) or an n×n matrix.
    stiffness: MatrixIn
    #: D_n, N·m·s/rad: one number (× I), a diagonal (n numbers) or an n×n matrix.
    damping: MatrixIn

    _num = number_fields("stiffness", "damping")


class ModalSpec(StrictModel):
    """A joint-based impedance task for modal analysis (``method: modal``)."""

    #: The result is written to DIR/<name>.json.
    name: str = Field(min_length=1, pattern=r"^[A-Za-z0-9_.\-]+$")
    #: The design method.
    method: Literal["modal"] = "modal"
    #: Free text, kept in the result.
    description: str = ""
    #: The arm (with ``q`` and ``frame``), or give explicit ``M`` and ``J``.
    robot: RobotSpec | None = None
    #: The pose, rad (with a robot).
    q: list[Num] | None = None
    #: The frame of the Cartesian impedance (with a robot).
    frame: str | None = None
    #: Explicit joint inertia, kg·m², n×n.
    M: list[list[Num]] | None = None
    #: Explicit Jacobian, m×n (rows x, y, z, rx, ry, rz).
    J: list[list[Num]] | None = None
    #: Explicit J̇, m×n (gives K_B = JᵀC_C J̇).
    J_dot: list[list[Num]] | None = None
    #: Explicit K_G of eq. (17), n×n.
    K_G: list[list[Num]] | None = None
    #: Cartesian stiffness, N/m and N·m/rad: a diagonal or m×m.
    K_C: MatrixIn
    #: Cartesian damping, N·s/m and N·m·s/rad: a diagonal or m×m.
    C_C: MatrixIn
    #: External wrench f at the frame, N and N·m (needs a robot): gives K_G, eq. (17).
    wrench: list[Num] | None = None
    #: Joint velocities, rad/s (needs a robot): gives K_B = JᵀC_C J̇.
    qd: list[Num] | None = None
    #: ``complete`` (eq. 18) or ``classical`` (JᵀK_C J only).
    mapping: Literal["complete", "classical"] = "complete"
    #: Null-space stiffness and damping of a redundant arm (J of m < n rows); none by default.
    nullspace: NullspaceSpec | None = None
    #: Optional parameter study (Fig. 7).
    study: StudySpec | None = None
    #: |λ| below which a mode counts as zero (a ZP mode of the redundancy); default relative to the spectrum.
    zero_tol: float | None = Field(default=None, gt=0)
    #: Time-domain scenario; validated by the simulation layer, not here.
    simulation: dict[str, Any] | None = None

    _num = number_fields("q", "M", "J", "J_dot", "K_G", "K_C", "C_C", "wrench", "qd", optional=True)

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
