"""Certification of damping-ratio designs (``method: damping``) and modal designs (``method: modal``).

Coleman et al.'s damping D makes every mode of the closed loop linearised at q* damped with
ratio ξ (Proposition 1); Saldarriaga et al.'s mapping gives the modes of a Cartesian K_C,
C_C at one pose q.  Both hold at that one pose.  This module checks what the same gains do
at every pose of a region (`impedance_synth.workflows.certify.region`).

**The loop at a pose.**  The gains are fixed — the design's K (the Hessian of V_d at q*) and
D — and the controller's set point is moved to the pose q, so that q is an equilibrium; the
closed loop linearised there is exactly

    M(q) q̃̈ + D_q(q) q̃̇ + K_q(q) q̃ = 0,        A(q) = [[0, I], [-M⁻¹K_q, -M⁻¹D_q]]

(gravity is compensated exactly; the Coriolis terms are quadratic in q̇; a torque −J(q)ᵀF
has ∂J(q)ᵀ/∂q · F = 0 at rest at the set point).  The joint matrices are those the design's
controller applies at q:

* ``method: damping``, ``space: joint`` (the law (2), `impedance_synth.sim.controllers.joint`):
  K_q = K, D_q = D;
* ``space: task`` (Remark 2, `impedance_synth.sim.controllers.task`): K_q = J(q)ᵀ K_x J(q),
  D_q = J(q)ᵀ D_x J(q) with the task map's Jacobian J(q) at q;
* ``method: modal`` (eqs (18)–(19), `impedance_synth.sim.controllers.tracking`): K_q =
  J(q)ᵀK_C J(q), C_q = J(q)ᵀC_C J(q) with the frame Jacobian at q, plus K_G(q) of the
  spec's wrench (eq. 17) and K_B = J(q)ᵀC_C J̇(q, q̇) of the spec's q̇ for the complete mapping.

A(q) is `impedance_synth.opspace.plant.state_matrix` with M(q) from the robot (Pinocchio's
CRBA).  The modes are computed here from the eigenvalues of A(q) (numpy's ``eigvals`` on the
stack of poses), not by the design's diagonalisation:

* a root with |λ| ≤ `ZERO_RTOL` · max|λ| is a zero root; zero roots pair into **zero
  modes** (no stiffness: the self-motion of a redundant task), ω_n = 0, ζ undefined;
* a complex pair is an underdamped mode: ω_n = |λ|, ζ = −Re λ / |λ|; ζ ≤ `UNDAMPED_ZETA`
  is flagged **undamped** (kind ``undamped``), Re λ > 0 **unstable**;
* two real roots make an overdamped mode, ω_n = √(λ_a λ_b), ζ = −(λ_a + λ_b) / (2 ω_n)
  (≥ 1 for any two negative roots; from the sum and product, which stay accurate where a
  double root splits); a pair of opposite signs is **unstable** (ζ undefined).

**Which real roots make a mode** (`pose_pairings`).  With more than two real roots the split
is not given by A(q) alone; it is the modal analysis's (`impedance_synth.design.modal`),
applied pose by pose: the roots are followed along A(s) = [[0, I], [-M⁻¹K_q, -s M⁻¹D_q]]
from the undamped loop s = 0, where every mode is a conjugate pair ±iω_k, to s = 1, and each
real root keeps the mode it came from (`impedance_synth.design.modal.follow_modes`; the
exact zero modes of a redundant task are split off first and the rest followed on the
reduced system).  At q* of Coleman's design, where the damping is proportional, this is
the split by mode shapes; elsewhere it is still one split, and one that rounding cannot
change.  The argument (details in `impedance_synth.design.modal.analysis`): the eigenvalues
of A(s) are continuous in s (Kato, *Perturbation Theory for Linear Operators*, II §5.1), so
following them from s = 0 defines the split wherever modes do not meet on the way; a step of
the continuation is accepted only when each root lands within a quarter of its distance to
other modes' roots and no distance between two modes changes by half of itself, tests on
distances above √u · max|λ| only (`impedance_synth.design.modal.analysis.COINCIDENT_RTOL`);
the computed eigenvalues are exact for A(s) + E, ‖E‖ ≲ c·n·u·‖A(s)‖ (backward stability of
the QR algorithm), so by Bauer–Fike within κ(X)‖E‖ of the exact ones, orders of magnitude
below that scale (which is the worst case, √‖E‖, at a defective double root): inputs moved by
rounding (another machine, BLAS, the last bit of M(q)) give the same matches, hence the same
split and the same ζ to rounding (tests/test_certify_pairing.py).  Where the continuation itself cannot decide — a
path not completed in `impedance_synth.design.modal.analysis.MAX_STEPS` steps (the real roots
are then paired by sorted order) or a step taken at the smallest step size without passing
its tests — the pose is flagged ``ambiguous_pairing`` (`UNDECIDED_PAIRINGS`) and its
overdamped ζ is the fallback's reading.  Stability, zero and undamped modes, the ζ and ω_n of
underdamped modes, and min ζ (whenever it is below 1) never depend on the split.

Nonzero modes are numbered by decreasing ω_n, the numbering of the design (Coleman et al.
eq. 10; `impedance_synth.methods.damping`), and mode i is compared with the reference ratio
ξ_i: the design's ξ for ``method: damping``, the ζ of the design's own gains at its pose for
``method: modal`` (which prescribes no ratio: its modal table), or one ``xi`` given to
`certify`.

**What passes.**  A pose passes when every nonzero mode is stable, the number of zero modes
is the design's redundancy (n − m: joints minus task coordinates; more means the task lost
rank there), every |ζ_i − ξ_i| ≤ ``xi_tol`` (`DEFAULT_XI_TOL`, two-sided: a prescribed ratio
is missed by overdamping as well as by underdamping), and, if given, every ζ_i ≥
``min_damping_ratio``.  ``xi_tol = inf`` with a ``min_damping_ratio`` is the "at least"
reading.  Coleman's ξ holds exactly only at q*: the report states how far ζ drifts over
the region (the worst |ζ − ξ| and its pose, the least damped pose, the range of ω_n), and
the region is certified only if the drift stays within the tolerance everywhere.  The report
counts the poses whose real roots the continuation did not split (``n_ambiguous_pairing``).

**Cost.**  M(q) and the Jacobians pose by pose (Pinocchio), one batched ``eigvals`` of the
stacked A(q), then the continuations of all poses of a chunk together, one batched
``eigvals`` per step (about 40 steps a pose): 1000 poses of the 7-DoF Panda in a few seconds
on one worker, 10⁴ in about half a minute (benchmarks/bench_certify_modes.py).
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from impedance_synth.core.errors import SpecError
from impedance_synth.design.modal.analysis import NOT_FOLLOWED, UNRESOLVED, follow_modes, pairs_from_labels
from impedance_synth.design.modal.analysis import _complement_system, _is_real, _zp_directions
from impedance_synth.opspace.plant import state_matrix
from impedance_synth.workflows.certify.region import Region
from impedance_synth.workflows.certify.report import RecordsMixin, pose_columns
from impedance_synth.workflows.parallel import stable_key
from impedance_synth.workflows.sweep.table import write_table

__all__ = ["DEFAULT_XI_TOL", "ZERO_RTOL", "UNDAMPED_ZETA", "UNDECIDED_PAIRINGS", "ModesDesign", "modes_design",
           "pose_pairings", "pose_modes", "modes_chunk", "ModesReport", "write_modes_csv", "modes_severity"]

#: Default tolerance on |ζ − ξ| (dimensionless): a 0.1 drift of a damping ratio is a visible
#: change of overshoot (about 16 % to 5 % from ζ = 0.5 to 0.7), smaller drifts hardly are.
DEFAULT_XI_TOL = 0.1

#: A root of A with |λ| ≤ ZERO_RTOL · max |λ| is a zero root (a double zero root of a direction
#: without stiffness and damping splits by about √ε · max |λ| in floating point).
ZERO_RTOL = 1e-6

#: An underdamped mode with ζ at or below this is flagged undamped.
UNDAMPED_ZETA = 1e-9

#: The real part of a root above this times |λ| is instability, below it rounding.
_MARGINAL_RTOL = 1e-12

#: The pairings of a pose that the continuation did not decide (`pose_pairings`), flagged
#: ``ambiguous_pairing``: ``unresolved`` (a step was taken at the smallest step without passing
#: its tests) and ``sorted`` (the path was not completed; the real roots paired by sorted order).
UNDECIDED_PAIRINGS = ("unresolved", "sorted")


# ------------------------------------------------------------------------------ the design
@dataclass
class ModesDesign:
    """What is certified: the fixed gains of a damping or modal result, and the reference ratios.

    Attributes
    ----------
    method : {"damping", "modal"}
    space : {"joint", "task", "cartesian"}
        Joint-space gains, task-space gains of a task map (damping), or Cartesian gains at a
        frame (modal).
    K, D : ndarray, shape (m, m)
        Stiffness and damping in the design's coordinates (N·m/rad, N·m·s/rad in joint
        space; SI task / Cartesian units otherwise).
    xi : ndarray, shape (m,)
        Reference damping ratio of each nonzero mode, numbered by decreasing ω_n.
    xi_source : str
        Where ``xi`` comes from, in words.
    q_ref : ndarray, shape (n,)
        The design pose, rad.
    n_zero : int
        Zero modes the design has everywhere: n − m for a redundant task, 0 in joint space.
    frame : str or None
        The frame of a modal design, or the first ``frame_position`` of a task (the default
        frame of ``ee`` regions).
    K_n, D_n : ndarray, shape (n, n), or None
        The null-space stiffness and damping of a redundant task or modal design
        (``nullspace`` of the result): at a pose q the controller adds N(q)ᵀK_nN(q) and
        N(q)ᵀD_nN(q), N = I − J̄J with the dynamically consistent J̄ = M⁻¹Jᵀ(JM⁻¹Jᵀ)⁻¹;
        the design then has no zero mode.
    """

    method: str
    space: str
    K: np.ndarray
    D: np.ndarray
    xi: np.ndarray
    xi_source: str
    q_ref: np.ndarray
    n_zero: int
    frame: str | None
    K_n: np.ndarray | None = None
    D_n: np.ndarray | None = None


def _matrix(doc: dict, key: str, m: int | None = None) -> np.ndarray:
    v = doc.get(key)
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        a = None
    if a is None or a.ndim != 2 or a.shape[0] != a.shape[1] or (m is not None and a.shape[0] != m) \
            or not np.all(np.isfinite(a)):
        want = "a square matrix" if m is None else f"a {m}×{m} matrix"
        raise SpecError(f"result: {key} must be {want} of finite numbers (lists of lists), got {v!r:.80}")
    return a


def modes_design(doc: dict, xi: float | None = None) -> tuple[ModesDesign, object]:
    """The `ModesDesign` of a ``method: damping`` or ``method: modal`` result document, and its robot.

    Parameters
    ----------
    doc : dict
        The result (``impedance-synth solve``): ``spec``, ``poses``, and ``K``, ``D``, ``xi``
        (damping) or ``K_C``, ``C_C`` (modal).  A modal result's reference ratios are the ζ of
        its gains at its pose, computed by `pose_modes` (the stored table is ``verify``'s
        business; at that pose the two agree, tests/test_certify_damping.py).
    xi : float, optional
        One reference ratio for every mode instead of the design's.

    Raises
    ------
    SpecError
        The result has no robot (an explicit M cannot be evaluated at other poses), or a
        field is missing or malformed.
    """
    method = doc.get("method")
    if method not in ("damping", "modal"):
        raise SpecError(f"result: method {method!r} is not a damping or modal design")
    if not doc.get("spec") or not isinstance(doc["spec"], dict):
        raise SpecError("result: missing field 'spec' (certify rebuilds the robot from it)")
    spec, robot, task_map = _built(method, doc["spec"], doc.get("spec_dir"))
    if robot is None:
        raise SpecError(f"result: the {method} design was made with an explicit inertia M, not a robot: "
                        "certify needs a robot to evaluate M(q) at other poses")
    poses = doc.get("poses") or []
    if not poses or not isinstance(poses[0], dict) or "q" not in poses[0]:
        raise SpecError("result: poses must hold the design pose {'q': [...]} (rad)")
    q_ref = np.asarray(poses[0]["q"], dtype=float)
    if q_ref.shape != (robot.n,):
        raise SpecError(f"result: poses[1].q must have {robot.n} joint values, got {q_ref.size}")
    n = robot.n
    if method == "damping":
        space = str(doc.get("space", "joint"))
        m = n if space == "joint" else task_map.dim
        K, D = _matrix(doc, "K", m), _matrix(doc, "D", m)
        ref = np.atleast_1d(np.asarray(doc.get("xi"), dtype=float))
        if ref.size == 1:
            ref = np.full(m, ref[0])
        if ref.shape != (m,):
            raise SpecError(f"result: xi must hold one damping ratio or {m}, got {doc.get('xi')!r}")
        source = "the design's ξ (Coleman et al. Proposition 1 at q*)"
        frames = [c.frame for c in (spec.task or []) if c.type == "frame_position"]
        frame = frames[0] if frames else None
    else:
        space = "cartesian"
        K = _matrix(doc, "K_C")
        m = K.shape[0]
        D = _matrix(doc, "C_C", m)
        ref = np.zeros(0)  # set below, once the design is complete
        source = "the ζ of the design's gains at its pose (its modal table), by the rules of this check"
        frame = spec.frame
    if xi is not None:
        if isinstance(xi, bool) or not isinstance(xi, (int, float)) or not (math.isfinite(xi) and xi > 0):
            raise SpecError(f"xi: a positive damping ratio is expected, got {xi!r}")
        ref = np.full(m if method == "damping" else 0, float(xi))
        source = f"ξ = {float(xi):g} given for every mode"
    ns = doc.get("nullspace")
    K_n = D_n = None
    if ns is not None:
        if not isinstance(ns, dict):
            raise SpecError("result: nullspace must be a mapping with K_n and D_n")
        K_n, D_n = _matrix(ns, "K_n", n), _matrix(ns, "D_n", n)
    n_zero = 0 if ns is not None else max(0, n - m)
    design = ModesDesign(str(method), space, K, D, ref, source, q_ref, n_zero, frame, K_n, D_n)
    if ns is not None and method == "damping" and xi is None:
        # The task modes have the design's ξ, the self-motion modes the ratio of the null-space
        # terms: both are read off the design's own loop at its pose, as for a modal design.
        design.xi_source = ("the ζ of the design's gains at its pose: ξ for the task modes, the null-space "
                            "term's for the self-motion")
    if (method == "modal" or ns is not None) and xi is None:
        M = robot.mass_matrix(q_ref)
        K_q, D_q, _ = joint_gains(design, spec, robot, task_map, q_ref)
        lam = np.linalg.eigvals(state_matrix(M, K_q, D_q))
        live = [x for x in pose_modes(lam, M, K_q, D_q)[0] if x["kind"] != "zero"]
        design.xi = np.array([x["zeta"] for x in live], dtype=float)
    elif xi is not None and (method == "modal" or ns is not None):
        design.xi = np.full(n - n_zero, float(xi))
    return design, robot


_local = threading.local()


def _built(method: str, spec_doc: dict, spec_dir: str | None):
    """(validated spec, robot or None, task map or None) of a result's spec, cached per thread."""
    cache = getattr(_local, "built", None)
    if cache is None:
        cache = _local.built = {}
    key = stable_key({"method": method, "spec": spec_doc, "dir": spec_dir})
    if key not in cache:
        cache.clear()
        base = Path(spec_dir) if spec_dir else None
        if method == "damping":
            from impedance_synth.methods.damping.schema import parse_spec

            spec = parse_spec(spec_doc, source="result spec")
        else:
            from impedance_synth.methods.modal.schema import parse_spec

            spec = parse_spec(spec_doc, source="result spec")
        robot, task_map = None, None
        if spec.robot is not None:
            from impedance_synth.core.errors import UnknownFrameError
            from impedance_synth.methods.build import build_robot

            robot = build_robot(spec.robot, base)
            try:
                if method == "damping" and spec.space == "task":
                    from impedance_synth.opspace import build_map

                    task_map = build_map(robot, [c.model_dump() for c in spec.task])
                elif method == "modal":
                    robot.frame_id(spec.frame)
            except UnknownFrameError as e:
                raise SpecError(f"result spec: {e}") from None
        cache[key] = (spec, robot, task_map)
    return cache[key]


