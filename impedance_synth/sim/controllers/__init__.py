"""Controllers for the simulated arm, each following one paper's equation.

Every controller maps the measured state (t, q, q̇) to joint torques τ, shape
(n,), N·m.  The simulation calls it at the control rate and holds τ constant
between calls (zero-order hold), whatever the physics step.  The controller
computes with its own model of the arm — the `Robot` on Pinocchio — never
with the simulator's, so a mismatch between the two would show in the
trajectories.

* `OpSpaceImpedance` — energy shaping and damping injection in an operation
  space with gravity compensation, Larby & Forni eqs (2)–(3); storage (1).
* `JointPD` — joint PD plus gravity compensation with a full damping matrix,
  Coleman et al. eq. (8); the damping matrix is constant or recomputed at the
  current pose at every control tick from a callable q ↦ D(q) (the online
  variant of their experiment, Fig. 8).
* `JointPotential` — the control law (2) of Coleman et al. for any desired
  potential V_d given by its gradient, e.g. the C11 potential of
  `impedance_synth.design.damping.coleman_c11_potential`.
* `TaskPotential` — the law (2) of Coleman et al. in task coordinates (Remark 2).
* `JointImpedanceTracking` — joint-based Cartesian impedance with the mapping
  of Saldarriaga et al. eqs (18)–(19), K_q = JᵀK_C J (+ K_B), C_q = JᵀC_C J,
  K_B = JᵀC_C J̇, tracking a joint reference such as `circle_reference` (§5).

Modules: `base` (the `Controller` interface and the gain readers), `opspace`, `joint`, `task`,
`tracking` (one paper's law each) and `references` (`JointTrajectory`, `circle_reference`).
The fast task kinematics they evaluate with is `impedance_synth.sim.kinematics`.

The damping designs themselves (Coleman Prop. 1, the naive 2ξ√K) are not
made here: `JointPD` takes the matrix D, or a callable returning it.
"""

from __future__ import annotations

from impedance_synth.sim.controllers.base import Controller
from impedance_synth.sim.controllers.joint import JointPD, JointPotential
from impedance_synth.sim.controllers.opspace import OpSpaceImpedance
from impedance_synth.sim.controllers.references import JointTrajectory, circle_reference
from impedance_synth.sim.controllers.task import TaskPotential
from impedance_synth.sim.controllers.tracking import JointImpedanceTracking

__all__ = [
    "Controller",
    "OpSpaceImpedance",
    "JointPD",
    "JointPotential",
    "JointImpedanceTracking",
    "JointTrajectory",
    "TaskPotential",
    "circle_reference",
]
