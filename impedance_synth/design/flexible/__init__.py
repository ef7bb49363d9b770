"""Force and state feedback for flexible-joint robots (Donaire et al.), pure math.

The robot is the flexible-joint model (1)–(2) of Donaire, Villani, Ficuciello, Tomassini &
Siciliano, "Force and state-feedback control for robots with non-collocated environmental and
actuator forces"::

    M(q) q̈ + C(q, q̇) q̇ − K(θ − q) − D(θ̇ − q̇) + ∇V(q) = τ_e        (link, 1)
    J θ̈ + K(θ − q) + D(θ̇ − q̇) = τ                                   (motor, 2)

and the control law (11) (linear case) or (39) (with the Coriolis term)::

    τ = K_F τ_e − K_G τ_a − K_F (C(q, q̇) q̇ + ∇V(q)) + K_H τ_u,    τ_a = K(θ − q) + D(θ̇ − q̇)  (12)

shapes the closed loop into a flexible-joint robot with motor inertia ``J_e``, joint stiffness
``K_e`` and joint damping ``D_e`` acting on the new motor coordinate φ (18) — eqs (28)–(29)::

    M q̈ + C q̇ − K_e(φ − q) − D_e(φ̇ − q̇) + ∇V(q) = τ_e
    J_e φ̈ + K_e(φ − q) + D_e(φ̇ − q̇) = τ_u

This package gives

* :func:`gains_from_shaped` — the gains (13)–(15) from a chosen ``(J_e, K_e)``, with the condition
  of Proposition 1 that ``D_e = D K⁻¹ K_e`` be symmetric and positive (semi)definite checked;
* :func:`shaped_from_gains` — the inverse map (25)–(27) from ``(K_F, K_G)`` (Remark 1);
* :func:`open_loop_ph`, :func:`closed_loop_ph` — the port-Hamiltonian forms (5)–(6) and
  (16)–(17); :func:`controlled_plant` — the plant (7)–(10) under the law (11), built from those
  equations alone; :func:`coordinate_change` — the map (18)–(19) between the two state vectors;
* :func:`closed_loop_model` and :func:`one_dof_model` — the linear closed loop with the outer
  loop (44) (``τ_u = −K_φ(φ − φ_d) − D_φ φ̇ + ḡ(φ)``), n DoF and one DoF, whose port
  ``τ_e → q̇`` the analysis module studies.

Conventions
-----------
* K is a stiffness and D a damping everywhere, as in the paper's (1)–(2), (16), (44) and (45).
  The paper's target dynamics (3) are the exception: they print ``M_d q̈ + K_d q̇ + D_d q`` and
  call K_d the stiffness.  This toolbox writes (3) as ``M_d q̈ + D_d q̇ + K_d q = τ_e`` (D_d
  damping, K_d stiffness), see :func:`impedance_synth.analysis.admittance.desired_admittance`.
* All matrices are constant, SI units: J, J_e in kg·m² (kg for a prismatic joint), K, K_e in
  N·m/rad (N/m), D, D_e in N·m·s/rad (N·s/m); the gains K_F, K_G, K_H are dimensionless
  when M and J have the same units.
* For a configuration-dependent M(q) (Proposition 2, law (39)) the gains K_F and K_G of (13),
  (14) depend on q through M(q)⁻¹; the functions here take the M at which they are evaluated
  (a constant M, or M(q*) at a pose).  ``J_e, K_e, D_e`` and ``K_H`` do not depend on M.
* The law (11) needs τ_e and τ_a: a force/torque sensor at the port and joint torque sensors.
"""

from impedance_synth.design.flexible.gains import (JOINT_UNITS, ROUND_OFF_REL, FlexibleDesign, damping_of,
                                                  gains_from_shaped, joint_units, shaped_from_gains)
from impedance_synth.design.flexible.port_hamiltonian import (LinearSystem, PortHamiltonianModel, closed_loop_coordinates,
                                                              closed_loop_model, closed_loop_ph, closed_loop_storage,
                                                              controlled_plant, coordinate_change, one_dof_model,
                                                              open_loop_ph)

__all__ = [
    "FlexibleDesign",
    "JOINT_UNITS",
    "ROUND_OFF_REL",
    "joint_units",
    "PortHamiltonianModel",
    "LinearSystem",
    "damping_of",
    "gains_from_shaped",
    "shaped_from_gains",
    "coordinate_change",
    "closed_loop_coordinates",
    "open_loop_ph",
    "closed_loop_ph",
    "controlled_plant",
    "closed_loop_model",
    "one_dof_model",
    "closed_loop_storage",
]
