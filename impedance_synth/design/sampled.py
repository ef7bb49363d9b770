"""Zero-order-hold discretisation of the plant (7) for a controller sampled at a fixed rate.

A digital impedance controller measures ``x_k = x(k h)``, computes ``F_c,k = −K x_k`` and
holds it over the period ``h = 1 / control_rate``.  With the disturbance also held over each
period (what the controller can see of it), the linearised plant (Larby & Forni eq. (7))
becomes, exactly at the sampling instants,

    x_{k+1} = Φ x_k + Γ1 F_c,k + Γ2 F_d,k,     y_k = C x_k,

with ``Φ = e^{A h}``, ``[Γ1 Γ2] = ∫₀ʰ e^{A s} ds [B1 B2]``.  Both come from one matrix
exponential of the augmented matrix ``[[A, B1, B2], [0, 0, 0]] h`` (Van Loan).  For eq. (7),
where ``A = [[0, I], [0, 0]]``, this gives ``Φ = [[I, hI], [0, I]]`` and
``Γ = [[h²/2 Λ⁻¹ ·], [h Λ⁻¹ ·]]``; the general form is kept so that any LinearPlant works.

Pure numpy and scipy; the analysis layer re-derives the same matrices with python-control.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from impedance_synth.core.errors import InputError
from impedance_synth.opspace.plant import LinearPlant

__all__ = ["SampledPlant", "zoh", "sample_time_of"]


@dataclass(frozen=True)
class SampledPlant:
    """The ZOH discretisation of a `LinearPlant` at sample time ``h``.

    Attributes
    ----------
    Phi : ndarray, shape (2N, 2N)
        ``e^{A h}``.
    G1 : ndarray, shape (2N, N)
        Input matrix of the held control force F_c.
    G2 : ndarray, shape (2N, m)
        Input matrix of the held disturbance F_d.
    C : ndarray, shape (p, 2N)
        Output matrix (unchanged).
    h : float
        Sample time, s.
    label : str
    """

    Phi: np.ndarray
    G1: np.ndarray
    G2: np.ndarray
    C: np.ndarray
    h: float
    label: str = ""


def sample_time_of(control_rate: float | None) -> float | None:
    """``1 / control_rate`` in s, or None for a continuous-time controller; rate in Hz."""
    if control_rate is None:
        return None
    r = float(control_rate)
    if not (math.isfinite(r) and r > 0.0):
        raise InputError(f"control_rate must be a positive number of Hz, got {control_rate!r}")
    return 1.0 / r


def zoh(plant: LinearPlant, h: float) -> SampledPlant:
    """ZOH discretisation of ``plant`` at sample time ``h`` (s), see the module notes."""
    h = float(h)
    if not (math.isfinite(h) and h > 0.0):
        raise InputError(f"sample time h must be a positive number of seconds, got {h!r}")
    nx, n, m = plant.A.shape[0], plant.n, plant.n_inputs
    aug = np.zeros((nx + n + m, nx + n + m))
    aug[:nx, :nx] = plant.A
    aug[:nx, nx:nx + n] = plant.B1
    aug[:nx, nx + n:] = plant.B2
    E = scipy.linalg.expm(aug * h)
    return SampledPlant(E[:nx, :nx], E[:nx, nx:nx + n], E[:nx, nx + n:], plant.C, h, plant.label)