# ------------------------------------------------------------------------------ the loop at a pose
def joint_gains(design: ModesDesign, spec, robot, task_map, q: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                                                    float | None]:
    """(K_q, D_q, cond J) the design's controller applies at the set point q (see the module's notes).

    ``cond J`` is the condition number of the task or frame Jacobian at q (None in joint space).
    """
    if design.space == "joint":
        return design.K, design.D, None
    if design.space == "task":
        J = task_map.jacobian(q)
        K_q, C_q = J.T @ design.K @ J, J.T @ design.D @ J
        K_q, C_q = _with_nullspace(design, robot, J, q, K_q, C_q)
        return K_q, C_q, float(np.linalg.cond(J))
    J = robot.frame_jacobian(q, spec.frame)
    K_q, C_q = J.T @ design.K @ J, J.T @ design.D @ J
    K_q, C_q = _with_nullspace(design, robot, J, q, K_q, C_q)
    if spec.mapping == "complete":
        if spec.wrench is not None:
            from impedance_synth.design.mapping import geometric_stiffness, jacobian_derivatives

            K_q = K_q + geometric_stiffness(jacobian_derivatives(robot, q, spec.frame),
                                            np.asarray(spec.wrench, dtype=float))
        if spec.qd is not None:
            K_q = K_q + J.T @ design.D @ robot.frame_jacobian_dot(q, np.asarray(spec.qd, dtype=float), spec.frame)
    return K_q, C_q, float(np.linalg.cond(J))


