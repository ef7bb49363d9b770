"""``method: damping``: damping for prescribed damping ratios (Coleman, Franzese & Borja).

A spec reads::

    name: coleman_panda_C1
    method: damping
    robot: panda                  # or an explicit inertia  M: [[...], ...]  (kg·m²)
    q_star: [1/4, 1/4, 1/4, 1/4, 1/4, 1/4, 1/4]    # rad; expressions allowed
    K: [80, 40, 80, 40, 80, 80, 20]  # N·m/rad: a diagonal, or a full matrix
    #   or  potential: {terms: [...]}  (see below)
    #   or  sigma_K: [...]            (approach: inertia_shaped)
    xi: 1                         # one ratio for every mode, or one per mode
    approach: proposed            # proposed | naive | inertia_shaped
    space: joint                  # joint (default) | task

In task space (Coleman et al. Remark 2) the design coordinates are task
coordinates x = h(q) instead of the joints: Proposition 1 is applied with the
operational-space inertia Λ(q*) = (J M(q*)⁻¹ Jᵀ)⁻¹ = J⁻ᵀ M J⁻¹ (square J) in place
of M, and K (or the potential, or sigma_K) and ξ are those of the m task
coordinates.  The controller is τ = g(q) - J(q)ᵀ(∂V_d/∂x + D J(q) q̇), i.e. the
joint stiffness and damping Jᵀ K J and Jᵀ D J at q*::

    space: task
    robot: planar_2link
    q_star: [0.3, 1.2]
    task:                         # operation-space components, as in method: hinf
      - {type: frame_position, frame: ee, axes: [x, y]}
    K: [[400, 50], [50, 900]]     # N/m, in the task coordinates
    xi: [0.4, 1.7]

With an explicit inertia ``M`` give the task Jacobian ``J`` (m×n) at q* instead
of ``task``.  A redundant task (m < n) leaves n - m joint directions without
stiffness or damping: the joint-space closed loop has the m designed modes and
n - m zero modes, unless the spec gives the self-motion its own impedance::

    nullspace:
      stiffness: 20               # K_n, N·m/rad (a number × I, a diagonal or n×n)
      xi: 0.8                     # the null-space modes' damping ratio; or  damping: D_n (N·m·s/rad)

The joint matrices gain NᵀK_n N and NᵀD_n N, N = I − J̄J with the dynamically
consistent J̄ = M⁻¹Jᵀ(JM⁻¹Jᵀ)⁻¹ (posture q*), which at q* decouples the self-motion
q = Z s (Z the null space of J) from the task: (ZᵀMZ) s̈ + (ZᵀD_nZ) ṡ + (ZᵀK_nZ) s = 0.
With ``xi``, D_n is Proposition 1 applied to that equation, so ξ means for the null-space
modes what it means for the task modes: each one's damping ratio.  The result then has
``nullspace`` (``projector``, ``K_n``, ``D_n``, ``xi`` or None, ``K_N`` = NᵀK_n N,
``C_N`` = NᵀD_n N, and the null-space ``modes``); ``task.K_q`` and ``task.D_q`` include
K_N and C_N, and no mode is zero.  The simulated law adds
τ_n = −N(q)ᵀ(K_n N(q)(q − q*) + D_n N(q) q̇) (`impedance_synth.sim.controllers.TaskPotential`).

``potential`` is a sum of terms, each in q̃ = q - q*:

* ``{type: quadratic, K: ...}``: ½ q̃ᵀKq̃ (eq. 7);
* ``{type: log_cosh, alpha: [...], beta: 10}``: Σ α_i ln cosh(β q̃_i);
* ``{type: power, joint: 2, coefficient: 1/4, exponent: 4}``: c q̃_j^p.

Joints are numbered from 1, as in the papers, or named (``panda_joint2``); in
task space the ``joint`` of a power term is a task coordinate, numbered from 1
or named by its label (``ee.x``).  Modes are numbered by decreasing natural
frequency (the order of the singular values in eq. 10); a list ``xi`` gives ξ_i
to mode i in that order.  Every number may be an expression (``sqrt(2)/2``,
``80/4``, ``pi/4``).

The result holds D, the modes the design predicts and the modes of the
linearised closed loop.  With a robot the closed loop is linearised
independently of the design: central differences of the forward dynamics
(Pinocchio's ABA) under τ = g(q) - ∂V_d/∂q - D q̇ at (q*, 0), eq. (2).  It also
holds the other design for comparison (the naive D = 2ξ√K, eq. 19, beside the
proposed one, or the proposed one beside the naive one).

Result JSON: the keys ``method`` ("damping"), ``M``, ``K`` (the Hessian of V_d
at q* actually used), ``D`` (lists of lists, SI units), ``xi``, ``modes`` and
``poses`` (``[{"q": q*}]`` in rad; empty with an explicit M and no q*) are a
contract.  ``modes`` lists the closed-loop modes in the design's order,
each with ``zeta``, ``omega_n`` (rad/s), ``kind``, ``eigenvalues`` ([re, im]
pairs, 1/s), ``stable``, and the design's ``predicted_zeta``,
``predicted_omega_n`` and ``xi``.  Also: ``W``, ``sigma_mk``, ``sigma_D``,
``phi`` (eqs 9–12), ``comparison``, ``linearisation`` (the method and A),
``verification`` (``passed``, ``claims``), the validated ``spec`` and
``spec_dir``.  ``space`` is joint or task; in task space ``M``, ``K``, ``D``
are Λ(q*), K_x and D_x, and ``task`` holds the coordinate ``labels``,
``x_star``, ``J``, the joint inertia ``M_q`` and the joint matrices ``K_q`` =
JᵀKJ, ``D_q`` = JᵀDJ the torque law applies, and ``n_zero_modes``.

`verify` recomputes the whole document from its stored spec and compares every
field (but `PROVENANCE`), and re-checks the stored matrices and modes without the
design code (`independent_checks`): see its notes.

The modules: `schema` (the spec), `model` (M(q*) or Λ(q*), V_d, the design of the
approach, the finite-difference linearisation), `result` (`DampingResult`), `method`
(`solve`, `solve_file`, `verify`), `checks` (`independent_checks`), `tolerances`
and `report` (`print_result`).
"""

from impedance_synth.methods.common import PROVENANCE, matrix_of
from impedance_synth.methods.damping.checks import independent_checks
from impedance_synth.methods.damping.method import solve, solve_file, verify
from impedance_synth.methods.damping.model import build_system, potential_of
from impedance_synth.methods.damping.report import print_result
from impedance_synth.methods.damping.result import DampingResult
from impedance_synth.methods.damping.schema import DampingSpec, load_spec, parse_spec
from impedance_synth.methods.damping.tolerances import LINEARISATION_RTOL, MODES_TOL, ZETA_TOL

__all__ = ["DampingSpec", "DampingResult", "parse_spec", "load_spec", "build_system", "potential_of",
           "independent_checks", "PROVENANCE", "solve", "solve_file", "verify", "print_result", "matrix_of",
           "ZETA_TOL", "LINEARISATION_RTOL", "MODES_TOL"]
