"""A ``method: flexible`` spec made concrete: the robot, M(q*), the design, the linear loop, the target.

Also the two checks of a design that its matrices alone decide: the round trip
(13)–(15) ↔ (25)–(27), and the controlled plant (7)–(12) in the coordinates (18)–(19) against (16).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from impedance_synth.analysis.admittance import desired_admittance
from impedance_synth.core.claims import Claim
from impedance_synth.core.errors import DimensionError, SpecError, UnknownFrameError
from impedance_synth.design.flexible import (JOINT_UNITS, FlexibleDesign, closed_loop_model, closed_loop_ph,
                                             controlled_plant, coordinate_change, gains_from_shaped, joint_units,
                                             shaped_from_gains)
from impedance_synth.design.flexible.gains import eigenvalue_value, residual_value
from impedance_synth.methods.common import matrix_of
from impedance_synth.methods.flexible.schema import DesignSpec, FlexibleSpec, PointMassLink
from impedance_synth.robots.flexible import FlexibleJointRobot, point_mass
from impedance_synth.robots.robot import Robot

__all__ = ["MARGIN_ATOL", "NOISE_ATOL_REL", "ROUND_TRIP_RTOL", "STATE_MATRIX_RTOL", "Problem", "build", "design_of", "joints_of",
           "matrix_of_spec", "round_trip_claim", "sorted_roots", "state_matrix_claim", "target_tf"]


#: Relative tolerance of the round trip (13)–(15) ↔ (25)–(27).
ROUND_TRIP_RTOL = 1e-9


#: Relative tolerance of ``T A T⁻¹ = (𝒥 − ℛ)𝒬`` and ``T B = 𝒢``.
STATE_MATRIX_RTOL = 1e-9


#: Absolute floor of a passivity margin (dimensionless, 1 without force feedback): near the
#: boundary of the region the relative error of a margin means nothing; 1e-9 is far above the
#: round-off of the eigenvalues of K⁻¹K_e and J J_e⁻¹ and far below any meaningful change.
MARGIN_ATOL = 1e-9


#: Absolute floor of noise-level quantities, relative to the scale they are computed at: the
#: frequency test's ``min_eig`` (0 up to round-off for a lossless-at-ω → 0, ∞ admittance),
#: relative to its ``scale``; the real parts of imaginary-axis poles and the imaginary parts of
#: real poles, relative to the largest pole modulus; the first samples of a step response
#: (0 at t = 0), relative to the largest sample.  Poles and zeros whose real parts agree to it
#: are one cluster when they are sorted (`sorted_roots`).
NOISE_ATOL_REL = 1e-9


def matrix_of_spec(field_name: str, value, n: int) -> np.ndarray:
    return matrix_of(field_name, value, n, mention_scalar=True)


@dataclass
class Problem:
    """A spec made concrete: the flexible-joint robot, the pose, M(q*), the design and the models."""

    spec: FlexibleSpec
    arm: FlexibleJointRobot
    pose: np.ndarray
    M: np.ndarray
    design: FlexibleDesign
    K_phi: np.ndarray | None
    D_phi: np.ndarray | None
    K_link: np.ndarray | None
    G_motor: np.ndarray | None
    notes: list[str] = field(default_factory=list)

    @property
    def joints(self) -> str:
        """``"revolute"``, ``"prismatic"`` or ``"mixed"``: the units of the design's numbers (`joints_of`)."""
        return joints_of(self.arm)

    def model(self, design: FlexibleDesign | None = None):
        """The linear closed loop at the pose (port τ_e → q̇) for ``design`` (default the spec's)."""
        d = design or self.design
        G_motor = self.G_motor
        if G_motor is not None and d is not self.design:
            G_motor = g_motor(self.K_link, d.K_e)
        return closed_loop_model(d, K_phi=self.K_phi, D_phi=self.D_phi, K_link=self.K_link, G_motor=G_motor)


def g_motor(G_q: np.ndarray, K_e: np.ndarray) -> np.ndarray:
    """∂ḡ/∂φ at the equilibrium: ḡ = g(q̄(φ)), K_e(φ − q̄) = g(q̄) ⇒ G_q (I + K_e⁻¹G_q)⁻¹."""
    n = G_q.shape[0]
    return G_q @ np.linalg.inv(np.eye(n) + np.linalg.solve(K_e, G_q))


def joints_of(arm: FlexibleJointRobot) -> str:
    """The kind of an arm's joints for the units of its design (`impedance_synth.design.flexible.joint_units`)."""
    return joint_units(arm.link.joint_kinds)


def _link(spec: FlexibleSpec, base_dir: Path | None) -> Robot:
    link = spec.robot.link
    if isinstance(link, PointMassLink):
        return point_mass(link.mass)
    from impedance_synth.methods.build import build_robot

    try:
        return build_robot(link, base_dir)
    except UnknownFrameError as e:
        raise SpecError(f"robot.link: {e}") from None