def _with_nullspace(design: ModesDesign, robot, J: np.ndarray, q: np.ndarray, K_q: np.ndarray, C_q: np.ndarray):
    """K_q + NᵀK_nN, C_q + NᵀD_nN at q (N = I − J̄J, J̄ = M⁻¹Jᵀ(JM⁻¹Jᵀ)⁻¹), or K_q, C_q without K_n.

    Written here from the formula rather than taken from the design code, so that the
    check does not reuse what it checks (the tests compare the two at the design pose).
    """
    if design.K_n is None:
        return K_q, C_q
    M = robot.mass_matrix(q)
    Minv_JT = np.linalg.solve(M, J.T)
    N = np.eye(M.shape[0]) - Minv_JT @ np.linalg.solve(J @ Minv_JT, J)
    return K_q + N.T @ design.K_n @ N, C_q + N.T @ design.D_n @ N


def _mode(la: complex, lb: complex, zero: bool) -> dict:
    """Kind, ζ and ω_n (rad/s) of the mode with the roots la, lb (from their sum and product)."""
    roots = [complex(la), complex(lb)]
    if zero:
        return {"kind": "zero", "zeta": math.nan, "omega_n": 0.0, "roots": roots}
    p = (roots[0] * roots[1]).real
    w = math.sqrt(abs(p))
    z = -(roots[0] + roots[1]).real / (2.0 * w) if p > 0 else math.nan  # no ratio for a saddle
    if p <= 0 or max(roots[0].real, roots[1].real) > _MARGINAL_RTOL * max(abs(roots[0]), abs(roots[1])):
        return {"kind": "unstable", "zeta": z, "omega_n": w, "roots": roots}
    kind = "overdamped" if roots[0].imag == 0 else ("undamped" if z <= UNDAMPED_ZETA else "underdamped")
    return {"kind": kind, "zeta": z, "omega_n": w, "roots": roots}


