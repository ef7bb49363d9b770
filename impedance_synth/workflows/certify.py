"""Workspace certification of an H∞ impedance design (Larby & Forni): does it hold over a region?

A design is certified by LMI 2 at a few poses q_i*.  `certify` samples many poses
of a region of the workspace and checks at every one, independently of the LMI:

* **passivity** — k, b > 0 makes the controlled robot passive at any port, at any
  pose (Theorem 1; the energy (1) is a storage function), so this is a check of the
  gains; the pose-wise part is **closed-loop stability** of the linearisation (7):
  every eigenvalue of A − B1 K in the open left half-plane;
* **the local L2 gain** — the H∞ norm from F_d to y of the closed loop at the pose
  (SLICOT ``ab13dd`` through slycot, the routine behind
  `impedance_synth.analysis.hinf_norm.system_hinf_norm`), against γ;
* **damping ratios** — ζ = −Re λ / |λ| of every closed-loop pole (one per complex
  pair; 1 for a real pole, as python-control's ``damp``), optionally against a
  minimum.

**A controller sampled at a fixed rate.**  When the result's spec has
``synthesis.control_rate`` (Hz), the controller holds ``F_c = −K x_k`` over each period
``h = 1 / control_rate`` (zero-order hold, the disturbance held too, as in
`impedance_synth.analysis.sampled`), and every pose also gets, as required checks:

* **stability at that rate** — the spectral radius ρ of the sampled closed loop
  ``Φ − Γ1 K`` below 1;
* **the sampled ℓ2 gain** — the discrete H∞ norm of ``(Φ − Γ1 K, Γ2, C, 0)`` from the
  held F_d to the sampled y (SLICOT ``ab13dd``, ``dico='D'``), against γ.

γ then bounds the sampled loop: a pose passes on its sampled ℓ2 gain, and the
continuous-time H∞ norm is kept in the records as information only (continuous-time
stability and passivity stay required, as in ``verify``).  Without a rate the checks are
those of a continuous-time controller only, and the report says so.

Poses whose J_c has a condition number above the spec's
``synthesis.max_jacobian_condition`` cannot be linearised (Λ = J_c⁻ᵀ M J_c⁻¹ does not
exist): they are reported with status ``singular`` and count as failures — no
operation-space design holds there.  Poses above ``near_singular`` (default 1e3)
are checked as usual and listed as near-singular.  Nothing is dropped.

**What is batched.**  Pinocchio gives M(q) and the Jacobians pose by pose (it has no
batched algorithms, and a call costs microseconds); everything after that is numpy
on stacks of poses: the linearisation (`impedance_synth.opspace.batch`), the closed
loops A − B1 K, their eigenvalues (stability, damping ratios) and condition numbers.
The H∞ norm is one ``ab13dd`` call per stable pose (SLICOT has no batched form);
calling it directly rather than through ``control.norm`` halves its cost.  With a
control rate the zero-order hold is batched too: the plant (7) has the same
``A = [[0, I], [0, 0]]`` at every pose, so one matrix exponential
``expm([[A, I], [0, 0]] h) = [[Φ, Ψ], [0, I]]`` gives ``Φ`` and ``Ψ = ∫₀ʰ e^{As} ds``, and
``Γ1 = Ψ B1``, ``Γ2 = Ψ B2`` are stacked products; the eigenvalues of the stacked
``Φ − Γ1 K`` give ρ, and the discrete norm is one ``ab13dd`` call per pose stable at the
rate.  This agrees with `impedance_synth.analysis.sampled` (python-control's
``sample_system`` and ``norm``) to 1e-9 relative (tests/test_certify_sampled.py) at a
fraction of its cost: for the 6-DoF UR5 about 1.5 ms per pose (0.06 ms for the ZOH and
eigenvalues, the rest in ``ab13dd``) against 17–28 ms per pose through that module.  The
poses are cut into chunks that run as Dask tasks (`impedance_synth.workflows.parallel`).

**Regions** (the text after ``--region``, or a YAML file with the same content):

``limits`` (default)
    every joint uniformly within its joint limits;
``box:q1=-0.5..0.5,q2=0.2..1.5``
    the listed joints over [lo, hi] (``qJ`` with J numbered from 1, or the joint's
    name; bounds may be expressions such as ``pi/4``), ``qJ=v`` holds joint J at v,
    ``qJ=limits`` gives it its whole range; joints not listed are held at the
    design's first pose.  Every interval must lie within the joint limits;
``ee:x=0.5..0.7,y=-0.2..0.2,z=0.4..0.6,frame=NAME``
    positions of a frame (default: the first ``frame_position`` of the operation
    space) in a box of the world frame, m; axes not listed are held at the frame's
    position at the design's first pose.  Each position is reached by inverse
    kinematics (`solve_ik`: damped least squares from the design's first pose, joint
    limits enforced at every step, seeded restarts); a position it cannot reach is
    reported with status ``ik_failed``;
``region.yaml``
    a mapping with one key: ``limits: true``, ``box: {q1: [-0.5, 0.5], q3: 0.0,
    q4: limits}`` or ``ee: {frame: NAME, x: [0.5, 0.7], z: 0.5}``.

Poses are drawn uniformly at random (``seed``), or on a regular grid (``grid``:
⌈N^(1/d)⌉ values along each of the d varying coordinates).

**Cutting planes.**  With ``resynthesize``, the worst failing poses (up to
``add_per_round`` per round, singular ones excepted) are added to the spec's poses,
the design is solved again through its method, and the whole sample is
certified again, until every pose passes or ``max_rounds`` designs were tried.  Each
design is checked against its own γ bound (for ``gamma: minimize`` the new minimum)
unless ``gamma`` is given.  With a control rate the designs are sampled-data ones
(`impedance_synth.design.hinf.synthesize` with ``sample_time = 1 / control_rate``,
verified by `impedance_synth.analysis.certificates.verify_design` at that rate), and the
failing poses are ranked by sampled ℓ2 gain / γ, then by spectral radius.

**Files** in ``DIR`` (``<name>`` is the result's name): ``<name>.certify.jsonl``, one
line per finished chunk of poses, keyed by a hash of the design, the chunk's poses
and the options (a stopped run resumes and skips them); ``<name>.certify.csv``, one
row per pose (with a control rate also ``spectral_radius``, ``discrete_norm`` and
``sampled_stable``); ``<name>.certify.json``, the report (worst pose, counts, failures,
near-singular poses, rounds, control rate, the pose of largest spectral radius);
``<name>.certify.png``, a map of a joint-space region when two coordinates vary; ``<name>.round<r>.json``, the design of each re-synthesis round.
"""

from __future__ import annotations

import math
import re
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from impedance_synth.analysis.hinf_norm import AXIS_ATOL, system_hinf_norm
from impedance_synth.core.errors import InfeasibleError, SingularPoseError, SolverFailedError, SpecError
from impedance_synth.workflows.parallel import LazyClient, RecordLog, iter_chunks, run_tasks, stable_key

__all__ = [
    "Region", "parse_region", "sample_region", "solve_ik", "certify_poses", "certify_chunk", "certify",
    "zoh_batch", "sampled_checks", "CertifyReport", "plot_region_map", "NEAR_SINGULAR_CONDITION",
    "DEFAULT_CHUNK", "IK_TOL",
]

