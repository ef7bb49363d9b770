"""Hand-written reference for the planar 2-link arm of Larby & Forni §V-A.

Independent of the package: closed-form M(q) and J(q) for 1 m links with 3 kg
point masses at the distal ends, Λ = J⁻ᵀ M J⁻¹, and the plant (7) from Λ.
"""

from __future__ import annotations

import math

import numpy as np

from impedance_synth.opspace.plant import LinearPlant

M1 = M2 = 3.0  # kg (§V-A)
L1 = L2 = 1.0  # m
POSES = {"q_a": (-1.0, math.pi / 2 + 1.0), "q_b": (0.0, math.pi / 2), "q_c": (1.0, math.pi / 2 - 1.0)}
W1 = np.diag([1.0, 10.0])
W2 = np.diag([0.01, 0.1])
#: Larby & Forni §V-A, the table of gains found with CVX (k in N/m, b in N·s/m).
PAPER_GAINS = {10.0: ((35.38, 293.61), (31.2, 14.32)), 0.1: ((367.52, 1267.59), (82.57, 20.3))}


def two_link_closed_form(q, l1=L1, l2=L2, m1=M1, m2=M2):
    """Point-mass 2-link arm: M(q) (kg·m²) and the end-effector Jacobian (m), by hand."""
    c2 = math.cos(q[1])
    s1, c1 = math.sin(q[0]), math.cos(q[0])
    s12, c12 = math.sin(q[0] + q[1]), math.cos(q[0] + q[1])
    M = np.array([[(m1 + m2) * l1**2 + m2 * l2**2 + 2 * m2 * l1 * l2 * c2, m2 * l2**2 + m2 * l1 * l2 * c2],
                  [m2 * l2**2 + m2 * l1 * l2 * c2, m2 * l2**2]])
    J = np.array([[-l1 * s1 - l2 * s12, -l2 * s12], [l1 * c1 + l2 * c12, l2 * c12]])
    return M, J


def two_link_lambda(q) -> np.ndarray:
    """Λ = J⁻ᵀ M J⁻¹ at q, kg."""
    M, J = two_link_closed_form(q)
    Ji = np.linalg.inv(J)
    return Ji.T @ M @ Ji


def plant_from(Lam, T, W1, W2, label="") -> LinearPlant:
    """Eq. (7) with Λ (N×N) and T = J_d J_c⁻¹ (m×N).

    B1 = [0; Λ⁻¹], B2 = [0; Λ⁻¹Tᵀ], C = blkdiag(W1 T, W2 T).
    """
    n, m = Lam.shape[0], T.shape[0]
    Li = np.linalg.inv(Lam)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [np.zeros((n, n)), np.zeros((n, n))]])
    B1 = np.vstack([np.zeros((n, n)), Li])
    B2 = np.vstack([np.zeros((n, m)), Li @ T.T])
    C = np.block([[W1 @ T, np.zeros((W1.shape[0], n))], [np.zeros((W2.shape[0], n)), W2 @ T]])
    return LinearPlant(A, B1, B2, C, label)


def two_link_plants() -> list[LinearPlant]:
    """The three plants of §V-A (disturbance at the end effector: T = I)."""
    return [plant_from(two_link_lambda(q), np.eye(2), W1, W2, name) for name, q in POSES.items()]


def random_plants(n: int, m: int, n_poses: int, seed: int) -> list:
    """Well-conditioned random plants: Λ with eigenvalues in [0.5, 5] kg, T near a selection."""
    rng = np.random.default_rng(seed)
    S = np.eye(n)[:m]
    out = []
    for i in range(n_poses):
        R, _ = np.linalg.qr(rng.standard_normal((n, n)))
        Lam = R @ np.diag(rng.uniform(0.5, 5.0, n)) @ R.T
        T = S + 0.2 * rng.standard_normal((m, n))
        out.append(plant_from(Lam, T, np.eye(m), 0.1 * np.eye(m), f"pose {i}"))
    return out
