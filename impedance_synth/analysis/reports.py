"""Report types of the H∞ re-checks (Larby & Forni): what :mod:`impedance_synth.analysis.certificates` returns.

* :class:`LmiCertificateCheck` — the LMI certificate ``(γ, Q, L)`` re-assembled and judged;
* :class:`PassivityCheck` — passivity of the co-located port at one pose;
* :class:`GainReport`, :class:`DesignReport` — all claims on a set of gains or a design.

The three with claims derive from :class:`impedance_synth.core.claims.Report`: their ``passed``
is computed from the claims, never stored beside them.  Each has ``to_dict``: JSON-ready values
through :func:`impedance_synth.core.jsonio.plain` with ``keep_nonfinite=True``: numbers stay
floats, inf and nan included (the norm of an unstable pose is inf); a result file written by
:func:`~impedance_synth.core.jsonio.write_json` holds None for them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from impedance_synth.core.claims import Report
from impedance_synth.core.jsonio import plain

__all__ = ["LmiCertificateCheck", "PassivityCheck", "GainReport", "DesignReport"]


class _ClaimsReport(Report):
    """A `Report` whose ``summary`` is a head line with the verdict, then the claims, and whose
    ``to_dict`` is the report's ``passed`` and ``claims`` followed by its own numbers."""

    def _summary(self, head: str) -> str:
        return "\n".join([f"{head}: {'passed' if self.passed else 'FAILED'}"] + [f"  {c}" for c in self.claims])

    def _document(self, fields: dict) -> dict:
        return plain({**Report.to_dict(self), **fields}, keep_nonfinite=True)


@dataclass(kw_only=True)
class LmiCertificateCheck(_ClaimsReport):
    """Outcome of :func:`check_lmi_certificate`; ``passed`` when every required claim holds.

    Attributes
    ----------
    claims : list of Claim
    max_eig : ndarray, shape (n_poses,)
        Largest eigenvalue of ``M̄(P_i, γ, Q, L)`` per pose (must be < 0).
    min_eig_Q : float
        Smallest eigenvalue of Q (must be > 0).
    gamma : float
        The γ that was checked.
    gamma_lmi : float
        Smallest γ that these ``Q, L`` certify (``max_i`` of :func:`lmi_gamma`).
    K : ndarray, shape (N, 2N)
        ``L Q⁻¹``, recomputed.
    k, b : ndarray, shape (N,), or None
        Diagonals of K1 and K2 (structure "diagonal").
    offdiag_rel : float or None
        Largest off-diagonal entry of K1, K2 relative to the largest diagonal entry.
    eig_atol : float
        Round-off of an eigenvalue of M̄ (``ROUND_OFF_RTOL · max|M̄|`` over the poses): the
        absolute tolerance of ``max_eig`` against a recomputation (not in :meth:`to_dict`).
    q_atol : float
        Round-off of an entry or an eigenvalue of Q (``ROUND_OFF_RTOL · max|Q|``; not in
        :meth:`to_dict`).
    """

    max_eig: np.ndarray
    min_eig_Q: float
    gamma: float
    gamma_lmi: float
    K: np.ndarray
    k: np.ndarray | None = None
    b: np.ndarray | None = None
    offdiag_rel: float | None = None
    eig_atol: float = 0.0
    q_atol: float = 0.0

    def summary(self) -> str:
        return self._summary(f"LMI certificate at γ = {self.gamma:.6g}")

    def to_dict(self) -> dict:
        """JSON-ready dict (lists and floats)."""
        return self._document({
            "max_eig": self.max_eig, "min_eig_Q": self.min_eig_Q, "gamma": self.gamma,
            "gamma_lmi": self.gamma_lmi, "K": self.K, "k": self.k, "b": self.b,
            "offdiag_rel": self.offdiag_rel,
        })


@dataclass
class PassivityCheck:
    """Outcome of :func:`is_positive_real` at one pose.

    Attributes
    ----------
    passive : bool
        Both verdicts hold (frequency domain and, if run, KYP).
    stable : bool
        All closed-loop poles in the open left half-plane.
    frequency : bool
        Stable and :func:`impedance_synth.analysis.positive_real.frequency_test` passed:
        ``λ_min(G(jω) + G(jω)ᴴ) ≥ −2δ`` on its refined grid.
    kyp : bool or None
        A KYP certificate P was found and re-checked; ``None`` if not run.
    freq_min_eig : float
        ``min_ω λ_min(G(jω) + G(jω)ᴴ)`` on the grid, in (m/s)/N (or rad/s per N·m); ``−inf``
        when G has a pole in the right half-plane.
    omega_at_min : float or None
        Frequency of that minimum, rad/s; None where the minimum is round-off (within ±δ/2 of 0,
        :func:`impedance_synth.analysis.positive_real.round_off_minimum`): a velocity port has
        G(0) = 0, and which low frequency round-off makes smallest differs from machine to machine.
    freq_scale : float
        ``max_ω ‖G(jω)‖₂`` on the grid, same units as ``freq_min_eig``.
    delta : float
        The shift δ of both verdicts (``G + δI`` is checked), same units.
    kyp_status : str
        "physical storage blkdiag(K1, Λ)" when Theorem 1's storage passed the KYP re-check,
        otherwise the cvxpy status of the KYP LMI ("optimal", "infeasible", "solver_error"),
        or "not_run".
    P : ndarray or None
        The KYP storage matrix, ``V = xᵀ P x``: ``blkdiag(K1, Λ)``, shape (2N, 2N), in the
        plant's coordinates, or the LMI's P in the minimal balanced coordinates of
        :func:`impedance_synth.analysis.positive_real.kyp_test`.
    """

    passive: bool
    stable: bool
    frequency: bool
    kyp: bool | None
    freq_min_eig: float
    omega_at_min: float | None
    freq_scale: float
    delta: float = 0.0
    kyp_status: str = "not_run"
    P: np.ndarray | None = None

    def to_dict(self) -> dict:
        """JSON-ready dict, without the matrix P."""
        return plain({
            "passive": self.passive, "stable": self.stable, "frequency": self.frequency, "kyp": self.kyp,
            "freq_min_eig": self.freq_min_eig, "omega_at_min": self.omega_at_min, "freq_scale": self.freq_scale,
            "delta": self.delta, "kyp_status": self.kyp_status,
        }, keep_nonfinite=True)