def design_of(where: str, d: DesignSpec, M, J, K, D, joints: str = "revolute") -> FlexibleDesign:
    n = M.shape[0]
    try:
        if d.kind == "gains":
            K_G = 0.0 if d.K_G is None else d.K_G
            return shaped_from_gains(M, J, K, D, matrix_of_spec(f"{where}.K_F", d.K_F, n),
                                     matrix_of_spec(f"{where}.K_G", K_G, n), joints=joints)
        J_e = d.J_e_over_J * J if d.J_e is None else matrix_of_spec(f"{where}.J_e", d.J_e, n)
        K_e = d.K_e_over_K * K if d.K_e is None else matrix_of_spec(f"{where}.K_e", d.K_e, n)
        return gains_from_shaped(M, J, K, D, J_e, K_e, joints=joints)
    except (ValueError, DimensionError) as e:
        if isinstance(e, SpecError):
            raise
        raise SpecError(f"{where}: {e}") from None


def build(spec: FlexibleSpec, base_dir: Path | None = None) -> Problem:
    """Build the robot, M(q*), the design and the data of the linear model from a spec.

    Raises
    ------
    SpecError
        A field does not fit (matrix size, pose length) or a matrix is not SPD / D_e not
        symmetric; the message names the field.
    """
    link = _link(spec, base_dir)
    n = link.n
    if spec.pose is None:
        if not isinstance(spec.robot.link, PointMassLink):
            raise SpecError(f"pose: missing field (the joint values q* of {link.name} where M(q*) is taken, rad)")
        pose = np.zeros(n)
    else:
        if len(spec.pose) != n:
            raise SpecError(f"pose: expected {n} joint values for {link.name}, got {len(spec.pose)}")
        pose = np.array(spec.pose, dtype=float)
    J = matrix_of_spec("robot.J", spec.robot.J, n)
    K = matrix_of_spec("robot.K", spec.robot.K, n)
    D = matrix_of_spec("robot.D", spec.robot.D, n)
    try:
        arm = FlexibleJointRobot(link, J, K, D, source="spec")
    except (ValueError, DimensionError) as e:
        raise SpecError(f"robot: {e}") from None
    M = arm.mass_matrix(pose)
    design = design_of("design", spec.design, M, arm.J, arm.K, arm.D, joints_of(arm))
    notes = []
    K_phi = D_phi = K_link = G_motor = None
    if spec.outer_loop is not None:
        K_phi = matrix_of_spec("outer_loop.K_phi", spec.outer_loop.K_phi, n)
        D_phi = matrix_of_spec("outer_loop.D_phi", spec.outer_loop.D_phi, n)
        for nm, X in (("outer_loop.K_phi", K_phi), ("outer_loop.D_phi", D_phi)):
            if np.max(np.abs(X - X.T)) > 1e-9 * max(1.0, float(np.max(np.abs(X)))) or np.linalg.eigvalsh(0.5 * (X + X.T))[0] < 0:
                raise SpecError(f"{nm}: must be symmetric positive semidefinite")
    has_gravity = bool(np.max(np.abs(arm.gravity(pose))) > 0 or np.max(np.abs(arm.gravity_jacobian(pose))) > 0)
    if spec.gravity and has_gravity:
        if spec.outer_loop is not None and spec.outer_loop.gravity_compensation:
            K_link = arm.gravity_jacobian(pose)
            G_motor = g_motor(K_link, design.K_e)
            notes.append("admittance linearised about the equilibrium q = q*, φ = φ_d of (39)+(44) with ḡ: "
                         "∂g/∂q and ∂ḡ/∂φ included")
        else:
            notes.append("gravity left out of the admittance: without the gravity compensation of (44) the pose "
                         "is not an equilibrium (Proposition 2's storage keeps V(q), bounded below)")
    return Problem(spec=spec, arm=arm, pose=pose, M=M, design=design, K_phi=K_phi, D_phi=D_phi, K_link=K_link,
                   G_motor=G_motor, notes=notes)


def target_tf(problem: Problem):
    t = problem.spec.target
    if t is None:
        return None, None
    n = problem.arm.n
    M_d = problem.M if t.M_d is None else matrix_of_spec("target.M_d", t.M_d, n)
    D_d = matrix_of_spec("target.D_d", t.D_d, n)
    K_d = matrix_of_spec("target.K_d", t.K_d, n)
    try:
        Y_d = desired_admittance(M_d[0, 0], D_d[0, 0], K_d[0, 0]) if n == 1 else desired_admittance(M_d, D_d, K_d)
    except (ValueError, DimensionError) as e:
        raise SpecError(f"target: {e}") from None
    lam = np.linalg.eigvals(np.linalg.solve(M_d, K_d)).real
    lam = lam[lam > 0]
    w = np.sqrt(lam) if lam.size else np.array([1.0])
    omega = np.logspace(np.log10(w.min()) - 2, np.log10(w.max()) + 2, 400)
    return Y_d, omega


