"""Shared by the tests of damping designs: a hand-written first-order form, and a task-space spec."""

from __future__ import annotations

import numpy as np

#: A task-space damping design (Coleman et al. Remark 2) on the 2-link arm: end-effector x-y at
#: q* = (0.3, 1.2) rad, a full stiffness and one underdamped and one overdamped mode.
TASK_2LINK = {"name": "two_link_task", "method": "damping", "robot": "planar_2link", "q_star": [0.3, 1.2],
              "space": "task", "task": [{"type": "frame_position", "frame": "ee", "axes": ["x", "y"]}],
              "K": [[400, 50], [50, 900]], "xi": [0.4, 1.7]}


def first_order(M, K, D) -> np.ndarray:
    """A = [[0, I], [−M⁻¹K, −M⁻¹D]] of M ẍ + D ẋ + K x = 0, shape (2n, 2n)."""
    n = np.shape(M)[0]
    return np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, D)]])
