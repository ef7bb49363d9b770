"""impedance_synth: stiffness and damping for robot impedance controllers, with guarantees.

::

    import impedance_synth as isx

    problem = isx.load("problems/larby_two_link_gamma10.yaml")   # a spec of any method
    result = problem.solve()                                     # design + independent verification
    result.verify().passed, result.write("results/")
    sim = isx.simulate(result)                                   # MuJoCo, the default disturbance

The entry points (`load`, `solve`, `verify`, `simulate`, `certify`, `sweep`, `export`, `Problem`) are those
of `impedance_synth.api`; the building blocks below them are re-exported from their layers
(robots, task maps and linearisation, the four papers' designs, the independent checks, the
errors, claims and reports).  Every name is imported on first use, so ``import impedance_synth``
loads neither the solvers (cvxpy), Pinocchio, MuJoCo, matplotlib nor Dask.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

#: Public name → the module that defines it (imported on first use).
_WHERE: dict[str, str] = {
    # entry points
    **dict.fromkeys(("Problem", "load", "solve", "verify", "simulate", "certify", "sweep", "export"), "impedance_synth.api"),
    # robots
    **dict.fromkeys(("Robot", "planar_2link", "panda", "iiwa14", "from_urdf", "example_robot_arm", "EXAMPLE_ROBOTS"),
                    "impedance_synth.robots"),
    "FlexibleJointRobot": "impedance_synth.robots.flexible",
    # task maps and the operation-space linearisation (Larby & Forni §IV-A)
    **dict.fromkeys(("linearize", "build_map", "FramePosition", "FrameOrientation", "JointCoordinates", "Stack"), "impedance_synth.opspace"),
    "LinearPlant": "impedance_synth.opspace.plant",
    # the designs
    **dict.fromkeys(("synthesize", "GainLimits"), "impedance_synth.design.hinf"),
    **dict.fromkeys(("design_damping", "naive_damping", "damping_ratios"), "impedance_synth.design.damping"),
    **dict.fromkeys(("cartesian_to_joint", "joint_to_cartesian", "robot_joint_impedance"),
                    "impedance_synth.design.mapping"),
    **dict.fromkeys(("modal_analysis", "cartesian_element_study"), "impedance_synth.design.modal"),
    # the independent checks
    **dict.fromkeys(("verify_gains", "verify_design"), "impedance_synth.analysis.certificates"),
    **dict.fromkeys(("hinf_norm", "closed_loop"), "impedance_synth.analysis.hinf_norm"),
    # errors, claims, results
    **dict.fromkeys(("ImpedanceSynthError", "SpecError", "InputError", "InputTypeError", "DimensionError",
                     "SingularPoseError", "UnknownFrameError", "InfeasibleError", "SolverFailedError",
                     "SimulationError"), "impedance_synth.core.errors"),
    **dict.fromkeys(("Claim", "Report"), "impedance_synth.core.claims"),
    "Result": "impedance_synth.methods.base",
    "SimResult": "impedance_synth.sim.result",
    "GAIN_RTOL": "impedance_synth.sim.checks",
}

__all__ = sorted(_WHERE)


def __getattr__(name: str):
    if name in _WHERE:
        value = getattr(importlib.import_module(_WHERE[name]), name)
        globals()[name] = value  # later look-ups do not come here
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_WHERE))
