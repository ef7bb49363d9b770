"""Checks of a state feedback ``F_c = −K x``, ``K = [K1 K2]``, on the plants (7) of a spec's poses.

The numbers come from the independent checks of `impedance_synth.analysis`
(:func:`~impedance_synth.analysis.hinf_norm.hinf_norm`,
:func:`~impedance_synth.analysis.certificates.is_positive_real`,
:func:`~impedance_synth.analysis.sampled.spectral_radius` and
:func:`~impedance_synth.analysis.sampled.discrete_hinf_norm`); this module only gathers them per
pose, for a diagonal ``[diag(k) diag(b)]`` or a full ``K`` alike, into claims whose details name
every pose that fails, its joint values and the number against its bound.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from impedance_synth.core.claims import Claim, Report
from impedance_synth.core.errors import DimensionError, InputError
from impedance_synth.testing.specs import Pose

__all__ = ["feedback_matrix", "PoseNumbers", "FeedbackCheck", "check_feedback", "per_pose_claim"]


def _block(name: str, v, n: int) -> np.ndarray:
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError) as e:
        raise InputError(f"{name}: expected numbers, got {v!r}") from e
    if a.ndim == 0:
        a = np.full(n, float(a))
    if a.shape == (n,):
        return np.diag(a)
    if a.shape != (n, n):
        raise DimensionError(f"Incompatible dimensions of {name}: expected ({n},) or ({n}, {n}), got {a.shape}")
    return a


def feedback_matrix(k, b, n: int) -> np.ndarray:
    """``K = [K1 K2]`` of stiffness and damping given as diagonals or as matrices.

    Parameters
    ----------
    k : array_like, shape (N,), (N, N) or (N, 2N)
        Stiffness: its diagonal (N/m or N·m/rad per coordinate), the matrix K1, or the whole
        feedback ``[K1 K2]`` (then ``b`` is None).
    b : array_like, shape (N,) or (N, N), or None
        Damping: its diagonal (N·s/m or N·m·s/rad) or the matrix K2.
    n : int
        N, the number of operation-space coordinates.

    Returns
    -------
    ndarray, shape (N, 2N)

    Raises
    ------
    DimensionError, InputError
        Wrong shapes, or entries that are not finite numbers.
    """
    if b is None:
        K = np.asarray(k, dtype=float)
        if K.shape != (n, 2 * n):
            raise DimensionError(f"Incompatible dimensions of K = [K1 K2]: expected ({n}, {2 * n}), got {K.shape}")
    else:
        K = np.hstack([_block("k", k, n), _block("b", b, n)])
    if not np.all(np.isfinite(K)):
        raise InputError("gains: every entry of k and b must be a finite number")
    return K


@dataclass
class PoseNumbers:
    """The checks of K at one pose.

    Attributes
    ----------
    pose : Pose
    max_real : float
        Largest real part of the closed-loop poles, 1/s (< 0: stable).
    hinf_norm : float
        ‖F_d → y‖∞ of the continuous-time loop (inf if unstable).
    passivity : PassivityCheck or None
        The co-located port ``F_d → ż_d`` (when checked).
    spectral_radius, sampled_norm : float or None
        The zero-order-hold loop at the control rate (when one is given).
    """

    pose: Pose
    max_real: float
    hinf_norm: float
    passivity: object | None = None
    spectral_radius: float | None = None
    sampled_norm: float | None = None


@dataclass(kw_only=True)
class FeedbackCheck(Report):
    """Claims on a feedback K at every pose, with the numbers of each pose.

    Attributes
    ----------
    claims : list of Claim
        With ids ``stable``, ``hinf_norm`` (γ given), ``sampled_stable`` and ``sampled_data``
        (a control rate given), ``positive_real`` (passivity checked).
    K : ndarray, shape (N, 2N)
    gamma : float or None
    control_rate : float or None
        Hz.
    poses : list of PoseNumbers
    """

    K: np.ndarray
    gamma: float | None
    control_rate: float | None
    poses: list[PoseNumbers] = field(default_factory=list)

    @property
    def worst_norm(self) -> float:
        """Largest continuous-time ‖F_d → y‖∞ over the poses."""
        return max(p.hinf_norm for p in self.poses)


def per_pose_claim(id: str, name: str, items: Sequence, ok: Callable, say: Callable, worst: Callable | None = None,
                   *, required: bool = True) -> Claim:
    """A claim that holds when ``ok(item)`` for every item; its detail names each item that fails
    with ``say(item)`` (or, when all hold, the item with the largest ``worst(item)``)."""
    bad = [it for it in items if not ok(it)]
    if bad:
        detail = f"fails at {len(bad)} of {len(items)}: " + "; ".join(say(it) for it in bad)
    else:
        top = max(items, key=worst) if worst is not None else None
        detail = f"holds at all {len(items)}" + ("" if top is None else f"; closest: {say(top)}")
    return Claim(name, not bad, detail, required=required, id=id)


def _nan_last(x: float) -> float:
    return math.inf if math.isnan(x) else x


def check_feedback(plants, poses: Sequence[Pose], K, *, gamma: float | None = None, passivity: bool = False,
                   kyp: bool = True, control_rate: float | None = None, tol: float = 0.0) -> FeedbackCheck:
    """Stability, L2 gain, passivity and the sampled loop of ``F_c = −K x`` at every pose.

    Parameters
    ----------
    plants : sequence of LinearPlant
        The plants (7), one per pose.
    poses : sequence of Pose
        The poses of ``plants``, for the messages.
    K : ndarray, shape (N, 2N)
    gamma : float, optional
        Bound of ‖F_d → y‖∞ (and, with a control rate, of the sampled loop's ℓ2 gain).
    passivity : bool
        Check the port ``F_d → ż_d`` (Larby & Forni Theorem 1).
    kyp : bool
        Also look for a KYP certificate of passivity.
    control_rate : float, optional
        Rate of a zero-order-hold controller, Hz: adds its stability and ℓ2 gain.  γ then bounds
        the sampled loop, and the continuous-time norm is reported for information.
    tol : float
        Relative slack of every bound: a norm passes up to ``γ (1 + tol)``; passivity passes
        when ``λ_min(G + Gᴴ) ≥ −2 tol max‖G‖`` on the grid even if the checker's own δ fails.

    Returns
    -------
    FeedbackCheck
    """
    from impedance_synth.analysis.certificates import is_positive_real
    from impedance_synth.analysis.hinf_norm import hinf_norm
    from impedance_synth.analysis.sampled import discrete_hinf_norm, spectral_radius

    if gamma is not None and not (math.isfinite(float(gamma)) and float(gamma) > 0):
        raise InputError(f"gamma must be a positive finite number, got {gamma!r}")
    h = None
    if control_rate is not None:
        if not (math.isfinite(float(control_rate)) and float(control_rate) > 0):
            raise InputError(f"control_rate must be a positive number of Hz, got {control_rate!r}")
        h = 1.0 / float(control_rate)
    rows = []
    for P, pose in zip(plants, poses):
        row = PoseNumbers(pose, float(np.max(np.linalg.eigvals(P.A - P.B1 @ K).real)), float(hinf_norm(P, K)))
        if passivity:
            row.passivity = is_positive_real(P, K, kyp=kyp)
        if h is not None:
            row.spectral_radius = spectral_radius(P, K, h)
            row.sampled_norm = discrete_hinf_norm(P, K, h)
        rows.append(row)
    slack = 1.0 + float(tol)
    claims = [per_pose_claim("stable", "closed loop stable at every pose", rows, lambda r: r.max_real < 0.0,
                             lambda r: f"{r.pose}: largest pole real part {r.max_real:.6g} 1/s (must be < 0)",
                             lambda r: r.max_real)]
    if gamma is not None:
        g = float(gamma)
        claims.append(per_pose_claim(
            "hinf_norm", "‖F_d → y‖∞ ≤ γ at every pose" + (" (continuous time)" if h else ""), rows,
            lambda r: r.hinf_norm <= g * slack,
            lambda r: f"{r.pose}: ‖F_d → y‖∞ = {r.hinf_norm:.6g} vs γ = {g:.6g} (ratio {r.hinf_norm / g:.3g})",
            lambda r: _nan_last(r.hinf_norm), required=h is None))
    if h is not None:
        rate = float(control_rate)
        claims.append(per_pose_claim(
            "sampled_stable", f"sampled loop stable at {rate:g} Hz at every pose (zero-order hold)", rows,
            lambda r: r.spectral_radius < 1.0,
            lambda r: f"{r.pose}: spectral radius {r.spectral_radius:.9g} (must be < 1)",
            lambda r: r.spectral_radius))
        if gamma is not None:
            claims.append(per_pose_claim(
                "sampled_data", f"sampled ‖F_d → y‖ ≤ γ at {rate:g} Hz at every pose", rows,
                lambda r: r.sampled_norm <= g * slack,
                lambda r: f"{r.pose}: ℓ2 gain {r.sampled_norm:.6g} vs γ = {g:.6g} (ratio {r.sampled_norm / g:.3g})",
                lambda r: _nan_last(r.sampled_norm)))
    if passivity:
        def passive(r):
            c = r.passivity
            return c.passive or (c.stable and c.freq_min_eig >= -2.0 * float(tol) * c.freq_scale)

        def say(r):
            c = r.passivity
            if not c.stable:
                return f"{r.pose}: the closed loop is unstable"
            where = "(round-off)" if c.omega_at_min is None else f"at ω = {c.omega_at_min:.4g} rad/s"
            return (f"{r.pose}: min λ_min(G + Gᴴ) = {c.freq_min_eig:.3g} {where} "
                    f"(passive needs ≥ {-2.0 * c.delta:.3g}; KYP: {c.kyp_status})")

        claims.append(per_pose_claim("positive_real", "passive at F_d → ż_d at every pose", rows, passive, say,
                                     lambda r: -r.passivity.freq_min_eig))
    return FeedbackCheck(claims=claims, K=K, gamma=None if gamma is None else float(gamma),
                         control_rate=None if control_rate is None else float(control_rate), poses=rows)
