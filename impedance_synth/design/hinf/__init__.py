"""H∞ synthesis of stiffness and damping by LMIs (Larby & Forni, §IV-B to §IV-D).

For a set of linearisations ``P_i`` (eq. (7), :class:`~impedance_synth.opspace.plant.LinearPlant`)
the state feedback ``F_c = -K x`` with ``K = L Q⁻¹`` guarantees an L2 gain below γ from the
disturbance ``F_d`` to the weighted output ``y`` at every pose if

    Q ≻ 0,   M̄(P_i, γ, Q, L) ≺ 0   for every i                         (LMI 1, eq. (8))

and, with ``Q11, Q12, Q22, L1, L2`` diagonal, ``Q12 ≺ 0`` and ``L1, L2 ≻ 0`` (LMI 2), the gain
is ``K = [diag(k) diag(b)]`` with ``k, b > 0`` (Lemma 1): a spring–damper controller that keeps
the robot passive (Theorem 1).

γ enters (8) linearly, so the smallest γ is one semidefinite programme, not a bisection.

Everything here is pure math: numpy in, dataclasses out; the SDP's data are built with numpy and
handed to the solvers (CVXOPT and SDPA directly, the others through cvxpy).
The modules, bottom to top:

* `limits` — `GainLimits` and the limits a design sits on;
* `lmi` — M̄ (8) and its sampled-data counterpart, described once and assembled by numpy
  (`lmi_matrix`, stacked over poses by `lmi_stack`) and cvxpy; `lmi_gamma`; the round-off-robust
  certification test;
* `working_set` — constraint generation over the poses (working set, batched check, binding poses);
* `conic` — affine matrix functions of the LMI variables (dense, and sparse for the delayed loop's
  storage), from which the SDPs take their data;
* `sdp` — the conic programme (variables, structure, limits, one M̄ per pose, built once per
  pose), its scaling and the solvers' interfaces;
* `certificate` — `HinfDesign` and the design a certificate (Q, L, γ) states;
* `solve` — the solve paths: one SDP, min γ, the compliance bisection;
* `delay` — a controller with computational delay: the certificate of the delayed loop, the
  dilated LMI 2 and the scaled LMI 2 family;
* `diagnose` — what binds when a γ is infeasible;
* `synthesis` — `synthesize`, the entry point.
"""

from impedance_synth.design.hinf.certificate import HinfDesign, certificate_design
from impedance_synth.design.hinf.limits import GainLimits
from impedance_synth.design.hinf.lmi import DEFAULT_MARGIN, lmi_gamma, lmi_matrix
from impedance_synth.design.hinf.sdp import DEFAULT_SOLVER, SOLVERS
from impedance_synth.design.hinf.solve import COMPLIANT_RTOL
from impedance_synth.design.hinf.synthesis import synthesize

__all__ = [
    "COMPLIANT_RTOL",
    "DEFAULT_MARGIN",
    "DEFAULT_SOLVER",
    "SOLVERS",
    "GainLimits",
    "HinfDesign",
    "certificate_design",
    "lmi_gamma",
    "lmi_matrix",
    "synthesize",
]
