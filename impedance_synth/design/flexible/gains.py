"""The gains (13)–(15) of the law (11)/(39) and the shaped matrices (25)–(27) (Donaire et al.).

Proposition 1: a chosen ``(J_e, K_e)`` gives the gains, with the condition that
``D_e = D K⁻¹ K_e`` be symmetric and positive (semi)definite checked; Remark 1:
``(K_F, K_G)`` give ``(J_e, K_e, D_e)``.  Conventions: `impedance_synth.design.flexible`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from impedance_synth.core.validate import PSD_RTOL, SYM_RTOL, _asymmetry, as_square, check_psd, check_spd
from impedance_synth.core.claims import Claim
from impedance_synth.core.errors import InputError

__all__ = ["FlexibleDesign", "damping_of", "gains_from_shaped", "shaped_from_gains"]


# --------------------------------------------------------------------------------------------
# Validation helpers
# --------------------------------------------------------------------------------------------


def _spd(name: str, value, n: int | None) -> np.ndarray:
    return check_spd(name, as_square(name, value, n))


def _eig_range(X: np.ndarray) -> tuple[float, float]:
    lam = np.linalg.eigvalsh(0.5 * (X + X.T))
    return float(lam[0]), float(lam[-1])


def _definiteness_claims(name: str, X: np.ndarray, *, strict: bool, what: str) -> list[Claim]:
    asym = _asymmetry(X)
    lo, hi = _eig_range(X)
    sym_ok = asym <= SYM_RTOL
    floor = PSD_RTOL * max(abs(lo), abs(hi), np.finfo(float).tiny)
    pos_ok = sym_ok and (lo > floor if strict else lo >= -floor)
    sign = "≻ 0" if strict else "⪰ 0"
    return [
        Claim(f"{name} symmetric", sym_ok, f"max |{name} − {name}ᵀ| / max |{name}| = {asym:.3g}"),
        Claim(f"{name} {sign} ({what})", bool(pos_ok), f"eigenvalues of sym({name}) in [{lo:.6g}, {hi:.6g}]"),
    ]


# --------------------------------------------------------------------------------------------
# The design: gains (13)–(15) and shaped matrices (25)–(27)
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FlexibleDesign:
    """Gains of the law (11)/(39) and the closed loop (J_e, K_e, D_e) they shape.

    Attributes
    ----------
    K_F : ndarray, shape (n, n)
        Feedback of the external torque τ_e, eq. (13); for a configuration-dependent M it is
        the value at the M given.
    K_G : ndarray, shape (n, n)
        Feedback of the joint torque τ_a, eq. (14).
    K_H : ndarray, shape (n, n)
        Gain of the outer-loop input τ_u, eq. (15); ``K_H = K_F + K_G + I`` (from (14)).
    J_e : ndarray, shape (n, n)
        Shaped motor inertia, kg·m² (or kg).
    K_e : ndarray, shape (n, n)
        Shaped joint stiffness, N·m/rad (or N/m).
    D_e : ndarray, shape (n, n)
        Shaped joint damping ``D K⁻¹ K_e``, N·m·s/rad (or N·s/m).
    M, J, K, D : ndarray, shape (n, n)
        Link inertia (at which K_F, K_G were computed), motor inertia, joint stiffness and
        damping of the robot.
    conditions : list of Claim
        The conditions of Proposition 1: J_e, K_e symmetric positive definite; D_e symmetric
        and positive semidefinite (required), positive definite (information: the paper asks
        for it, but its §IV-B uses D = 0, hence D_e = 0).
    source : str
        ``"shaped"`` (from (J_e, K_e) by (13)–(15)) or ``"gains"`` (from (K_F, K_G) by (25)–(27)).
    """

    K_F: np.ndarray
    K_G: np.ndarray
    K_H: np.ndarray
    J_e: np.ndarray
    K_e: np.ndarray
    D_e: np.ndarray
    M: np.ndarray
    J: np.ndarray
    K: np.ndarray
    D: np.ndarray
    conditions: list[Claim] = field(default_factory=list)
    source: str = "shaped"

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.M.shape[0]

    @property
    def admissible(self) -> bool:
        """Every required condition of Proposition 1 holds."""
        return all(c.holds for c in self.conditions if c.required)

    @property
    def d_e_asymmetry(self) -> float:
        """``max |D_e − D_eᵀ| / max |D_e|`` (0 when D = 0)."""
        return _asymmetry(self.D_e)

    @property
    def d_e_min_eig(self) -> float:
        """Smallest eigenvalue of the symmetric part of D_e, N·m·s/rad."""
        return _eig_range(self.D_e)[0]

    def summary(self) -> str:
        """The conditions, one per line."""
        return "\n".join([f"flexible-joint design ({self.source}), n = {self.n}"] + [f"  {c}" for c in self.conditions])

    def to_dict(self) -> dict:
        """JSON-ready dict: matrices as lists of lists, conditions as dicts."""
        return {
            "K_F": self.K_F.tolist(), "K_G": self.K_G.tolist(), "K_H": self.K_H.tolist(),
            "J_e": self.J_e.tolist(), "K_e": self.K_e.tolist(), "D_e": self.D_e.tolist(),
            "M": self.M.tolist(), "J": self.J.tolist(), "K": self.K.tolist(), "D": self.D.tolist(),
            "conditions": [c.to_dict() for c in self.conditions], "source": self.source,
        }


def _robot_matrices(M, J, K, D) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    M = as_square("M", M)
    n = M.shape[0]
    M = check_spd("M", M)
    return M, _spd("J", J, n), _spd("K", K, n), check_psd("D", D, n)


def damping_of(D, K, K_e) -> np.ndarray:
    """Shaped damping ``D_e = D K⁻¹ K_e`` (Proposition 1), shape (n, n), N·m·s/rad.

    Not symmetrised: whether it is symmetric is a condition on the choice of K_e.
    """
    K = as_square("K", K)
    n = K.shape[0]
    return as_square("D", D, n) @ np.linalg.solve(K, as_square("K_e", K_e, n))


def _conditions(J_e, K_e, D_e) -> list[Claim]:
    claims = _definiteness_claims("J_e", J_e, strict=True, what="shaped inertia")
    claims += _definiteness_claims("K_e", K_e, strict=True, what="shaped stiffness")
    claims += _definiteness_claims("D_e", D_e, strict=False, what="shaped damping")
    lo = _eig_range(D_e)[0]
    pd = bool(claims[-2].holds and lo > 0)
    claims.append(Claim("D_e ≻ 0 (Proposition 1 asks for it; D = 0 gives a lossless joint)", pd,
                        f"λ_min(sym D_e) = {lo:.6g}", required=False))
    return claims


def gains_from_shaped(M, J, K, D, J_e, K_e, *, check: bool = True) -> FlexibleDesign:
    """Gains K_F, K_G, K_H of the law (11)/(39) that shape the closed loop into (J_e, K_e, D_e).

    Donaire et al., Proposition 1, eqs (13)–(15)::

        K_F = −J K⁻¹ (K_e − K) M⁻¹,   K_G = J K⁻¹ K_e J_e⁻¹ − K_F − I,   K_H = J K⁻¹ K_e J_e⁻¹,

    with ``D_e = D K⁻¹ K_e``.

    Parameters
    ----------
    M : array_like, shape (n, n)
        Link inertia (constant, assumption A1, or M(q*) at a pose), kg·m².
    J : array_like, shape (n, n)
        Motor inertia (reflected to the link side), kg·m², SPD.
    K : array_like, shape (n, n)
        Joint stiffness, N·m/rad, SPD.
    D : array_like, shape (n, n)
        Joint damping, N·m·s/rad, symmetric positive semidefinite.
    J_e : array_like, shape (n, n)
        Desired (shaped) motor inertia, SPD.
    K_e : array_like, shape (n, n)
        Desired (shaped) joint stiffness, SPD.
    check : bool
        Raise ``ValueError`` unless ``D_e = D K⁻¹ K_e`` is symmetric positive semidefinite (the
        condition of Proposition 1).  With ``check=False`` the design is returned and the
        failing condition is in ``conditions``.

    A number stands for a 1×1 matrix (n = 1), a vector for a diagonal matrix.

    Returns
    -------
    FlexibleDesign

    Raises
    ------
    ValueError, DimensionError
        A matrix has the wrong shape, M, J, K, J_e or K_e is not SPD, D is not symmetric PSD,
        or (with ``check``) D_e is not symmetric PSD; the message names the matrix.
    """
    M, J, K, D = _robot_matrices(M, J, K, D)
    n = M.shape[0]
    J_e = _spd("J_e", J_e, n)
    K_e = _spd("K_e", K_e, n)
    D_e = D @ np.linalg.solve(K, K_e)
    if check:
        asym = _asymmetry(D_e)
        if asym > SYM_RTOL:
            raise InputError(
                f"D_e = D K⁻¹ K_e must be symmetric (Donaire et al., Proposition 1): max |D_e − D_eᵀ| / max |D_e| = "
                f"{asym:.3g}; choose K_e with D K⁻¹ K_e symmetric, e.g. K_e = c·K, or D, K and K_e diagonal"
            )
        lo = _eig_range(D_e)[0]
        if lo < -PSD_RTOL * max(1.0, float(np.max(np.abs(D_e)))):
            raise InputError(f"D_e = D K⁻¹ K_e must be positive semidefinite (Proposition 1), smallest eigenvalue {lo:.6g}")
    I = np.eye(n)
    JKinv = J @ np.linalg.inv(K)
    K_F = -JKinv @ (K_e - K) @ np.linalg.inv(M)                 # (13)
    K_H = JKinv @ K_e @ np.linalg.inv(J_e)                       # (15)
    K_G = K_H - K_F - I                                          # (14)
    return FlexibleDesign(K_F=K_F, K_G=K_G, K_H=K_H, J_e=J_e, K_e=K_e, D_e=D_e, M=M, J=J, K=K, D=D,
                          conditions=_conditions(J_e, K_e, D_e), source="shaped")


def shaped_from_gains(M, J, K, D, K_F, K_G) -> FlexibleDesign:
    """The closed loop (J_e, K_e, D_e) that the gains (K_F, K_G) produce — Remark 1, (25)–(27)::

        J_e = (K_F + K_G + I)⁻¹ (J − K_F M),   K_e = K J⁻¹ (J − K_F M),   D_e = D J⁻¹ (J − K_F M),

    and ``K_H = K_F + K_G + I`` (eq. (14) solved for K_H with (15)).

    Any gains are accepted (the point is to explore both sides of the passivity boundary): the
    conditions of Proposition 1 (J_e, K_e SPD, D_e symmetric PSD) are reported in
    ``conditions``, not enforced.  For n = 1 and K_G = 0 they hold iff ``−1 < K_F < J/M``
    (Remark 2).

    Parameters
    ----------
    M, J, K, D : array_like, shape (n, n)
        As in :func:`gains_from_shaped`.
    K_F, K_G : array_like, shape (n, n)
        Gains of the law (11); numbers for n = 1, vectors for diagonal gains.

    Returns
    -------
    FlexibleDesign

    Raises
    ------
    ValueError
        ``K_F + K_G + I`` is singular: J_e of (25) does not exist (infinite shaped inertia,
        the boundary ``K_F + K_G = −1`` of the passivity region for n = 1).
    """
    M, J, K, D = _robot_matrices(M, J, K, D)
    n = M.shape[0]
    K_F = as_square("K_F", K_F, n)
    K_G = as_square("K_G", K_G, n)
    I = np.eye(n)
    K_H = K_F + K_G + I
    if np.linalg.cond(K_H) > 1e12:
        raise InputError(
            f"K_F + K_G + I is singular (condition number {np.linalg.cond(K_H):.3g}): J_e of eq. (25) does not "
            "exist; for one joint this is the boundary K_F + K_G = −1 of the passivity region"
        )
    E = J - K_F @ M                                             # J − K_F M
    J_e = np.linalg.solve(K_H, E)                               # (25)
    K_e = K @ np.linalg.solve(J, E)                             # (26)
    D_e = D @ np.linalg.solve(J, E)                             # (27)
    return FlexibleDesign(K_F=K_F, K_G=K_G, K_H=K_H, J_e=J_e, K_e=K_e, D_e=D_e, M=M, J=J, K=K, D=D,
                          conditions=_conditions(J_e, K_e, D_e), source="gains")