class _PerPoseNorms(_ClaimsReport):
    """``hinf_norms``: the per-pose H∞ norms of a report (its ``norms``)."""

    norms: np.ndarray

    @property
    def hinf_norms(self) -> np.ndarray:
        return self.norms


@dataclass(kw_only=True)
class GainReport(_PerPoseNorms):
    """Outcome of :func:`verify_gains`; ``passed`` when every required claim holds.

    Attributes
    ----------
    claims : list of Claim
    norms : ndarray, shape (n_poses,)
        Closed-loop H∞ norm from ``F_d`` to ``y`` per pose (inf if unstable).
    worst_norm : float
        ``max(norms)``: the true worst-case L2 gain of the linearisations.
    gamma : float or None
        The bound that was checked (the LMI bound for a design).
    labels : list of str
    K : ndarray, shape (N, 2N)
    passivity : list of PassivityCheck
        One per pose.
    sample_time : float or None
        Sample time h (s) of the zero-order-hold controller that was checked, if any.
    spectral_radii : ndarray, shape (n_poses,), or None
        Spectral radius of the sampled closed loop per pose (< 1: stable at that rate).
    discrete_norms : ndarray, shape (n_poses,), or None
        ℓ2 gain of the sampled closed loop per pose (inf if unstable at that rate).
    delay : int
        Samples of computational delay of the sampled loop that was checked (0: none).
    """

    norms: np.ndarray
    worst_norm: float
    gamma: float | None
    labels: list[str]
    K: np.ndarray
    passivity: list[PassivityCheck] = field(default_factory=list)
    sample_time: float | None = None
    spectral_radii: np.ndarray | None = None
    discrete_norms: np.ndarray | None = None
    delay: int = 0

    def summary(self) -> str:
        g = "—" if self.gamma is None else f"{self.gamma:.6g}"
        head = f"gains: γ bound {g}, true worst-case H∞ norm {self.worst_norm:.6g}"
        rows = [f"  {lab or i}: ‖·‖∞ = {nrm:.6g}" for i, (lab, nrm) in enumerate(zip(self.labels, self.norms))]
        return "\n".join([self._summary(head)] + rows)

    def to_dict(self) -> dict:
        """JSON-ready dict (lists and floats; inf marks an unstable pose)."""
        d = {
            "gamma": self.gamma,
            "worst_norm": self.worst_norm, "hinf_norms": self.norms, "labels": list(self.labels),
            "K": self.K, "passivity": [c.to_dict() for c in self.passivity],
        }
        if self.sample_time is not None:
            d.update(sample_time=self.sample_time, spectral_radii=self.spectral_radii,
                     discrete_norms=self.discrete_norms)
            if self.delay:
                d["delay_samples"] = self.delay
        return self._document(d)


@dataclass(kw_only=True)
class DesignReport(_PerPoseNorms):
    """Outcome of :func:`verify_design`: certificate re-check plus the gains' true norms;
    ``passed`` when every required claim holds.

    Attributes
    ----------
    claims : list of Claim
        Certificate claims, then gain claims.
    gamma : float
        The LMI bound of the design.
    gamma_lmi : float
        Smallest γ that the design's ``Q, L`` certify.
    worst_norm : float
        True worst-case closed-loop H∞ norm over the poses (``≤ gamma_lmi`` for a valid
        certificate; usually well below, LMI 2 being conservative).
    norms : ndarray, shape (n_poses,)
    certificate : LmiCertificateCheck
    gains : GainReport
    """

    gamma: float
    gamma_lmi: float
    worst_norm: float
    norms: np.ndarray
    certificate: LmiCertificateCheck
    gains: GainReport

    def summary(self) -> str:
        return self._summary(f"design: LMI bound γ = {self.gamma:.6g} (Q, L certify down to "
                             f"{self.gamma_lmi:.6g}), true worst-case H∞ norm {self.worst_norm:.6g}")

    def to_dict(self) -> dict:
        """JSON-ready dict (lists and floats)."""
        return self._document({
            "gamma": self.gamma, "gamma_lmi": self.gamma_lmi, "worst_norm": self.worst_norm,
            "hinf_norms": self.norms, "certificate": self.certificate.to_dict(), "gains": self.gains.to_dict(),
        })
