"""The gains (13)–(15) of the law (11)/(39) and the shaped matrices (25)–(27) (Donaire et al.).

Proposition 1: a chosen ``(J_e, K_e)`` gives the gains, with the condition that
``D_e = D K⁻¹ K_e`` be symmetric and positive (semi)definite checked; Remark 1:
``(K_F, K_G)`` give ``(J_e, K_e, D_e)``.  Conventions: `impedance_synth.design.flexible`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from impedance_synth.core.validate import PSD_RTOL, SYM_RTOL, _asymmetry, as_square, check_psd, check_spd
from impedance_synth.core.claims import Claim, Value
from impedance_synth.core.errors import InputError
from impedance_synth.core.noise import noise_atol

__all__ = ["FlexibleDesign", "JOINT_UNITS", "ROUND_OFF_REL", "damping_of", "eigenvalue_value", "gains_from_shaped",
           "joint_units", "residual_value", "shaped_from_gains"]


#: The level below which a number that is zero in exact arithmetic means round-off, relative
#: to the scale of the matrices it is computed from (dimensionless).  The entries of the design
#: matrices are computed by a few products and solves of n×n matrices (n ≤ 7, condition numbers
#: ≲ 10³ here): their round-off is n·κ·ε ≲ 1e-12 of the largest entry, and 1e-10 leaves a factor
#: of 100 for another BLAS.  A relative residual (an asymmetry max |X − Xᵀ| / max |X|, the
#: relative difference of a round trip) has scale 1 and is held to 1e-10 absolutely, ten times
#: below the thresholds it is tested against (SYM_RTOL, 1e-9); an eigenvalue of a design matrix
#: to 1e-10 of the decade of the matrix's largest |eigenvalue| (`impedance_synth.core.noise`),
#: since the matrix itself is only defined to that much.  ``verify`` of a flexible-joint result
#: compares the stored matrices with the same floor.
ROUND_OFF_REL = 1e-10


#: Units of the inertia, stiffness and damping of a flexible-joint arm by the kind of its joints
#: (``"revolute"``: rad; ``"prismatic"``: m; ``"mixed"``: the entries of one matrix have
#: different units, and its eigenvalues have none).
JOINT_UNITS = {
    "revolute": {"inertia": "kg·m²", "stiffness": "N·m/rad", "damping": "N·m·s/rad"},
    "prismatic": {"inertia": "kg", "stiffness": "N/m", "damping": "N·s/m"},
    "mixed": {"inertia": "SI, mixed", "stiffness": "SI, mixed", "damping": "SI, mixed"},
}


def joint_units(kinds) -> str:
    """``"revolute"``, ``"prismatic"`` or ``"mixed"`` for a list of joint kinds (`Robot.joint_kinds`;
    a continuous joint is revolute)."""
    rot = {"revolute" if k in ("revolute", "continuous") else "prismatic" for k in kinds}
    return rot.pop() if len(rot) == 1 else ("revolute" if not rot else "mixed")


def _unit_text(unit: str) -> str:
    """A unit as printed after a number in a claim's detail (none for mixed units)."""
    return "" if unit == JOINT_UNITS["mixed"]["inertia"] else f" {unit}"


def _units(joints: str) -> dict:
    try:
        return JOINT_UNITS[joints]
    except KeyError:
        raise InputError(f"joints: expected one of {', '.join(JOINT_UNITS)}, got {joints!r}") from None


# --------------------------------------------------------------------------------------------
# Validation helpers
# --------------------------------------------------------------------------------------------


def _spd(name: str, value, n: int | None) -> np.ndarray:
    return check_spd(name, as_square(name, value, n))


def _eig_range(X: np.ndarray) -> tuple[float, float]:
    lam = np.linalg.eigvalsh(0.5 * (X + X.T))
    return float(lam[0]), float(lam[-1])


def eigenvalue_value(lam: float, scale: float, unit: str) -> Value:
    """An eigenvalue of a design matrix as a claim's value: :data:`ROUND_OFF_REL` of the decade of
    ``scale`` (the matrix's largest |eigenvalue|) absolutely, for an eigenvalue that is zero up to
    round-off (D_e of a singular D)."""
    return Value(float(lam), unit, atol=noise_atol(ROUND_OFF_REL, scale))


def residual_value(r: float) -> Value:
    """A relative residual (scale 1) as a claim's value, held to :data:`ROUND_OFF_REL` absolutely."""
    return Value(float(r), atol=ROUND_OFF_REL)


def _definiteness_claims(name: str, X: np.ndarray, *, strict: bool, what: str, unit: str) -> list[Claim]:
    asym = _asymmetry(X)
    lo, hi = _eig_range(X)
    sym_ok = asym <= SYM_RTOL
    scale = max(abs(lo), abs(hi))
    floor = PSD_RTOL * max(scale, np.finfo(float).tiny)
    pos_ok = sym_ok and (lo > floor if strict else lo >= -floor)
    sign = "≻ 0" if strict else "⪰ 0"
    return [
        Claim(f"{name} symmetric", bool(sym_ok), f"max |{name} − {name}ᵀ| / max |{name}| = {{asym:.3g}} (≤ {{tol:g}})",
              values={"asym": residual_value(asym), "tol": SYM_RTOL}),
        Claim(f"{name} {sign} ({what})", bool(pos_ok), f"eigenvalues of sym({name}) in [{{lo:.6g}}, {{hi:.6g}}]{_unit_text(unit)}",
              values={"lo": eigenvalue_value(lo, scale, unit), "hi": eigenvalue_value(hi, scale, unit)}),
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


def _conditions(J_e, K_e, D_e, joints: str = "revolute") -> list[Claim]:
    """The conditions of Proposition 1 as claims; their numbers are values in the units of ``joints``."""
    units = _units(joints)
    claims = _definiteness_claims("J_e", J_e, strict=True, what="shaped inertia", unit=units["inertia"])
    claims += _definiteness_claims("K_e", K_e, strict=True, what="shaped stiffness", unit=units["stiffness"])
    claims += _definiteness_claims("D_e", D_e, strict=False, what="shaped damping", unit=units["damping"])
    lo, hi = _eig_range(D_e)
    scale = max(abs(lo), abs(hi))
    # positive definite beyond round-off: the floor of the strict conditions above, so that a
    # singular D_e (a joint without damping) is not "≻ 0" by the sign of its round-off
    pd = bool(claims[-2].holds and lo > PSD_RTOL * max(scale, np.finfo(float).tiny))
    claims.append(Claim("D_e ≻ 0 (Proposition 1 asks for it; D = 0 gives a lossless joint)", pd,
                        f"λ_min(sym D_e) = {{lo:.6g}}{_unit_text(units['damping'])}",
                        values={"lo": eigenvalue_value(lo, scale, units["damping"])},
                        required=False))
    return claims


def gains_from_shaped(M, J, K, D, J_e, K_e, *, check: bool = True, joints: str = "revolute") -> FlexibleDesign:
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
    joints : {"revolute", "prismatic", "mixed"}
        The kind of the joints (`joint_units`), for the units of the numbers in ``conditions``.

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
                          conditions=_conditions(J_e, K_e, D_e, joints), source="shaped")


def shaped_from_gains(M, J, K, D, K_F, K_G, *, joints: str = "revolute") -> FlexibleDesign:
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
    joints : {"revolute", "prismatic", "mixed"}
        As in :func:`gains_from_shaped`.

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
                          conditions=_conditions(J_e, K_e, D_e, joints), source="gains")
