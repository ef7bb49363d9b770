"""The admittance τ_e → q̇ of a flexible-joint closed loop and its passivity region (Donaire et al., §III-C, §IV-A).

* :func:`admittance` — the transfer matrix ``Y(s) = L[q̇]/L[τ_e]`` of a linear closed-loop
  model (n × n); :func:`admittance_1dof` — the same for one DoF as a rational function, eq. (31)
  when the outer loop (44) is off; :func:`desired_admittance` — the target (4);
  :func:`admittance_error` — how far Y is from it.
* Is Y positive real?  That test is
  :func:`impedance_synth.analysis.positive_real.positive_real` (frequency test and KYP LMI, with
  the pole at s = 0 of (31) and other imaginary-axis poles handled).
* :func:`passivity_margin` — how far a design is inside the passivity region, dimensionless;
  :func:`passivity_region` — the region in (K_F, K_G) for one DoF (the paper's −1 < K_F < J/M
  at K_G = 0).  The same region found by the numerical test on a grid is
  :func:`impedance_synth.workflows.studies.passivity_map`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np

from impedance_synth.analysis.realization import as_statespace, square_system
from impedance_synth.core.errors import DimensionError, InputError
from impedance_synth.core.validate import check_psd, check_spd
from impedance_synth.opspace.plant import state_matrix

__all__ = [
    "PassivityRegion",
    "admittance",
    "admittance_1dof",
    "desired_admittance",
    "admittance_error",
    "passivity_margin",
    "passivity_region",
]


# --------------------------------------------------------------------------------------------
# Transfer functions
# --------------------------------------------------------------------------------------------


def admittance(model) -> control.StateSpace:
    """Admittance ``Y(s) = L[q̇](s) / L[τ_e](s)`` of a linear closed-loop model, n × n.

    Parameters
    ----------
    model : PortHamiltonianModel, control.StateSpace or (A, B, C[, D])
        E.g. :func:`impedance_synth.design.flexible.closed_loop_model` (input τ_e, output q̇).

    Returns
    -------
    control.StateSpace
        Same realization (not reduced), inputs τ_e (N·m), outputs q̇ (rad/s).
    """
    return square_system(model)


def admittance_1dof(M: float, J_e: float, K_e: float, D_e: float, K_phi: float = 0.0, D_phi: float = 0.0
                    ) -> control.TransferFunction:
    """Admittance of the one-DoF closed loop (28)–(29) with the outer loop (44).

    With ``a(s) = D_e s + K_e`` (the shaped joint) and ``b(s) = J_e s² + D_φ s + K_φ`` (the shaped
    motor held by (44))::

        Y(s) = s (a + b) / (M s² (a + b) + a b).

    For ``K_φ = D_φ = 0`` this is eq. (31) (a common factor s cancelled)::

        Y(s) = (J_e s² + D_e s + K_e) / (s [J_e M s² + D_e (J_e + M) s + K_e (J_e + M)]).

    Parameters
    ----------
    M, J_e : float
        Link mass and shaped motor mass, kg.
    K_e, D_e : float
        Shaped stiffness N/m and damping N·s/m.
    K_phi, D_phi : float
        Gains of (44), N/m and N·s/m.

    Returns
    -------
    control.TransferFunction
        (m/s)/N.
    """
    vals = [float(v) for v in (M, J_e, K_e, D_e, K_phi, D_phi)]
    if not all(math.isfinite(v) for v in vals):
        raise InputError(f"M, J_e, K_e, D_e, K_phi, D_phi must be finite numbers, got {vals}")
    M, J_e, K_e, D_e, K_phi, D_phi = vals
    if K_phi == 0.0 and D_phi == 0.0:
        num = [J_e, D_e, K_e]
        den = np.polymul([1.0, 0.0], [J_e * M, D_e * (J_e + M), K_e * (J_e + M)])
        return control.tf(num, den)
    a = np.array([D_e, K_e])
    b = np.array([J_e, D_phi, K_phi])
    apb = np.polyadd(a, b)
    num = np.polymul([1.0, 0.0], apb)
    den = np.polyadd(np.polymul([M, 0.0, 0.0], apb), np.polymul(a, b))
    return control.tf(num, den)


def desired_admittance(M_d, D_d, K_d):
    """Target admittance (4) of the target dynamics (3), in this toolbox's naming.

    ``Y_d(s) = s (M_d s² + D_d s + K_d)⁻¹`` for ``M_d q̈ + D_d q̇ + K_d q = τ_e``.

    Naming: Donaire et al. print (3) as ``M_d q̈ + K_d q̇ + D_d q = τ_e`` and (4) as
    ``s/(M_d s² + K_d s + D_d)``, calling K_d the stiffness and D_d the damping, which contradicts
    their own equation (the term in q̇ is a damping).  Here D_d is the damping (N·s/m) and K_d the
    stiffness (N/m), as K and D everywhere else in the paper.  Their §IV-A numbers are read as
    placed in (3)–(4): the 10 multiplies s (damping 10 N·s/m), the 100 is the constant term
    (stiffness 100 N/m); this is also what the closed loop reaches as J_e → 0, since (44) uses
    K_φ = 100 and D_φ = 10 (the analogue of K_φ = K_θ, D_φ = D_θ in §IV-B).

    Parameters
    ----------
    M_d : float or array_like, shape (n, n)
        Desired mass, kg (kg·m²).
    D_d : float or array_like, shape (n, n)
        Desired damping, N·s/m (N·m·s/rad).
    K_d : float or array_like, shape (n, n)
        Desired stiffness, N/m (N·m/rad).

    Returns
    -------
    control.TransferFunction (scalars) or control.StateSpace (matrices)
    """
    if np.ndim(M_d) == 0 and np.ndim(D_d) == 0 and np.ndim(K_d) == 0:
        M_d, D_d, K_d = float(M_d), float(D_d), float(K_d)
        if not (M_d > 0 and D_d >= 0 and K_d >= 0):
            raise InputError(f"desired admittance needs M_d > 0, D_d ≥ 0, K_d ≥ 0; got {M_d}, {D_d}, {K_d}")
        return control.tf([1.0, 0.0], [M_d, D_d, K_d])

    Md = check_spd("M_d", M_d)
    n = Md.shape[0]
    Dd, Kd = check_psd("D_d", D_d, n), check_psd("K_d", K_d, n)
    Z = np.zeros((n, n))
    A = state_matrix(Md, Kd, Dd)
    B = np.vstack([Z, np.linalg.inv(Md)])
    C = np.hstack([Z, np.eye(n)])
    return control.ss(A, B, C, np.zeros((n, n)))


def admittance_error(Y, Y_d, omega) -> float:
    """``max_ω ‖Y(jω) − Y_d(jω)‖₂ / ‖Y_d(jω)‖₂`` on the grid ``omega`` (rad/s): how far Y is from Y_d."""
    omega = np.asarray(omega, dtype=float).ravel()
    Ya = np.asarray(as_statespace(Y)(1j * omega, squeeze=False))
    Yb = np.asarray(as_statespace(Y_d)(1j * omega, squeeze=False))
    if Ya.shape != Yb.shape:
        raise DimensionError(f"Incompatible dimensions of Y and Y_d: {Ya.shape[:2]} and {Yb.shape[:2]}")
    worst = 0.0
    for k in range(omega.size):
        d = np.linalg.norm(Ya[:, :, k] - Yb[:, :, k], 2)
        worst = max(worst, float(d / max(np.linalg.norm(Yb[:, :, k], 2), np.finfo(float).tiny)))
    return worst


# --------------------------------------------------------------------------------------------
# Margin and region
# --------------------------------------------------------------------------------------------


def passivity_margin(design) -> float:
    """How far a design is inside the passivity region of Proposition 1, dimensionless.

    With ``μ_K = λ_min(K⁻¹K_e)`` (the smallest fraction of the physical joint stiffness kept in
    K_e) and ``μ_J = λ_min(J J_e⁻¹)`` (of the motor's inverse inertia kept in J_e⁻¹), both
    eigenvalues of symmetric pencils and so real for symmetric K_e, J_e::

        margin = min(μ_K, μ_K · μ_J).

    It is 1 for the robot without force feedback (K_F = K_G = 0), 0 on the boundary of the
    region (K_e or J_e⁻¹ singular) and negative outside.  For one DoF, by (25)–(26),
    ``μ_K = 1 − K_F M/J`` and ``μ_K μ_J = 1 + K_F + K_G``, so::

        margin = min(1 − K_F M/J,  1 + K_F + K_G),

    the distances to the two boundaries ``K_F = J/M`` and ``K_F + K_G = −1`` (at K_G = 0 the
    paper's −1 < K_F < J/M), linear in the gains.

    Frequency-domain indices are no use here: the admittance of a mass is lossless as ω → ∞
    (and as ω → 0 in (31)), so ``min_ω Re Y(jω)`` is 0 for every passive design.

    Parameters
    ----------
    design : FlexibleDesign

    Returns
    -------
    float
        The margin; ``nan`` if J_e is singular.
    """
    K, K_e, J, J_e = design.K, design.K_e, design.J, design.J_e
    mu_K = float(np.min(np.linalg.eigvals(np.linalg.solve(K, K_e)).real))
    try:
        mu_J = float(np.min(np.linalg.eigvals(J @ np.linalg.inv(J_e)).real))
    except np.linalg.LinAlgError:
        return math.nan
    return float(min(mu_K, mu_K * mu_J))


@dataclass(frozen=True)
class PassivityRegion:
    """The passivity region of the one-DoF closed loop in the (K_F, K_G) plane (Remark 2).

    The closed loop (28)–(29) is passive iff ``J_e > 0`` and ``K_e > 0`` (D_e has the sign of
    K_e), i.e. by (25)–(26) iff ``K_F < J/M`` and ``K_F + K_G > −1``.  At K_G = 0 this is the
    paper's ``−1 < K_F < J/M`` ([9], §IV-A).

    Attributes
    ----------
    M, J : float
        Link and motor mass, kg.
    """

    M: float
    J: float

    @property
    def K_F_max(self) -> float:
        """Upper bound J/M of K_F (K_e = 0 there)."""
        return self.J / self.M

    def K_G_min(self, K_F) -> np.ndarray:
        """Lower bound ``−1 − K_F`` of K_G (J_e⁻¹ = 0 there)."""
        return -1.0 - np.asarray(K_F, dtype=float)

    def contains(self, K_F, K_G) -> np.ndarray:
        """Inside (strictly)?  Broadcasts over arrays."""
        K_F, K_G = np.asarray(K_F, dtype=float), np.asarray(K_G, dtype=float)
        return (K_F < self.K_F_max) & (K_F + K_G > -1.0)

    def margin(self, K_F, K_G) -> np.ndarray:
        """:func:`passivity_margin` in closed form, ``min(1 − K_F M/J, 1 + K_F + K_G)`` (broadcasts)."""
        K_F, K_G = np.asarray(K_F, dtype=float), np.asarray(K_G, dtype=float)
        return np.minimum(1.0 - K_F * self.M / self.J, 1.0 + K_F + K_G)


def passivity_region(M: float, J: float) -> PassivityRegion:
    """The one-DoF passivity region (see `PassivityRegion`), for M, J > 0 (kg)."""
    M, J = float(M), float(J)
    if not (M > 0 and J > 0 and math.isfinite(M) and math.isfinite(J)):
        raise InputError(f"M and J must be positive finite numbers, got M = {M}, J = {J}")
    return PassivityRegion(M, J)
