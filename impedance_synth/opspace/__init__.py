"""Task maps h(q) and the operation-space linearisation (Larby & Forni §IV-A)."""

from impedance_synth.opspace.linearize import DEFAULT_MAX_CONDITION, OpSpacePlant, linearize, linearize_poses, weight_matrix
from impedance_synth.opspace.maps import (
    AXES, MAX_ROTATION, FrameHeight, FrameOrientation, FramePosition, JointCoordinates, Stack, TaskMap, build_map,
)

__all__ = [
    "TaskMap", "FramePosition", "FrameHeight", "FrameOrientation", "JointCoordinates", "Stack", "build_map", "AXES",
    "MAX_ROTATION",
    "OpSpacePlant", "linearize", "linearize_poses", "weight_matrix", "DEFAULT_MAX_CONDITION",
]
