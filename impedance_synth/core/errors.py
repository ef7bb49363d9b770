"""Exception family of impedance_synth, built on the built-in exceptions.

Every error names the field, matrix or pose it is about and what was expected,
so that a user can fix the input without reading the code.
"""

from __future__ import annotations

__all__ = [
    "ImpedanceSynthError",
    "SpecError",
    "DimensionError",
    "SingularPoseError",
    "InfeasibleError",
    "SolverFailedError",
    "UnknownFrameError",
    "InputError",
    "InputTypeError",
    "SimulationError",
]


class ImpedanceSynthError(Exception):
    """Base class of every error raised on purpose by impedance_synth."""


class SpecError(ImpedanceSynthError, ValueError):
    """A task specification (YAML or dict) is malformed; the message names the field."""


class InputError(ImpedanceSynthError, ValueError):
    """A value given to a function is invalid (not finite, not definite, out of range); the message names it."""


class InputTypeError(ImpedanceSynthError, TypeError):
    """An argument has the wrong type; the message names it and the type expected."""


class SimulationError(ImpedanceSynthError, RuntimeError):
    """A simulation or a fixed-point iteration inside it stopped without a usable answer."""


class DimensionError(ImpedanceSynthError, ValueError):
    """A matrix or vector has the wrong shape; the message names it and both shapes."""


class UnknownFrameError(ImpedanceSynthError, KeyError):
    """A frame or joint name does not exist in the robot model."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class SingularPoseError(ImpedanceSynthError, ValueError):
    """The operation-space Jacobian J_c is singular or non-square at a pose.

    Attributes
    ----------
    pose_index : int or None
        Index of the pose in the spec (0-based), if known.
    q : ndarray or None
        The pose, rad (or m for prismatic joints).
    condition_number : float
        2-norm condition number of J_c at that pose (inf when not square).
    """

    def __init__(self, message: str, *, pose_index=None, q=None, condition_number=float("inf")):
        super().__init__(message)
        self.pose_index = pose_index
        self.q = q
        self.condition_number = condition_number


class InfeasibleError(ImpedanceSynthError, RuntimeError):
    """The LMI problem has no solution (solver status infeasible or not solved)."""

    def __init__(self, message: str, *, status: str = "infeasible", solver: str | None = None,
                 diagnosis: dict | None = None):
        super().__init__(message)
        self.status = status
        self.solver = solver
        #: What binds, when known: ``best_gamma``, ``worst_poses``, ``active_limits``, ``limits_alone``.
        self.diagnosis = diagnosis


class SolverFailedError(ImpedanceSynthError, RuntimeError):
    """The solver stopped without a usable answer (numerical trouble, not a certificate)."""
