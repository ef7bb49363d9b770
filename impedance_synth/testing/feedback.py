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
import string
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from impedance_synth.core.claims import Claim, Report, Value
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


def _numbered(template: str, j: int) -> str:
    """``template`` with every field ``{x…}`` renamed ``{x_j…}`` (literal braces kept)."""
    out = []
    for literal, field_name, spec, conversion in string.Formatter().parse(template):
        out.append(literal.replace("{", "{{").replace("}", "}}"))
        if field_name is not None:
            out.append("{" + f"{field_name}_{j}" + (f"!{conversion}" if conversion else "")
                       + (f":{spec}" if spec else "") + "}")
    return "".join(out)


def per_pose_claim(id: str, name: str, items: Sequence, ok: Callable, say: Callable, worst: Callable | None = None,
                   *, required: bool = True) -> Claim:
    """A claim that holds when ``ok(item)`` for every item; its detail names each item that fails
    with ``say(item)`` (or, when all hold, the item with the largest ``worst(item)``).

    ``say(item)`` returns the text of the item, or a claim template and its values
    (`impedance_synth.core.claims`): the claim then carries every item's numbers as values, the
    fields of the j-th item named with the suffix ``_j``, and the counts as ``n_bad`` and ``n``.
    """
    bad = [it for it in items if not ok(it)]
    values: dict = {"n": len(items)}
    parts = []
    for j, it in enumerate(bad or ([max(items, key=worst)] if worst is not None and items else []), start=1):
        said = say(it)
        if isinstance(said, str):
            parts.append(said.replace("{", "{{").replace("}", "}}"))
        else:
            template, vals = said
            parts.append(_numbered(template, j))
            values.update({f"{k}_{j}": v for k, v in vals.items()})
    if bad:
        values["n_bad"] = len(bad)
        template = "fails at {n_bad} of {n}: " + "; ".join(parts)
    else:
        template = "holds at all {n}" + (f"; closest: {parts[0]}" if parts else "")
    return Claim(name, not bad, template, values=values, required=required, id=id)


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
    from impedance_synth.analysis.certificates import G_UNIT, freq_min_atol

    slack = 1.0 + float(tol)
    claims = [per_pose_claim("stable", "closed loop stable at every pose", rows, lambda r: r.max_real < 0.0,
                             lambda r: ("{pose}: largest pole real part {rate:.6g} 1/s (must be < 0)",
                                        {"pose": str(r.pose), "rate": Value(r.max_real, "1/s")}),
                             lambda r: r.max_real)]
    if gamma is not None:
        g = float(gamma)
        claims.append(per_pose_claim(
            "hinf_norm", "‖F_d → y‖∞ ≤ γ at every pose" + (" (continuous time)" if h else ""), rows,
            lambda r: r.hinf_norm <= g * slack,
            lambda r: ("{pose}: ‖F_d → y‖∞ = {norm:.6g} vs γ = {gamma:.6g} (ratio {ratio:.3g})",
                       {"pose": str(r.pose), "norm": r.hinf_norm, "gamma": g, "ratio": r.hinf_norm / g}),
            lambda r: _nan_last(r.hinf_norm), required=h is None))
    if h is not None:
        rate = float(control_rate)
        claims.append(per_pose_claim(
            "sampled_stable", f"sampled loop stable at {rate:g} Hz at every pose (zero-order hold)", rows,
            lambda r: r.spectral_radius < 1.0,
            lambda r: ("{pose}: spectral radius {rho:.9g} (must be < 1)", {"pose": str(r.pose), "rho": r.spectral_radius}),
            lambda r: r.spectral_radius))
        if gamma is not None:
            claims.append(per_pose_claim(
                "sampled_data", f"sampled ‖F_d → y‖ ≤ γ at {rate:g} Hz at every pose", rows,
                lambda r: r.sampled_norm <= g * slack,
                lambda r: ("{pose}: ℓ2 gain {norm:.6g} vs γ = {gamma:.6g} (ratio {ratio:.3g})",
                           {"pose": str(r.pose), "norm": r.sampled_norm, "gamma": g, "ratio": r.sampled_norm / g}),
                lambda r: _nan_last(r.sampled_norm)))
    if passivity:
        def passive(r):
            c = r.passivity
            return c.passive or (c.stable and c.freq_min_eig >= -2.0 * float(tol) * c.freq_scale)

        def say(r):
            c = r.passivity
            if not c.stable:
                return f"{r.pose}: the closed loop is unstable"
            values = {"pose": str(r.pose), "fmin": Value(c.freq_min_eig, G_UNIT, atol=freq_min_atol(c.freq_scale, c.delta)),
                      "bound": Value(-2.0 * c.delta, G_UNIT), "kyp": c.kyp_status}
            where = "(round-off)"
            if c.omega_at_min is not None:
                where = "at ω = {omega:.4g} rad/s"
                values["omega"] = Value(c.omega_at_min, "rad/s")
            return ("{pose}: min λ_min(G + Gᴴ) = {fmin:.3g} " + where + " (passive needs ≥ {bound:.3g}; KYP: {kyp})",
                    values)

        claims.append(per_pose_claim("positive_real", "passive at F_d → ż_d at every pose", rows, passive, say,
                                     lambda r: -r.passivity.freq_min_eig))
    return FeedbackCheck(claims=claims, K=K, gamma=None if gamma is None else float(gamma),
                         control_rate=None if control_rate is None else float(control_rate), poses=rows)
