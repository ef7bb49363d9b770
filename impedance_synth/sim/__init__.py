"""Disturbance-response simulation in MuJoCo, and time-domain checks of the designs.

* `build_model` — a MuJoCo model of a `Robot` (same kinematics, masses, inertias).
* `controllers` — Larby & Forni (2)–(3), Coleman et al. (2) and (8) in joint or task coordinates,
  Saldarriaga et al. (18)–(19), and the joint references they track; `kinematics` — the fast
  task kinematics they and the analysis of a run evaluate with.
* Disturbances — step and pulse forces, wrenches or task-space forces F_d.
* `simulate` (`runner`) — runs them and returns a `SimResult` (`result`) with the metrics of
  `metrics` and the energy-balance and L2-gain checks of `checks`.
* `flexible` — the flexible-joint arm of Donaire et al. (its own integrator, no MuJoCo).

The names below are loaded on first use, so that ``import impedance_synth.sim`` does not load
MuJoCo or Pinocchio until a simulation is asked for.  Running a *result file* under a scenario
file is a workflow: `impedance_synth.workflows.scenario`.
"""

from __future__ import annotations

import importlib

_WHERE = {
    "build_model": "model", "mjcf_from_robot": "model", "SimModel": "model",
    "Controller": "controllers", "OpSpaceImpedance": "controllers", "JointPD": "controllers",
    "JointPotential": "controllers", "JointImpedanceTracking": "controllers",
    "JointTrajectory": "controllers", "TaskPotential": "controllers", "circle_reference": "controllers",
    "TaskKinematics": "kinematics", "AppliedDisturbance": "applied",
    "Disturbance": "disturbances", "TaskForce": "disturbances", "FrameWrench": "disturbances",
    "Pulse": "disturbances", "larby_fig4": "disturbances", "larby_fig6": "disturbances",
    "simulate": "runner", "SimResult": "result", "Performance": "metrics", "segment_metrics": "metrics",
}

__all__ = sorted(_WHERE)


def __getattr__(name: str):
    if name in _WHERE:
        value = getattr(importlib.import_module(f"{__name__}.{_WHERE[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_WHERE))