#: Condition number of J_c above which a pose is listed as near-singular (it is still checked).
NEAR_SINGULAR_CONDITION = 1e3
#: Poses per Dask task.  Fixed (not derived from the number of workers) so that a run resumed
#: on another cluster finds the same chunks.
DEFAULT_CHUNK = 250
#: Position error, m, below which inverse kinematics counts as converged.
IK_TOL = 1e-6


# --------------------------------------------------------------------------------------------
# Regions
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Region:
    """A box of joint space (``kind="joints"``) or of end-effector positions (``kind="ee"``).

    Attributes
    ----------
    kind : {"joints", "ee"}
    lo, hi : ndarray
        Bounds per coordinate: (n,) joints, rad; or (3,) world x, y, z of ``frame``, m.
        ``lo == hi`` holds a coordinate fixed.
    labels : list of str
        ``q1 … qn`` or ``x, y, z``.
    frame : str or None
        The frame whose position is boxed (kind "ee").
    text : str
        The region as written.
    """

    kind: str
    lo: np.ndarray
    hi: np.ndarray
    labels: list[str]
    frame: str | None = None
    text: str = ""

    @property
    def varying(self) -> list[int]:
        """Indices of the coordinates that vary (hi > lo)."""
        return [i for i in range(len(self.lo)) if self.hi[i] > self.lo[i]]

    def to_dict(self) -> dict:
        return {"kind": self.kind, "text": self.text, "frame": self.frame, "labels": list(self.labels),
                "lo": self.lo.tolist(), "hi": self.hi.tolist()}


def _value(text: str, where: str) -> float:
    from impedance_synth.core.expr import ExpressionError, evaluate

    try:
        return float(evaluate(text.strip() if isinstance(text, str) else text))
    except (ExpressionError, TypeError, ValueError) as e:
        raise SpecError(f"region: {where}: {text!r} is not a number or expression ({e})") from None


def _interval(spec, where: str, full: tuple[float, float]) -> tuple[float, float]:
    """``lo..hi``, ``[lo, hi]``, a single value, or ``limits``."""
    if isinstance(spec, str) and spec.strip() == "limits":
        return full
    if isinstance(spec, str) and ".." in spec:
        a, _, b = spec.partition("..")
        lo, hi = _value(a, where), _value(b, where)
    elif isinstance(spec, (list, tuple)):
        if len(spec) != 2:
            raise SpecError(f"region: {where}: expected [lo, hi], got {list(spec)!r}")
        lo, hi = _value(spec[0], where), _value(spec[1], where)
    else:
        lo = hi = _value(spec, where)
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise SpecError(f"region: {where}: bounds must be finite, got {lo}..{hi}")
    if lo > hi:
        raise SpecError(f"region: {where}: lower bound {lo:g} above upper bound {hi:g}")
    return lo, hi


def _joint_of(robot, name: str) -> int:
    from impedance_synth.core.errors import UnknownFrameError

    m = re.fullmatch(r"q(\d+)", name.strip())
    try:
        return robot.joint_index(int(m.group(1)) if m else name.strip())
    except UnknownFrameError as e:
        raise SpecError(f"region: {e}") from None


def _items(text: str) -> list[tuple[str, str]]:
    out = []
    for part in text.split(","):
        if not part.strip():
            continue
        name, eq, val = part.partition("=")
        if not eq or not name.strip() or not val.strip():
            raise SpecError(f"region: {part.strip()!r} must read NAME=lo..hi, NAME=value or NAME=limits")
        out.append((name.strip(), val.strip()))
    return out


def _joint_region(robot, q_ref: np.ndarray, entries: dict, text: str) -> Region:
    n = robot.n
    lim_lo, lim_hi = robot.lower_limits, robot.upper_limits
    lo, hi = q_ref.astype(float).copy(), q_ref.astype(float).copy()
    labels = [f"q{i + 1}" for i in range(n)]
    for name, spec in entries.items():
        j = _joint_of(robot, str(name))
        where = f"{name} (joint {j + 1}, {robot.joint_names[j]})"
        full = (float(lim_lo[j]), float(lim_hi[j]))
        if spec == "limits" and not (math.isfinite(full[0]) and math.isfinite(full[1])):
            raise SpecError(f"region: {where} has no finite joint limits; give its range as lo..hi")
        a, b = _interval(spec, where, full)
        tol = 1e-12 * max(1.0, abs(a), abs(b))
        if a < lim_lo[j] - tol or b > lim_hi[j] + tol:
            raise SpecError(f"region: {where} = {a:g}..{b:g} leaves the joint limits "
                            f"[{lim_lo[j]:g}, {lim_hi[j]:g}]")
        lo[j], hi[j] = max(a, lim_lo[j]), min(b, lim_hi[j])
    return Region("joints", lo, hi, labels, None, text)


def _ee_region(robot, q_ref, entries: dict, default_frame: str | None, text: str) -> Region:
    frame = entries.pop("frame", None) or default_frame
    if frame is None:
        raise SpecError("region: ee needs frame=NAME (the operation space has no frame_position component)")
    try:
        p_ref = robot.frame_position(q_ref, str(frame))
    except KeyError as e:
        raise SpecError(f"region: {e}") from None
    lo, hi = p_ref.copy(), p_ref.copy()
    for name, spec in entries.items():
        if name not in ("x", "y", "z"):
            raise SpecError(f"region: ee coordinates are x, y, z and frame, got {name!r}")
        i = "xyz".index(name)
        lo[i], hi[i] = _interval(spec, f"ee {name}", (lo[i], hi[i]))
    return Region("ee", lo, hi, ["x", "y", "z"], str(frame), text)


def parse_region(region: str | Path | dict | None, robot, q_ref, *, default_frame: str | None = None) -> Region:
    """Read a region (see the module notes for the syntax).

    Parameters
    ----------
    region : str, Path, dict or None
        ``limits`` (also None), ``box:…``, ``ee:…``, a YAML file, or its mapping.
    robot : Robot
    q_ref : array_like, shape (n,)
        The pose at which unlisted coordinates are held (the design's first pose).
    default_frame : str, optional
        Frame of ``ee`` regions that do not name one.

    Raises
    ------
    SpecError
        Naming the joint, axis or entry that is wrong.
    """
    q_ref = np.asarray(q_ref, dtype=float)
    if region is None:
        region = "limits"
    if isinstance(region, (str, Path)) and not str(region).startswith(("box:", "ee:")) \
            and str(region).strip() != "limits":
        path = Path(region)
        if path.suffix not in (".yaml", ".yml") or not path.is_file():
            raise SpecError(f"region: expected 'limits', 'box:q1=lo..hi,…', 'ee:x=lo..hi,…' or a YAML file, "
                            f"got {str(region)!r}")
        import yaml

        try:
            region = yaml.safe_load(path.read_text())
        except yaml.YAMLError as e:
            raise SpecError(f"region: {path.name} is not valid YAML: {e}") from None
        if not isinstance(region, dict):
            raise SpecError(f"region: {path.name} must hold a mapping with one of limits, box, ee")
    if isinstance(region, dict):
        if len(region) != 1 or next(iter(region)) not in ("limits", "box", "ee"):
            raise SpecError(f"region: expected one of the keys limits, box, ee; got {sorted(region)!r}")
        (kind, body), = region.items()
        text = f"{kind}: {body!r}"
        if kind == "limits":
            return _joint_region(robot, q_ref, {f"q{i + 1}": "limits" for i in range(robot.n)}, text)
        if not isinstance(body, dict) or not body:
            raise SpecError(f"region: {kind} must map coordinates to ranges, got {body!r}")
        if kind == "box":
            return _joint_region(robot, q_ref, dict(body), text)
        return _ee_region(robot, q_ref, dict(body), default_frame, text)
    text = str(region).strip()
    if text == "limits":
        return _joint_region(robot, q_ref, {f"q{i + 1}": "limits" for i in range(robot.n)}, text)
    kind, _, body = text.partition(":")
    entries: dict[str, str] = {}
    for name, val in _items(body):
        if name in entries:
            raise SpecError(f"region: {name} is given twice")
        entries[name] = val
    if not entries:
        raise SpecError(f"region: {kind}: needs at least one entry, e.g. {kind}:"
                        + ("q1=-0.5..0.5" if kind == "box" else "x=0.4..0.6"))
    if kind == "box":
        return _joint_region(robot, q_ref, entries, text)
    return _ee_region(robot, q_ref, entries, default_frame, text)


