"""The controller interface of the simulation, and what its controllers share.

A `Controller` maps the measured state (t, q, q̇) to joint torques τ, shape (n,), N·m, and,
where its closed loop has one, gives the storage H_d and the power of its damping injection for
the energy-balance check of the run.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from impedance_synth.core.validate import as_matrix, as_vector
from impedance_synth.core.errors import DimensionError, SpecError
from impedance_synth.opspace.maps import TaskMap
from impedance_synth.robots.robot import Robot

__all__ = ["Controller", "online_damping", "gain_matrix", "same_robot"]


class Controller(ABC):
    """A feedback law τ = u(t, q, q̇) for a `Robot`.

    Subclasses give ``torque`` and, where the closed loop has one, the storage
    function H_d (the desired energy) and the power dissipated by the damping
    injection, which the simulation uses for its energy-balance check.
    """

    robot: Robot
    name: str = "controller"

    @property
    def n(self) -> int:
        return self.robot.n

    @abstractmethod
    def torque(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Joint torques τ, shape (n,), N·m, at time t (s) and state (q, q̇)."""

    def storage(self, q, qd) -> float | None:
        """H_d(q, q̇), J, or None when the closed loop has no storage function."""
        return None

    def dissipation(self, q, qd) -> float | None:
        """Power removed by the damping injection at (q, q̇), W (≥ 0), or None."""
        return None

    def storage_series(self, Q: np.ndarray, QD: np.ndarray) -> np.ndarray | None:
        """`storage` at every sample of a trajectory, shape (T,), or None."""
        if self.storage(Q[0], QD[0]) is None:
            return None
        return np.array([self.storage(q, v) for q, v in zip(Q, QD)])

    def dissipation_series(self, Q: np.ndarray, QD: np.ndarray) -> np.ndarray | None:
        """`dissipation` at every sample of a trajectory, shape (T,), or None."""
        if self.dissipation(Q[0], QD[0]) is None:
            return None
        return np.array([self.dissipation(q, v) for q, v in zip(Q, QD)])

    def energy_series(self, Q: np.ndarray, QD: np.ndarray) -> tuple[np.ndarray | None, np.ndarray | None]:
        """(`storage_series`, `dissipation_series`) of a trajectory; subclasses may share one pass."""
        return self.storage_series(Q, QD), self.dissipation_series(Q, QD)

    def linear_feedback(self, q_star) -> tuple[TaskMap, np.ndarray] | None:
        """(h_c, K) with K = [K1 K2], shape (N, 2N): the controller linearised at q*.

        The state feedback F_c = −K [z_c − z*; ż_c] of Larby & Forni (7c) that the
        controller reduces to near q*, for the linear prediction of the response.
        None when the controller has no such form.
        """
        return None

    def task_reference(self, t: np.ndarray) -> np.ndarray | None:
        """The reference of ``h_c`` at the times t, shape (T, N), for a controller that tracks a
        moving one; None (the default) for a fixed reference."""
        return None

    def joint_reference(self, t: np.ndarray) -> np.ndarray | None:
        """The joint reference q_d at the times t, shape (T, n), rad, of a controller that has one
        (for the self-motion metric, `impedance_synth.sim.metrics.self_motion_metrics`); None by default."""
        return None

    def task_jacobian(self, q) -> np.ndarray | None:
        """The Jacobian J(q), shape (m, n), of the task whose null space is the arm's self-motion; None
        (the default) for a controller without one."""
        return None

    def gravity_torque(self, q) -> np.ndarray | float:
        """g(q) = ∂V/∂q, shape (n,), N·m, with ``gravity_compensation`` (0 without).

        Uses the controller's own Pinocchio data ``_gdata``.
        """
        if not getattr(self, "gravity_compensation", False):
            return 0.0
        return pin.computeGeneralizedGravity(self.robot.model, self._gdata, q)

    def kinetic_energy_series(self, Q: np.ndarray, QD: np.ndarray) -> np.ndarray:
        """½ q̇ᵀM(q)q̇ at every sample of a trajectory, shape (T,), J."""
        model, data = self.robot.model, self._gdata
        return np.array([pin.computeKineticEnergy(model, data, q, v) for q, v in zip(Q, QD)])

    def reset(self) -> None:
        """Forget any internal state before a new run."""

    def describe(self) -> dict:
        """Settings for the simulation summary (JSON-ready)."""
        return {"type": type(self).__name__}


def online_damping(D_of: Callable, q, size: int, name: str) -> np.ndarray:
    """D_of(q), checked to be (size, size): the damping of an online controller at pose q."""
    D = np.asarray(D_of(q), dtype=float)
    if D.shape != (size, size):
        raise DimensionError(f"Incompatible dimensions of {name}: expected ({size}, {size}), got {D.shape}")
    return D


def gain_matrix(name: str, v, N: int) -> np.ndarray:
    """A gain given as a number, a vector (a diagonal) or a matrix, as a matrix of shape (N, N)."""
    a = np.asarray(v, dtype=float)
    if a.ndim == 0:
        a = np.full(N, float(a))
    if a.ndim == 1:
        a = np.diag(as_vector(name, a, N))
    return as_matrix(name, a, (N, N))


def same_robot(h: TaskMap, robot: Robot, who: str) -> TaskMap:
    """``h``, checked to be a map of ``robot`` (``who`` names the controller and argument)."""
    if h.robot is not robot:
        raise SpecError(f"{who} must be a map of the same robot")
    return h
