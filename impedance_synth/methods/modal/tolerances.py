"""The named tolerances of the ``method: modal`` checks (the solve's own and `verify`'s)."""

from __future__ import annotations

__all__ = ["EIG_RTOL", "ROUND_TRIP_RTOL", "MODE_TOL", "STUDY_RTOL"]

#: Tolerance of the independent eigenvalue check, relative to max(1, max |λ|).
EIG_RTOL = 1e-6
#: Tolerance of the mapping round trip, relative to the largest entry.
ROUND_TRIP_RTOL = 1e-9
#: Stored ζ (absolute) and ω_n (relative) vs those of the recomputed eigenvalues, mode by mode.
MODE_TOL = 1e-7
#: Roots of the stored study modes vs the eigenvalues of A at each value, relative to max(1, max |λ|).
STUDY_RTOL = 1e-5
