"""Parameter studies: modes followed across the values of a damping or stiffness element.

Saldarriaga et al. §6 and Fig. 7: elements of C_C (or K_C) are set to a sweep of
values, mapped to joint space (`impedance_synth.design.mapping`) and each mode is
followed across the values by matching modes between neighbouring values
(eigenvalues and mode shapes), not by sorting.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from impedance_synth.core.validate import as_matrix, as_vector, check_spd
from impedance_synth.core.errors import DimensionError, InputError
from impedance_synth.design.mapping import cartesian_to_joint
from impedance_synth.design.modal.analysis import ModalAnalysis, Mode, modal_analysis

__all__ = ["ModalStudy", "track_modes", "study_modes", "cartesian_element_study"]


@dataclass
class ModalStudy:
    """Modes followed across the values of a parameter (Saldarriaga et al. §6, Fig. 7).

    Attributes
    ----------
    label : str
        What was varied, e.g. ``"C_C(3,5)"``.
    values : ndarray, shape (n_values,)
        The parameter values, in the units of the varied element.
    analyses : list of ModalAnalysis
        One per value, with its modes re-ordered so that ``modes[i]`` is the
        same physical mode at every value (mode i is numbered by its position
        at the first value).
    zeta, omega_n : ndarray, shape (n_modes, n_values)
        ζ_i(v) and ω_n,i(v) (rad/s) per mode per value; NaN for zero modes.
    kinds : list of list of str
        ``kinds[i][k]``: kind of mode i at value k.
    stable : ndarray of bool, shape (n_values,)
        No eigenvalue in the open right half plane.
    positive_definite : ndarray of bool, shape (n_values,)
        The varied matrix satisfies yᵀXy > 0 for all y ≠ 0 (its symmetric part is
        positive definite), the condition of Saldarriaga et al. §6.
    flags : list of str
        Values where a mode crosses into the right half plane or the matrix
        loses positive definiteness (and where they come back).
    """

    label: str
    values: np.ndarray
    analyses: list[ModalAnalysis]
    zeta: np.ndarray
    omega_n: np.ndarray
    kinds: list[list[str]]
    stable: np.ndarray
    positive_definite: np.ndarray
    flags: list[str] = field(default_factory=list)

    @property
    def n_modes(self) -> int:
        return self.zeta.shape[0]


def _mode_cost(a: Mode, b: Mode) -> float:
    """Dissimilarity of two modes: relative distance of eigenvalue pairs plus 1 - MAC of the shapes."""
    if (a.kind == "zero") != (b.kind == "zero"):
        return 1e6
    la, lb = a.eigenvalues, b.eigenvalues
    d = min(abs(la[0] - lb[0]) + abs(la[1] - lb[1]), abs(la[0] - lb[1]) + abs(la[1] - lb[0]))
    size = np.sum(np.abs(la)) + np.sum(np.abs(lb))
    rel = d / size if size > 0 else 0.0
    xa, xb = a.shape, b.shape
    mac = abs(np.vdot(xa, xb)) ** 2 / max(np.vdot(xa, xa).real * np.vdot(xb, xb).real, 1e-300)
    return float(rel + (1.0 - mac))


def track_modes(analyses: Sequence[ModalAnalysis]) -> list[ModalAnalysis]:
    """Re-order the modes of each analysis so that mode i stays the same mode across a sweep.

    Neighbouring analyses are matched by a Hungarian assignment on the
    relative distance of their eigenvalue pairs plus (1 - MAC) of their shapes;
    the order of the first analysis is kept.
    """
    out: list[ModalAnalysis] = []
    for k, an in enumerate(analyses):
        if k == 0:
            out.append(an)
            continue
        ref = out[-1].modes
        if len(an.modes) != len(ref):
            raise DimensionError(
                f"track_modes: analysis {k + 1} has {len(an.modes)} modes, the previous one {len(ref)}"
            )
        cost = np.array([[_mode_cost(a, b) for b in an.modes] for a in ref])
        ri, ci = linear_sum_assignment(cost)
        modes = [an.modes[j] for j in ci[np.argsort(ri)]]
        out.append(ModalAnalysis(modes=modes, A=an.A, null_space=an.null_space, pairing=an.pairing))
    return out


def _crossings(label: str, values: np.ndarray, ok: np.ndarray, bad: str, good: str) -> list[str]:
    flags = []
    if not ok[0]:
        flags.append(f"{label} = {values[0]:.6g}: {bad}")
    for k in range(1, values.size):
        if ok[k - 1] and not ok[k]:
            flags.append(f"{label} between {values[k - 1]:.6g} and {values[k]:.6g}: {bad}")
        elif ok[k] and not ok[k - 1]:
            flags.append(f"{label} between {values[k - 1]:.6g} and {values[k]:.6g}: {good}")
    return flags


def study_modes(values, system: Callable[[float], tuple], *, label: str = "parameter",
                positive_definite: Callable[[float], bool] | None = None,
                zero_tol: float | None = None) -> ModalStudy:
    """Follow each mode of ``system(v) = (M, K, C)`` across ``values``.

    Parameters
    ----------
    values : array_like, shape (n_values,)
        Parameter values, in order (neighbours are matched to each other).
    system : callable
        ``v ↦ (M, K, C)``, each shape (n, n).
    label : str
        Name of the parameter in flags and plots.
    positive_definite : callable, optional
        ``v ↦ bool``: does the varied matrix stay positive definite; default: always True.
    zero_tol : float, optional
        Passed to `modal_analysis`.

    Returns
    -------
    ModalStudy
    """
    values = as_vector("values", values)
    if values.size < 1:
        raise DimensionError("values: expected at least one parameter value")
    analyses = track_modes([modal_analysis(*system(float(v)), zero_tol=zero_tol) for v in values])
    zeta = np.array([[an.modes[i].zeta for an in analyses] for i in range(len(analyses[0].modes))])
    omega = np.array([[an.modes[i].omega_n for an in analyses] for i in range(len(analyses[0].modes))])
    kinds = [[an.modes[i].kind for an in analyses] for i in range(len(analyses[0].modes))]
    stable = np.array([an.stable for an in analyses])
    pd = np.array([True if positive_definite is None else bool(positive_definite(float(v))) for v in values])
    flags = _crossings(label, values, stable, "a mode crosses into the right half plane",
                       "every mode is back in the left half plane")
    for i in range(zeta.shape[0]):
        unstable = np.array([an.modes[i].unstable for an in analyses])
        flags += _crossings(label, values, ~unstable, f"mode {i + 1} crosses into the right half plane",
                            f"mode {i + 1} returns to the left half plane")
    flags += _crossings(label, values, pd, "loses positive definiteness (yᵀXy > 0 fails for some y)",
                        "is positive definite again")
    return ModalStudy(label=label, values=values, analyses=analyses, zeta=zeta, omega_n=omega,
                      kinds=kinds, stable=stable, positive_definite=pd, flags=flags)


def _sym_pd(X: np.ndarray) -> bool:
    return bool(np.linalg.eigvalsh(0.5 * (X + X.T))[0] > 0.0)


def cartesian_element_study(M, J, K_C, C_C, elements: Sequence[tuple[int, int]], values, *,
                            matrix: str = "C_C", Jdot=None, K_G=None, nullspace=None,
                            zero_tol: float | None = None) -> ModalStudy:
    """Parameter study of elements of C_C (or K_C): ζ_i(v), ω_n,i(v) of the joint-space closed loop.

    For each value v, every element in ``elements`` of the chosen Cartesian
    matrix is set to v, the pair is mapped to joint space with eqs. (18)–(19)
    (K_q = JᵀK_C J + K_G + K_B, C_q = JᵀC_C J, K_B = JᵀC_C J̇ when ``Jdot`` is
    given, so K_B follows C_C) and the modes of (M, K_q, C_q) are followed
    across the values.  This is the study of Saldarriaga et al. Fig. 7.

    Parameters
    ----------
    M : array_like, shape (n, n)
        Joint inertia at the pose, kg·m².
    J : array_like, shape (m, n)
        Jacobian at the pose (rows v_x, v_y, v_z, ω_x, ω_y, ω_z for m = 6).
    K_C, C_C : array_like, shape (m, m)
        Cartesian stiffness (N/m, N·m/rad) and damping (N·s/m, N·m·s/rad).
    elements : sequence of (row, col)
        0-based indices of the varied elements; all take the same value.
    values : array_like, shape (n_values,)
    matrix : {"C_C", "K_C"}
    Jdot : array_like, shape (m, n), optional
        J̇ at the pose and joint velocity, for K_B.
    K_G : array_like, shape (n, n), optional
        Geometric stiffness from an external wrench, eq. (17) (independent of K_C, C_C).
    nullspace : (K_N, C_N), arrays of shape (n, n), optional
        Null-space stiffness and damping added to K_q and C_q at every value
        (`impedance_synth.design.mapping.nullspace_impedance`; independent of K_C, C_C).

    Returns
    -------
    ModalStudy
        ``positive_definite`` refers to the varied Cartesian matrix.
    """
    if matrix not in ("C_C", "K_C"):
        raise InputError(f"matrix must be 'C_C' or 'K_C', got {matrix!r}")
    M = check_spd("M", M)
    n = M.shape[0]
    J = as_matrix("J", J, (None, n))
    m = J.shape[0]
    K_C = as_matrix("K_C", K_C, (m, m))
    C_C = as_matrix("C_C", C_C, (m, m))
    elements = [tuple(int(x) for x in e) for e in elements]
    if not elements:
        raise DimensionError("elements: expected at least one (row, col) element")
    for e in elements:
        if len(e) != 2 or not all(0 <= x < m for x in e):
            raise DimensionError(f"elements: {e} is not an element of the {m}×{m} matrix {matrix}")

    def with_value(v):
        X = (C_C if matrix == "C_C" else K_C).copy()
        for i, j in elements:
            X[i, j] = v
        return X

    def system(v):
        X = with_value(v)
        KC, CC = (K_C, X) if matrix == "C_C" else (X, C_C)
        imp = cartesian_to_joint(J, KC, CC, Jdot=Jdot, K_G=K_G)
        if nullspace is None:
            return M, imp.K_q, imp.C_q
        return M, imp.K_q + K_N, imp.C_q + C_N

    if nullspace is not None:
        K_N = as_matrix("K_N", nullspace[0], (n, n))
        C_N = as_matrix("C_N", nullspace[1], (n, n))

    label = f"{matrix}(" + "; ".join(f"{i + 1},{j + 1}" for i, j in elements) + ")"
    return study_modes(values, system, label=label, positive_definite=lambda v: _sym_pd(with_value(v)),
                       zero_tol=zero_tol)
