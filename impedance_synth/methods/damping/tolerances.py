"""The named tolerances of the ``method: damping`` checks (the design's own and `verify`'s)."""

from __future__ import annotations

__all__ = ["ZETA_TOL", "LINEARISATION_RTOL", "CLUSTER_RTOL", "FD_RANK_RTOL", "MODES_TOL",
           "TASK_EIG_RTOL", "FD_ATOL_REL", "ZETA_ATOL"]

#: Largest |ζ - ξ| accepted by the check of the proposed and inertia-shaped designs.
ZETA_TOL = 1e-6
#: Largest relative difference between the independently linearised closed loop and the model.
LINEARISATION_RTOL = 1e-5
#: Designed modes whose ω_n agree to this (relative) and whose ξ are equal are checked as one cluster.
CLUSTER_RTOL = 1e-4
#: Relative rank tolerance of the zero (null-space) modes of a redundant task in a finite-difference A.
FD_RANK_RTOL = 1e-7
#: Stored modes vs the eigenvalues of A recomputed from the stored matrices: |Δζ| and |Δω_n| / ω_n of a
#: mode, or of a cluster's invariants (Σ ζω_n / Σ ω_n and (Π ω_n)^(1/k), `checks._modes_vs_eigenvalues`).
MODES_TOL = 1e-6
#: Eigenvalues of the joint-space loop vs those of the task-space loop, relative to max |λ|.
TASK_EIG_RTOL = 1e-6
#: The linearised A is by central differences (step `model.FD_STEP`): its round-off is ε·|f| / h ≈ 1e-10
#: of its largest entry, so its entries (and ``relative_error``) get this absolute tolerance.
FD_ATOL_REL = 1e-8
#: Absolute tolerance of a stored |ζ - ξ| (``comparison.max_zeta_error``): ζ of the proposed design
#: meets ξ to round-off, and a relative tolerance of a number at round-off level means nothing.
ZETA_ATOL = 1e-9