@dataclass
class Pairing:
    """How the roots of A at one pose split into modes (`pose_pairings`).

    Attributes
    ----------
    pairs : list of (int, int)
        Indices into the pose's eigenvalues, one pair per mode that is not a zero mode of the
        exact null space (a pair may still hold a zero root: damping without stiffness).
    zeros : list of (int, int)
        The pairs of zero roots along the common null space of K_q and D_q (zero modes).
    pairing : {"conjugate", "continuation", "unresolved", "sorted"}
        ``conjugate``: at most two nonzero roots are real, nothing to decide (complex roots
        pair with their conjugates, two real roots are one mode); ``continuation``: the real
        roots were split by following them from C = 0; ``unresolved``: so, but a step was
        taken at the smallest step without passing its tests; ``sorted``: the path was not
        completed, the real roots were paired by sorted order.
    """

    pairs: list
    zeros: list
    pairing: str


def _nonzero_roots(lam: np.ndarray, K, C) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """(indices of the roots to pair, indices of the exact zero roots, ZP directions N or None).

    The common null space N of K, C, Kᵀ and Cᵀ (d directions: the self-motion of a redundant
    task) gives 2d zero roots that decouple exactly (`impedance_synth.design.modal.reduced_system`);
    they are set apart when the 2d smallest roots are zero roots (|λ| ≤ `ZERO_RTOL` · max |λ|),
    and the other roots are followed on the reduced system, whose roots they are (built from N
    only where they are followed: `_reduced_state_matrix`).  Otherwise (no such N, or its roots
    not among the zero roots) every root is followed on the full system.
    """
    order = np.argsort(np.abs(lam), kind="stable")
    scale = float(np.max(np.abs(lam))) if lam.size else 0.0
    if not lam.size or np.abs(lam[order[0]]) > ZERO_RTOL * scale:  # no zero root: nothing to split off
        return np.arange(lam.size), np.zeros(0, dtype=int), None
    N = _zp_directions(np.asarray(K, dtype=float), np.asarray(C, dtype=float))
    d = N.shape[1]
    if d and np.all(np.abs(lam[order[:2 * d]]) <= ZERO_RTOL * scale):
        return np.sort(order[2 * d:]), np.sort(order[:2 * d]), N
    return np.arange(lam.size), np.zeros(0, dtype=int), None


