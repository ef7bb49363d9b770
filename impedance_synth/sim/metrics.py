"""What is measured on a run: the performance output y (`Performance`), signal norms, and the
step-response figures of every coordinate (`segment_metrics`: peak, overshoot, settling time).

A run that nothing excites measures nothing: its overshoot and settling time are None and the
checks say `NO_EXCITATION`, never numbers computed on round-off.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from impedance_synth.core.validate import as_vector
from impedance_synth.core.errors import SpecError
from impedance_synth.opspace.linearize import weight_matrix
from impedance_synth.opspace.maps import TaskMap
from impedance_synth.sim.kinematics import TaskKinematics

__all__ = ["Performance", "segment_metrics", "coordinate_metrics", "cumulative_trapezoid", "l2_norm",
           "l2_norm_held", "self_motion_metrics", "SETTLING_BAND", "MIN_MOVE", "MOVE_ATOL", "NO_EXCITATION"]

#: Settling band, fraction of the change of a coordinate within a segment.
SETTLING_BAND = 0.02
#: Segments where a coordinate moves less than this fraction of its peak deviation are not
#: used for its overshoot and settling time.
MIN_MOVE = 0.1
#: Absolute floor of a move that counts for overshoot and settling time, m or rad: a nanometre
#: or a nanoradian, some 10⁶ times the round-off of coordinates of order 1 (a run at rest
#: deviates by ~1e-17) and 10⁷ below the default deflection of 1 cm.  A coordinate whose peak
#: deviation stays below it has no overshoot or settling time (None: not measured).
MOVE_ATOL = 1e-9
#: What the checks and metrics that need an excitation say when there is none.
NO_EXCITATION = "not measured: no excitation"


@dataclass
class Performance:
    """The performance output of Larby & Forni (5), (7b): y = [W1 (z_d − z_d*); W2 ż_d].

    Parameters
    ----------
    h_d : TaskMap
        z_d = h_d(q), m coordinates.
    W1, W2 : array_like, shape (m, m) or (m,)
        Weights (a vector is a diagonal).
    q_star : array_like, shape (n,)
        The pose q* of the linearisation; z_d* = h_d(q*).
    gamma : float, optional
        The L2-gain bound the design certifies.
    """

    h_d: TaskMap
    W1: np.ndarray
    W2: np.ndarray
    q_star: np.ndarray
    gamma: float | None = None

    def __post_init__(self):
        m = self.h_d.dim
        self.W1 = weight_matrix("W1", self.W1, m)
        self.W2 = weight_matrix("W2", self.W2, m)
        self.q_star = as_vector("q_star", self.q_star, self.h_d.robot.n)
        if self.gamma is not None and not (math.isfinite(self.gamma) and self.gamma > 0):
            raise SpecError(f"gamma must be a positive number, got {self.gamma!r}")


    def output(self, Q: np.ndarray, QD: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(z_d, z_d*, y) along a trajectory: shapes (T, m), (m,) and (T, 2m), y = [W1 (z_d − z_d*); W2 ż_d]."""
        z_d, zd_dot = TaskKinematics(self.h_d).evaluate_motion(Q, QD)
        z_ref = self.h_d.value(self.q_star)
        return z_d, z_ref, np.hstack([(z_d - z_ref) @ self.W1.T, zd_dot @ self.W2.T])


# --------------------------------------------------------------------------------------------
# Signal norms
# --------------------------------------------------------------------------------------------


def cumulative_trapezoid(t: np.ndarray, f: np.ndarray) -> np.ndarray:
    """∫₀ᵗ f dτ at every sample (trapezoidal rule), shape (T,)."""
    out = np.zeros_like(t)
    if t.size > 1:
        out[1:] = np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(t))
    return out


def l2_norm(t: np.ndarray, y: np.ndarray) -> float:
    """‖y‖₂ over the run (trapezoidal rule), y of shape (T, p)."""
    if t.size < 2:
        return 0.0
    s = np.sum(y * y, axis=1)
    return math.sqrt(float(np.sum(0.5 * (s[1:] + s[:-1]) * np.diff(t))))


def l2_norm_held(t: np.ndarray, F: np.ndarray) -> float:
    """‖F‖₂ of a signal held constant over [t_k, t_k+1) (exact), F of shape (T, m)."""
    if t.size < 2:
        return 0.0
    return math.sqrt(float(np.sum(np.sum(F[:-1] ** 2, axis=1) * np.diff(t))))


# --------------------------------------------------------------------------------------------
# Step-response figures
# --------------------------------------------------------------------------------------------


