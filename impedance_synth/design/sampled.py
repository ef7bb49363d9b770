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

**Computational delay** (`delayed`).  A torque loop computes the force of period k from an
older measurement: with N samples of delay, ``c_j = −K x_j`` is computed at period j and
applied (held) over period j + N.  The N forces computed but not yet applied are states of
the loop; with ``x_a,k = [x_k; c_{k−N}; …; c_{k−1}]`` (the first of them applied now)

    x_{k+1} = Φ x_k + Γ1 c_{k−N} + Γ2 F_d,k,   c_{j} shifted up one slot,   c_k = −K x_k,      (D1)

i.e. ``x_a,k+1 = (Φ_a − Γ_u K E) x_a,k + Γ2,a F_d,k``, ``y_k = C_a x_a,k`` with

    Φ_a = [[Φ, Γ1, 0, …, 0],          Γ_u = [0; …; 0; I],   Γ2,a = [Γ2; 0; …; 0],
           [0, 0,  I, …, 0],          E = [I_2N, 0, …, 0],  C_a = [C, 0, …, 0],           (D2)
           [ …             ],
           [0, 0,  0, …, I],
           [0, 0,  0, …, 0]]

of size ``2N_c + N·N_c`` (N_c the coordinates of the plant).  The feedback K sees only the
x entry of the augmented state, through the newest slot of the shift register.  N = 0 is the
undelayed loop itself (Φ, Γ1, Γ2, C).

**δ-operator form** (`delta_form`).  At high rates Φ → I and Γ → 0, and the discrete
inequalities written with them are near-singular.  With ``Δ_A = (Φ − I)/h = A·φ1(hA)``,
``Δ_B = Γ/h`` (``φ1(hA) = (1/h)∫₀ʰ e^{As} ds``, taken from the same augmented exponential, so
that ``Φ − I`` is never formed by a cancellation) the sampled plant reads
``(x_{k+1} − x_k)/h = Δ_A x_k + Δ_B1 F_c,k + Δ_B2 F_d,k``, and ``(Δ_A, Δ_B) → (A, B)`` as h → 0.

Pure numpy and scipy; the analysis layer re-derives the same matrices with python-control.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from impedance_synth.core.errors import InputError
from impedance_synth.opspace.plant import LinearPlant

__all__ = ["DeltaPlant", "SampledPlant", "delayed", "delta_form", "loop_radius", "zoh", "sample_time_of"]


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


@dataclass(frozen=True)
class DeltaPlant:
    """The ZOH plant at sample time ``h`` in δ-operator form (module notes).

    Attributes
    ----------
    DA : ndarray, shape (2N, 2N)
        ``Δ_A = (Φ − I)/h``.
    DB1 : ndarray, shape (2N, N)
        ``Δ_B1 = Γ1/h``.
    DB2 : ndarray, shape (2N, m)
        ``Δ_B2 = Γ2/h``.
    C : ndarray, shape (p, 2N)
    h : float
        Sample time, s.
    label : str
    """

    DA: np.ndarray
    DB1: np.ndarray
    DB2: np.ndarray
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


def delayed(d: SampledPlant, delay: int) -> SampledPlant:
    """The loop of ``d`` with ``delay`` samples of computational delay, open: eq. (D2).

    Parameters
    ----------
    d : SampledPlant
        ZOH plant ``(Φ, Γ1, Γ2, C)``, 2N_c states, N_c control inputs.
    delay : int
        N ≥ 0, samples between the measurement a force is computed from and the period it is
        applied over.

    Returns
    -------
    SampledPlant
        ``(Φ_a, Γ_u, Γ2,a, C_a)`` of (D2), ``2N_c + N·N_c`` states; the control input ``Γ_u``
        is the force computed now, ``c_k = −K x_k``, so the closed loop is
        ``Φ_a − Γ_u [K, 0]``.  ``d`` itself when N = 0.
    """
    N = int(delay)
    if N != delay or N < 0:
        raise InputError(f"delay must be a whole number of samples >= 0, got {delay!r}")
    if N == 0:
        return d
    nx, nc = d.Phi.shape[0], d.G1.shape[1]
    na = nx + N * nc
    Phi = np.zeros((na, na))
    Phi[:nx, :nx] = d.Phi
    Phi[:nx, nx:nx + nc] = d.G1
    for j in range(N - 1):  # slot j + 1 moves to slot j
        Phi[nx + j * nc:nx + (j + 1) * nc, nx + (j + 1) * nc:nx + (j + 2) * nc] = np.eye(nc)
    Gu = np.zeros((na, nc))
    Gu[nx + (N - 1) * nc:] = np.eye(nc)
    G2 = np.zeros((na, d.G2.shape[1]))
    G2[:nx] = d.G2
    C = np.zeros((d.C.shape[0], na))
    C[:, :nx] = d.C
    return SampledPlant(Phi, Gu, G2, C, d.h, d.label)


def delta_form(plant: LinearPlant, h: float) -> DeltaPlant:
    """The ZOH plant at sample time ``h`` (s) in δ-operator form, see the module notes.

    One exponential of ``[[A, B1, B2, I], [0, 0, 0, 0]] h`` (Van Loan) gives ``Γ1, Γ2`` and
    ``∫₀ʰ e^{As} ds = h φ1(hA)`` together; ``Δ_A = A φ1(hA)``.
    """
    h = float(h)
    if not (math.isfinite(h) and h > 0.0):
        raise InputError(f"sample time h must be a positive number of seconds, got {h!r}")
    nx, n, m = plant.A.shape[0], plant.n, plant.n_inputs
    aug = np.zeros((2 * nx + n + m, 2 * nx + n + m))
    aug[:nx, :nx] = plant.A
    aug[:nx, nx:nx + n] = plant.B1
    aug[:nx, nx + n:nx + n + m] = plant.B2
    aug[:nx, nx + n + m:] = np.eye(nx)
    E = scipy.linalg.expm(aug * h)
    phi1 = E[:nx, nx + n + m:] / h
    return DeltaPlant(plant.A @ phi1, E[:nx, nx:nx + n] / h, E[:nx, nx + n:nx + n + m] / h, plant.C, h,
                      plant.label)


def loop_radius(plant: LinearPlant, K: np.ndarray, h: float, delay: int = 0) -> float:
    """Spectral radius of the held loop ``Φ_a − Γ_u [K, 0]`` (D2) with ``delay`` samples of delay
    at one pose (``Φ − Γ1 K`` without delay): < 1 is stable at that rate."""
    d = delayed(zoh(plant, h), delay)
    K_a = np.hstack([K, np.zeros((K.shape[0], d.Phi.shape[0] - K.shape[1]))])
    return float(np.max(np.abs(np.linalg.eigvals(d.Phi - d.G1 @ K_a))))
