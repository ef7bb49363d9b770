"""The ``method: flexible`` spec (see `impedance_synth.methods.flexible` for an example)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Discriminator, Field, Tag, ValidationError, field_validator, model_validator

from impedance_synth.core.errors import InputError, SpecError
from impedance_synth.core.expr import numbers
from impedance_synth.core.ranges import MASS_RANGE, Count, check_pose, check_range
from impedance_synth.methods.common import MatrixIn, number_fields
from impedance_synth.methods.schema import RobotSpec, StrictModel, read_yaml, spec_error_from_validation, validate_spec

__all__ = ["AnalysisSpec", "DesignSpec", "FlexibleRobotSpec", "FlexibleSpec", "OuterLoopSpec", "PointMassLink",
           "TargetSpec", "load_spec", "parse_spec"]


class PointMassLink(StrictModel):
    """A single prismatic joint moving a mass horizontally (the constant M of §IV-A)."""

    #: A mass on one prismatic joint.
    name: Literal["point_mass"]
    #: M, kg, within [1e-6, 1e5] kg (``MASS_RANGE``: a milligram to 100 t).
    mass: float

    @field_validator("mass", mode="before")
    @classmethod
    def _mass(cls, v):
        m = numbers(v, None)
        if not (isinstance(m, float) and m > 0):
            raise InputError(f"mass must be a positive number (kg), got {v!r}")
        return check_range("mass", m, *MASS_RANGE, "kg")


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

    #: The link side: ``point_mass`` or any robot of ``method: hinf``.
    link: LinkSpec
    #: Motor inertia, kg·m² (or kg): a number, a diagonal or a matrix.
    J: MatrixIn
    #: Joint stiffness, N·m/rad (or N/m).
    K: MatrixIn
    #: Joint damping, N·m·s/rad (or N·s/m).
    D: MatrixIn = 0.0

    @field_validator("link", mode="before")
    @classmethod
    def _link_string(cls, v):
        return {"name": "point_mass", "mass": None} if v == "point_mass" else v

    _num = number_fields("J", "K", "D")


class DesignSpec(StrictModel):
    """Either the gains (K_F, K_G) of law (11) or the shaped (J_e, K_e) of Proposition 1."""

    #: Force-feedback gain of law (11).
    K_F: MatrixIn | None = None
    #: Gain on the joint torque τ_a of law (11).
    K_G: MatrixIn | None = None
    #: Shaped motor inertia (Proposition 1), same units as J.
    J_e: MatrixIn | None = None
    #: Shaped joint stiffness (Proposition 1), same units as K.
    K_e: MatrixIn | None = None
    #: J_e as a multiple of J (instead of J_e).
    J_e_over_J: float | None = Field(default=None, gt=0)
    #: K_e as a multiple of K (instead of K_e).
    K_e_over_K: float | None = Field(default=None, gt=0)

    _num = number_fields("K_F", "K_G", "J_e", "K_e", "J_e_over_J", "K_e_over_K", optional=True)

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

    #: K_φ of (44), N·m/rad.
    K_phi: MatrixIn = 0.0
    #: D_φ of (44), N·m·s/rad.
    D_phi: MatrixIn = 0.0
    #: Add ḡ(φ) in (44).
    gravity_compensation: bool = True

    _num = number_fields("K_phi", "D_phi")


class TargetSpec(StrictModel):
    """Target dynamics ``M_d q̈ + D_d q̇ + K_d q = τ_e`` (3)–(4), or (45) when M_d is left out."""

    #: Desired inertia of (4); left out: (45).
    M_d: MatrixIn | None = None
    #: Desired damping (the paper's K_d in (3)).
    D_d: MatrixIn
    #: Desired stiffness.
    K_d: MatrixIn

    _num = number_fields("M_d", "D_d", "K_d", optional=True)


class AnalysisSpec(StrictModel):
    """Options of the positive-realness test."""

    #: Also run the KYP LMI beside the frequency-domain test.
    kyp: bool = True
    #: cvxpy solver of the KYP LMI.
    solver: str | None = None
    #: Frequencies of the positive-realness grid (a whole number).
    n_omega: Count(50, 20000) = 400


class FlexibleSpec(StrictModel):
    """A flexible-joint design task (``method: flexible``)."""

    #: The result is written to DIR/<name>.json.
    name: str = Field(min_length=1, pattern=r"^[A-Za-z0-9_.\-]+$")
    #: The design method.
    method: Literal["flexible"] = "flexible"
    #: Free text, kept in the result.
    description: str = ""
    #: The arm, motors and joints.
    robot: FlexibleRobotSpec
    #: Pose of a rigid link model, rad (or m), each entry within ±4π.
    pose: list[float] | None = None
    #: Compensate gravity (a rigid link model).
    gravity: bool = True
    #: The gains or the shaped matrices.
    design: DesignSpec
    #: The outer loop (44).
    outer_loop: OuterLoopSpec | None = None
    #: The desired admittance (4).
    target: TargetSpec | None = None
    #: Further designs compared with ``design``.
    cases: list[DesignSpec] = Field(default_factory=list)
    #: Options of the positive-realness test.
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
        return check_pose("pose", numbers(v, None))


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
