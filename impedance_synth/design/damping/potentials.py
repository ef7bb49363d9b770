"""Desired potentials V_d(q) and the damping designed from their Hessian at q*.

Proposition 1 needs 𝒦 = ∂²V_d/∂q² at q* (eq. 14); Assumption 1 (∂V_d/∂q = 0 at
q*) and Assumption 2 (𝒦 ≻ 0) are checked by `design_from_potential`.  The
potential of the paper's simulation (§3.1) is `coleman_c11_potential`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from impedance_synth.core.validate import as_matrix, as_vector, check_spd
from impedance_synth.core.errors import DimensionError, InputError
from impedance_synth.design.damping.baselines import naive_design
from impedance_synth.design.damping.coleman import DampingDesign, design_damping

__all__ = [
    "Potential",
    "QuadraticPotential",
    "LogCoshPotential",
    "PowerPotential",
    "SumPotential",
    "GradientPotential",
    "complex_step_hessian",
    "coleman_c11_potential",
    "design_from_potential",
]


class Potential:
    """A desired potential V_d(q) with its minimum at ``q_star``: value, gradient, Hessian.

    Subclasses implement ``_value``, ``_gradient`` and ``_hessian`` in q̃ = q - q*.
    Gradients written with numpy ufuncs also accept complex q̃ (used by
    `complex_step_hessian`).
    """

    n: int
    q_star: np.ndarray

    def _qt(self, q) -> np.ndarray:
        q = np.asarray(q)
        if q.shape != (self.n,):
            raise DimensionError(f"Incompatible dimensions of q: expected ({self.n},), got {q.shape}")
        return q - self.q_star

    def value(self, q) -> float:
        """V_d(q), J."""
        return float(self._value(self._qt(q)))

    def gradient(self, q) -> np.ndarray:
        """∂V_d/∂q, shape (n,), N·m (complex q gives the complex extension)."""
        return self._gradient(self._qt(q))

    def hessian(self, q=None) -> np.ndarray:
        """∂²V_d/∂q², shape (n, n), N·m/rad (at q*, i.e. 𝒦, if q is None)."""
        q = self.q_star if q is None else q
        return self._hessian(self._qt(np.asarray(q, dtype=float)))

    def _value(self, qt):  # pragma: no cover - abstract
        raise NotImplementedError

    def _gradient(self, qt):  # pragma: no cover - abstract
        raise NotImplementedError

    def _hessian(self, qt):  # pragma: no cover - abstract
        raise NotImplementedError

    def __add__(self, other: Potential) -> SumPotential:
        return SumPotential([self, other])


def _q_star(q_star, n: int | None) -> np.ndarray:
    if q_star is None:
        if n is None:
            raise InputError("q_star is needed when the size n cannot be inferred")
        return np.zeros(n)
    return as_vector("q_star", q_star, n)


class QuadraticPotential(Potential):
    """V_d = ½ q̃ᵀ K q̃, eq. (7): the PD controller plus gravity compensation (8).

    Parameters
    ----------
    K : array_like, shape (n, n)
        Symmetric positive definite, N·m/rad.
    q_star : array_like, shape (n,), optional
        Minimum, rad (default 0).
    """

    def __init__(self, K, q_star=None):
        self.K = check_spd("K", K)
        self.n = self.K.shape[0]
        self.q_star = _q_star(q_star, self.n)

    def _value(self, qt):
        return 0.5 * qt @ self.K @ qt

    def _gradient(self, qt):
        return self.K @ qt

    def _hessian(self, qt):
        return self.K.copy()


class LogCoshPotential(Potential):
    """V_d = Σ_i α_i ln cosh(β q̃_i), the saturating spring of case C11.

    Gradient α_i β tanh(β q̃_i), Hessian diag(α_i β² sech²(β q̃_i)) (closed form);
    at q* the Hessian is diag(α_i β²).

    Parameters
    ----------
    alpha : array_like, shape (n,)
        α_i ≥ 0, J.
    beta : float
        β > 0, 1/rad (10 in C11).
    q_star : array_like, shape (n,), optional
    """

    def __init__(self, alpha, beta: float = 10.0, q_star=None):
        self.alpha = as_vector("alpha", alpha)
        if np.any(self.alpha < 0):
            raise InputError(f"alpha must be non-negative, got {self.alpha.tolist()}")
        if not (np.isfinite(beta) and beta > 0):
            raise InputError(f"beta must be a positive number, got {beta!r}")
        self.beta = float(beta)
        self.n = self.alpha.size
        self.q_star = _q_star(q_star, self.n)

    def _value(self, qt):
        x = self.beta * np.abs(qt)
        # ln cosh x = x + ln(1 + e^{-2x}) - ln 2, stable for large x
        return float(np.sum(self.alpha * (x + np.log1p(np.exp(-2 * x)) - np.log(2.0))))

    def _gradient(self, qt):
        return self.alpha * self.beta * np.tanh(self.beta * qt)

    def _hessian(self, qt):
        return np.diag(self.alpha * self.beta**2 / np.cosh(self.beta * qt) ** 2)


class PowerPotential(Potential):
    """V_d = c q̃_j^p on one joint (the ¼ q̃_2⁴ of case C11).

    Gradient c p q̃_j^(p-1) e_j, Hessian c p (p-1) q̃_j^(p-2) e_j e_jᵀ.

    Parameters
    ----------
    n : int
        Number of joints.
    joint : int
        0-based index j.
    coefficient : float
        c > 0.
    exponent : int
        p ≥ 2, even (so that V_d ≥ 0).
    q_star : array_like, shape (n,), optional
    """

    def __init__(self, n: int, joint: int, coefficient: float, exponent: int = 4, q_star=None):
        if not (isinstance(n, (int, np.integer)) and n >= 1):
            raise InputError(f"n must be a positive integer, got {n!r}")
        if not (isinstance(joint, (int, np.integer)) and 0 <= joint < n):
            raise InputError(f"joint must be an index 0..{n - 1}, got {joint!r}")
        if not (isinstance(exponent, (int, np.integer)) and exponent >= 2 and exponent % 2 == 0):
            raise InputError(f"exponent must be an even integer ≥ 2, got {exponent!r}")
        if not (np.isfinite(coefficient) and coefficient > 0):
            raise InputError(f"coefficient must be positive, got {coefficient!r}")
        self.n, self.joint, self.c, self.p = int(n), int(joint), float(coefficient), int(exponent)
        self.q_star = _q_star(q_star, self.n)

    def _value(self, qt):
        return self.c * qt[self.joint] ** self.p

    def _gradient(self, qt):
        g = np.zeros(self.n, dtype=np.result_type(qt, float))
        g[self.joint] = self.c * self.p * qt[self.joint] ** (self.p - 1)
        return g

    def _hessian(self, qt):
        H = np.zeros((self.n, self.n))
        H[self.joint, self.joint] = self.c * self.p * (self.p - 1) * qt[self.joint] ** (self.p - 2)
        return H


class SumPotential(Potential):
    """The sum of potentials with the same n and q*."""

    def __init__(self, terms: Sequence[Potential]):
        terms = list(terms)
        if not terms:
            raise InputError("a sum of potentials needs at least one term")
        flat: list[Potential] = []
        for t in terms:
            flat += t.terms if isinstance(t, SumPotential) else [t]
        self.terms = flat
        self.n = flat[0].n
        self.q_star = flat[0].q_star
        for t in flat[1:]:
            if t.n != self.n:
                raise DimensionError(f"potential terms have different sizes: {self.n} and {t.n}")
            if not np.allclose(t.q_star, self.q_star, rtol=0, atol=1e-12):
                raise InputError("potential terms must share q_star")

    def _value(self, qt):
        return sum(t._value(qt) for t in self.terms)

    def _gradient(self, qt):
        return sum(t._gradient(qt) for t in self.terms)

    def _hessian(self, qt):
        return sum(t._hessian(qt) for t in self.terms)


def coleman_c11_potential(q_star=None) -> SumPotential:
    """V_d of case C11: Σ α_i ln cosh(10 q̃_i) + ¼ q̃_2⁴ (Coleman et al. §3.1).

    α = (0.8, 0.4, 0.8, 0.4, 0.8, 0.8, 0.2), so ∂V_d/∂q = (8 tanh 10q̃_1, 4 tanh 10q̃_2
    + q̃_2³, 8 tanh 10q̃_3, 4 tanh 10q̃_4, 8 tanh 10q̃_5, 8 tanh 10q̃_6, 2 tanh 10q̃_7)
    and the Hessian at q* is diag(80, 40, 80, 40, 80, 80, 20) = K_d: the
    linearisations of C1 and C11 are the same.
    """
    alpha = [0.8, 0.4, 0.8, 0.4, 0.8, 0.8, 0.2]
    return SumPotential([LogCoshPotential(alpha, 10.0, q_star),
                         PowerPotential(7, 1, 0.25, 4, q_star)])


def complex_step_hessian(gradient: Callable, q, *, h: float = 1e-30, name: str = "gradient") -> np.ndarray:
    """Hessian of V from its gradient by the complex step: H[:, j] = Im ∇V(q + i h e_j) / h.

    Exact to rounding for any gradient that is a real-analytic function written
    with operations that extend to complex numbers (numpy ufuncs, +, *, /, **):
    there is no subtraction of nearly equal numbers, so h can be tiny and the
    truncation error O(h²) vanishes (Squire & Trapp, SIAM Rev. 40(1), 1998).

    Parameters
    ----------
    gradient : callable
        q ↦ ∂V/∂q, shape (n,).  Must accept a complex q (no abs, no np.real,
        no conversion to float inside).
    q : array_like, shape (n,)
    h : float
        Imaginary step.

    Raises
    ------
    ValueError
        The gradient drops the imaginary part (it cannot take complex input),
        or its Jacobian is not symmetric (it is not the gradient of a potential).
    """
    q = as_vector("q", q)
    n = q.size
    H = np.empty((n, n))
    for j in range(n):
        x = q.astype(complex)
        x[j] += 1j * h
        try:
            g = np.asarray(gradient(x))
        except TypeError as e:
            raise InputError(f"{name} must accept complex input for the complex-step Hessian: {e}") from e
        if g.shape != (n,):
            raise DimensionError(f"Incompatible dimensions of {name}(q): expected ({n},), got {g.shape}")
        if not np.iscomplexobj(g):
            raise InputError(
                f"{name} returned real numbers for a complex q: it cannot be differentiated by the "
                "complex step; give its Hessian explicitly"
            )
        H[:, j] = g.imag / h
    scale = max(1.0, float(np.max(np.abs(H))))
    asym = float(np.max(np.abs(H - H.T)))
    if asym > 1e-8 * scale:
        raise InputError(f"the Jacobian of {name} is not symmetric (max |H - Hᵀ| = {asym:.3g}): "
                         "it is not the gradient of a potential")
    return 0.5 * (H + H.T)


class GradientPotential(Potential):
    """A potential given by its gradient only; Hessian analytic if given, else by the complex step.

    Parameters
    ----------
    gradient : callable
        q̃ ↦ ∂V_d/∂q at q = q* + q̃, shape (n,).
    q_star : array_like, shape (n,)
    hessian : callable, optional
        q̃ ↦ ∂²V_d/∂q².  Without it, `complex_step_hessian` is used.
    """

    def __init__(self, gradient: Callable, q_star, hessian: Callable | None = None):
        self.q_star = as_vector("q_star", q_star)
        self.n = self.q_star.size
        self._grad, self._hess = gradient, hessian

    def _value(self, qt):
        raise NotImplementedError("a potential given by its gradient has no value function")

    def _gradient(self, qt):
        return np.asarray(self._grad(qt))

    def _hessian(self, qt):
        if self._hess is not None:
            return as_matrix("hessian(q)", self._hess(qt), (self.n, self.n))
        return complex_step_hessian(self._grad, qt, name="gradient")


def design_from_potential(M, potential: Potential, xi, *, approach: str = "proposed",
                          gradient_tol: float = 1e-9) -> DampingDesign:
    """Proposition 1 for a general V_d: 𝒦 = ∂²V_d/∂q² at q*, exactly.

    Checks Assumption 1 (∂V_d/∂q = 0 at q*) and Assumption 2 (𝒦 ≻ 0).

    Parameters
    ----------
    M : array_like, shape (n, n)
        M(q*), kg·m².
    potential : Potential
    xi : float or array_like, shape (n,)
    approach : {"proposed", "naive"}
    gradient_tol : float
        Largest |∂V_d/∂q(q*)| accepted, N·m.
    """
    g = np.asarray(potential.gradient(potential.q_star), dtype=complex)
    if np.max(np.abs(g)) > gradient_tol:
        raise InputError(f"the gradient of V_d at q* must vanish (Assumption 1), got {np.real(g).tolist()}")
    Kh = potential.hessian()
    name = "Hessian of V_d at q*"
    if approach == "proposed":
        return design_damping(M, Kh, xi, names=("M", name))
    if approach == "naive":
        check_spd(name, Kh)
        return naive_design(M, Kh, xi)
    raise InputError(f"approach must be 'proposed' or 'naive' for a potential, got {approach!r}")
