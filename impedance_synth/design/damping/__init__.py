"""Damping for prescribed damping ratios ξ_i (Coleman, Franzese & Borja).

Near the desired configuration q*, the closed loop (5) of the control law (2)
τ = ∂V/∂q - ∂V_d/∂q - D q̇ behaves like M* q̃'' + D q̃' + 𝒦 q̃ = 0, with
M* = M(q*) and 𝒦 the Hessian of the desired potential V_d at q* (eq. 14).
Lemma 1 diagonalises M* and 𝒦 at once:

* φ_m with M*⁻¹ = φ_mᵀ φ_m (9),
* φ_m 𝒦 φ_mᵀ = U_mk Σ_mk U_mkᵀ (10), Σ_mk = diag(σ_mk,1 ≥ … ≥ σ_mk,n) ≻ 0 (11),
* W_mk = φ_mᵀ U_mk (17), so W_mkᵀ M* W_mk = I and W_mkᵀ 𝒦 W_mk = Σ_mk,

and D = W_mk⁻ᵀ Σ_D W_mk⁻¹ (12) with σ_D,i = 2 ξ_i √σ_mk,i turns the linearised
closed loop into n decoupled second-order systems λ² + σ_D,i λ + σ_mk,i = 0
(18) with damping ratio ξ_i (13) and natural frequency ω_n,i = √σ_mk,i.

Conventions
-----------
* φ_m is the upper-triangular Cholesky factor of M*⁻¹ (M*⁻¹ = φ_mᵀ φ_m), the
  choice of the authors' published controller (the repository cited in the
  paper's footnote 4).  D does not depend on this choice (any other φ is Q φ_m
  with Q orthogonal, and W_mk is unchanged); the inertia-shaped stiffness
  K = φ_m⁻¹ Σ_K φ_m⁻ᵀ does when Σ_K is not a multiple of I.
* The modes are ordered like the singular values of (10): σ_mk,1 ≥ … ≥ σ_mk,n,
  i.e. highest natural frequency first; ξ_i belongs to the i-th mode in that order.
* Remark 2: the same construction holds in task space with the
  operational-space inertia Λ in place of M (`design_task_space_damping`); on a redundant arm, the
  null-space damping of the self-motion for the same ξ (`design_nullspace_damping`).

References
----------
T. Coleman, G. Franzese, P. Borja, "Damping Design for Robot Manipulators",
HFR 2022, Springer Proc. Adv. Robotics 26 (2023), pp. 74–89: Lemma 1,
Proposition 1, eqs. (9)–(19), Table 1, §3.1.
"""

from impedance_synth.design.damping.baselines import (inertia_shaped_design, inertia_shaped_stiffness, naive_damping,
                                                      naive_design)
from impedance_synth.design.damping.coleman import (DampingDesign, damping_ratios, design_damping, inertia_factor,
                                                    linearized_closed_loop, simultaneous_diagonalization)
from impedance_synth.design.damping.potentials import (GradientPotential, LogCoshPotential, Potential, PowerPotential,
                                                       QuadraticPotential, SumPotential, coleman_c11_potential,
                                                       complex_step_hessian, design_from_potential)
from impedance_synth.design.damping.task_space import (design_nullspace_damping, design_task_space_damping,
                                                       operational_space_inertia)

__all__ = [
    "DampingDesign",
    "inertia_factor",
    "simultaneous_diagonalization",
    "damping_ratios",
    "design_damping",
    "naive_damping",
    "naive_design",
    "inertia_shaped_stiffness",
    "inertia_shaped_design",
    "operational_space_inertia",
    "design_task_space_damping",
    "design_nullspace_damping",
    "linearized_closed_loop",
    "Potential",
    "QuadraticPotential",
    "LogCoshPotential",
    "PowerPotential",
    "SumPotential",
    "GradientPotential",
    "complex_step_hessian",
    "coleman_c11_potential",
    "design_from_potential",
]