def _reduced_state_matrix(M, K, C, N: np.ndarray) -> np.ndarray:
    """A of the reduced (Mr, Kr, Cr) of `impedance_synth.design.modal.reduced_system` for the ZP
    directions N (`_nonzero_roots`)."""
    _, reduced = _complement_system(np.asarray(M, dtype=float), np.asarray(K, dtype=float),
                                    np.asarray(C, dtype=float), N)
    return state_matrix(*reduced)


def pose_pairings(systems: list[tuple[np.ndarray, np.ndarray, np.ndarray]], lam: np.ndarray,
                  A: np.ndarray | None = None) -> list[Pairing]:
    """Split the roots of A(q) into modes at many poses: complex roots with their conjugates, real
    roots by following them from C = 0 (`impedance_synth.design.modal.follow_modes`).

    The rule is the modal analysis's (`impedance_synth.design.modal.pairs_from_labels`); the
    continuations of all poses of one size are followed together (one batched ``eigvals`` per
    step).

    Parameters
    ----------
    systems : list of (M, K_q, D_q)
        Per pose, the inertia (kg·m²), stiffness (N·m/rad) and damping (N·m·s/rad), each (n, n).
    lam : ndarray, shape (P, 2n), complex
        The eigenvalues of each pose's A(q), 1/s.
    A : ndarray, shape (P, 2n, 2n), optional
        The A(q) themselves, if already formed (`impedance_synth.opspace.plant.state_matrix`).

    Returns
    -------
    list of Pairing
        One per pose.
    """
    lam = np.asarray(lam, dtype=complex)
    out: list[Pairing | None] = [None] * len(systems)
    todo: dict[int, list] = {}  # size of the followed system → [(pose, roots, zeros, A)]
    for p, (M, K, C) in enumerate(systems):
        keep, zero_idx, N = _nonzero_roots(lam[p], K, C)
        zeros = [(int(zero_idx[k]), int(zero_idx[k + 1])) for k in range(0, zero_idx.size - 1, 2)]
        roots = lam[p][keep]
        if np.count_nonzero(_is_real(roots)) <= 2:
            pairs, _ = pairs_from_labels(roots, None)
            out[p] = Pairing([(int(keep[i]), int(keep[j])) for i, j in pairs], zeros, "conjugate")
            continue
        if N is not None:
            Ap = _reduced_state_matrix(M, K, C, N)
        else:
            Ap = A[p] if A is not None else state_matrix(M, K, C)
        todo.setdefault(Ap.shape[0], []).append((p, keep, zeros, Ap))
    for items in todo.values():
        labels, status = follow_modes(np.stack([x[3] for x in items]), np.stack([lam[x[0]][x[1]] for x in items]))
        for (p, keep, zeros, _), lab, stat in zip(items, labels, status):
            pairs, _ = pairs_from_labels(lam[p][keep], None if stat == NOT_FOLLOWED else lab)
            name = {NOT_FOLLOWED: "sorted", UNRESOLVED: "unresolved"}.get(int(stat), "continuation")
            out[p] = Pairing([(int(keep[i]), int(keep[j])) for i, j in pairs], zeros, name)
    return out


def pose_modes(lam: np.ndarray, M: np.ndarray, K: np.ndarray, C: np.ndarray,
               pairing: Pairing | None = None) -> tuple[list[dict], str]:
    """The modes of one pose from the eigenvalues of A (rules: the module's notes).

    Parameters
    ----------
    lam : ndarray, shape (2n,), complex
        Eigenvalues of A(q), 1/s (numpy's ``eig`` of a real matrix: real roots have a zero
        imaginary part, complex ones come with their exact conjugates).
    M, K, C : ndarray, shape (n, n)
        M(q), K_q(q) and D_q(q) of A(q) (kg·m², N·m/rad, N·m·s/rad): the real roots are split
        into modes by following A(s) = [[0, I], [-M⁻¹K, -s M⁻¹C]] from s = 0.
    pairing : Pairing, optional
        The split, if already computed for a batch of poses (`pose_pairings`).

    Returns
    -------
    modes : list of dict
        One per mode: ``kind`` (``underdamped`` | ``undamped`` | ``overdamped`` | ``zero`` |
        ``unstable``), ``zeta`` (NaN for zero modes and saddles), ``omega_n`` (rad/s),
        ``roots`` (the complex one with Im > 0 first, of real ones the slower first);
        nonzero modes by decreasing ω_n, then zero modes.
    pairing : str
        How the real roots were split (`Pairing.pairing`).
    """
    lam = np.asarray(lam, dtype=complex)
    if pairing is None:
        pairing = pose_pairings([(M, K, C)], lam[None])[0]
    scale = float(np.max(np.abs(lam))) if lam.size else 0.0
    zero = np.abs(lam) <= ZERO_RTOL * scale
    modes = [_mode(lam[i], lam[j], True) for i, j in pairing.zeros]
    for i, j in pairing.pairs:
        a, b = lam[i], lam[j]
        if a.imag < 0 or (a.imag == 0 and abs(b) < abs(a)):
            a, b = b, a
        modes.append(_mode(a, b, bool(zero[i] or zero[j])))
    live = sorted((x for x in modes if x["kind"] != "zero"), key=lambda x: -x["omega_n"])
    return live + [x for x in modes if x["kind"] == "zero"], pairing.pairing