def segment_metrics(t: np.ndarray, dev: np.ndarray, events, band: float = SETTLING_BAND) -> dict:
    """Peak deviation, overshoot and settling time of each coordinate of ``dev``.

    The run is cut into segments at the disturbance switching times (and t = 0).
    Within a segment a coordinate moves from its value at the start to its value
    at the end; its overshoot is the largest excursion beyond the end value, in
    the direction of the move, relative to the size of the move; its settling
    time is the time from the segment start until it stays within ``band`` ×
    the move of the end value.  A coordinate still outside the band in the last
    tenth of a segment has not settled (settling time None).  Segments in which a
    coordinate moves by less than `MIN_MOVE` × its peak deviation, or by less
    than `MOVE_ATOL` (1e-9 m or rad), are not counted for it (e.g. the small
    coupled motion of y while a force acts along x); a coordinate with no such
    segment has overshoot 0 and settling time 0 if its peak deviation reaches
    `MOVE_ATOL`, and None (not measured: it did not move, e.g. round-off of a
    run at rest) if it does not.

    Parameters
    ----------
    t : ndarray, shape (T,)
    dev : ndarray, shape (T, N)
        z − z_ref per coordinate.
    events : sequence of float
        Switching times, s.

    Returns
    -------
    dict
        ``peak`` (N,), ``overshoot`` (N,) fraction or None, ``settling_time`` (N,) s or None.
    """
    T, N = dev.shape
    cuts = [0] + [int(np.searchsorted(t, e - 1e-12)) for e in events if t[0] < e < t[-1]] + [T]
    cuts = sorted(set(cuts))
    peak = np.max(np.abs(dev), axis=0) if T else np.zeros(N)
    over = np.zeros(N)
    settle: list[float | None] = [0.0] * N
    for a, b in zip(cuts[:-1], cuts[1:]):
        if b - a < 2:
            continue
        seg = dev[a:b]
        ts = t[a:b]
        for i in range(N):
            delta = seg[-1, i] - seg[0, i]
            if abs(delta) < max(MIN_MOVE * peak[i], MOVE_ATOL):
                continue
            s = math.copysign(1.0, delta)
            over[i] = max(over[i], max(0.0, float(np.max(s * (seg[:, i] - seg[-1, i])))) / abs(delta))
            outside = np.nonzero(np.abs(seg[:, i] - seg[-1, i]) > band * abs(delta))[0]
            if outside.size == 0:
                ts_i = 0.0
            else:
                last = int(outside[-1])
                ts_i = None if last >= int(0.9 * (b - a)) else float(ts[min(last + 1, b - a - 1)] - ts[0])
            if settle[i] is not None:
                settle[i] = None if ts_i is None else max(settle[i], ts_i)
    still = peak < MOVE_ATOL
    return {"peak": peak.tolist(), "overshoot": [None if still[i] else float(over[i]) for i in range(N)],
            "settling_time": [None if still[i] else settle[i] for i in range(N)]}


def coordinate_metrics(res, *, excited: bool) -> dict:
    """Step-response figures, RMS and final deviation of the coordinates of a run, and its peak torque.

    The coordinates are z_d if the run has a performance output, else z_c, else q.  Overshoot and
    settling time are None against a moving reference (``tracking``) and for a run that nothing
    excites.

    Parameters
    ----------
    res : SimResult
    excited : bool

    Returns
    -------
    dict
        ``coordinates`` (``which``, ``labels``, ``tracking`` and the `segment_metrics`, ``rms``,
        ``final_deviation``) and ``peak_torque`` (``per_joint``, ``max``).
    """
    T = res.t.size
    which = "z_d" if res.z_d is not None else ("z_c" if res.z_c is not None else "q")
    dev, labels = res.deviation(which)
    sm = segment_metrics(res.t, dev, res.events)
    tracking = which == "z_c" and res.z_c_ref is not None and np.ndim(res.z_c_ref) == 2
    if tracking or not excited:  # step-response measures: not defined against a moving reference or without
        sm["overshoot"] = [None] * dev.shape[1]  # a step (a run at rest would measure its round-off)
        sm["settling_time"] = [None] * dev.shape[1]
    return {
        "coordinates": {"which": which, "labels": labels, "tracking": tracking, **sm,
                        "rms": np.sqrt(np.mean(dev**2, axis=0)).tolist() if T else [],
                        "final_deviation": dev[-1].tolist() if T else []},
        "peak_torque": {"per_joint": np.max(np.abs(res.tau), axis=0).tolist() if T else [],
                        "max": float(np.max(np.abs(res.tau))) if T else 0.0},
    }


def self_motion_metrics(res, controller) -> dict | None:
    """The self-motion of a redundant arm along a run: the joint deviation and its null-space part.

    With the joint reference q_d(t) of the controller (`Controller.joint_reference`) and the
    Jacobian J(q) of its task (`Controller.task_jacobian`, m < n rows), at every sample

        δq = q − q_d(t),   drift = ‖(I − J⁺J) δq‖₂  (rad),

    the Euclidean norm of the part of the joint deviation in the null space of J(q) (J⁺ the
    Moore–Penrose inverse, so I − J⁺J is the orthogonal projector; a metric, not a control law,
    hence not weighted by M).  It is the motion the task does not see: on a redundant arm
    whose joint impedance JᵀK_C J has no null-space term it drifts, and a null-space stiffness
    holds it.

    Parameters
    ----------
    res : SimResult
    controller : Controller

    Returns
    -------
    dict or None
        ``definition``; ``max_nullspace_drift`` and ``final_nullspace_drift`` (rad);
        ``max_joint_deviation`` (max over the run and the joints of |q_i − q_d,i|, rad) and
        ``joint_deviation_peak`` (per joint, rad); None without a joint reference, a task
        Jacobian, or a null space (m ≥ n).
    """
    if res.t.size == 0:
        return None
    Q = np.asarray(res.q, dtype=float)
    q_ref = controller.joint_reference(res.t)
    J0 = controller.task_jacobian(Q[0])
    if q_ref is None or J0 is None or J0.shape[0] >= J0.shape[1]:
        return None
    dev = Q - np.asarray(q_ref, dtype=float)
    n = Q.shape[1]
    drift = np.empty(Q.shape[0])
    for k, (q, d) in enumerate(zip(Q, dev)):
        J = np.asarray(controller.task_jacobian(q), dtype=float)
        drift[k] = float(np.linalg.norm(d - np.linalg.pinv(J) @ (J @ d)))
    peak = np.max(np.abs(dev), axis=0)
    return {"definition": "‖(I − J⁺J)(q − q_d)‖₂, rad: the joint deviation's part in the null space of the "
                          "task Jacobian J(q)",
            "max_nullspace_drift": float(np.max(drift)), "final_nullspace_drift": float(drift[-1]),
            "max_joint_deviation": float(np.max(peak)), "joint_deviation_peak": peak.tolist(),
            "null_space_dim": int(n - np.linalg.matrix_rank(J0))}
