"""Result of a ``method: flexible`` design and its JSON form.

The JSON keys ``method``, ``K_F``, ``K_G``, ``K_H``, ``J_e``, ``K_e``, ``D_e`` (lists of lists),
``passive``, ``passivity_margin`` and ``poses`` (one entry, the pose ``q`` where M(q*) is taken)
are a contract: other tools read them.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import ClassVar

from impedance_synth.core.claims import Claim, Report
from impedance_synth.design.flexible import FlexibleDesign
from impedance_synth.methods.base import Result
from impedance_synth.methods.common import result_document

__all__ = ["FlexiblePose", "FlexibleResult"]


@dataclass
class FlexiblePose:
    """The pose of a flexible-joint design.

    Attributes
    ----------
    q : list of float
        Joint values q* (rad or m) where M(q*) is taken; zeros for a point mass.
    """

    q: list[float]


@dataclass
class FlexibleResult(Result):
    """A flexible-joint design with its passivity verdict and independent checks.

    Attributes
    ----------
    name : str
    design : FlexibleDesign
    passive : bool
        Verdict of the positive-realness tests of the admittance τ_e → q̇.
    passivity_margin : float
        :func:`impedance_synth.analysis.admittance.passivity_margin`.
    verification : Report
        The independent checks; the required ones decide `passed`.
    poses : list of FlexiblePose
        The one pose of the design.
    """

    method: ClassVar[str] = "flexible"

    name: str
    design: FlexibleDesign
    passive: bool
    passivity_margin: float
    verification: Report
    admittance: dict
    cases: list[dict]
    target: dict | None
    robot: dict
    poses: list[FlexiblePose]
    notes: list[str]
    spec: dict
    spec_dir: str | None = None
    time_response: dict | None = None
    timing: dict = field(default_factory=dict)

    @property
    def claims(self) -> list[Claim]:
        """The independent checks of the design (`verification`)."""
        return self.verification.claims

    def to_dict(self) -> dict:
        """The JSON document; ``method``, ``K_F`` … ``D_e``, ``passive``, ``passivity_margin`` are a contract."""
        d = self.design
        return result_document(self, {
            "K_F": d.K_F, "K_G": d.K_G, "K_H": d.K_H,
            "J_e": d.J_e, "K_e": d.K_e, "D_e": d.D_e,
            "passive": bool(self.passive),
            "passivity_margin": self.passivity_margin,
            "design_source": d.source,
            "conditions": [c.to_dict() for c in d.conditions],
            "M": d.M, "J": d.J, "K": d.K, "D": d.D,
            "robot": self.robot,
            "poses": [asdict(p) for p in self.poses],
            "admittance": self.admittance,
            "target": self.target,
            "cases": self.cases,
            "time_response": self.time_response,
            "notes": self.notes,
        }, report=self.verification)

    def plot(self, axes=None):
        """Bode plot of the admittance τ_e → q̇ at the pose (joint 1), with the target when one DoF.

        The linear loop is rebuilt from the stored ``spec`` (`impedance_synth.plotting.flexible.plot_bode`).

        Returns
        -------
        (Axes, Axes)
            Magnitude and phase.
        """
        from pathlib import Path

        from impedance_synth.methods.flexible.model import build, target_tf
        from impedance_synth.methods.flexible.schema import parse_spec
        from impedance_synth.plotting.flexible import plot_bode

        problem = build(parse_spec(self.spec, source="result spec"), Path(self.spec_dir) if self.spec_dir else None)
        Y_d, omega = target_tf(problem)
        desired = Y_d if problem.arm.n == 1 else None
        return plot_bode({"design": problem.model()}, desired, omega=omega, axes=axes,
                         title=f"{self.name}: admittance τ_e → q̇" + ("" if problem.arm.n == 1 else " (joint 1)"))
