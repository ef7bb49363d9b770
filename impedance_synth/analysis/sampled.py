"""Independent checks of a design for a controller sampled at a fixed rate (zero-order hold).

Re-derived from the definitions with python-control, never from the design code:

* :func:`discretize` — the closed loop ``x_{k+1} = (Φ − Γ1 K) x_k + Γ2 F_d,k``, ``y_k = C x_k``
  of the linearised plant (Larby & Forni eq. (7)) with ``F_c`` and ``F_d`` held over each
  period h, from ``control.sample_system(..., 'zoh')``;
* :func:`spectral_radius` — stability of that loop (ρ < 1);
* :func:`discrete_hinf_norm` — its ℓ2 gain ``max_θ σ_max(C (e^{jθ} I − Φ_cl)⁻¹ Γ2)`` by SLICOT's
  ``ab13dd`` (python-control), ``inf`` when ρ ≥ 1;
* :func:`sampled_lmi_matrix` — the discrete bounded-real inequality of a certificate (Q, L, γ),
  assembled from the python-control discretisation.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from impedance_synth.analysis.hinf_norm import system_hinf_norm
from impedance_synth.opspace.plant import LinearPlant
from impedance_synth.core.errors import InputError

if TYPE_CHECKING:  # annotations only; python-control is imported where it is used
    import control

__all__ = ["discretize", "spectral_radius", "discrete_hinf_norm", "sampled_lmi_matrix", "open_loop_zoh"]


def _check_h(h: float) -> float:
    h = float(h)
    if not (math.isfinite(h) and h > 0.0):
        raise InputError(f"sample time must be a positive number of seconds, got {h!r}")
    return h


def open_loop_zoh(plant: LinearPlant, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(Φ, Γ1, Γ2)``: the plant (7) with both inputs held over a period h (python-control)."""
    import control  # here, not at import: python-control loads scipy.signal and matplotlib

    h = _check_h(h)
    B = np.hstack([plant.B1, plant.B2])
    sysd = control.sample_system(control.ss(plant.A, B, plant.C, np.zeros((plant.n_outputs, B.shape[1]))),
                                 h, method="zoh")
    n = plant.n
    return np.asarray(sysd.A), np.asarray(sysd.B[:, :n]), np.asarray(sysd.B[:, n:])


def discretize(plant: LinearPlant, K, h: float) -> control.StateSpace:
    """The sampled closed loop at period h: ``(Φ − Γ1 K, Γ2, C, 0)`` with time step h.

    Parameters
    ----------
    plant : LinearPlant
        Linearisation at a pose, eq. (7).
    K : array_like, shape (N, 2N)
        State feedback ``F_c,k = −K x_k`` (for LMI 2, ``[diag(k) diag(b)]``).
    h : float
        Sample time, s.
    """
    import control  # here, not at import: python-control loads scipy.signal and matplotlib

    Phi, G1, G2 = open_loop_zoh(plant, h)
    K = np.asarray(K, dtype=float)
    return control.ss(Phi - G1 @ K, G2, plant.C, np.zeros((plant.n_outputs, plant.n_inputs)), h)


def spectral_radius(plant: LinearPlant, K, h: float) -> float:
    """Largest eigenvalue modulus of the sampled closed loop (< 1: stable at that rate)."""
    return float(np.max(np.abs(np.linalg.eigvals(discretize(plant, K, h).A))))


def discrete_hinf_norm(plant: LinearPlant, K, h: float, *, tol: float = 1e-10) -> float:
    """ℓ2 gain from the held ``F_d`` to the sampled ``y`` (``inf`` if not stable at that rate)."""
    sysd = discretize(plant, K, h)
    return system_hinf_norm(sysd.A, sysd.B, sysd.C, sample_time=h, tol=tol)


def sampled_lmi_matrix(plant: LinearPlant, gamma: float, Q, L, h: float) -> np.ndarray:
    """``−M_d``: the discrete bounded-real inequality of (Q, L, γ), which must be ≺ 0.

    ``M_d = [[Q, ΦQ − Γ1L, Γ2, 0], [·ᵀ, Q, 0, QCᵀ], [Γ2ᵀ, 0, γI, 0], [0, CQ, 0, γI]]``.  The
    congruence with ``blkdiag(I, Q⁻¹, I, I)`` and Schur complements make ``M_d ≻ 0`` the
    bounded-real lemma of the sampled loop ``Φ_cl = Φ − Γ1 L Q⁻¹`` with the storage
    ``xᵀ Q⁻¹ x``: stable, with ℓ2 gain below γ from ``F_d,k`` to ``y_k``.
    """
    Phi, G1, G2 = open_loop_zoh(plant, h)
    Q = np.asarray(Q, dtype=float)
    L = np.asarray(L, dtype=float)
    n2, m, p = Q.shape[0], plant.n_inputs, plant.n_outputs
    X = Phi @ Q - G1 @ L
    CQ = plant.C @ Q
    g = float(gamma)
    Md = np.block(
        [
            [Q, X, G2, np.zeros((n2, p))],
            [X.T, Q, np.zeros((n2, m)), CQ.T],
            [G2.T, np.zeros((m, n2)), g * np.eye(m), np.zeros((m, p))],
            [np.zeros((p, n2)), CQ, np.zeros((p, m)), g * np.eye(p)],
        ]
    )
    return -Md
