"""The result of a ``method: modal`` analysis and its JSON form.

The keys ``method`` ("modal"), ``K_q``, ``C_q``, ``modes``, ``study`` and ``poses`` are a
contract: see `impedance_synth.methods.modal`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from impedance_synth.core.claims import Claim
from impedance_synth.design.mapping import JointImpedance
from impedance_synth.design.modal import ModalAnalysis, ModalStudy
from impedance_synth.methods.base import Result
from impedance_synth.methods.common import result_document

__all__ = ["ModalResult"]


@dataclass
class ModalResult(Result):
    """Joint impedance, its modes and an optional study.

    Attributes
    ----------
    M : ndarray, shape (n, n)
        Joint inertia at the pose, kg·m².
    J : ndarray, shape (m, n)
    K_C, C_C : ndarray, shape (m, m)
        Cartesian stiffness and damping (N/m, N·m/rad; N·s/m, N·m·s/rad).
    impedance : JointImpedance
        K_q, C_q and the parts K_J, K_G, K_B of eqs (17)–(19).
    analysis : ModalAnalysis
        The modes of A (23).
    poses : list of dict
        The pose ``{"q": q}`` (rad) with a robot; none with explicit matrices.
    checks : list of Claim
        The solve's own checks (`claims`).
    K_n, D_n : ndarray, shape (n, n), or None
        Null-space stiffness (N·m/rad) and damping (N·m·s/rad) of the spec; their projections
        K_N = NᵀK_n N, C_N = NᵀD_n N are ``impedance.K_N``, ``impedance.C_N`` (in K_q, C_q).
    """

    method: ClassVar[str] = "modal"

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
    checks: list[Claim]
    spec: dict
    robot: str | None = None
    poses: list[dict] = field(default_factory=list)
    frame: str | None = None
    timing: dict = field(default_factory=dict)
    J_dot: np.ndarray | None = None
    spec_dir: str | None = None
    #: The spec's null-space stiffness K_n and damping D_n, shape (n, n), or None.
    K_n: np.ndarray | None = None
    D_n: np.ndarray | None = None

    @property
    def claims(self) -> list[Claim]:
        """The solve's own checks (eigenvalues, ζ and ω_n, ZP modes, the mapping round trip)."""
        return self.checks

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

    def nullspace_dict(self) -> dict | None:
        """The null-space terms: K_n, D_n, K_N = NᵀK_n N, C_N = NᵀD_n N, and which inverse N uses."""
        imp = self.impedance
        if imp.K_N is None:
            return None
        return {"projector": "dynamically_consistent", "K_n": self.K_n, "D_n": self.D_n,
                "K_N": imp.K_N, "C_N": imp.C_N}

    def to_dict(self) -> dict:
        """JSON: ``method``, ``K_q``, ``C_q``, ``modes`` and ``study`` are a contract; ``nullspace`` only with one."""
        imp = self.impedance
        extra = {} if imp.K_N is None else {"nullspace": self.nullspace_dict()}
        return result_document(self, {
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
            "robot": self.robot, "poses": self.poses, "frame": self.frame,
            **extra,
        })
