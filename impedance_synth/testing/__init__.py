"""Assertions for users' own test suites: "my gains stay passive and under γ".

::

    from impedance_synth.testing import assert_l2_gain

    def test_my_gains():
        assert_l2_gain("problems/larby_two_link_gamma0p1.yaml", k=(367.52, 1267.59), b=(82.57, 20.3),
                       gamma=0.1)

Each ``assert_*`` re-checks from the definitions (the independent checks of
`impedance_synth.analysis`), raises `AssertionError` with a message that names the pose (label and
joint values), the claim (its stable id and statement) and the number against the bound, and
returns its report on success.  ``spec`` is a YAML file, a mapping of its fields or a loaded
problem (``isx.load(...)``); gains are diagonals or full matrices; ``poses=`` adds joint poses,
``at=`` replaces the spec's, ``tol=`` loosens the bound.

* `assert_l2_gain`, `assert_passive` — operation-space gains on an H∞ spec (Larby & Forni),
  with ``control_rate=`` (Hz) for the zero-order-hold loop and ``delay_samples=`` for its
  computational delay;
* `assert_damping_ratio` — stiffness and damping on a damping spec (Coleman et al.);
* `assert_positive_real` — a flexible-joint admittance (Donaire et al.), or any square system;
* `assert_certified` — a stored result of any method still verifies;
* `poses_of` — a spec's poses as pytest parameters;
* `region_poses` — poses drawn from a workspace region (the language of ``certify``), to pass
  as ``poses=`` or ``at=``.

The pytest plugin `impedance_synth.testing.plugin` (registered as ``impedance_synth``) adds the
fixtures ``impedance_problem`` and ``impedance_result``, which load a spec or a result once per
test run.
"""

from __future__ import annotations

from impedance_synth.testing.certified import assert_certified
from impedance_synth.testing.damping import DampingCheck, assert_damping_ratio
from impedance_synth.testing.feedback import FeedbackCheck, feedback_matrix
from impedance_synth.testing.flexible import AdmittanceCheck, assert_positive_real
from impedance_synth.testing.hinf import assert_l2_gain, assert_passive
from impedance_synth.testing.params import poses_of
from impedance_synth.testing.region import region_poses
from impedance_synth.testing.specs import Pose

__all__ = [
    "assert_l2_gain",
    "assert_passive",
    "assert_damping_ratio",
    "assert_positive_real",
    "assert_certified",
    "poses_of",
    "region_poses",
    "Pose",
    "FeedbackCheck",
    "DampingCheck",
    "AdmittanceCheck",
    "feedback_matrix",
]
