"""Parameter studies that join a design and an independent check.

* :func:`passivity_map` — the flexible-joint design of Donaire et al. (one DoF) on a grid of
  (K_F, K_G), each point checked by the positive-real test; the numerical counterpart of the
  region :func:`impedance_synth.analysis.admittance.passivity_region` (§IV-A, Remark 2).
"""

from __future__ import annotations

import numpy as np

from impedance_synth.analysis.positive_real import positive_real
from impedance_synth.design.flexible import one_dof_model

__all__ = ["passivity_map"]


def passivity_map(M: float, J: float, K: float, D: float, K_F_values, K_G_values, *, K_phi: float = 0.0,
                  D_phi: float = 0.0, kyp: bool = False) -> np.ndarray:
    """The numerical passivity verdict on a (K_G, K_F) grid for one DoF (Donaire et al. §IV-A).

    Each point is designed by :func:`impedance_synth.design.flexible.one_dof_model` and checked
    by :func:`impedance_synth.analysis.positive_real.positive_real`.

    Parameters
    ----------
    M, J, K, D : float
        Robot (§IV-A: 3 kg, 3 kg, 1e6 N/m, 1 N·s/m).
    K_F_values, K_G_values : array_like
        Grid axes.
    K_phi, D_phi : float
        Outer loop (44).
    kyp : bool
        Require the KYP LMI too (slower).

    Returns
    -------
    ndarray of bool, shape (len(K_G_values), len(K_F_values))
        NaN-free; a point where ``K_F + K_G + I`` is singular counts as not passive.
    """
    KF = np.asarray(K_F_values, dtype=float).ravel()
    KG = np.asarray(K_G_values, dtype=float).ravel()
    out = np.zeros((KG.size, KF.size), bool)
    for i, kg in enumerate(KG):
        for j, kf in enumerate(KF):
            try:
                _, model = one_dof_model(M, J, K, D, kf, kg, K_phi=K_phi, D_phi=D_phi)
            except ValueError:
                continue
            out[i, j] = positive_real(model, kyp=kyp).passive
    return out
