"""Modal analysis of M q̈ + C q̇ + K q = τ and parameter studies of the damping (Saldarriaga et al.).

The closed loop of a joint-based impedance controller, Saldarriaga et al. eq. (2),
has the state matrix of eq. (23)::

    A = [[0, I], [-M⁻¹K, -M⁻¹C]]

Each *mode* is a pair of eigenvalues of A, with a damping ratio ζ and a natural
frequency ω_n read from the pair's second-order factor λ² + 2ζω_n λ + ω_n²:

* ``underdamped``: a complex-conjugate pair λ, λ̄ (|ζ| < 1), ω_n = |λ|, ζ = -Re λ / |λ|;
* ``overdamped``: two real roots λ_a, λ_b, ω_n = √(λ_a λ_b), ζ = -(λ_a + λ_b) / (2 ω_n) ≥ 1
  (the paper prints these as "1+" with no ω_n);
* ``zero``: a zero-potential-energy (ZP) mode of a redundant arm: a direction of
  joint motion that K and C do not see (J v = 0 for K = JᵀK_C J, C = JᵀC_C J).
  The paper sets these apart; ζ is undefined (None in JSON) and ω_n = 0.

ZP modes are removed exactly: the common null space N of K, C, Kᵀ and Cᵀ is
split off, and the remaining (non-zero-potential, NZP) dynamics are written on
the complement of N that is M-orthogonal to it, where they decouple from the
ZP coordinates (Nᵀ M q̈ = 0).  Two real roots of A have no unique pairing in
general; they are paired by following the roots from the undamped system
(C scaled by s = 0, where each mode is the pair ±√(-μ) of an eigenvalue μ of
M⁻¹K) to s = 1, matching eigenvalues step by step with a predictor and steps
short enough to resolve every encounter of two modes; a complex root always
pairs with its conjugate, and roots the path cannot tell apart (equal modes)
pair nested (`impedance_synth.design.modal.analysis`, which also states why no
pairing depends on rounding).  `follow_modes` follows many systems at once.

A parameter study sets one or more elements of C_C (or K_C) to a sweep of
values, maps them to joint space (`impedance_synth.design.mapping`) and follows
each mode across the values by matching modes between neighbouring values
(eigenvalues and mode shapes), not by sorting.

References
----------
C. Saldarriaga, J. J. Patiño, C. G. Helguero, I. Kao, "Joint-Based Robotic
Impedance Control Transformations: An Experimental Study", §4, eqs. (22)–(24),
§5.2 (the modal table), §6 and Fig. 7 (the study of element (3, 5) of C_C).
"""

from impedance_synth.design.modal.analysis import (KINDS, ModalAnalysis, Mode, follow_modes, modal_analysis,
                                                   mode_of_pair, pairs_from_labels, reduced_system)
from impedance_synth.design.modal.studies import ModalStudy, cartesian_element_study, study_modes, track_modes

__all__ = [
    "KINDS",
    "Mode",
    "ModalAnalysis",
    "ModalStudy",
    "modal_analysis",
    "mode_of_pair",
    "follow_modes",
    "pairs_from_labels",
    "reduced_system",
    "track_modes",
    "study_modes",
    "cartesian_element_study",
]
