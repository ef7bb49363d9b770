"""Force and state feedback for flexible-joint robots (Donaire et al.), pure math.

The robot is the flexible-joint model (1)–(2) of Donaire, Villani, Ficuciello, Tomassini &
Siciliano, "Force and state-feedback control for robots with non-collocated environmental and
actuator forces"::

    M(q) q̈ + C(q, q̇) q̇ − K(θ − q) − D(θ̇ − q̇) + ∇V(q) = τ_e        (link, 1)
    J θ̈ + K(θ − q) + D(θ̇ − q̇) = τ                                   (motor, 2)

and the control law (11) (linear case) or (39) (with the Coriolis term)::

    τ = K_F τ_e − K_G τ_a − K_F (C(q, q̇) q̇ + ∇V(q)) + K_H τ_u,    τ_a = K(θ − q) + D(θ̇ − q̇)  (12)

shapes the closed loop into a flexible-joint robot with motor inertia ``J_e``, joint stiffness
``K_e`` and joint damping ``D_e`` acting on the new motor coordinate φ (18) — eqs (28)–(29)::

    M q̈ + C q̇ − K_e(φ − q) − D_e(φ̇ − q̇) + ∇V(q) = τ_e
    J_e φ̈ + K_e(φ − q) + D_e(φ̇ − q̇) = τ_u

This module gives

* :func:`gains_from_shaped` — the gains (13)–(15) from a chosen ``(J_e, K_e)``, with the condition
  of Proposition 1 that ``D_e = D K⁻¹ K_e`` be symmetric and positive (semi)definite checked;
* :func:`shaped_from_gains` — the inverse map (25)–(27) from ``(K_F, K_G)`` (Remark 1);
* :func:`open_loop_ph`, :func:`closed_loop_ph` — the port-Hamiltonian forms (5)–(6) and
  (16)–(17); :func:`controlled_plant` — the plant (7)–(10) under the law (11), built from those
  equations alone; :func:`coordinate_change` — the map (18)–(19) between the two state vectors;
* :func:`closed_loop_model` and :func:`one_dof_model` — the linear closed loop with the outer
  loop (44) (``τ_u = −K_φ(φ − φ_d) − D_φ φ̇ + ḡ(φ)``), n DoF and one DoF, whose port
  ``τ_e → q̇`` the analysis module studies.

Conventions
-----------
* K is a stiffness and D a damping everywhere, as in the paper's (1)–(2), (16), (44) and (45).
  The paper's target dynamics (3) are the exception: they print ``M_d q̈ + K_d q̇ + D_d q`` and
  call K_d the stiffness.  This toolbox writes (3) as ``M_d q̈ + D_d q̇ + K_d q = τ_e`` (D_d
  damping, K_d stiffness), see :func:`impedance_synth.analysis.admittance.desired_admittance`.
* All matrices are constant, SI units: J, J_e in kg·m² (kg for a prismatic joint), K, K_e in
  N·m/rad (N/m), D, D_e in N·m·s/rad (N·s/m); the gains K_F, K_G, K_H are dimensionless
  when M and J have the same units.
* For a configuration-dependent M(q) (Proposition 2, law (39)) the gains K_F and K_G of (13),
  (14) depend on q through M(q)⁻¹; the functions here take the M at which they are evaluated
  (a constant M, or M(q*) at a pose).  ``J_e, K_e, D_e`` and ``K_H`` do not depend on M.
* The law (11) needs τ_e and τ_a: a force/torque sensor at the port and joint torque sensors.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from impedance_synth.core.validate import PSD_RTOL, SYM_RTOL, _asymmetry, as_square, check_psd, check_spd
from impedance_synth.core.claims import Claim
from impedance_synth.core.errors import InputError

__all__ = [
    "FlexibleDesign",
    "PortHamiltonianModel",
    "LinearSystem",
    "damping_of",
    "gains_from_shaped",
    "shaped_from_gains",
    "coordinate_change",
    "closed_loop_coordinates",
    "open_loop_ph",
    "closed_loop_ph",
    "controlled_plant",
    "closed_loop_model",
    "one_dof_model",
    "closed_loop_storage",
]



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


# --------------------------------------------------------------------------------------------
# Port-Hamiltonian forms and the coordinate change
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PortHamiltonianModel:
    """A linear port-Hamiltonian system ``ẋ = (𝒥 − ℛ) 𝒬 x + 𝒢 u``, ``y = 𝒢ᵀ 𝒬 x``, ``H = ½ xᵀ 𝒬 x``.

    Attributes
    ----------
    interconnection : ndarray, shape (N, N)
        Skew-symmetric 𝒥 (the paper's block matrix of (5) and (16) without its D blocks).
    dissipation : ndarray, shape (N, N)
        ℛ = [[0, 0], [0, [[D, −D], [−D, D]]]]-type block, symmetric PSD for a passive design.
    hessian : ndarray, shape (N, N)
        𝒬 = ∇²H; for (17) ``blkdiag([[K_e + K_q, −K_e], [−K_e, K_e]], M⁻¹, J_e⁻¹)``.
    input_matrix : ndarray, shape (N, m)
        𝒢; the outputs ``𝒢ᵀ ∇H`` are the power-conjugate velocities (q̇, φ̇).
    states, inputs, outputs : tuple of str
        Names, e.g. ``("q1", "phi1", "p1", "z1")``, ``("tau_e1", "tau_u1")``, ``("qd1", "phid1")``.
    """

    interconnection: np.ndarray
    dissipation: np.ndarray
    hessian: np.ndarray
    input_matrix: np.ndarray
    states: tuple[str, ...] = ()
    inputs: tuple[str, ...] = ()
    outputs: tuple[str, ...] = ()

    @property
    def A(self) -> np.ndarray:
        """State matrix ``(𝒥 − ℛ) 𝒬``."""
        return (self.interconnection - self.dissipation) @ self.hessian

    @property
    def B(self) -> np.ndarray:
        """Input matrix 𝒢."""
        return self.input_matrix

    @property
    def C(self) -> np.ndarray:
        """Output matrix ``𝒢ᵀ 𝒬`` (velocities at the ports)."""
        return self.input_matrix.T @ self.hessian

    def hamiltonian(self, x) -> np.ndarray:
        """Storage ``H = ½ xᵀ 𝒬 x`` for one state (shape (N,)) or many (shape (T, N)), J."""
        x = np.asarray(x, dtype=float)
        return 0.5 * np.einsum("...i,ij,...j->...", x, self.hessian, x)

    def port(self, inputs) -> PortHamiltonianModel:
        """The same system with only the named inputs (and their conjugate outputs)."""
        idx = [self.inputs.index(u) for u in inputs]
        return PortHamiltonianModel(self.interconnection, self.dissipation, self.hessian, self.input_matrix[:, idx],
                                    self.states, tuple(self.inputs[i] for i in idx),
                                    tuple(self.outputs[i] for i in idx) if self.outputs else ())


@dataclass(frozen=True)
class LinearSystem:
    """``ẋ = A x + B u`` with named states and inputs (the controlled plant of Proposition 1)."""

    A: np.ndarray
    B: np.ndarray
    states: tuple[str, ...] = ()
    inputs: tuple[str, ...] = ()


def _names(prefix: str, n: int) -> list[str]:
    return [f"{prefix}{i + 1}" for i in range(n)]


def _mechanical_ph(M, Jm, Ks, Ds, K_link, K_motor, D_motor, labels) -> PortHamiltonianModel:
    """Two masses M (link) and Jm (motor) joined by (Ks, Ds), optional springs/damper to ground."""
    n = M.shape[0]
    Z, I = np.zeros((n, n)), np.eye(n)
    Jint = np.block([[Z, Z, I, Z], [Z, Z, Z, I], [-I, Z, Z, Z], [Z, -I, Z, Z]])
    R = np.block([[Z, Z, Z, Z], [Z, Z, Z, Z], [Z, Z, Ds, -Ds], [Z, Z, -Ds, Ds + D_motor]])
    Q = np.block([
        [Ks + K_link, -Ks, Z, Z],
        [-Ks, Ks + K_motor, Z, Z],
        [Z, Z, np.linalg.inv(M), Z],
        [Z, Z, Z, np.linalg.inv(Jm)],
    ])
    G = np.block([[Z, Z], [Z, Z], [I, Z], [Z, I]])
    pos, mot, mom, mmom, u1, u2, y1, y2 = labels
    states = tuple(_names(pos, n) + _names(mot, n) + _names(mom, n) + _names(mmom, n))
    return PortHamiltonianModel(Jint, R, Q, G, states, tuple(_names(u1, n) + _names(u2, n)),
                                tuple(_names(y1, n) + _names(y2, n)))


def _K_link(K_link, n) -> np.ndarray:
    return np.zeros((n, n)) if K_link is None else as_square("K_link", K_link, n)


def open_loop_ph(M, J, K, D, *, K_link=None) -> PortHamiltonianModel:
    """The robot (1)–(2) under assumption A1 in port-Hamiltonian form, eqs (5)–(6).

    State ``x = (q, θ, p, s)`` with ``p = M q̇``, ``s = J θ̇``; inputs ``(τ_e, τ)``; outputs
    ``(q̇, θ̇)``; ``H_OL = ½pᵀM⁻¹p + ½sᵀJ⁻¹s + ½(θ − q)ᵀK(θ − q) + ½qᵀK_link q``.

    Parameters
    ----------
    M, J, K, D : array_like, shape (n, n)
        Constant link inertia, motor inertia, joint stiffness and damping (SI).
    K_link : array_like, shape (n, n), optional
        Hessian of the potential V at the pose (∂g/∂q, N·m/rad); zero for horizontal motion.
    """
    M, J, K, D = _robot_matrices(M, J, K, D)
    n = M.shape[0]
    Z = np.zeros((n, n))
    return _mechanical_ph(M, J, K, D, _K_link(K_link, n), Z, Z,
                          ("q", "theta", "p", "s", "tau_e", "tau", "qd", "thetad"))


def closed_loop_ph(design: FlexibleDesign, *, K_link=None) -> PortHamiltonianModel:
    """The closed loop of Proposition 1 in port-Hamiltonian form, eqs (16)–(17).

    State ``x = (q, φ, p, z)`` with φ of (18) and z of (19) (``z = J_e φ̇``); inputs
    ``(τ_e, τ_u)``; outputs ``(q̇, φ̇)``; ``H_CL = ½pᵀM⁻¹p + ½zᵀJ_e⁻¹z + ½(φ − q)ᵀK_e(φ − q) +
    ½qᵀK_link q``.  Its dissipation block is ``[[D_e, −D_e], [−D_e, D_e]]``.
    """
    n = design.n
    Z = np.zeros((n, n))
    return _mechanical_ph(design.M, design.J_e, design.K_e, design.D_e, _K_link(K_link, n), Z, Z,
                          ("q", "phi", "p", "z", "tau_e", "tau_u", "qd", "phid"))


def controlled_plant(design: FlexibleDesign, *, K_link=None) -> LinearSystem:
    """The robot (7)–(10) under the control law (11), written from those equations alone.

    State ``x = (q, θ, p, s)``, inputs ``(τ_e, τ_u)``.  With ``τ_a = K(θ − q) + D(J⁻¹s − M⁻¹p)``
    (12) and ``∇V = K_link q``::

        q̇ = M⁻¹p,  θ̇ = J⁻¹s,  ṗ = −K_link q + τ_a + τ_e,
        ṡ = −τ_a + K_F τ_e − K_G τ_a − K_F K_link q + K_H τ_u.

    In the coordinates of :func:`coordinate_change` its state matrix is that of (16)
    (:func:`closed_loop_ph`): ``T A T⁻¹ = (𝒥 − ℛ)𝒬`` and ``T B = 𝒢``.
    """
    n = design.n
    Kl = _K_link(K_link, n)
    M, J, K, D = design.M, design.J, design.K, design.D
    Mi, Ji = np.linalg.inv(M), np.linalg.inv(J)
    Z, I = np.zeros((n, n)), np.eye(n)
    Ta = np.hstack([-K, K, -D @ Mi, D @ Ji])                   # τ_a = Ta x, eq. (12)
    Eq = np.hstack([I, Z, Z, Z])                                # q = Eq x
    A = np.vstack([
        np.hstack([Z, Z, Mi, Z]),                               # (7)
        np.hstack([Z, Z, Z, Ji]),                               # (8)
        -Kl @ Eq + Ta,                                          # (9)
        -Ta - design.K_G @ Ta - design.K_F @ Kl @ Eq,           # (10) with (11)
    ])
    B = np.vstack([np.hstack([Z, Z]), np.hstack([Z, Z]), np.hstack([I, Z]), np.hstack([design.K_F, design.K_H])])
    states = tuple(_names("q", n) + _names("theta", n) + _names("p", n) + _names("s", n))
    return LinearSystem(A, B, states, tuple(_names("tau_e", n) + _names("tau_u", n)))


def coordinate_change(design: FlexibleDesign) -> np.ndarray:
    """Matrix T with ``(q, φ, p, z) = T (q, θ, p, s)``, eqs (18)–(19).

    ``φ = K_e⁻¹(K_e − K) q + K_e⁻¹K θ``, ``z = J_e K_e⁻¹(K_e − K) M⁻¹ p + J_e K_e⁻¹ K J⁻¹ s``.

    Returns
    -------
    ndarray, shape (4n, 4n)
    """
    n = design.n
    Z, I = np.zeros((n, n)), np.eye(n)
    Kei = np.linalg.inv(design.K_e)
    Ta = Kei @ (design.K_e - design.K)
    Tb = Kei @ design.K
    return np.block([
        [I, Z, Z, Z],
        [Ta, Tb, Z, Z],
        [Z, Z, I, Z],
        [Z, Z, design.J_e @ Ta @ np.linalg.inv(design.M), design.J_e @ Tb @ np.linalg.inv(design.J)],
    ])


def closed_loop_coordinates(K, K_e, q, theta, qd=None, thetad=None):
    """φ of eq. (18)/(42) and φ̇ from link and motor positions (and velocities).

    Parameters
    ----------
    K, K_e : array_like, shape (n, n)
        Physical and shaped joint stiffness.
    q, theta : array_like, shape (n,) or (T, n)
        Link and motor positions, rad.
    qd, thetad : array_like, same shape, optional
        Velocities, rad/s.

    Returns
    -------
    phi : ndarray
    phid : ndarray or None
        ``φ̇ = K_e⁻¹(K_e − K) q̇ + K_e⁻¹K θ̇`` (= J_e⁻¹ z, eq. (21)).
    """
    K = as_square("K", K)
    K_e = as_square("K_e", K_e, K.shape[0])
    Ta = np.linalg.solve(K_e, K_e - K)
    Tb = np.linalg.solve(K_e, K)
    q, theta = np.asarray(q, dtype=float), np.asarray(theta, dtype=float)
    phi = q @ Ta.T + theta @ Tb.T
    phid = None
    if qd is not None and thetad is not None:
        phid = np.asarray(qd, dtype=float) @ Ta.T + np.asarray(thetad, dtype=float) @ Tb.T
    return phi, phid


def closed_loop_storage(M, J_e, K_e, q, phi, qd, phid, V=0.0):
    """Storage ``H_CL`` (17) / ``H_NCL`` (41) in velocity form, J.

    ``H = ½ q̇ᵀM(q)q̇ + ½ φ̇ᵀJ_eφ̇ + ½ (φ − q)ᵀK_e(φ − q) + V(q)`` (``p = M q̇``, ``z = J_e φ̇``).

    Parameters
    ----------
    M : array_like, shape (n, n) or (T, n, n)
        Link inertia (at each sample for a configuration-dependent M).
    J_e, K_e : array_like, shape (n, n)
    q, phi, qd, phid : array_like, shape (n,) or (T, n)
    V : float or array_like, shape (T,)
        Potential energy V(q), J.
    """
    M = np.asarray(M, dtype=float)
    J_e, K_e = np.asarray(J_e, dtype=float), np.asarray(K_e, dtype=float)
    q, phi, qd, phid = (np.asarray(a, dtype=float) for a in (q, phi, qd, phid))
    e = phi - q
    kin = 0.5 * np.einsum("...i,...ij,...j->...", qd, M, qd)
    mot = 0.5 * np.einsum("...i,ij,...j->...", phid, J_e, phid)
    spring = 0.5 * np.einsum("...i,ij,...j->...", e, K_e, e)
    return kin + mot + spring + np.asarray(V, dtype=float)


# --------------------------------------------------------------------------------------------
# Linear closed-loop models with the outer loop (44)
# --------------------------------------------------------------------------------------------


def closed_loop_model(design: FlexibleDesign, *, K_phi=None, D_phi=None, K_link=None, G_motor=None
                      ) -> PortHamiltonianModel:
    """The linear(ised) closed loop (28)–(29) with the outer loop (44), n DoF.

    With ``τ_u = −K_φ(φ − φ_d) − D_φ φ̇ + ḡ(φ)`` (44) linearised about the equilibrium::

        M q̈ + K_link Δq − K_e(Δφ − Δq) − D_e(φ̇ − q̇) = τ_e
        J_e φ̈ + K_e(Δφ − Δq) + D_e(φ̇ − q̇) + (K_φ − G_motor) Δφ + D_φ φ̇ = 0

    in port-Hamiltonian form, state ``(q, φ, p, z)``, input τ_e, output q̇ (the admittance port).

    Parameters
    ----------
    design : FlexibleDesign
    K_phi : array_like, shape (n, n), optional
        Stiffness of the outer loop (44), N·m/rad (N/m); default 0 (τ_u = 0, which gives (31)).
    D_phi : array_like, shape (n, n), optional
        Damping of the outer loop (44), N·m·s/rad; default 0.
    K_link : array_like, shape (n, n), optional
        Hessian ∂g/∂q of the potential at the pose, N·m/rad; default 0 (horizontal motion).
    G_motor : array_like, shape (n, n), optional
        Jacobian ∂ḡ/∂φ of the gravity compensation at the equilibrium, N·m/rad; default 0.

    Returns
    -------
    PortHamiltonianModel
        One input ``tau_e`` block (n inputs), outputs q̇.  Its state matrix is
        ``(𝒥 − ℛ)𝒬``; ``𝒬`` is the Hessian of ``H_CL + ½φᵀ(K_φ − G_motor)φ``.
    """
    n = design.n
    Kphi = np.zeros((n, n)) if K_phi is None else as_square("K_phi", K_phi, n)
    Dphi = np.zeros((n, n)) if D_phi is None else as_square("D_phi", D_phi, n)
    Gm = np.zeros((n, n)) if G_motor is None else as_square("G_motor", G_motor, n)
    model = _mechanical_ph(design.M, design.J_e, design.K_e, design.D_e, _K_link(K_link, n), Kphi - Gm, Dphi,
                           ("q", "phi", "p", "z", "tau_e", "tau_u", "qd", "phid"))
    return model.port(_names("tau_e", n))


def one_dof_model(M: float, J: float, K: float, D: float, K_F: float, K_G: float, *,
                  K_phi: float = 0.0, D_phi: float = 0.0) -> tuple[FlexibleDesign, PortHamiltonianModel]:
    """The one-DoF closed loop of §IV-A: gains (K_F, K_G) by (25)–(27), outer loop (44).

    Parameters
    ----------
    M, J : float
        Link and motor mass (or inertia), kg.
    K, D : float
        Joint stiffness N/m and damping N·s/m.
    K_F, K_G : float
        Gains of the law (11).
    K_phi, D_phi : float
        Gains of (44), N/m and N·s/m (0 for the admittance (31)).

    Returns
    -------
    design : FlexibleDesign
    model : PortHamiltonianModel
        4 states ``(q, φ, p, z)``, input τ_e, output q̇.
    """
    design = shaped_from_gains(M, J, K, D, K_F, K_G)
    return design, closed_loop_model(design, K_phi=K_phi, D_phi=D_phi)
