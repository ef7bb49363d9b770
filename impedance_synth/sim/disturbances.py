"""Disturbances: forces, wrenches or task-space forces F_d that switch on and off.

A disturbance is a piecewise-constant signal F_d(t) ∈ R^m — a sum of `Pulse`s,
each a constant vector between a start and an end time (an end of ``inf`` is a
step) — and a way to apply it to the arm:

* `TaskForce` — F_d in the coordinates of a task map z_d = h_d(q), entering the
  dynamics as J_d(q)ᵀF_d (Larby & Forni eq. (4)).  Each component of h_d acts
  where it lives: a `FramePosition` component is a world-frame force at its
  frame's origin along its axes, a `FrameHeight` component a force against
  gravity, a `FrameOrientation` component a moment (N·m) about the world x, y,
  z axes on its frame's body, a `JointCoordinates` component a torque at its
  joints.
* `FrameWrench` — a force (3,) or a wrench [force; torque] (6,), world axes,
  at a frame's origin.

The simulation applies a disturbance through MuJoCo's own kinematics, not
through the controller's Pinocchio model: a force or torque at a frame stays
constant in world axes between switching times while the arm moves under it
(`impedance_synth.sim.applied`); a switching time falls on the first physics
step at or after it.

`larby_fig4` and `larby_fig6` are the disturbances of Larby & Forni, Figs 4 and 6.

`default_pulses` is the disturbance of a run that names none (see its notes): one
step of F_d per coordinate, in turn, each the force or torque that would deflect
its coordinate by `DEFAULT_DEFLECTION` under the controller's stiffness, held
for as long as the slowest mode of the linear loop at q* needs to settle.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from impedance_synth.core.validate import as_vector
from impedance_synth.core.errors import SpecError
from impedance_synth.opspace.plant import state_matrix
from impedance_synth.opspace.maps import (AXES, FrameHeight, FrameOrientation, FramePosition, JointCoordinates,
                                         NullspaceCoordinates, Stack,
                                          TaskMap)

__all__ = ["Pulse", "Disturbance", "TaskForce", "FrameWrench", "larby_fig4", "larby_fig6",
           "static_compliance", "slowest_decay_rate", "default_pulses", "DEFAULT_DEFLECTION",
           "SETTLE_DECAY", "MAX_HOLD", "MIN_HOLD", "LEAD"]

#: Static deflection of each coordinate under its default pulse: m for ``linear`` coordinates,
#: rad for ``angular`` ones.  1 cm and 0.01 rad (0.57°) are small against the links of the arms
#: here (0.1–1 m), so the linearisation at q* still describes the response and the measured L2
#: gain can be compared with the linear one, and some 10¹³ times the round-off of a coordinate of
#: order 1, so every response is a measurement and not noise.
DEFAULT_DEFLECTION = {"linear": 0.01, "angular": 0.01}
#: Each default pulse is held for SETTLE_DECAY / σ_min and followed by as long a rest, σ_min the
#: slowest decay rate (1/s) of the linear loop at q*.  After 6 / σ_min even a critically damped
#: mode, (1 + σt) e^(−σt) = 7 e⁻⁶ = 1.7 %, is inside the 2 % settling band, so the response to one
#: coordinate's pulse has died out before the next one starts.
SETTLE_DECAY = 6.0
#: Bounds of the hold time of a default pulse, s (a loop with σ_min ≤ 0, not damped, is held MAX_HOLD).
#: 10 s keeps a default run within 20 s per coordinate; a mode slower than 0.6 1/s is then shown
#: as not settled (settling time None) rather than waited for.
MAX_HOLD = 10.0
MIN_HOLD = 0.1
#: Rest before the first default pulse, s (at most 5 % of the run).
LEAD = 0.1


@dataclass(frozen=True)
class Pulse:
    """A constant vector ``value`` acting for ``start <= t < end`` (s); ``end = inf`` is a step.

    Attributes
    ----------
    value : ndarray, shape (m,)
        N, N·m or mixed, in the coordinates of the disturbance.
    start, end : float
        Switching times, s.
    """

    value: np.ndarray
    start: float = 0.0
    end: float = math.inf

    def __post_init__(self):
        object.__setattr__(self, "value", as_vector("pulse.value", self.value))
        s, e = float(self.start), float(self.end)
        if not math.isfinite(s) or s < 0:
            raise SpecError(f"pulse start must be a finite time >= 0 s, got {self.start!r}")
        if not (e > s):
            raise SpecError(f"pulse end ({self.end!r} s) must be after its start ({self.start!r} s)")
        object.__setattr__(self, "start", s)
        object.__setattr__(self, "end", e)


@dataclass
class _Channel:
    """One place where the disturbance acts: a frame (site) or a joint."""

    kind: str  # "frame" or "joint"
    target: str | int  # frame name, or joint index into q
    force: np.ndarray  # (3, m): world force = force @ F_d   (frame) ; (m,) row (joint)
    torque: np.ndarray | None = None  # (3, m): world torque = torque @ F_d (frame)


class Disturbance:
    """A piecewise-constant F_d(t), shape (m,), and where it acts.

    Parameters
    ----------
    pulses : sequence of Pulse
        Summed; each ``value`` has m entries.
    labels : list of str
        One label per coordinate of F_d.
    """

    def __init__(self, pulses: Sequence[Pulse], labels: Sequence[str]):
        self.labels = list(labels)
        m = len(self.labels)
        self.pulses = [p if isinstance(p, Pulse) else Pulse(**p) for p in pulses]
        for i, p in enumerate(self.pulses):
            if p.value.shape != (m,):
                raise SpecError(
                    f"disturbance pulse {i + 1}: expected {m} values ({', '.join(self.labels)}), got {p.value.size}"
                )
        times = sorted({0.0} | {p.start for p in self.pulses} | {p.end for p in self.pulses if math.isfinite(p.end)})
        self.events = np.array(times)
        self._values = np.array([self._sum(t) for t in times]) if times else np.zeros((1, m))
        self.channels: list[_Channel] = []

    @property
    def dim(self) -> int:
        """m, the number of coordinates of F_d."""
        return len(self.labels)

    def _sum(self, t: float) -> np.ndarray:
        F = np.zeros(self.dim)
        for p in self.pulses:
            if p.start <= t < p.end:
                F += p.value
        return F

    def value(self, t: float) -> np.ndarray:
        """F_d(t), shape (m,)."""
        i = int(np.searchsorted(self.events, t, side="right")) - 1
        return self._values[max(i, 0)].copy()

    def schedule(self) -> tuple[np.ndarray, np.ndarray]:
        """(switching times (K,), values (K, m)): F_d(t) = values[i] for events[i] <= t < events[i+1]."""
        return self.events.copy(), self._values.copy()

    def frames(self) -> list[str]:
        """Frames at which the disturbance applies a force or torque."""
        return [c.target for c in self.channels if c.kind == "frame"]

    def wrench_matrix(self, frame: str) -> np.ndarray:
        """W, shape (6, m): the world wrench [force; torque] that F_d applies at ``frame`` is W F_d."""
        W = np.zeros((6, self.dim))
        for c in self.channels:
            if c.kind == "frame" and c.target == frame:
                W[:3] += c.force
                if c.torque is not None:
                    W[3:] += c.torque
        return W

    def wrench_at(self, F: np.ndarray, frame: str) -> np.ndarray:
        """World wrench [force; torque], shape (6,), that F_d applies at ``frame``."""
        return self.wrench_matrix(frame) @ np.asarray(F, dtype=float)

    #: How a default disturbance was chosen (`default_pulses`), None for a given one.
    default: dict | None = None

    def describe(self) -> dict:
        d = {
            "type": type(self).__name__,
            "labels": self.labels,
            "pulses": [{"value": p.value.tolist(), "start": p.start, "end": None if math.isinf(p.end) else p.end}
                       for p in self.pulses],
        }
        if self.default is not None:
            d["default"] = self.default
        return d


class TaskForce(Disturbance):
    """F_d in the coordinates of z_d = h_d(q), applied as J_d(q)ᵀF_d (Larby & Forni (4)).

    Parameters
    ----------
    h_d : TaskMap
        `FramePosition`, `FrameHeight`, `FrameOrientation`, `JointCoordinates`
        or a `Stack` of them.
    pulses : sequence of Pulse
        Values of shape (h_d.dim,): N along world axes for frame positions,
        N·m about world axes for frame orientations, N·m for joint coordinates.

    Notes
    -----
    On the coordinates e = log(R R_refᵀ) of a `FrameOrientation`, J_dᵀF_d =
    J_ωᵀ Aᵀ F_d with A = Jlog3(E)Eᵀ (see the map): the moment Aᵀ F_d, which is
    F_d itself where the frame has its reference orientation (A = I) and
    differs from it by O(|e|) elsewhere.  The moment applied is F_d, a constant
    world moment like the forces: the response at a design pose q* is the one
    the design's plant describes when R_ref is the frame's orientation at q*
    (``reference: {pose: q*}``).
    """

    def __init__(self, h_d: TaskMap, pulses: Sequence[Pulse]):
        super().__init__(pulses, h_d.labels)
        self.h_d = h_d
        comps = h_d.components if isinstance(h_d, Stack) else [h_d]
        m = h_d.dim
        row = 0
        by_frame: dict[str, np.ndarray] = {}
        moment: dict[str, np.ndarray] = {}
        for c in comps:
            if isinstance(c, FramePosition):
                A = by_frame.setdefault(c.frame, np.zeros((3, m)))
                for i, a in enumerate(c.axes):
                    A[AXES[a], row + i] += 1.0
            elif isinstance(c, FrameHeight):
                g = np.array(h_d.robot.model.gravity.linear, dtype=float)
                A = by_frame.setdefault(c.frame, np.zeros((3, m)))
                A[:, row] += -g / np.linalg.norm(g)
            elif isinstance(c, FrameOrientation):
                by_frame.setdefault(c.frame, np.zeros((3, m)))
                T = moment.setdefault(c.frame, np.zeros((3, m)))
                T[:, row:row + 3] += np.eye(3)
            elif isinstance(c, JointCoordinates):
                for i, j in enumerate(c.joints):
                    r = np.zeros(m)
                    r[row + i] = 1.0
                    self.channels.append(_Channel("joint", h_d.robot.joint_index(j), r))
            elif isinstance(c, NullspaceCoordinates):  # s = Zᵀ(q − q₀): τ = Z F_d on the joints
                for j in range(h_d.robot.n):
                    r = np.zeros(m)
                    r[row:row + c.dim] = c.Z[j]
                    self.channels.append(_Channel("joint", j, r))
            else:
                raise SpecError(f"TaskForce: cannot apply a force along a {type(c).__name__} coordinate")
            row += c.dim
        for frame, A in by_frame.items():
            self.channels.append(_Channel("frame", frame, A, moment.get(frame)))

    def describe(self):
        d = super().describe()
        d["at"] = self.h_d.describe()
        return d


class FrameWrench(Disturbance):
    """A world-frame force (3,) or wrench [force; torque] (6,) at a frame's origin.

    Parameters
    ----------
    frame : str
        Frame name of the robot.
    pulses : sequence of Pulse
        Values of shape (3,) (N) or (6,) (N, N·m), world axes.
    """

    def __init__(self, robot, frame: str, pulses: Sequence[Pulse]):
        robot.frame_id(frame)
        pulses = [p if isinstance(p, Pulse) else Pulse(**p) for p in pulses]
        sizes = {p.value.size for p in pulses}
        if not sizes <= {3, 6} or len(sizes) > 1:
            raise SpecError(f"frame wrench at {frame!r}: every value must have 3 (force) or 6 (force, torque) entries")
        m = sizes.pop() if sizes else 3
        names = ["fx", "fy", "fz", "tx", "ty", "tz"][:m]
        super().__init__(pulses, [f"{frame}.{a}" for a in names])
        self.robot, self.frame = robot, frame
        E = np.eye(m)
        self.channels.append(_Channel("frame", frame, E[:3], E[3:6] if m == 6 else None))

    def describe(self):
        d = super().describe()
        d["frame"] = self.frame
        return d


def larby_fig4(h_d: TaskMap, magnitude: float = 10.0, t_x: tuple[float, float] = (1.0, 4.0),
               t_y: tuple[float, float] = (4.0, 7.0)) -> TaskForce:
    """Larby & Forni Fig. 4: a step force along x, then one along y, at the end effector.

    The paper states the order (x first, then y) but not the magnitude or the
    times; the defaults — 10 N (the magnitude of its Fig. 6), along x on
    [1, 4) s, along y on [4, 7) s — are our choice.

    Parameters
    ----------
    h_d : TaskMap
        z_d with two coordinates, end-effector x and y (the spec's ``disturbance.at``).
    magnitude : float
        N.
    t_x, t_y : (float, float)
        (start, end) of each step, s.
    """
    if h_d.dim != 2:
        raise SpecError(f"larby_fig4 needs z_d = (x, y) of the end effector, got {h_d.labels}")
    return TaskForce(h_d, [Pulse([magnitude, 0.0], *t_x), Pulse([0.0, magnitude], *t_y)])


def larby_fig6(h_d: TaskMap, magnitude: float = 10.0, start: float = 1.0, end: float = 4.0) -> TaskForce:
    """Larby & Forni Fig. 6: F_d = (10/√3)[1, 1, 1, 0, 0, 0] on z_d = [z_ee; z_q].

    A force of ``magnitude`` newtons along (1, 1, 1)/√3 at the end effector,
    no torque on joints 5–7.  The paper shows a transient at the onset and at
    the removal of the force, so it is a pulse; its times are not stated and
    the defaults ([1, 4) s) are our choice.
    """
    if h_d.dim != 6:
        raise SpecError(f"larby_fig6 needs z_d = [end-effector position (3); joints 5-7 (3)], got {h_d.labels}")
    v = magnitude / math.sqrt(3.0)
    return TaskForce(h_d, [Pulse([v, v, v, 0.0, 0.0, 0.0], start, end)])


# --------------------------------------------------------------------------------------------
# The default disturbance
# --------------------------------------------------------------------------------------------


def _matrix(name: str, A, shape: tuple[int, int]) -> np.ndarray:
    A = np.asarray(A, dtype=float)
    if A.shape != shape:
        raise SpecError(f"Incompatible dimensions of {name}: expected {shape}, got {A.shape}")
    if not np.all(np.isfinite(A)):
        raise SpecError(f"{name} has entries that are not finite")
    return A


def static_compliance(J_c, K, J_d) -> np.ndarray:
    """Static compliance C of the coordinates z_d under a spring K on z_c, gravity compensated.

    At an equilibrium of the law τ = g(q) − J_cᵀ K (z_c − r) (+ damping), a
    small constant force F_d on z_d moves the arm by δq with K_q δq = J_dᵀ F_d,
    K_q = J_cᵀ K J_c (the term ∂J_cᵀ/∂q · F_c vanishes with F_c = 0 at rest), so
    δz_d = C F_d with C = J_d K_q⁺ J_dᵀ.  The pseudo-inverse leaves out the
    joint motions no spring holds (the self-motion of a redundant arm); every
    row of J_d must then lie in the row space of J_c, else that coordinate is
    held by no spring and its compliance is unbounded.

    Parameters
    ----------
    J_c : array_like, shape (N, n)
        Jacobian of the coordinates the springs act on at q*.
    K : array_like, shape (N, N)
        Stiffness, N/m, N·m/rad or mixed (its symmetric part is used).
    J_d : array_like, shape (m, n)
        Jacobian of the disturbance coordinates at q*.

    Returns
    -------
    ndarray, shape (m, m)
        m/N, rad/(N·m) or mixed.

    Raises
    ------
    SpecError
        A coordinate of z_d that no spring holds, or a stiffness that is not
        positive on the coordinates it holds.
    """
    J_c = np.asarray(J_c, dtype=float)
    N, n = J_c.shape
    K = _matrix("K", K, (N, N))
    J_d = np.asarray(J_d, dtype=float)
    if J_d.ndim != 2 or J_d.shape[1] != n:
        raise SpecError(f"Incompatible dimensions of J_d: expected (m, {n}), got {J_d.shape}")
    K_q = J_c.T @ (0.5 * (K + K.T)) @ J_c
    P = np.linalg.pinv(J_c) @ J_c  # projector on the row space of J_c
    free = np.linalg.norm(J_d - J_d @ P, axis=1) > 1e-8 * np.maximum(np.linalg.norm(J_d, axis=1), 1e-300)
    if np.any(free):
        raise SpecError(f"z_d coordinate(s) {np.nonzero(free)[0] + 1} are held by no spring of the controller: "
                        "their static compliance is unbounded")
    w, V = np.linalg.eigh(0.5 * (K_q + K_q.T))
    tol = 1e-10 * max(float(np.max(np.abs(w))), 1e-300)
    held = np.abs(w) > tol
    if np.any(w[held] < 0):
        raise SpecError(f"the joint stiffness J_cᵀ K J_c at q* is not positive semidefinite "
                        f"(eigenvalues down to {w.min():.4g}): no static deflection to size a disturbance by")
    Vh = V[:, held]
    return J_d @ Vh @ np.diag(1.0 / w[held]) @ Vh.T @ J_d.T


def slowest_decay_rate(M, J_c, K, B) -> float:
    """σ_min, 1/s: the slowest decay rate −Re λ of the joint-space loop linearised at q*.

    λ are the eigenvalues of [[0, I], [−M⁻¹K_q, −M⁻¹D_q]], K_q = J_cᵀ K J_c and
    D_q = J_cᵀ B J_c.  When J_c has rank r < n, the 2 (n − r) eigenvalues
    nearest zero are left out: they belong to the unsprung, undamped joint
    motions in the null space of J_c (the self-motion of a redundant arm),
    which hold no spring and which the default disturbance is not about.

    Parameters
    ----------
    M : array_like, shape (n, n)
        Joint inertia at q*, kg·m².
    J_c : array_like, shape (N, n)
    K, B : array_like, shape (N, N)
        Stiffness and damping on z_c.

    Returns
    -------
    float
        1/s; ≤ 0 for a loop that is not damped (or not stable).
    """
    J_c = np.asarray(J_c, dtype=float)
    N, n = J_c.shape
    M = _matrix("M", M, (n, n))
    K_q = J_c.T @ _matrix("K", K, (N, N)) @ J_c
    D_q = J_c.T @ _matrix("B", B, (N, N)) @ J_c
    lam = np.linalg.eigvals(state_matrix(M, K_q, D_q))
    r = np.linalg.matrix_rank(J_c)
    lam = lam[np.argsort(np.abs(lam))][2 * (n - r):]
    return float(np.min(-lam.real)) if lam.size else 0.0


def default_pulses(M, J_c, K, B, J_d, kinds: Sequence[str], labels: Sequence[str],
                   duration: float | None = None) -> tuple[list[Pulse], dict]:
    """The default disturbance: one step of F_d per coordinate of z_d, in turn.

    Coordinate i gets F_d = e_i δ_i / C_ii, the force (N) or torque (N·m) that
    would deflect it statically by δ_i = `DEFAULT_DEFLECTION` (0.01 m or
    0.01 rad) under the controller's stiffness, C = `static_compliance`.
    Sizing by the stiffness, not by a fixed 1 N, puts every coordinate of every
    design in the same small-deflection regime: 1 N moves the softest 2-link
    design here (k_x ≈ 6 N/m) by 16 cm and the iiwa's joints by micro-radians.

    The pulses follow each other without overlap: pulse i is on over
    [LEAD + 2 i T_h, LEAD + (2 i + 1) T_h) and off for the next T_h, with the
    hold time T_h = `SETTLE_DECAY` / σ_min (σ_min = `slowest_decay_rate`),
    clipped to [`MIN_HOLD`, `MAX_HOLD`], so each response settles within its
    window.  The run then lasts LEAD + 2 m T_h.  A ``duration`` given by the
    user keeps its length: a longer one adds rest at the end, a shorter one
    shrinks T_h to (duration − LEAD) / (2 m) (the responses may then overlap;
    the record says so).  A coordinate the arm cannot move (C_ii = 0, e.g. z
    of a planar arm) gets no pulse and is listed as ``unexcitable``.

    Parameters
    ----------
    M : array_like, shape (n, n)
        Joint inertia at q*, kg·m².
    J_c : array_like, shape (N, n)
        Jacobian at q* of the coordinates the springs act on.
    K, B : array_like, shape (N, N)
        Stiffness and damping on them.
    J_d : array_like, shape (m, n)
        Jacobian at q* of the disturbance coordinates.
    kinds : sequence of {"linear", "angular"}, length m
        Whether each disturbance coordinate is a length (m) or an angle (rad).
    labels : sequence of str, length m
    duration : float, optional
        Length of the run, s, if the user gave one.

    Returns
    -------
    pulses : list of Pulse
    record : dict
        The rule and its numbers: ``rule``, ``deflection`` (per coordinate, m or
        rad), ``compliance`` (C_ii), ``amplitude`` (N or N·m), ``hold_s``,
        ``slowest_decay_rate_per_s``, ``duration_s``, ``overlap`` and
        ``unexcitable``.
    """
    labels, kinds = list(labels), list(kinds)
    m = len(labels)
    if len(kinds) != m or any(k not in DEFAULT_DEFLECTION for k in kinds):
        raise SpecError(f"default disturbance: kinds must be {m} of {sorted(DEFAULT_DEFLECTION)}, got {kinds}")
    C = static_compliance(J_c, K, J_d)
    c = np.diag(C).copy()
    scale = max(float(np.max(np.abs(c))), 1e-300) if m else 1.0
    movable = c > 1e-12 * scale
    order = [i for i in range(m) if movable[i]]
    if not order:
        raise SpecError("default disturbance: the arm cannot move along any coordinate of z_d at q*")
    sigma = slowest_decay_rate(M, J_c, K, B)
    hold = MAX_HOLD if sigma <= 0 else min(max(SETTLE_DECAY / sigma, MIN_HOLD), MAX_HOLD)
    n_p = len(order)
    lead = LEAD if duration is None else min(LEAD, 0.05 * float(duration))
    need = lead + 2 * n_p * hold
    overlap = False
    if duration is not None and float(duration) < need:
        hold = (float(duration) - lead) / (2 * n_p)
        overlap = True
    delta = np.array([DEFAULT_DEFLECTION[k] for k in kinds])
    amp = np.where(movable, delta / np.where(movable, c, 1.0), 0.0)
    pulses = []
    for j, i in enumerate(order):
        v = np.zeros(m)
        v[i] = amp[i]
        start = lead + 2 * j * hold
        pulses.append(Pulse(v, start, start + hold))
    record = {
        "rule": "one step of F_d per coordinate in turn, each the force (N) or torque (N·m) of a static "
                "deflection delta under the controller's stiffness: F_i = delta_i / C_ii, "
                "C = J_d (J_c^T K J_c)^+ J_d^T at q*; held SETTLE_DECAY / sigma_min, then as long at rest",
        "labels": labels,
        "deflection": delta.tolist(),
        "deflection_units": ["m" if k == "linear" else "rad" for k in kinds],
        "compliance": c.tolist(),
        "amplitude": amp.tolist(),
        "hold_s": hold,
        "settle_decay": SETTLE_DECAY,
        "slowest_decay_rate_per_s": sigma,
        "duration_s": need if duration is None else float(duration),
        "overlap": overlap,
        "unexcitable": [labels[i] for i in range(m) if not movable[i]],
    }
    return pulses, record
