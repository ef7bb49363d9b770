"""The H∞ norm: one implementation, with two methods, for continuous and sampled loops.

* ``method="slycot"`` — SLICOT ``ab13dd`` (Bruinsma–Steinbuch), called with the arguments
  python-control's ``linfnorm`` passes (``jobe='I', equil='S', jobd='Z'/'D'``).  Called directly
  rather than through ``control.norm`` because the per-pose checks of a region evaluate it
  thousands of times and python-control's wrapper re-derives the poles and builds a
  ``StateSpace`` each time; python-control's own ``method='scipy'`` fails on non-square systems
  in 0.10.2.  The tests compare it with ``control.norm``.
* ``method="hamiltonian"`` — the Boyd–Balakrishnan bisection on the Hamiltonian's imaginary
  eigenvalues, written here (continuous time only): a second method that shares no code with
  SLICOT, used by the tests and by anyone who wants the norm recomputed independently.

A loop with a pole in the closed right half-plane, or within `AXIS_ATOL` of the imaginary axis
(continuous time; python-control's rule), or on or outside the unit circle (sampled), has an
infinite norm.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from impedance_synth.core.errors import DimensionError, InputError
from impedance_synth.core.validate import as_matrix
from impedance_synth.opspace.plant import LinearPlant

if TYPE_CHECKING:  # annotations only; python-control is imported where it is used
    import control

__all__ = ["AXIS_ATOL", "closed_loop", "hinf_norm", "system_hinf_norm", "hinf_norm_hamiltonian"]

#: A continuous-time pole with ``|Re p| ≤ AXIS_ATOL`` (1/s) counts as on the imaginary axis.
AXIS_ATOL = 1e-8

METHODS = ("slycot", "hamiltonian")


def system_hinf_norm(A, B, C, D=None, *, sample_time: float | None = None, method: str = "slycot",
                     tol: float = 1e-10, poles=None) -> float:
    """‖G‖∞ of ``G = (A, B, C, D)``, continuous-time or sampled with ``sample_time``.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
    C : array_like, shape (p, n)
    D : array_like, shape (p, m), optional
        Feedthrough; None or 0 means zero.
    sample_time : float, optional
        Sample time (s) of a discrete-time system; None: continuous time.
    method : {"slycot", "hamiltonian"}
        See the module notes; ``"hamiltonian"`` is continuous-time only.
    tol : float
        Relative accuracy.
    poles : array_like, optional
        The eigenvalues of A, when the caller has them already (batched checks).

    Returns
    -------
    float
        The norm (units of the output per unit input), ``inf`` if the system is not
        asymptotically stable.
    """
    if method not in METHODS:
        raise InputError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    if method == "hamiltonian":
        if sample_time is not None:
            raise InputError("method 'hamiltonian' is for continuous-time systems (sample_time=None)")
        return hinf_norm_hamiltonian(A, B, C, D, tol=tol)
    from slycot import ab13dd

    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    C = np.asarray(C, dtype=float)
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    zero_d = D is None or (np.isscalar(D) and D == 0)
    D = np.zeros((p, m)) if zero_d else np.asarray(D, dtype=float)
    poles = np.linalg.eigvals(A) if poles is None else np.asarray(poles)
    if sample_time is None:
        if np.any(poles.real > -AXIS_ATOL):
            return math.inf
    elif np.any(np.abs(poles) >= 1.0):
        return math.inf
    F = {"order": "F"}
    return float(ab13dd("C" if sample_time is None else "D", "I", "S", "Z" if zero_d else "D", n, m, p,
                        np.array(A, **F), np.eye(n, **F), np.array(B, **F), np.array(C, **F),
                        np.array(D, **F), tol)[0])


def _check_K(plant: LinearPlant, K) -> np.ndarray:
    return as_matrix("K", K, (plant.n, 2 * plant.n))


def closed_loop(plant: LinearPlant, K) -> control.StateSpace:
    """Closed loop of eq. (7) with ``F_c = −K x``: ``(A − B1 K, B2, C, 0)``.

    Parameters
    ----------
    plant : LinearPlant
        Linearisation at a pose, Larby & Forni eq. (7).
    K : array_like, shape (N, 2N)
        State feedback ``[K1 K2]``; for the spring–damper controller ``[diag(k) diag(b)]``.

    Returns
    -------
    control.StateSpace
        2N states, m inputs ``F_d`` (N or N·m), p outputs ``y`` (weighted).
    """
    import control  # here, not at import: python-control loads scipy.signal and matplotlib

    K = _check_K(plant, K)
    return control.ss(plant.A - plant.B1 @ K, plant.B2, plant.C, np.zeros((plant.n_outputs, plant.n_inputs)))


def hinf_norm(plant: LinearPlant, K, *, tol: float = 1e-10) -> float:
    """Closed-loop H∞ norm from ``F_d`` to ``y`` (Larby & Forni eq. (7) with (7c)).

    `system_hinf_norm` of `closed_loop`.

    Parameters
    ----------
    plant : LinearPlant
    K : array_like, shape (N, 2N)
    tol : float
        Relative accuracy passed to python-control.

    Returns
    -------
    float
        The norm (units of y per N), or ``inf`` if the closed loop is not asymptotically stable.
    """
    K = _check_K(plant, K)
    return system_hinf_norm(plant.A - plant.B1 @ K, plant.B2, plant.C, tol=tol)


def _sigma_max(A, B, C, D, w: float) -> float:
    n = A.shape[0]
    G = C @ np.linalg.solve(1j * w * np.eye(n) - A, B) + D
    return float(np.linalg.norm(G, 2))


def hinf_norm_hamiltonian(A, B, C, D=0, tol: float = 1e-8, max_iter: int = 200) -> float:
    """H∞ norm of a stable continuous-time system by the Boyd–Balakrishnan iteration.

    A second method, independent of SLICOT: γ > ‖G‖∞ iff the Hamiltonian

        H(γ) = [[A − B R⁻¹ Dᵀ C, −γ B R⁻¹ Bᵀ], [γ Cᵀ S⁻¹ C, −Aᵀ + Cᵀ D R⁻¹ Bᵀ]],
        R = DᵀD − γ² I,  S = D Dᵀ − γ² I,

    has no eigenvalue on the imaginary axis; each imaginary eigenvalue ``jω`` marks a frequency
    where a singular value of ``G(jω)`` equals γ.  Starting from a lower bound, γ is raised to
    the largest ``σ_max(G(jω))`` at the midpoints of those frequencies until ``H((1 + 2 tol) γ)``
    has none (quadratic convergence).

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
    C : array_like, shape (p, n)
    D : array_like, shape (p, m), or 0
        Feedthrough; 0 (or None) means a zero matrix.
    tol : float
        Relative accuracy of the result.
    max_iter : int
        Iteration cap.

    Returns
    -------
    float
        ‖G‖∞, or ``inf`` if A has an eigenvalue with non-negative real part.

    References
    ----------
    S. Boyd and V. Balakrishnan, "A regularity result for the singular values of a transfer
    matrix and a quadratically convergent algorithm for computing its L∞-norm", Systems &
    Control Letters 15 (1990); N. A. Bruinsma and M. Steinbuch, Systems & Control Letters 14 (1990).
    """
    A = as_matrix("A", A)
    n = A.shape[0]
    if A.shape != (n, n):
        raise DimensionError(f"A must be square, got shape {A.shape}")
    B = as_matrix("B", B, (n, None))
    C = as_matrix("C", C, (None, n))
    m, p = B.shape[1], C.shape[0]
    D = np.zeros((p, m)) if D is None or (np.isscalar(D) and D == 0) else as_matrix("D", D, (p, m))
    if not (math.isfinite(tol) and 0.0 < tol < 1.0):
        raise InputError(f"tol must be in (0, 1), got {tol!r}")
    poles = np.linalg.eigvals(A)
    if np.any(poles.real >= 0.0):
        return math.inf

    # Initial lower bound: D, G(0) and G at the pole of least relative damping.
    cands = [0.0]
    cplx = poles[np.abs(poles.imag) > 0]
    if cplx.size:
        i = int(np.argmax(np.abs(cplx.imag / cplx.real) / np.abs(cplx)))
        cands.append(float(abs(cplx[i])))
    else:
        cands.append(float(np.max(np.abs(poles))))
    glb = max([float(np.linalg.norm(D, 2))] + [_sigma_max(A, B, C, D, w) for w in cands])
    if glb == 0.0:
        return 0.0

    for _ in range(max_iter):
        g = (1.0 + 2.0 * tol) * glb
        R = D.T @ D - g**2 * np.eye(m)
        S = D @ D.T - g**2 * np.eye(p)
        Ri = np.linalg.inv(R)
        H = np.block(
            [
                [A - B @ Ri @ D.T @ C, -g * B @ Ri @ B.T],
                [g * C.T @ np.linalg.solve(S, C), -A.T + C.T @ D @ Ri @ B.T],
            ]
        )
        ev = np.linalg.eigvals(H)
        scale = np.linalg.norm(H, 1)
        on_axis = np.abs(ev.real) <= 1e-6 * (np.abs(ev) + 1e-6 * scale)
        w = np.sort(np.unique(np.round(np.abs(ev[on_axis].imag), 12)))
        if w.size == 0:
            return 0.5 * (glb + g)
        mids = 0.5 * (w[:-1] + w[1:]) if w.size > 1 else w
        new = max(_sigma_max(A, B, C, D, float(x)) for x in mids)
        if new <= glb * (1.0 + tol):
            return 0.5 * (glb + g)  # no progress: glb is within tol of the peak
        glb = new
    raise RuntimeError(f"hinf_norm_hamiltonian did not converge in {max_iter} iterations (last bound {glb:.6g})")