def check_modes(modes: list[dict], design: ModesDesign, xi_tol: float,
                min_damping_ratio: float | None) -> dict:
    """The record fields of one pose's modes against the design (what passes: the module's notes)."""
    live = [x for x in modes if x["kind"] != "zero"]
    n_zero = len(modes) - len(live)
    zeta = np.array([x["zeta"] for x in live], dtype=float)
    omega = np.array([x["omega_n"] for x in live], dtype=float)
    k = min(zeta.size, design.xi.size)
    err = np.abs(zeta[:k] - design.xi[:k])
    err = np.where(np.isnan(err), math.inf, err)  # a mode without ζ (a saddle) misses any ξ
    roots = np.concatenate([np.asarray(x["roots"]) for x in live]) if live else np.zeros(0)
    max_re = float(np.max(roots.real)) if roots.size else -math.inf
    stable = all(x["kind"] != "unstable" for x in live)
    worst = int(np.argmax(err)) if err.size else None
    with np.errstate(invalid="ignore"):
        min_zeta = float(np.nanmin(zeta)) if np.any(np.isfinite(zeta)) else math.nan
    why = []
    if not stable:
        why.append(f"unstable (max Re λ = {max_re:.3g} 1/s)")
    if n_zero != design.n_zero:
        why.append(f"{n_zero} zero mode(s) (no stiffness), the design has {design.n_zero}: the task loses rank here")
    undamped = [i + 1 for i, x in enumerate(live) if x["kind"] == "undamped"]
    if undamped:
        why.append(f"undamped mode(s) {undamped}")
    if worst is not None and not err[worst] <= xi_tol:
        why.append(f"mode {worst + 1}: |ζ − ξ| = |{zeta[worst]:.4g} − {design.xi[worst]:.4g}| = {err[worst]:.3g} "
                   f"> {xi_tol:g}")
    if min_damping_ratio is not None and not min_zeta >= min_damping_ratio:
        why.append(f"damping ratio {min_zeta:.3g} < {min_damping_ratio:g}")
    ratio = float(err[worst]) / xi_tol if worst is not None and xi_tol > 0 else 0.0
    if min_damping_ratio is not None and min_zeta > 0:
        ratio = max(ratio, min_damping_ratio / min_zeta)
    elif min_damping_ratio is not None:
        ratio = math.inf
    return {
        "status": "fail" if why else "pass", "reason": "; ".join(why),
        "zeta": [None if not math.isfinite(z) else float(z) for z in zeta],
        "omega_n": omega.tolist(), "kinds": [x["kind"] for x in live],
        "max_zeta_error": float(err[worst]) if worst is not None else None,
        "worst_mode": None if worst is None else worst + 1,
        "min_damping_ratio": min_zeta if math.isfinite(min_zeta) else None,
        "omega_min": float(np.min(omega)) if omega.size else None,
        "omega_max": float(np.max(omega)) if omega.size else None, "n_zero_modes": n_zero,
        "max_real_pole": max_re if math.isfinite(max_re) else None, "stable": stable,
        "ratio": ratio if math.isfinite(ratio) else None,
    }


def modes_chunk(task: dict) -> list[dict]:
    """Certify one chunk of poses of a damping or modal design (a Dask task); one record per pose.

    ``task`` holds ``doc`` (the result's ``method``, ``spec``, ``spec_dir``, ``poses``, gains,
    reference), ``xi`` (an override or None), ``xi_tol``, ``min_damping_ratio``,
    ``near_singular``, ``kind``, ``points``, ``start``, ``q_ref``, ``frame``, ``seed``.

    A record has ``index`` (1-based), ``q`` (rad), ``status`` (``pass`` | ``fail`` |
    ``ik_failed``), ``reason``, and at a reached pose ``zeta`` and ``omega_n`` (rad/s) of the
    nonzero modes by decreasing ω_n, ``kinds``, ``max_zeta_error`` (max |ζ_i − ξ_i|),
    ``worst_mode`` (its number), ``min_damping_ratio``, ``omega_min``, ``omega_max``,
    ``n_zero_modes``, ``max_real_pole`` (1/s), ``stable``, ``ratio`` (the pose's miss against
    its criteria: |ζ − ξ| / xi_tol, or min_damping_ratio / min ζ if larger; > 1 fails),
    ``pairing`` (how the real roots were split into modes, `Pairing.pairing`) and
    ``ambiguous_pairing`` (the continuation did not decide it: `UNDECIDED_PAIRINGS`),
    ``cond_J`` and ``near_singular`` (task and modal designs); ``target`` and ``ik_error``
    (m) for ee regions.
    """
    from impedance_synth.workflows.certify.checks import reach_points

    doc = task["doc"]
    design, robot = modes_design(doc, task.get("xi"))
    spec, _, task_map = _built(design.method, doc["spec"], doc.get("spec_dir"))
    pts = np.asarray(task["points"], dtype=float)
    start = int(task["start"])
    recs, qs, reached = reach_points(robot, task, pts, start)
    idx = np.flatnonzero(reached)
    if idx.size:
        systems, As, conds = [], [], []
        for i in idx:
            M = robot.mass_matrix(qs[i])
            K_q, D_q, c = joint_gains(design, spec, robot, task_map, qs[i])
            systems.append((M, K_q, D_q))
            As.append(state_matrix(M, K_q, D_q))
            conds.append(c)
        As = np.stack(As)
        lam = np.linalg.eigvals(As)
        pairings = pose_pairings(systems, lam, As)
        for j, i in enumerate(idx):
            r = recs[i]
            modes, pairing = pose_modes(lam[j], *systems[j], pairings[j])
            r.update(check_modes(modes, design, task["xi_tol"], task["min_damping_ratio"]))
            r["pairing"] = pairing
            r["ambiguous_pairing"] = pairing in UNDECIDED_PAIRINGS
            r["cond_J"] = conds[j]
            r["near_singular"] = bool(conds[j] is not None and not conds[j] <= task["near_singular"])
    return recs


