"""Assertion on the damping ratios of a stiffness–damping pair (Coleman et al.): ζ_i = ξ_i at q*.

::

    from impedance_synth.testing import assert_damping_ratio

    def test_critically_damped():
        assert_damping_ratio("problems/coleman_panda_C1.yaml", K, D, xi=1.0)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from impedance_synth.core.claims import Report, Value
from impedance_synth.core.errors import DimensionError, InputError
from impedance_synth.testing.failures import raise_unless_passed
from impedance_synth.testing.feedback import joined, per_pose_claim, pose_part
from impedance_synth.testing.specs import Pose, as_problem, pose_list, respecified, spec_poses, with_extra

__all__ = ["DampingCheck", "PoseModes", "assert_damping_ratio", "ZETA_TOL"]

#: Largest |ζ − ξ| accepted by default (the damping method's own check of its designs).
ZETA_TOL = 1e-6

#: Absolute tolerance of a damping ratio and of |ζ − ξ| as claim values (dimensionless): the
#: ratio of a double root (ξ = 1, a defective eigenvalue) carries round-off of order √ε ≈ 1.5e-8,
#: since such a root moves by the square root of a perturbation; 1e-7 is above it and ten times
#: below `ZETA_TOL`.
ZETA_ATOL = 1e-7


@dataclass
class PoseModes:
    """The modes of ``M q̈ + D q̇ + K q = 0`` at one pose, by decreasing ω_n.

    Attributes
    ----------
    pose : Pose
    zeta : ndarray, shape (n,)
        Damping ratios (NaN for a zero mode).
    omega_n : ndarray, shape (n,)
        Natural frequencies, rad/s.
    xi : ndarray, shape (n,)
        The ratios asked for.
    stable : bool
    """

    pose: Pose
    zeta: np.ndarray
    omega_n: np.ndarray
    xi: np.ndarray
    stable: bool

    @property
    def error(self) -> float:
        """max |ζ_i − ξ_i| (inf if a mode has no ratio)."""
        e = np.abs(self.zeta - self.xi)
        return float(np.max(np.where(np.isnan(e), np.inf, e)))

    @property
    def worst(self) -> int:
        e = np.abs(self.zeta - self.xi)
        return int(np.argmax(np.where(np.isnan(e), np.inf, e)))


@dataclass(kw_only=True)
class DampingCheck(Report):
    """Claims ``stable`` and ``damping_ratio`` at every pose, and the modes of each.

    Attributes
    ----------
    claims : list of Claim
    K, D : ndarray, shape (n, n)
    tol : float
    poses : list of PoseModes
    """

    K: np.ndarray
    D: np.ndarray
    tol: float
    poses: list[PoseModes] = field(default_factory=list)


def _square(name: str, v, n: int) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    if a.ndim == 0:
        a = np.full(n, float(a))
    if a.shape == (n,):
        a = np.diag(a)
    if a.shape != (n, n):
        raise DimensionError(f"Incompatible dimensions of {name}: expected ({n},) or ({n}, {n}), got {a.shape}")
    return a


def _inertias(spec, poses, at) -> tuple[list[Pose], list[np.ndarray], np.ndarray, str]:
    """The poses, M(q) (or Λ(q) in task space) at each, the spec's ξ, and the spec's name in messages."""
    from impedance_synth.methods.damping.model import build_system

    problem = as_problem(spec)
    if problem.method != "damping":
        raise InputError(f"{problem.source}: damping ratios need a spec of method 'damping', got {problem.method!r}")
    chosen = with_extra(spec_poses(problem) if at is None else pose_list(at), pose_list(poses))
    if not chosen:  # an explicit inertia M: no pose to vary
        if poses is not None or at is not None:
            raise InputError(f"poses: {problem.source} gives an inertia M, not a robot; it has no pose to vary")
        model = build_system(problem.spec, problem.base_dir)
        return [Pose("M", ())], [model.M], model.xi, problem.source
    inertias, xi = [], None
    for p in chosen:
        model = build_system(respecified(problem, q_star=list(p.q)).spec, problem.base_dir)
        inertias.append(model.M)
        xi = model.xi
    return chosen, inertias, xi, problem.source


def assert_damping_ratio(spec, K, D, xi=None, *, poses=None, at=None, tol: float = ZETA_TOL) -> DampingCheck:
    """Assert that ``M(q) q̈ + D q̇ + K q = 0`` has damping ratio ξ_i in every mode at every pose.

    The modes are those of the linearised closed loop of Coleman et al. eq. (14), by the
    eigenvalues of ``[[0, I], [−M⁻¹K, −M⁻¹D]]`` (:func:`impedance_synth.design.damping.damping_ratios`),
    with M = M(q*) from the spec's robot (or Λ(q*) for ``space: task``).

    Parameters
    ----------
    spec : path, mapping or loaded problem
        A ``method: damping`` spec (robot and ``q_star``, or an inertia ``M``).
    K : array_like, shape (n,) or (n, n)
        Stiffness: diag(K) or the matrix, N·m/rad (SI of the task coordinates in task space).
    D : array_like, shape (n,) or (n, n)
        Damping: diag(D) or the matrix, N·m·s/rad.
    xi : float or array_like, shape (n,), optional
        The damping ratios asked for; a vector lists them by decreasing natural frequency (the
        order of Proposition 1's modes).  Default: the spec's ``xi``.
    poses, at : list, optional
        More joint poses (rad) beside ``q_star``, or poses instead of it (see
        `impedance_synth.testing.assert_l2_gain`).
    tol : float
        Largest |ζ_i − ξ_i| accepted.

    Returns
    -------
    DampingCheck

    Raises
    ------
    AssertionError
        A mode's ratio is off (or the loop is unstable): the message names the pose, the mode,
        ω_n, ζ and ξ.
    """
    __tracebackhide__ = True
    from impedance_synth.design.modal import modal_analysis

    chosen, inertias, xi_spec, source = _inertias(spec, poses, at)
    n = inertias[0].shape[0]
    K, D = _square("K", K, n), _square("D", D, n)
    want = np.atleast_1d(np.asarray(xi_spec if xi is None else xi, dtype=float))
    if want.size == 1:
        want = np.full(n, want[0])
    if want.shape != (n,):
        raise DimensionError(f"Incompatible dimensions of xi: expected one ratio or ({n},), got {want.shape}")
    rows = []
    for pose, M in zip(chosen, inertias):
        an = modal_analysis(M, K, D)
        order = np.argsort(an.omega_n)[::-1]
        rows.append(PoseModes(pose, an.zeta[order], an.omega_n[order], want, bool(an.stable)))

    def say(r: PoseModes):
        i = r.worst
        return joined(pose_part(r.pose), (
            ": mode {mode} of {n_modes} (ω_n = {omega_n:.4g} rad/s) has ζ = {zeta:.6g} vs ξ = {xi:.6g} "
            "(|ζ − ξ| = {error:.3g}, tol {tol:g})",
            {"mode": i + 1, "n_modes": n, "omega_n": Value(float(r.omega_n[i]), "rad/s"),
             "zeta": Value(float(r.zeta[i]), atol=ZETA_ATOL), "xi": float(r.xi[i]),
             "error": Value(float(r.error), atol=ZETA_ATOL), "tol": float(tol)}))

    claims = [
        per_pose_claim("stable", "closed loop stable at every pose", rows, lambda r: r.stable,
                       lambda r: joined(pose_part(r.pose), ": a mode with Re λ ≥ 0")),
        per_pose_claim("damping_ratio", "damping ratio ζ_i = ξ_i of every mode at every pose", rows,
                       lambda r: r.error <= tol, say, lambda r: r.error),
    ]
    return raise_unless_passed("damping ratios", source, DampingCheck(claims=claims, K=K, D=D, tol=tol, poses=rows))
