"""The result of a ``method: damping`` design and its JSON form.

The keys ``method`` ("damping"), ``M``, ``K`` (the Hessian of V_d at q* actually used), ``D``
(lists of lists, SI units), ``xi``, ``modes`` and ``poses`` are a contract: see
`impedance_synth.methods.damping`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from impedance_synth.core.claims import Claim
from impedance_synth.design.damping import DampingDesign
from impedance_synth.design.modal import ModalAnalysis
from impedance_synth.methods.base import Result
from impedance_synth.methods.common import result_document

__all__ = ["DampingResult"]


@dataclass
class DampingResult(Result):
    """A damping design with the modes it predicts and the modes of the linearised closed loop.

    Attributes
    ----------
    poses : list of dict
        The design pose ``{"q": q*}`` (rad), or none with an explicit M and no q*.
    M, K, D : ndarray, shape (n, n)
        Inertia M(q*) (Λ(q*) in task space), stiffness (the Hessian of V_d at q*) and the
        designed damping, SI units.
    xi : ndarray, shape (n,)
        Prescribed damping ratio of each mode, in the design's order (decreasing ω_n).
    design : DampingDesign
        W, σ, φ and the predicted modes (Coleman et al. eqs 9–12).
    closed_loop : ModalAnalysis
        Modes of the (independently) linearised closed loop in joint space.
    matched : list of int
        Closed-loop mode matched to each designed mode.
    checks : list of Claim
        The design's own checks (`claims`).
    """

    method: ClassVar[str] = "damping"

    name: str
    approach: str
    robot: str | None
    poses: list[dict]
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
    checks: list[Claim]
    spec: dict
    timing: dict = field(default_factory=dict)
    space: str = "joint"
    #: Task space only: ``labels``, ``x_star``, ``J``, ``M_q``, ``K_q`` = JᵀK_xJ, ``D_q`` = JᵀD_xJ, ``n_zero_modes``.
    task: dict | None = None
    spec_dir: str | None = None
    #: Task space with ``nullspace``: ``projector``, ``K_n``, ``D_n``, ``xi`` (or None), ``K_N`` = NᵀK_nN,
    #: ``C_N`` = NᵀD_nN (included in ``task.K_q``, ``task.D_q``) and the null-space ``modes``; None without.
    nullspace: dict | None = None

    @property
    def claims(self) -> list[Claim]:
        """The design's own checks (linearisation, damping ratios, natural frequencies, SPD, stability)."""
        return self.checks

    def plot(self, ax=None, **kwargs):
        """Closed-loop eigenvalues against the rays of constant ζ = ξ (`plotting.modal.plot_damping_poles`)."""
        from impedance_synth.plotting.modal import plot_damping_poles

        return plot_damping_poles(self, ax=ax, **kwargs)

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
        """The JSON document; ``method``, ``M``, ``K``, ``D``, ``xi``, ``modes``, ``poses`` are a contract."""
        d = self.design
        return result_document(self, {
            "approach": self.approach,
            "M": self.M,
            "K": self.K,
            "D": self.D,
            "xi": self.xi,
            "modes": self.modes(),
            "predicted_modes": [{"zeta": float(z), "omega_n": float(w)}
                                for z, w in zip(d.predicted_zeta, d.predicted_omega_n)],
            "robot": self.robot,
            "poses": self.poses,
            "space": self.space,
            "task": self.task,
            "stiffness_source": self.stiffness_source,
            "W": d.W, "sigma_mk": d.sigma_mk, "sigma_D": d.sigma_D, "phi": d.phi,
            "comparison": self.comparison,
            "linearisation": self.linearisation,
            **({} if self.nullspace is None else {"nullspace": self.nullspace}),
        })