def sorted_roots(z) -> list[list[float]]:
    """Poles or zeros as ``[[re, im], …]``, sorted by real part, then imaginary part, robust to round-off.

    ``np.sort_complex`` orders a complex-conjugate pair by its real parts, which are equal only
    up to round-off: the pair comes out as (a − bi, a + bi) or as (a + bi, a − bi) by the last
    bits, and a result solved on another machine lists its zeros in another order.  Here, roots
    whose real parts follow each other within :data:`NOISE_ATOL_REL` of the largest modulus form
    one cluster, ordered by imaginary part (then real part); the clusters are in the order of
    their real parts.
    """
    z = np.asarray(z, dtype=complex).ravel()
    if not z.size:
        return []
    tol = NOISE_ATOL_REL * max(float(np.max(np.abs(z))), 1e-300)
    order = [int(i) for i in np.argsort(z.real, kind="stable")]
    clusters, current = [], [order[0]]
    for a, b in zip(order[:-1], order[1:]):
        if z[b].real - z[a].real <= tol:
            current.append(b)
        else:
            clusters.append(current)
            current = [b]
    clusters.append(current)
    out = []
    for c in clusters:
        out += [[float(z[i].real), float(z[i].imag)] for i in sorted(c, key=lambda i: (z[i].imag, z[i].real))]
    return out


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b))) / max(float(np.max(np.abs(b))), 1e-300)


def _not_applicable(design: FlexibleDesign, error: Exception, joints: str) -> Claim:
    """The round trip (25)–(27) → (13)–(15) where (13)–(15) do not apply (J_e or K_e not SPD)."""
    name = "round trip (25)–(27) → (13)–(15)"
    units = JOINT_UNITS[joints]
    values, parts = {}, []
    for key, X, unit in (("J_e", design.J_e, units["inertia"]), ("K_e", design.K_e, units["stiffness"])):
        lam = np.linalg.eigvalsh(0.5 * (X + X.T))
        values[key] = eigenvalue_value(lam[0], max(abs(lam[0]), abs(lam[-1])), unit)
        values[f"asym_{key}"] = residual_value(float(np.max(np.abs(X - X.T))) / max(float(np.max(np.abs(X))), 1e-300))
        parts.append(f"λ_min(sym {key}) = {{{key}:.6g}}{'' if joints == 'mixed' else ' ' + unit}"
                     f" (asymmetry {{asym_{key}:.3g}})")
    if all(values[k].value > 0 and values[f"asym_{k}"].value <= 1e-9 for k in ("J_e", "K_e")):
        # another input is wrong (a stored M, J, K or D): the message, which names it
        return Claim(name, False, f"(13)–(15) do not apply: {error}")
    return Claim(name, False, "(13)–(15) need J_e, K_e symmetric positive definite: " + ", ".join(parts),
                 values=values)


def round_trip_claim(design: FlexibleDesign, joints: str = "revolute") -> Claim:
    """(13)–(15) and (25)–(27) are inverse maps: recompute the other side and compare.

    The claim's number is the largest relative difference (a residual, `residual_value`); where
    (13)–(15) do not apply, the smallest eigenvalues of J_e and K_e in the units of ``joints``.
    """
    M, J, K, D = design.M, design.J, design.K, design.D
    if design.source == "shaped":
        back = shaped_from_gains(M, J, K, D, design.K_F, design.K_G)
        err = max(_rel(back.J_e, design.J_e), _rel(back.K_e, design.K_e), _rel(back.D_e, design.D_e),
                  _rel(back.K_H, design.K_H))
        return Claim("round trip (13)–(15) → (25)–(27)", err <= ROUND_TRIP_RTOL,
                     "max relative difference of J_e, K_e, D_e, K_H = {err:.3g} (≤ {tol:g})",
                     values={"err": residual_value(err), "tol": ROUND_TRIP_RTOL})
    try:
        fwd = gains_from_shaped(M, J, K, D, design.J_e, design.K_e, check=False)
    except ValueError as e:
        return _not_applicable(design, e, joints)
    err = max(_rel(fwd.K_F, design.K_F), _rel(fwd.K_G + np.eye(design.n), design.K_G + np.eye(design.n)),
              _rel(fwd.K_H, design.K_H))
    return Claim("round trip (25)–(27) → (13)–(15)", err <= ROUND_TRIP_RTOL,
                 "max relative difference of K_F, K_G + I, K_H = {err:.3g} (≤ {tol:g})",
                 values={"err": residual_value(err), "tol": ROUND_TRIP_RTOL})


def state_matrix_claim(design: FlexibleDesign, K_link=None) -> Claim:
    """The plant (7)–(12) under (11), in the coordinates (18)–(19), has the state matrix of (16).

    The claim's number is the largest relative difference (a residual, `residual_value`).
    """
    plant = controlled_plant(design, K_link=K_link)
    ph = closed_loop_ph(design, K_link=K_link)
    T = coordinate_change(design)
    A_new = T @ plant.A @ np.linalg.inv(T)
    err = max(_rel(A_new, ph.A), _rel(T @ plant.B, ph.B))
    return Claim("controlled plant (7)–(12) in coordinates (18)–(19) = (16)", err <= STATE_MATRIX_RTOL,
                 "max relative difference of T A T⁻¹ vs (𝒥 − ℛ)𝒬 and T B vs 𝒢 = {err:.3g} (≤ {tol:g})",
                 values={"err": residual_value(err), "tol": STATE_MATRIX_RTOL})
