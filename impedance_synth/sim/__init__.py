"""Disturbance-response simulation in MuJoCo, and time-domain checks of the designs.

* `build_model` — a MuJoCo model of a `Robot` (same kinematics, masses, inertias).
* Controllers — Larby & Forni (2)–(3), Coleman et al. (2) and (8) in joint or task coordinates,
  Saldarriaga et al. (18)–(19).
* Disturbances — step and pulse forces, wrenches or task-space forces F_d.
* `simulate` — runs them and returns a `SimResult` with the energy-balance and L2-gain checks.

The names below are loaded on first use, so that ``import impedance_synth.sim``
(and the command line, which registers ``simulate`` and ``compare``) does not
load MuJoCo or Pinocchio until a simulation is asked for.
"""

from __future__ import annotations

import importlib
import sys
import types

_WHERE = {
    "build_model": "model", "mjcf_from_robot": "model", "SimModel": "model",
    "Controller": "controllers", "OpSpaceImpedance": "controllers", "JointPD": "controllers",
    "JointPotential": "controllers", "JointImpedanceTracking": "controllers",
    "JointTrajectory": "controllers", "TaskPotential": "controllers", "circle_reference": "controllers",
    "TaskKinematics": "controllers", "AppliedDisturbance": "applied",
    "Disturbance": "disturbances", "TaskForce": "disturbances", "FrameWrench": "disturbances",
    "Pulse": "disturbances", "larby_fig4": "disturbances", "larby_fig6": "disturbances",
    "simulate": "simulate", "SimResult": "simulate", "Performance": "simulate", "segment_metrics": "simulate",
    "run_file": "spec", "run_design": "spec", "load_design": "spec", "parse_simulation": "spec",
}

__all__ = sorted(_WHERE)


def __getattr__(name: str):
    if name in _WHERE:
        value = getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)
        if name != "simulate":
            globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_WHERE))


class _Package(types.ModuleType):
    """Keeps ``impedance_synth.sim.simulate`` the function although a submodule has that name.

    Loading the submodule ``simulate`` binds the package attribute of the same name to the
    module; this property answers the function instead (the module stays importable as
    ``from impedance_synth.sim.simulate import ...``).
    """

    @property
    def simulate(self):
        from .simulate import simulate

        return simulate

    @simulate.setter
    def simulate(self, value):  # the import system's binding of the submodule
        pass


sys.modules[__name__].__class__ = _Package