# ------------------------------------------------------------------------------ the report
def modes_severity(r: dict) -> tuple[float, float]:
    """How badly a record misses, for sorting: (unstable first, then max |ζ − ξ|, then −min ζ)."""
    e = r.get("max_zeta_error")
    z = r.get("min_damping_ratio")
    unstable = r.get("stable") is False
    return (math.inf if unstable or e is None else float(e),
            math.inf if z is None or not math.isfinite(z) else -float(z))


@dataclass
class ModesReport(RecordsMixin):
    """Outcome of certifying a damping or modal design over a region.

    Attributes
    ----------
    name : str
    method : {"damping", "modal"}
    region : Region
    records : list of dict
        One per pose (fields: `modes_chunk`).
    design : dict
        The result document certified.
    xi : ndarray
        The reference ratio of each nonzero mode (by decreasing ω_n), and ``xi_source`` where
        it comes from.
    xi_tol : float
        Tolerance on |ζ − ξ|.
    min_damping_ratio : float or None
    n_zero : int
        Zero modes the design has everywhere (its redundancy).
    seed, grid, n_requested, timing, files, lost
        As in `impedance_synth.workflows.certify.report.CertifyReport`.
    """

    name: str
    method: str
    region: Region
    records: list[dict]
    design: dict
    xi: np.ndarray
    xi_source: str
    xi_tol: float
    min_damping_ratio: float | None
    n_zero: int
    seed: int
    grid: bool
    n_requested: int
    q_ref: np.ndarray | None = None
    timing: dict = field(default_factory=dict)
    files: dict = field(default_factory=dict)
    lost: list = field(default_factory=list)
    #: The map's colour (`impedance_synth.plotting.certify.plot_region_map`).
    map_quantity = "max |ζ − ξ| / tolerance"

    def _severity(self, r: dict) -> tuple[float, float]:
        return modes_severity(r)

    @property
    def map_title(self) -> str:
        return f"ξ within ±{self.xi_tol:g}"

    def _linearised(self) -> list[dict]:
        return [r for r in self.records if r["status"] in ("pass", "fail")]

    @property
    def worst(self) -> dict | None:
        """The pose whose ζ is farthest from ξ (an unstable pose first), or None."""
        lin = self._linearised()
        return max(lin, key=modes_severity) if lin else None

    @property
    def least_damped(self) -> dict | None:
        """The pose with the smallest damping ratio of any mode, or None."""
        lin = [r for r in self._linearised() if r.get("min_damping_ratio") is not None
               and math.isfinite(r["min_damping_ratio"])]
        return min(lin, key=lambda r: r["min_damping_ratio"]) if lin else None

    @property
    def drift(self) -> dict:
        """Over the region: max |ζ − ξ|, the range of ζ and of ω_n (rad/s), per mode and overall."""
        lin = self._linearised()
        out = {"max_zeta_error": None, "zeta_min": None, "zeta_max": None, "omega_min": None, "omega_max": None,
               "per_mode": []}
        if not lin:
            return out
        errs = [r["max_zeta_error"] for r in lin if r.get("max_zeta_error") is not None]
        zs = [z for r in lin for z in r["zeta"] if z is not None]
        ws = [w for r in lin for w in r["omega_n"]]
        out.update(max_zeta_error=max(errs) if errs else None, zeta_min=min(zs) if zs else None,
                   zeta_max=max(zs) if zs else None, omega_min=min(ws) if ws else None,
                   omega_max=max(ws) if ws else None)
        for i, x in enumerate(self.xi.tolist()):
            zi = [r["zeta"][i] for r in lin if len(r["zeta"]) > i and r["zeta"][i] is not None]
            wi = [r["omega_n"][i] for r in lin if len(r["omega_n"]) > i]
            out["per_mode"].append({"mode": i + 1, "xi": x, "zeta_min": min(zi) if zi else None,
                                    "zeta_max": max(zi) if zi else None, "omega_min": min(wi) if wi else None,
                                    "omega_max": max(wi) if wi else None})
        return out

    @property
    def n_ambiguous(self) -> int:
        """Poses whose real roots the continuation did not split into modes (``ambiguous_pairing``)."""
        return sum(bool(r.get("ambiguous_pairing")) for r in self.records)

    @property
    def meaning(self) -> str:
        """What the certificate says, in words (also a line of `summary`)."""
        extra = f" and every ζ ≥ {self.min_damping_ratio:g}" if self.min_damping_ratio is not None else ""
        zero = (f"; the {self.n_zero} zero mode(s) of the redundancy (self-motion without stiffness or damping) "
                "are expected and not certified" if self.n_zero else "")
        exact = (" Coleman's ξ holds exactly only at q*: this states how far ζ drifts with the same K and D."
                 if self.method == "damping" else "")
        return (f"fixed gains with the set point at each pose: certified when every mode is stable and "
                f"|ζ − ξ| ≤ {self.xi_tol:g}{extra} at every sampled pose (ξ: {self.xi_source}){zero}.{exact}")

    def to_dict(self, max_listed: int = 20) -> dict:
        """The report file ``<name>.certify.json``."""
        return {
            "name": self.name, "method": self.method, "passed": self.passed, "region": self.region.to_dict(),
            "n_requested": self.n_requested, "n_poses": len(self.records), "seed": self.seed, "grid": self.grid,
            "q_ref": None if self.q_ref is None else self.q_ref.tolist(),
            "xi": self.xi.tolist(), "xi_source": self.xi_source, "xi_tol": self.xi_tol,
            "min_damping_ratio": self.min_damping_ratio, "n_zero_modes_expected": self.n_zero,
            "meaning": self.meaning, "counts": self.counts, "n_ambiguous_pairing": self.n_ambiguous,
            "worst": self.worst, "least_damped": self.least_damped,
            "drift": self.drift, "failing": self.failing[:max_listed],
            "near_singular": [r for r in self.records if r.get("near_singular")][:max_listed],
            "lost_chunks": [f"{x.key}: {x.reason}" for x in self.lost], "timing": self.timing, "files": self.files,
        }

    def plot(self, **kwargs):
        """Map of a joint-space region: `impedance_synth.plotting.certify.plot_region_map`."""
        from impedance_synth.plotting.certify import plot_region_map

        return plot_region_map(self, **kwargs)

    def summary(self) -> str:
        """The report in a few lines of text."""
        c = self.counts
        lines = [f"{self.name}: {len(self.records)} poses of region {self.region.text!r}: "
                 f"{c['pass']} pass, {c['fail']} fail, {c['ik_failed']} unreached, "
                 f"{c['near_singular']} near-singular — {'CERTIFIED' if self.passed else 'NOT certified'}",
                 self.meaning]
        d = self.drift
        w = self.worst
        if w is not None:
            e = w.get("max_zeta_error")
            mode = w.get("worst_mode")
            lines.append(f"worst pose {w['index']}: q = {np.round(w['q'], 4).tolist()}, max |ζ − ξ| = "
                         f"{_num(e)} (mode {mode}: ζ = {_num(w['zeta'][mode - 1] if mode else None, 4)}, "
                         f"ξ = {_num(self.xi[mode - 1] if mode else None, 4)}), min ζ = "
                         f"{_num(w['min_damping_ratio'])}, ω_n {_num(w['omega_min'])}..{_num(w['omega_max'])} rad/s")
        ld = self.least_damped
        if ld is not None:
            lines.append(f"least damped pose {ld['index']}: q = {np.round(ld['q'], 4).tolist()}, min ζ = "
                         f"{_num(ld['min_damping_ratio'], 4)}")
        if d["zeta_min"] is not None:
            lines.append(f"over the region: ζ from {_num(d['zeta_min'], 4)} to {_num(d['zeta_max'], 4)} "
                         f"(ξ = {', '.join(f'{x:.4g}' for x in sorted(set(self.xi.tolist())))}), ω_n from "
                         f"{_num(d['omega_min'], 4)} to {_num(d['omega_max'], 4)} rad/s")
        if self.n_ambiguous:
            lines.append(f"{self.n_ambiguous} pose(s) whose real roots the continuation from C = 0 did not split into "
                         f"modes (a path not completed, or a step not resolved): their overdamped ζ (> 1) is the "
                         f"fallback's reading; stability and every ζ < 1 are not affected")
        return "\n".join(lines)