def sample_region(region: Region, n: int, *, seed: int = 0, grid: bool = False) -> np.ndarray:
    """Points of ``region``: joint vectors (n_joints columns) or positions (3 columns).

    Random points are uniform in the box, drawn with ``numpy.random.default_rng(seed)``
    row by row (the first N of a larger sample are the N of a smaller one).  A grid has
    ⌈n^(1/d)⌉ evenly spaced values, ends included, along each of the d varying
    coordinates (so it may hold more than n points).
    """
    if not isinstance(n, (int, np.integer)) or n < 1:
        raise SpecError(f"n: the number of poses must be a positive integer, got {n!r}")
    var = region.varying
    dim = len(region.lo)
    if not var:
        return region.lo[None, :].copy()
    if grid:
        per = int(math.ceil(n ** (1.0 / len(var)) - 1e-9))
        axes = [np.linspace(region.lo[i], region.hi[i], per) for i in var]
        mesh = np.meshgrid(*axes, indexing="ij")
        pts = np.tile(region.lo, (per ** len(var), 1))
        for i, m in zip(var, mesh):
            pts[:, i] = m.ravel()
        return pts
    rng = np.random.default_rng(seed)
    u = rng.random((int(n), dim))
    return region.lo + u * (region.hi - region.lo)


# --------------------------------------------------------------------------------------------
# Inverse kinematics
# --------------------------------------------------------------------------------------------


def solve_ik(robot, frame: str, target, q0, *, tol: float = IK_TOL, max_iter: int = 200, damping: float = 1e-3,
             max_step: float = 0.3, restarts: int = 3, seed: int = 0) -> tuple[np.ndarray, float, bool]:
    """Joint vector placing ``frame`` at ``target`` (CLIK, damped least squares, joint limits kept).

    Iterates ``q ← clip(q + Jᵀ(J Jᵀ + λ²I)⁻¹ e, lower, upper)`` with ``e`` the position
    error and ``J`` the frame's position Jacobian (Pinocchio, world-aligned), the step
    limited to ``max_step`` rad.  Starts at ``q0`` and, if that fails, at ``restarts``
    poses drawn uniformly within the joint limits (``default_rng(seed)``).

    Returns
    -------
    q : ndarray, shape (n,)
        The best pose found.
    error : float
        ‖target − p(q)‖, m.
    converged : bool
        ``error <= tol``.
    """
    target = np.asarray(target, dtype=float)
    lo, hi = robot.lower_limits, robot.upper_limits
    finite = np.isfinite(lo) & np.isfinite(hi)
    rng = np.random.default_rng(seed)
    best_q, best_e = np.clip(np.asarray(q0, dtype=float), lo, hi), math.inf
    starts = [best_q]
    for _ in range(restarts):
        s = best_q.copy()
        s[finite] = rng.uniform(lo[finite], hi[finite])
        starts.append(s)
    lam2 = damping ** 2
    for q in starts:
        q = q.copy()
        for _ in range(max_iter):
            e = target - robot.frame_position(q, frame)
            err = float(np.linalg.norm(e))
            if err < best_e:
                best_q, best_e = q.copy(), err
            if err <= tol:
                return best_q, best_e, True
            J = robot.frame_jacobian(q, frame)[:3]
            dq = J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(3), e)
            step = float(np.max(np.abs(dq)))
            if step > max_step:
                dq *= max_step / step
            q = np.clip(q + dq, lo, hi)
    return best_q, best_e, best_e <= tol


# --------------------------------------------------------------------------------------------
# Checks at many poses
# --------------------------------------------------------------------------------------------


