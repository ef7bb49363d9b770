"""``method: flexible``: force and state feedback for flexible-joint robots (Donaire et al.).

A spec reads::

    name: donaire_1dof
    method: flexible
    robot:
      link: {name: point_mass, mass: 3.0}   # or iiwa14, panda, planar_2link, {urdf: ...}
      J: 3.0                   # motor inertia: a number, a diagonal or a full matrix (kg, kg·m²)
      K: 1.0e6                 # joint stiffness (N/m, N·m/rad)
      D: 1.0                   # joint damping (N·s/m, N·m·s/rad); 0 allowed
    pose: [0, 0.5, 0, -1.2, 0, 0.8, 0]      # q* (rad), where M(q*) is taken; not for a point mass
    design:                    # either the gains of law (11) ...
      K_F: 0.9
      K_G: 4.0
    #  ... or the shaped closed loop: J_e (or J_e_over_J) and K_e (or K_e_over_K)
    outer_loop: {K_phi: 100.0, D_phi: 10.0}  # eq. (44); gravity compensation ḡ on by default
    target: {M_d: 3.0, D_d: 10.0, K_d: 100.0} # eq. (3)–(4): M_d q̈ + D_d q̇ + K_d q = τ_e
    cases: [{K_F: -0.9, K_G: 0.0}, ...]       # other designs to compare (Figs 4–7)
    analysis: {kyp: true, solver: CLARABEL}
    simulation: {t_final: 0.6, step: {joint: 2, value: 10.0}, J_e_over_J: [1.0, 0.3, 0.1]}

Target naming: D_d is the damping and K_d the stiffness (the paper's (3) swaps the names, see
`impedance_synth.analysis.admittance.desired_admittance`).  Joints are numbered from 1.  Every
number may be an expression (``1e6``, ``2*pi``); a bare ``1e6`` is a string to YAML 1.1, which is
why expressions are accepted everywhere.

The result holds the contract keys ``method``, ``K_F``, ``K_G``, ``K_H``, ``J_e``, ``K_e``,
``D_e`` (lists of lists), ``passive``, ``passivity_margin`` and ``poses`` (``[{"q": q*}]``), and the independent checks:
the round trip (13)–(15) ↔ (25)–(27), the controlled plant (7)–(12) against (16) in the
coordinates (18)–(19), the conditions of Proposition 1, and the frequency-domain and KYP
positive-realness tests of the admittance τ_e → q̇ (with the outer loop (44) when given).

The modules: `schema` (the spec), `model` (the spec made concrete, and the checks its matrices
decide), `simulation` (the time response), `pipeline` (spec → `FlexibleResult`, `result`),
`checks` (what `verify` recomputes and compares), `method` (solve, solve_file, verify,
print_result) and `report` (the tables).

`verify` holds a result to every number it stores: it recomputes the whole document from the
stored ``spec`` with `solve`'s own pipeline (the closed-form gains, the analysis, the compared
cases and, when the result has one, the time response) and compares it field by field; only the
wall-clock ``timing`` (:data:`PROVENANCE`) is left out.  Then it runs the independent checks on
the stored matrices themselves.
"""


from impedance_synth.methods.flexible.checks import (PROVENANCE, FlexibleReport, Recomputation,
                                                     compare_with_recomputation, document_tolerances, recompute)
from impedance_synth.methods.flexible.method import load_spec, parse_spec, print_result, solve, solve_file, verify
from impedance_synth.methods.flexible.model import ROUND_TRIP_RTOL, STATE_MATRIX_RTOL, build
from impedance_synth.methods.flexible.result import FlexiblePose, FlexibleResult
from impedance_synth.methods.flexible.schema import FlexibleSpec

__all__ = ["FlexiblePose", "FlexibleReport", "FlexibleResult", "FlexibleSpec", "PROVENANCE", "ROUND_TRIP_RTOL",
           "Recomputation", "STATE_MATRIX_RTOL", "build", "compare_with_recomputation", "document_tolerances",
           "load_spec", "parse_spec", "print_result", "recompute", "solve", "solve_file", "verify"]
