"""Port-Hamiltonian forms of the flexible-joint robot, open and closed loop (Donaire et al.).

The forms (5)–(6) and (16)–(17), the plant (7)–(10) under the law (11), the
coordinate change (18)–(19), the closed-loop storage, and the linear closed
loop with the outer loop (44), n DoF and one DoF (§IV-A).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from impedance_synth.core.validate import as_square
from impedance_synth.design.flexible.gains import FlexibleDesign, _robot_matrices, shaped_from_gains

__all__ = [
    "PortHamiltonianModel",
    "LinearSystem",
    "open_loop_ph",
    "closed_loop_ph",
    "controlled_plant",
    "coordinate_change",
    "closed_loop_coordinates",
    "closed_loop_storage",
    "closed_loop_model",
    "one_dof_model",
]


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