def zoh_batch(batch, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation of every plant of a `PlantBatch` at sample time ``h``.

    The plant (7) has one ``A`` for every pose, so one matrix exponential (Van Loan)
    ``expm([[A, I], [0, 0]] h) = [[Φ, Ψ], [0, I]]`` gives ``Φ = e^{Ah}`` and
    ``Ψ = ∫₀ʰ e^{As} ds``, and the input matrices of the held F_c and F_d are ``Ψ B1``
    and ``Ψ B2``: the same matrices as ``control.sample_system(..., 'zoh')`` of each plant.

    Parameters
    ----------
    batch : impedance_synth.opspace.batch.PlantBatch
        Linearisations (7) at P poses.
    h : float
        Sample time, s.

    Returns
    -------
    Phi : ndarray, shape (2N, 2N)
    G1 : ndarray, shape (P, 2N, N)
    G2 : ndarray, shape (P, 2N, m)
        NaN at singular poses, as ``batch.B1`` and ``batch.B2``.
    """
    import scipy.linalg

    h = _sample_time(h)
    A = np.asarray(batch.A, dtype=float)
    n2 = A.shape[0]
    aug = np.zeros((2 * n2, 2 * n2))
    aug[:n2, :n2] = A
    aug[:n2, n2:] = np.eye(n2)
    E = scipy.linalg.expm(aug * h)
    Phi, Psi = E[:n2, :n2], E[:n2, n2:]
    return Phi, Psi @ batch.B1, Psi @ batch.B2


def _sample_time(h) -> float:
    if isinstance(h, bool) or not isinstance(h, (int, float, np.floating)) or not (math.isfinite(h) and h > 0):
        raise SpecError(f"sample_time: must be a positive number of seconds (1 / synthesis.control_rate), got {h!r}")
    return float(h)


def _discrete_norm_direct(Phi_cl: np.ndarray, G2: np.ndarray, C: np.ndarray, poles: np.ndarray,
                          tol: float = 1e-10) -> float:
    """ℓ2 gain of ``(Φ_cl, G2, C, 0)`` with time step h: SLICOT ab13dd (``dico='D'``), with
    python-control's rules (as `impedance_synth.analysis.sampled.discrete_hinf_norm`).

    Infinite when a pole is on or outside the unit circle, or within ``np.isclose`` of it
    (``control.norm``'s test); otherwise ab13dd with the arguments ``control.linfnorm``
    passes for a discrete-time system.  The norm does not depend on h.
    """
    from slycot import ab13dd

    mod = np.abs(poles)
    if np.any(mod >= 1.0) or np.any(np.isclose(mod, 1.0)):
        return math.inf
    n, m, p = Phi_cl.shape[0], G2.shape[1], C.shape[0]
    return float(ab13dd("D", "I", "S", "Z", n, m, p, np.array(Phi_cl, order="F"), np.eye(n, order="F"),
                        np.array(G2, order="F"), np.array(C, order="F"), np.zeros((p, m), order="F"), tol)[0])


def sampled_checks(batch, K, h: float) -> dict[str, np.ndarray]:
    """Stability and ℓ2 gain of the sampled closed loop at every pose of a `PlantBatch`.

    The batched counterpart of `impedance_synth.analysis.sampled.spectral_radius` and
    `~impedance_synth.analysis.sampled.discrete_hinf_norm` (which it matches to 1e-9
    relative): the ZOH matrices from `zoh_batch`, the eigenvalues of the stacked
    ``Φ − Γ1 K`` in one numpy call, then one ``ab13dd`` call per pose stable at the rate.

    Parameters
    ----------
    batch : impedance_synth.opspace.batch.PlantBatch
        Linearisations (7) at P poses.
    K : array_like, shape (N, 2N)
        State feedback ``F_c,k = −K x_k`` held over each period (``[diag(k) diag(b)]``).
    h : float
        Sample time, s (1 / control rate in Hz).

    Returns
    -------
    dict of ndarray, each of length P
        ``spectral_radius`` (max |λ| of ``Φ − Γ1 K``; NaN at singular poses),
        ``discrete_norm`` (ℓ2 gain F_d,k → y_k, dimensionless as the H∞ norm; inf when
        not stable at the rate, NaN at singular poses), ``sampled_stable`` (ρ < 1).
    """
    h = _sample_time(h)
    K = np.asarray(K, dtype=float)
    P = len(batch)
    ok = ~np.asarray(batch.singular, dtype=bool)
    rho = np.full(P, np.nan)
    dnorm = np.full(P, np.nan)
    if np.any(ok):
        Phi, G1, G2 = zoh_batch(batch, h)
        Acl = Phi[None, :, :] - G1[ok] @ K
        lam = np.linalg.eigvals(Acl)
        rho[ok] = np.max(np.abs(lam), axis=1)
        for j, i in enumerate(np.flatnonzero(ok)):
            dnorm[i] = _discrete_norm_direct(Acl[j], G2[i], batch.C[i], lam[j])
    with np.errstate(invalid="ignore"):
        stable = ok & (rho < 1.0)
    return {"spectral_radius": rho, "discrete_norm": dnorm, "sampled_stable": stable}


def certify_poses(batch, k, b, gamma: float, *, near_singular: float = NEAR_SINGULAR_CONDITION,
                  min_damping_ratio: float | None = None, sample_time: float | None = None) -> dict[str, np.ndarray]:
    """Check the spring–damper gains at every pose of a `PlantBatch` (vectorised).

    Parameters
    ----------
    batch : impedance_synth.opspace.batch.PlantBatch
        Linearisations (7) at P poses.
    k, b : array_like, shape (N,)
        Stiffness and damping, Larby & Forni eq. (3).
    gamma : float
        Bound on the H∞ norm F_d → y.
    near_singular : float
        Condition number of J_c above which a pose is flagged.
    min_damping_ratio : float, optional
        Smallest acceptable ζ of a closed-loop pole.
    sample_time : float, optional
        Sample time h = 1 / control rate, s, of a controller holding F_c over each period
        (zero-order hold).  Given, a pose passes only if the sampled loop is stable
        (spectral radius < 1) and its ℓ2 gain is at most γ (`sampled_checks`); γ then
        bounds the sampled loop and the continuous-time H∞ norm is information only.

    Returns
    -------
    dict of ndarray, each of length P
        ``hinf_norm`` (continuous time; inf if unstable, NaN if singular; both are null in the files),
        ``ratio`` (the checked norm / γ: ``discrete_norm / γ`` with a sample time, ``hinf_norm / γ``
        without), ``stable`` (continuous time), ``max_real_pole`` (1/s), ``min_damping_ratio``,
        ``damping_ratios`` (P, 2N, NaN-padded: one per complex pair), ``passive`` (k, b > 0:
        Theorem 1), ``singular``, ``near_singular``, ``cond_Jc``, ``passed``; with a sample time
        also ``spectral_radius``, ``discrete_norm`` and ``sampled_stable`` (see `sampled_checks`).

    Raises
    ------
    SpecError
        Gains of the wrong length, or a sample time that is not a positive number.
    """
    N = batch.n
    k = np.asarray(k, dtype=float).reshape(-1)
    b = np.asarray(b, dtype=float).reshape(-1)
    if k.shape != (N,) or b.shape != (N,):
        raise SpecError(f"gains: k and b need {N} entries each, got {k.size} and {b.size}")
    P = len(batch)
    K = np.hstack([np.diag(k), np.diag(b)])
    passive = bool(np.all(np.isfinite(k)) and np.all(np.isfinite(b)) and np.all(k > 0) and np.all(b > 0))
    ok = ~batch.singular
    poles = np.full((P, 2 * N), np.nan + 0j)
    if np.any(ok):
        poles[ok] = np.linalg.eigvals(batch.closed_loop_A(K)[ok])
    with np.errstate(invalid="ignore", divide="ignore"):
        max_re = np.max(poles.real, axis=1)
        zeta_all = -poles.real / np.abs(poles)
    upper = np.where(poles.imag >= 0.0, zeta_all, np.nan)  # one ζ per complex pair
    zeta = np.sort(upper, axis=1)
    with np.errstate(invalid="ignore"):
        min_zeta = np.where(ok, np.nanmin(np.where(np.isnan(upper), np.inf, upper), axis=1), np.nan)
    stable = ok & (max_re < 0.0)
    norms = np.full(P, np.nan)
    Acl = batch.closed_loop_A(K)
    for i in np.flatnonzero(ok):
        norms[i] = system_hinf_norm(Acl[i], batch.B2[i], batch.C[i], poles=poles[i])
    sampled = None
    if sample_time is not None:
        sampled = sampled_checks(batch, K, sample_time)
        ratio = sampled["discrete_norm"] / float(gamma)
        passed = ok & stable & sampled["sampled_stable"] & (sampled["discrete_norm"] <= gamma) & passive
    else:
        ratio = norms / float(gamma)
        passed = ok & stable & (norms <= gamma) & passive
    if min_damping_ratio is not None:
        passed &= min_zeta >= min_damping_ratio
    out = {
        "hinf_norm": norms, "ratio": ratio, "stable": stable, "max_real_pole": max_re,
        "min_damping_ratio": min_zeta, "damping_ratios": zeta, "passive": np.full(P, passive),
        "singular": batch.singular.copy(), "near_singular": ~(batch.cond_Jc <= near_singular),
        "cond_Jc": batch.cond_Jc.copy(), "passed": passed,
    }
    if sampled is not None:
        out.update(sampled)
    return out


_local = threading.local()


def _problem(spec: dict, spec_dir: str | None):
    """The built problem of a spec, cached per worker thread (Pinocchio data are per thread)."""
    from impedance_synth.methods.build import build_problem
    from impedance_synth.methods.schema import parse_spec

    cache = getattr(_local, "problems", None)
    if cache is None:
        cache = _local.problems = {}
    key = stable_key({"spec": spec, "dir": spec_dir})
    if key not in cache:
        cache.clear()
        cache[key] = build_problem(parse_spec(spec, source="result spec"), Path(spec_dir) if spec_dir else None)
    return cache[key]


def certify_chunk(task: dict) -> list[dict]:
    """Certify one chunk of poses (a Dask task); one record per pose.

    ``task`` holds ``spec``, ``spec_dir``, ``k``, ``b``, ``gamma``, ``kind`` ("joints" or
    "ee"), ``points`` (joint vectors or target positions), ``start`` (index of the first
    pose, 0-based), ``q_ref``, ``frame``, ``near_singular``, ``min_damping_ratio``, ``seed``,
    and, for a controller sampled at a fixed rate, ``sample_time`` (s).

    A record has ``index`` (1-based), ``q`` (rad), ``status`` (``pass`` | ``fail`` |
    ``singular`` | ``ik_failed``), ``reason``, and at a linearised pose ``z_c``,
    ``hinf_norm`` (continuous time), ``ratio`` (the checked norm / γ), ``stable``,
    ``passive``, ``max_real_pole`` (1/s), ``min_damping_ratio``, ``damping_ratios``,
    ``cond_Jc``, ``near_singular``; with a sample time also ``spectral_radius``,
    ``discrete_norm`` and ``sampled_stable``.  ``target`` and ``ik_error`` (m) for ee regions.
    """
    from impedance_synth.opspace.batch import linearize_batch

    problem = _problem(task["spec"], task["spec_dir"])
    spec = problem.spec
    pts = np.asarray(task["points"], dtype=float)
    P = pts.shape[0]
    start = int(task["start"])
    recs: list[dict] = [{"index": start + i + 1} for i in range(P)]
    if task["kind"] == "ee":
        qs = np.empty((P, problem.robot.n))
        reached = np.zeros(P, dtype=bool)
        for i in range(P):
            q, e, conv = solve_ik(problem.robot, task["frame"], pts[i], task["q_ref"],
                                  seed=task["seed"] * 1_000_003 + start + i)
            qs[i], reached[i] = q, conv
            recs[i].update(target=pts[i].tolist(), ik_error=e)
    else:
        qs, reached = pts, np.ones(P, dtype=bool)
    for i in range(P):
        recs[i]["q"] = qs[i].tolist()
    idx = np.flatnonzero(reached)
    if idx.size:
        batch = linearize_batch(problem.h_c, problem.h_d, qs[idx], spec.disturbance.W1, spec.disturbance.W2,
                                max_condition=spec.synthesis.max_jacobian_condition)
        h = task.get("sample_time")
        res = certify_poses(batch, task["k"], task["b"], task["gamma"], near_singular=task["near_singular"],
                            min_damping_ratio=task["min_damping_ratio"], sample_time=h)
        floats = ("hinf_norm", "ratio", "max_real_pole", "min_damping_ratio", "cond_Jc")
        bools = ("stable", "passive", "near_singular")
        if h is not None:
            floats += ("spectral_radius", "discrete_norm")
            bools += ("sampled_stable",)
        for j, i in enumerate(idx):
            r = recs[i]
            r["z_c"] = batch.z_c[j].tolist()
            for f in floats:
                r[f] = float(res[f][j])
            for f in bools:
                r[f] = bool(res[f][j])
            z = res["damping_ratios"][j]
            r["damping_ratios"] = z[np.isfinite(z)].tolist()
            if res["singular"][j]:
                r["status"] = "singular"
                r["reason"] = (f"J_c singular or nearly so (condition number {r['cond_Jc']:.3g} > "
                               f"{spec.synthesis.max_jacobian_condition:.3g}): no linearisation")
            elif res["passed"][j]:
                r["status"], r["reason"] = "pass", ""
            else:
                why = []
                if not r["passive"]:
                    why.append("k, b not all > 0")
                if not r["stable"]:
                    why.append(f"unstable (max Re λ = {r['max_real_pole']:.3g} 1/s)")
                elif math.isinf(r["hinf_norm"]):
                    why.append(f"a closed-loop pole within {AXIS_ATOL:g} 1/s of the imaginary axis "
                               f"(max Re λ = {r['max_real_pole']:.3g} 1/s): H∞ norm taken as infinite")
                elif h is None and not r["hinf_norm"] <= task["gamma"]:
                    why.append(f"H∞ norm {r['hinf_norm']:.6g} > γ = {task['gamma']:.6g}")
                if h is not None:
                    rate = 1.0 / h
                    if not r["sampled_stable"]:
                        why.append(f"sampled loop unstable at {rate:g} Hz (zero-order hold): spectral radius "
                                   f"{r['spectral_radius']:.6g} ≥ 1")
                    elif math.isinf(r["discrete_norm"]):
                        why.append(f"a sampled pole on the unit circle to within np.isclose (spectral radius "
                                   f"{r['spectral_radius']:.9g}) at {rate:g} Hz: ℓ2 gain taken as infinite")
                    elif not r["discrete_norm"] <= task["gamma"]:
                        why.append(f"sampled ℓ2 gain {r['discrete_norm']:.6g} > γ = {task['gamma']:.6g} "
                                   f"at {rate:g} Hz")
                md = task["min_damping_ratio"]
                if md is not None and not r["min_damping_ratio"] >= md:
                    why.append(f"damping ratio {r['min_damping_ratio']:.3g} < {md:g}")
                r["status"], r["reason"] = "fail", "; ".join(why)
    for i in np.flatnonzero(~reached):
        recs[i].update(status="ik_failed", near_singular=False,
                       reason=f"inverse kinematics did not reach the target (error {recs[i]['ik_error']:.3g} m)")
    return recs


# --------------------------------------------------------------------------------------------
# The driver
# --------------------------------------------------------------------------------------------


@dataclass
class CertifyReport:
    """Outcome of `certify`: every pose's record, the worst pose, and the rounds.

    Attributes
    ----------
    name : str
    passed : bool
        Every sampled pose passes (with the final design).
    gamma : float
        The bound checked: on the sampled loop's ℓ2 gain with a control rate, on the
        continuous-time H∞ norm without.
    records : list of dict
        One per pose, with ``status`` ``pass`` | ``fail`` | ``singular`` | ``ik_failed``
        (fields: see `certify_chunk`).
    worst : dict or None
        The linearised pose with the largest checked norm / γ (unstable first; with a
        control rate ties are broken by the spectral radius).
    worst_sampled : dict or None
        With a control rate, the linearised pose with the largest spectral radius of the
        sampled loop; None without.
    rounds : list of dict
        One per design certified: its gains, γ, failures and the poses added after it.
    design : dict
        The final design's result document.
    control_rate : float or None
        Rate of the digital controller, Hz (the spec's ``synthesis.control_rate``); None
        for a continuous-time controller, which is all the certificate then covers.
    """

    name: str
    region: Region
    gamma: float
    records: list[dict]
    rounds: list[dict]
    design: dict
    seed: int
    grid: bool
    n_requested: int
    timing: dict = field(default_factory=dict)
    files: dict = field(default_factory=dict)
    lost: list = field(default_factory=list)
    stopped_reason: str = ""
    control_rate: float | None = None

    @property
    def sample_time(self) -> float | None:
        """``1 / control_rate``, s, or None."""
        return None if self.control_rate is None else 1.0 / self.control_rate

    @property
    def time_base(self) -> str:
        """What the certificate covers, in words (also a line of `summary`)."""
        if self.control_rate is None:
            return ("continuous-time controller only: the result's spec has no synthesis.control_rate, so "
                    "nothing is certified for a controller sampled at a fixed rate (set synthesis.control_rate, Hz)")
        return (f"controller sampled at {self.control_rate:g} Hz (zero-order hold, h = {self.sample_time:.6g} s): "
                f"spectral radius < 1 and sampled ℓ2 gain ≤ γ required at every pose; the continuous-time "
                f"H∞ norm is information only")

    @property
    def counts(self) -> dict[str, int]:
        c = {s: 0 for s in ("pass", "fail", "singular", "ik_failed")}
        for r in self.records:
            c[r["status"]] = c.get(r["status"], 0) + 1
        c["near_singular"] = sum(bool(r.get("near_singular")) for r in self.records)
        return c

    @property
    def passed(self) -> bool:
        return bool(self.records) and not self.lost and all(r["status"] == "pass" for r in self.records)

    @property
    def worst(self) -> dict | None:
        lin = [r for r in self.records if r["status"] in ("pass", "fail")]
        if not lin:
            return None
        return max(lin, key=_severity)

    @property
    def worst_sampled(self) -> dict | None:
        if self.control_rate is None:
            return None
        lin = [r for r in self.records if r["status"] in ("pass", "fail") and r.get("spectral_radius") is not None]
        return max(lin, key=lambda r: r["spectral_radius"]) if lin else None

    @property
    def failing(self) -> list[dict]:
        """Records that do not pass, worst first (singular and unreached poses last)."""
        order = {"fail": 0, "singular": 1, "ik_failed": 2}
        bad = [r for r in self.records if r["status"] != "pass"]
        return sorted(bad, key=lambda r: (order[r["status"]], tuple(-v for v in _severity(r))))

    def to_dict(self, max_listed: int = 20) -> dict:
        d = self.design
        return {
            "name": self.name, "passed": self.passed, "region": self.region.to_dict(),
            "n_requested": self.n_requested, "n_poses": len(self.records), "seed": self.seed, "grid": self.grid,
            "gamma": self.gamma, "gains": {"k": (d.get("gains") or {}).get("k"), "b": (d.get("gains") or {}).get("b")},
            "control_rate": self.control_rate, "sample_time": self.sample_time, "time_base": self.time_base,
            "labels": d.get("labels"), "counts": self.counts, "worst": self.worst,
            "worst_spectral_radius": self.worst_sampled,
            "failing": self.failing[:max_listed],
            "near_singular": [r for r in self.records if r.get("near_singular")][:max_listed],
            "rounds": self.rounds, "stopped_reason": self.stopped_reason,
            "lost_chunks": [f"{x.key}: {x.reason}" for x in self.lost],
            "timing": self.timing, "files": self.files,
        }

    def summary(self) -> str:
        c = self.counts
        w = self.worst
        lines = [f"{self.name}: {len(self.records)} poses of region {self.region.text!r}: "
                 f"{c['pass']} pass, {c['fail']} fail, {c['singular']} singular, {c['ik_failed']} unreached, "
                 f"{c['near_singular']} near-singular — {'CERTIFIED' if self.passed else 'NOT certified'}"]
        lines.append(f"certificate for a {self.time_base}")
        if w is not None and self.control_rate is None:
            lines.append(f"worst pose {w['index']}: q = {np.round(w['q'], 4).tolist()}, H∞ norm "
                         f"{_num(w['hinf_norm'], 6)} vs γ = {self.gamma:.6g} (ratio {_num(w['ratio'])}), "
                         f"min ζ = {_num(w['min_damping_ratio'])}, cond J_c = {_num(w['cond_Jc'])}")
        elif w is not None:
            rate = f"{self.control_rate:g} Hz"
            lines.append(f"worst pose {w['index']}: q = {np.round(w['q'], 4).tolist()}, sampled ℓ2 gain "
                         f"{_num(w.get('discrete_norm'), 6)} vs γ = {self.gamma:.6g} at {rate} "
                         f"(ratio {_num(w['ratio'])}), spectral radius {_num(w.get('spectral_radius'), 6)}, "
                         f"continuous-time H∞ norm {_num(w['hinf_norm'], 6)} (information), "
                         f"min ζ = {_num(w['min_damping_ratio'])}, cond J_c = {_num(w['cond_Jc'])}")
            ws = self.worst_sampled
            if ws is not None:
                rho = ws["spectral_radius"]
                lines.append(f"largest spectral radius at {rate}: {rho:.6g} at pose {ws['index']}, "
                             f"q = {np.round(ws['q'], 4).tolist()} — "
                             + ("stable at this rate" if rho < 1.0 else "UNSTABLE at this rate (must be < 1)"))
        if len(self.rounds) > 1:
            lines.append(f"{len(self.rounds)} designs certified (cutting planes); "
                         f"{sum(len(r['added']) for r in self.rounds)} poses added")
        if self.stopped_reason:
            lines.append(self.stopped_reason)
        return "\n".join(lines)


def _severity(r: dict) -> tuple[float, float]:
    """How badly a record misses: (checked norm / γ, spectral radius); None (infinite) first."""
    ratio = r.get("ratio")
    rho = r.get("spectral_radius")
    return (math.inf if ratio is None else float(ratio), -math.inf if rho is None else float(rho))


def _gains(doc: dict, N: int) -> tuple[list[float], list[float]]:
    from impedance_synth.methods.build import expand

    gains = doc.get("gains") or {}
    if gains.get("k") is None or gains.get("b") is None:
        raise SpecError("result: gains.k and gains.b are needed to certify a design (a diagonal design)")
    return expand("gains.k", gains["k"], N).tolist(), expand("gains.b", gains["b"], N).tolist()


def _num(x, digits: int = 3) -> str:
    """A record's number for reading; None (an infinite or undefined value in the files) is ∞."""
    return "∞" if x is None or (isinstance(x, float) and math.isinf(x)) else f"{x:.{digits}g}"


def _bound(g) -> float:
    if isinstance(g, bool) or not isinstance(g, (int, float)) or not (math.isfinite(g) and g > 0):
        raise SpecError(f"gamma: the bound to check against must be a positive number, got {g!r}")
    return float(g)


def _read(result) -> tuple[dict, str]:
    from impedance_synth.core.jsonio import read_json

    if isinstance(result, dict):
        return result, str(result.get("name") or "design")
    doc = read_json(result)
    return doc, str(doc.get("name") or Path(result).stem)


def _resolve(method: str, spec: dict, base: str | None, sample_time: float | None = None) -> dict:
    """Solve a spec again through its method (the registry's ``solve``).

    With a sample time (the spec's ``synthesis.control_rate``) the H∞ method solves the
    sampled-data LMI 2 (`impedance_synth.methods.hinf.method` calls ``synthesize(...,
    sample_time=1 / control_rate)``) and verifies it at that rate; the document must say
    so (its ``control_rate``), otherwise `SolverFailedError` (a continuous-time re-design
    would be certified against the wrong loop).
    """
    from impedance_synth.methods.registry import method_module
    from impedance_synth.workflows.sweep import _call_solve

    doc = _call_solve(method_module(method), spec, base).to_dict()
    if sample_time is not None:
        rate = doc.get("control_rate")
        if rate is None or not math.isclose(1.0 / float(rate), sample_time, rel_tol=1e-12):
            got = "a continuous-time controller" if rate is None else f"{float(rate):g} Hz"
            raise SolverFailedError(
                f"control_rate: the re-solved design is for {got}, not for the spec's {1.0 / sample_time:g} Hz "
                f"(the {method!r} method must solve the sampled-data LMI)")
    return doc


def certify(
    result: str | Path | dict,
    region: str | Path | dict | None = None,
    n: int = 1000,
    *,
    out_dir: str | Path = "results",
    seed: int = 0,
    grid: bool = False,
    gamma: float | None = None,
    near_singular: float = NEAR_SINGULAR_CONDITION,
    min_damping_ratio: float | None = None,
    chunk: int = DEFAULT_CHUNK,
    resynthesize: bool = False,
    max_rounds: int = 5,
    add_per_round: int = 3,
    client=None,
    scheduler: str | None = None,
    workers: int | None = None,
    processes: bool = True,
    progress: bool = True,
    plot: bool = True,
    on_chunk: Callable[[dict], None] | None = None,
) -> CertifyReport:
    """Certify a design over a region of the workspace (see the module notes).

    Parameters
    ----------
    result : path or dict
        A result document (``impedance-synth solve``) with ``spec``, ``gains.k``,
        ``gains.b`` and ``gamma``.
    region : str, path, dict or None
        See `parse_region`; None means the joint limits.
    n : int
        Number of poses (a grid may hold a few more).
    out_dir : path
        Folder of the record, table, report and designs.
    seed : int
        Seed of the random poses and of the inverse kinematics' restarts.
    grid : bool
        A regular grid instead of random poses.
    gamma : float, optional
        Bound to check against (default: the result's ``gamma``): the sampled loop's ℓ2
        gain when the spec has ``synthesis.control_rate``, the continuous-time H∞ norm
        F_d → y otherwise.
    near_singular : float
        Condition number of J_c from which a pose is listed as near-singular.
    min_damping_ratio : float, optional
        Fail poses with a closed-loop pole less damped than this.
    chunk : int
        Poses per task (and per line of the record).
    resynthesize : bool
        Cutting-plane loop: add the worst failing poses to the spec and solve again (with a
        control rate, as a sampled-data design: ``sample_time = 1 / control_rate``).
    max_rounds : int
        Most designs certified in the loop (the first included).
    add_per_round : int
        Most poses added per round.
    client, scheduler, workers, processes
        As for `impedance_synth.workflows.sweep.run_sweep`.
    on_chunk : callable, optional
        Called with each new line of the record right after it is written; an exception
        there stops the run like a kill.

    Returns
    -------
    CertifyReport
        With ``control_rate`` set (Hz) when the result's spec has
        ``synthesis.control_rate``: every pose then also passes only if the sampled loop
        (zero-order hold at h = 1 / control_rate, s) has spectral radius < 1 and ℓ2 gain
        ≤ γ.  Without a rate the report says that it covers a continuous-time controller
        only (`CertifyReport.time_base`).

    Raises
    ------
    SpecError
        A bad result, region or option (nothing is written).
    """
    from impedance_synth.core.jsonio import write_json
    from impedance_synth.methods.build import build_problem
    from impedance_synth.methods.schema import parse_spec

    t0 = time.perf_counter()
    doc, name = _read(result)
    for f in ("spec", "gains"):
        if f not in doc:
            raise SpecError(f"result: missing field {f!r} (certify needs spec, gains and gamma)")
    method = str(doc.get("method", "hinf"))
    if method != "hinf":
        raise SpecError(f"result: certify checks H∞ spring–damper designs (method 'hinf'); this result is "
                        f"method {method!r}")
    spec_model = parse_spec(doc["spec"], source="result spec")
    base = doc.get("spec_dir")
    problem = build_problem(spec_model, Path(base) if base else None)
    N = problem.h_c.dim
    g = _bound(gamma if gamma is not None else doc.get("gamma"))
    if chunk < 1:
        raise SpecError(f"chunk: must be a positive number of poses, got {chunk}")
    if max_rounds < 1 or add_per_round < 1:
        raise SpecError("max_rounds and add_per_round must be positive")
    if not (near_singular > 1):
        raise SpecError(f"near_singular: a condition number above 1 is expected, got {near_singular!r}")
    if not re.fullmatch(r"[A-Za-z0-9_.\-]+", name):
        raise SpecError(f"name: {name!r} cannot name files")
    _gains(doc, N)
    q_ref = np.asarray(spec_model.poses[0], dtype=float)
    frames = [c.frame for c in spec_model.operation_space if c.type == "frame_position"]
    reg = parse_region(region, problem.robot, q_ref, default_frame=frames[0] if frames else None)
    points = sample_region(reg, n, seed=seed, grid=grid)
    out_dir = Path(out_dir)
    options = {"near_singular": float(near_singular), "min_damping_ratio": min_damping_ratio, "kind": reg.kind,
               "frame": reg.frame, "q_ref": q_ref.tolist(), "seed": int(seed)}
    rate = spec_model.synthesis.control_rate
    h = None
    if rate is not None:
        rate = float(rate)
        if not (math.isfinite(rate) and rate > 0):
            raise SpecError(f"synthesis.control_rate: must be a positive number of Hz, got {rate!r}")
        h = 1.0 / rate
        options["sample_time"] = h  # only with a rate, so that records of continuous-time runs keep their keys

    rounds: list[dict] = []
    lost: list = []
    stopped = ""
    t_check = 0.0
    with RecordLog(out_dir / f"{name}.certify.jsonl") as log:
        with LazyClient(client, scheduler, workers, processes=processes) as c:
            design = doc
            spec_dict = dict(doc["spec"])
            for r in range(1, max_rounds + 1):
                k, b = _gains(design, N)
                if r > 1 and gamma is None:  # a re-solved design is checked against its own bound
                    g = _bound(design.get("gamma"))
                t1 = time.perf_counter()
                records, lost = _certify_design(c, log, design, k, b, g, points, options, chunk, progress,
                                                f"certify {name}" + (f" round {r}" if resynthesize else ""),
                                                on_chunk)
                t_check += time.perf_counter() - t1
                bad = [x for x in records if x["status"] == "fail"]
                info = {"round": r, "k": k, "b": b, "gamma": g,
                        "n_fail": len(bad), "n_singular": sum(x["status"] == "singular" for x in records),
                        "n_ik_failed": sum(x["status"] == "ik_failed" for x in records),
                        "n_poses_in_spec": len(design["spec"]["poses"]), "added": [],
                        "design_verified": (design.get("verification") or {}).get("passed"),
                        "design_file": None if r == 1 else f"{name}.round{r}.json"}
                rounds.append(info)
                if lost or not resynthesize or not bad:
                    if resynthesize and not bad and any(x["status"] != "pass" for x in records):
                        stopped = ("the remaining failures are singular or unreachable poses, "
                                   "which no operation-space design can certify")
                    break
                if r == max_rounds:
                    stopped = f"stopped after {max_rounds} designs with {len(bad)} failing poses"
                    break
                bad.sort(key=_severity, reverse=True)
                have = {tuple(np.round(q, 12)) for q in spec_dict["poses"]}
                add = [x for x in bad if tuple(np.round(x["q"], 12)) not in have][:add_per_round]
                if not add:
                    stopped = "the failing poses are already in the spec; the loop cannot improve"
                    break
                spec_dict = dict(spec_dict)
                spec_dict["poses"] = [list(p) for p in spec_dict["poses"]] + [x["q"] for x in add]
                if spec_dict.get("pose_labels") is not None:
                    spec_dict["pose_labels"] = list(spec_dict["pose_labels"]) + [
                        f"cut{r}.{j + 1}" for j in range(len(add))]
                info["added"] = [x["q"] for x in add]
                path = out_dir / f"{name}.round{r + 1}.json"
                new = _reuse_round(path, spec_dict, h)
                if new is None:
                    try:
                        new = _resolve(method, spec_dict, base, h)
                    except (InfeasibleError, SolverFailedError, SingularPoseError) as e:
                        stopped = f"re-synthesis with {len(spec_dict['poses'])} poses failed: {e}"
                        info["added"] = []
                        break  # the report keeps the design that the records belong to
                    write_json(path, new)
                design = new
    rep = CertifyReport(name=name, region=reg, gamma=g, records=records, rounds=rounds, design=design, seed=seed,
                        grid=grid, n_requested=int(n), lost=lost, stopped_reason=stopped, control_rate=rate)
    rep.timing = {"total_s": time.perf_counter() - t0, "check_s": t_check,
                  "per_pose_ms": 1e3 * t_check / max(1, len(records) * len(rounds))}
    files = {"record": str(out_dir / f"{name}.certify.jsonl")}
    if records:
        files["table"] = str(_write_csv(out_dir / f"{name}.certify.csv", records, reg, sampled=h is not None))
        if plot and len(reg.varying) == 2 and reg.kind == "joints":
            files["map"] = str(plot_region_map(rep, path=out_dir / f"{name}.certify.png"))
    files["report"] = str(out_dir / f"{name}.certify.json")
    if len(rounds) > 1:
        files["design"] = str(out_dir / rounds[-1]["design_file"]) if rounds[-1]["design_file"] else None
    rep.files = files
    write_json(out_dir / f"{name}.certify.json", rep.to_dict())
    return rep


def _reuse_round(path: Path, spec_dict: dict, sample_time: float | None = None) -> dict | None:
    """The design of a round written by an earlier run, if it was solved for the same spec
    (and, with a sample time, for that controller rate)."""
    from impedance_synth.core.jsonio import read_json

    if not path.is_file():
        return None
    try:
        doc = read_json(path)
    except SpecError:
        return None
    from impedance_synth.methods.schema import parse_spec

    try:
        same = parse_spec(spec_dict).model_dump(mode="json") == doc.get("spec")
    except SpecError:
        return None
    if same and sample_time is not None:
        rate = doc.get("control_rate")
        same = rate is not None and math.isclose(1.0 / float(rate), sample_time, rel_tol=1e-12)
    return doc if same else None


def _certify_design(client, log: RecordLog, design: dict, k, b, gamma, points, options, chunk, progress, label,
                    on_chunk) -> tuple[list[dict], list]:
    design_key = stable_key({"spec": design["spec"], "spec_dir": design.get("spec_dir"), "k": k, "b": b,
                             "gamma": gamma})
    chunks = list(iter_chunks(range(points.shape[0]), chunk))
    jobs, keys = [], []
    for idx in chunks:
        pts = points[idx[0]: idx[-1] + 1]
        key = stable_key({"design": design_key, "points": pts, "options": options, "start": idx[0]})
        keys.append(key)
        if key in log.records:
            continue
        task = {"spec": design["spec"], "spec_dir": design.get("spec_dir"), "k": k, "b": b, "gamma": gamma,
                "points": pts, "start": idx[0], **options}
        jobs.append((key, (task,)))

    def store(key: str, recs: list[dict]) -> None:
        line = {"key": key, "design": design_key, "start": recs[0]["index"] - 1 if recs else 0, "poses": recs}
        log.append(line)
        if on_chunk is not None:
            on_chunk(line)

    summary = run_tasks(client.get(), certify_chunk, jobs, store, progress=progress and label,
                        description="certify") if jobs else None
    records = []
    for key in keys:
        line = log.records.get(key)
        if line is not None:
            records.extend(line["poses"])
    return records, (summary.lost if summary else [])


def _write_csv(path: Path, records: list[dict], region: Region, sampled: bool = False) -> Path:
    """One row per pose; with ``sampled`` also ``spectral_radius``, ``discrete_norm``, ``sampled_stable``."""
    from impedance_synth.workflows.sweep import write_table

    rows = []
    for r in records:
        row = {"index": r["index"], "status": r["status"]}
        q = r.get("q") or []
        for i, v in enumerate(q):
            row[f"q{i + 1}"] = v
        if region.kind == "ee":
            for a, v in zip("xyz", r.get("target") or []):
                row[f"target_{a}"] = v
            row["ik_error"] = r.get("ik_error")
        for f in ("hinf_norm", "ratio", "stable", "passive", "min_damping_ratio", "max_real_pole", "cond_Jc",
                  "near_singular"):
            row[f] = r.get(f)
        if sampled:
            for f in ("spectral_radius", "discrete_norm", "sampled_stable"):
                row[f] = r.get(f)
        row["reason"] = r.get("reason")
        rows.append(row)
    return write_table(path, rows)


def plot_region_map(report: CertifyReport, *, x: int | None = None, y: int | None = None, ax=None, path=None):
    """Map of a joint-space region: checked norm / γ at every pose, failures marked.

    The checked norm is the sampled ℓ2 gain with a control rate (a pose unstable at the
    rate has none and is marked as failing), the continuous-time H∞ norm without.

    Parameters
    ----------
    report : CertifyReport
    x, y : int, optional
        Joint indices (0-based) of the axes; default: the two varying joints.
    ax : matplotlib Axes, optional
    path : path, optional
        Write a PNG there (atomically) and return its path; otherwise return the Axes.
    """
    from matplotlib.colors import TwoSlopeNorm
    from matplotlib.figure import Figure

    var = report.region.varying
    x = var[0] if x is None else x
    y = var[1] if y is None else y
    fig = None
    if ax is None:
        fig = Figure(figsize=(6.4, 5.4), layout="constrained")
        ax = fig.subplots()
    recs = [r for r in report.records if r.get("q") is not None]
    qx = np.array([r["q"][x] for r in recs])
    qy = np.array([r["q"][y] for r in recs])
    ratio = np.array([np.nan if r.get("ratio") is None else r["ratio"] for r in recs], dtype=float)
    status = np.array([r["status"] for r in recs])
    finite = np.isfinite(ratio) & (ratio > 0)
    if np.any(finite):
        lr = np.log10(ratio[finite])
        span = max(float(np.max(np.abs(lr))), 1e-3)
        sc = ax.scatter(qx[finite], qy[finite], c=lr, s=14, cmap="RdYlGn_r",
                        norm=TwoSlopeNorm(vcenter=0.0, vmin=-span, vmax=span))
        what = "H∞ norm" if report.control_rate is None else f"sampled ℓ2 gain at {report.control_rate:g} Hz"
        ax.figure.colorbar(sc, ax=ax, label=f"log₁₀({what} / γ)   (> 0 fails)")
    for st, mk, col, lab in (("fail", "x", "red", "fails"), ("singular", "s", "black", "singular J_c")):
        m = status == st
        if np.any(m):
            ax.scatter(qx[m], qy[m], marker=mk, c=col, s=18, label=lab)
    design_poses = np.asarray(report.design["spec"]["poses"], dtype=float)
    ax.scatter(design_poses[:, x], design_poses[:, y], marker="*", s=120, c="white", edgecolors="k",
               label="design poses")
    ax.set_xlabel(f"q{x + 1} (rad)")
    ax.set_ylabel(f"q{y + 1} (rad)")
    c = report.counts
    ax.set_title(f"{report.name}: {c['pass']}/{len(report.records)} poses pass (γ = {report.gamma:g})")
    ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(0.0, -0.12), ncols=3, frameon=False)
    if path is None:
        return ax
    import os
    import tempfile

    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".png", dir=path.parent)
    os.close(fd)
    try:
        (fig or ax.figure).savefig(tmp, dpi=110)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path