def _num(x, digits: int = 3) -> str:
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}g}"


def write_modes_csv(path: Path, records: list[dict], region: Region, n_modes: int) -> Path:
    """Write the records as CSV (atomically), one row per pose.

    Columns: ``index``, ``status``, ``q1 … qn`` (rad), for an ee region ``target_x/y/z`` (m) (and ``target_rx/ry/rz``, rad, ``ik_rotation_error``) and
    ``ik_error`` (m), then ``max_zeta_error``, ``worst_mode``, ``min_damping_ratio``,
    ``omega_min``, ``omega_max`` (rad/s), ``n_zero_modes``, ``max_real_pole`` (1/s),
    ``stable``, ``pairing``, ``ambiguous_pairing``, ``cond_J``, ``near_singular``, ``zeta_1 …
    zeta_m`` and ``omega_n_1 … omega_n_m`` (rad/s, by decreasing ω_n), last ``reason``.
    Undefined values are empty cells.
    """
    rows = []
    for r in records:
        row = pose_columns(r, region)
        for f in ("max_zeta_error", "worst_mode", "min_damping_ratio", "omega_min", "omega_max", "n_zero_modes",
                  "max_real_pole", "stable", "pairing", "ambiguous_pairing", "cond_J", "near_singular"):
            row[f] = r.get(f)
        z, w = r.get("zeta") or [], r.get("omega_n") or []
        for i in range(n_modes):
            row[f"zeta_{i + 1}"] = z[i] if i < len(z) else None
        for i in range(n_modes):
            row[f"omega_n_{i + 1}"] = w[i] if i < len(w) else None
        row["reason"] = r.get("reason")
        rows.append(row)
    return write_table(path, rows)
