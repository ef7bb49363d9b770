"""Disturbances: forces, wrenches or task-space forces F_d that switch on and off.

A disturbance is a piecewise-constant signal F_d(t) ∈ R^m — a sum of `Pulse`s,
each a constant vector between a start and an end time (an end of ``inf`` is a
step) — and a way to apply it to the arm:

* `TaskForce` — F_d in the coordinates of a task map z_d = h_d(q), entering the
  dynamics as J_d(q)ᵀF_d (Larby & Forni eq. (4)).  Each component of h_d acts
  where it lives: a `FramePosition` component is a world-frame force at its
  frame's origin along its axes, a `FrameHeight` component a force against
  gravity, a `JointCoordinates` component a torque at its joints.
* `FrameWrench` — a force (3,) or a wrench [force; torque] (6,), world axes,
  at a frame's origin.

The simulation applies a disturbance through MuJoCo's own kinematics, not
through the controller's Pinocchio model: a force or torque at a frame stays
constant in world axes between switching times while the arm moves under it
(`impedance_synth.sim.applied`); a switching time falls on the first physics
step at or after it.

`larby_fig4` and `larby_fig6` are the disturbances of Larby & Forni, Figs 4 and 6.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._validate import as_vector
from ..exceptions import SpecError
from ..opspace.maps import AXES, FrameHeight, FramePosition, JointCoordinates, Stack, TaskMap

__all__ = ["Pulse", "Disturbance", "TaskForce", "FrameWrench", "larby_fig4", "larby_fig6"]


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

    def describe(self) -> dict:
        return {
            "type": type(self).__name__,
            "labels": self.labels,
            "pulses": [{"value": p.value.tolist(), "start": p.start, "end": None if math.isinf(p.end) else p.end}
                       for p in self.pulses],
        }


class TaskForce(Disturbance):
    """F_d in the coordinates of z_d = h_d(q), applied as J_d(q)ᵀF_d (Larby & Forni (4)).

    Parameters
    ----------
    h_d : TaskMap
        `FramePosition`, `FrameHeight`, `JointCoordinates` or a `Stack` of them.
    pulses : sequence of Pulse
        Values of shape (h_d.dim,): N along world axes for frame coordinates,
        N·m for joint coordinates.
    """

    def __init__(self, h_d: TaskMap, pulses: Sequence[Pulse]):
        super().__init__(pulses, h_d.labels)
        self.h_d = h_d
        comps = h_d.components if isinstance(h_d, Stack) else [h_d]
        m = h_d.dim
        row = 0
        by_frame: dict[str, np.ndarray] = {}
        for c in comps:
            if isinstance(c, FramePosition):
                A = by_frame.setdefault(c.frame, np.zeros((3, m)))
                for i, a in enumerate(c.axes):
                    A[AXES[a], row + i] += 1.0
            elif isinstance(c, FrameHeight):
                g = np.array(h_d.robot.model.gravity.linear, dtype=float)
                A = by_frame.setdefault(c.frame, np.zeros((3, m)))
                A[:, row] += -g / np.linalg.norm(g)
            elif isinstance(c, JointCoordinates):
                for i, j in enumerate(c.joints):
                    r = np.zeros(m)
                    r[row + i] = 1.0
                    self.channels.append(_Channel("joint", h_d.robot.joint_index(j), r))
            else:
                raise SpecError(f"TaskForce: cannot apply a force along a {type(c).__name__} coordinate")
            row += c.dim
        for frame, A in by_frame.items():
            self.channels.append(_Channel("frame", frame, A))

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
