"""Larby & Forni §V: our gains beside the paper's tables, and the paper's qualitative findings.

The paper only tests feasibility for a fixed γ, so its gains are one feasible point
among many; what must carry over are its findings (§V-A, §V-B):

* vertical stiffness above horizontal for W1 = diag(1, 10) (2-link);
* larger gains for smaller γ (both arms);
* every design passive (k, b > 0) with true H∞ norm below γ at every pose.

The paper's own gains are run through the same independent verification.  The
paper's third 2-link remark (more damping along x, explained by a larger inertia
along x) is not a property of the LMI: with the stated 1 m / 3 kg links the
operation-space inertia at q_b* is diag(3, 6) kg (checked below by hand), i.e.
larger along y, and our designs damp y more.
"""

import numpy as np
import pytest

from impedance_synth.analysis.certificates import verify_gains
from impedance_synth.methods.build import build_problem
from impedance_synth.methods.hinf import solve_file
from impedance_synth.methods.schema import load_spec
from paths import PROBLEMS
from two_link_reference import PAPER_GAINS

# Larby & Forni §V-A (table after Fig. 3; in two_link_reference) and §V-B (table after Fig. 5): (k, b) per γ.

PAPER_IIWA = {
    10.0: ([316.01, 50.4, 179.89, 1.55, 2.24, 22.38, 0.32], [522.8, 32.5, 264.57, 104.17, 0.35, 11.48, 0.04]),
    1.0: ([1746.61, 326.15, 1118.97, 1.2, 18.15, 135.98, 7.4], [1034.74, 76.36, 596.19, 77.54, 1.42, 26.6, 0.64]),
}
FILES = {
    ("two_link", 10.0): PROBLEMS / "larby_two_link_gamma10.yaml",
    ("two_link", 0.1): PROBLEMS / "larby_two_link_gamma0p1.yaml",
    ("iiwa", 10.0): PROBLEMS / "larby_iiwa14_gamma10.yaml",
    ("iiwa", 1.0): PROBLEMS / "larby_iiwa14_gamma1.yaml",
}


@pytest.fixture(scope="module")
def results():
    return {key: solve_file(path) for key, path in FILES.items()}


def test_every_paper_problem_is_certified(results):
    for key, r in results.items():
        assert r.passed, key
        assert r.status == "optimal"
        assert min(r.k) > 0 and min(r.b) > 0
        assert r.worst_hinf_norm <= r.gamma
        assert r.gamma <= key[1]


def test_two_link_vertical_stiffer_than_horizontal(results):
    for g in (10.0, 0.1):
        k = results[("two_link", g)].k
        assert k[1] > k[0], (g, k)
        # the paper's own tables show the same ordering
        assert PAPER_GAINS[g][0][1] > PAPER_GAINS[g][0][0]


@pytest.mark.parametrize("arm, big, small", [("two_link", 10.0, 0.1), ("iiwa", 10.0, 1.0)])
def test_smaller_gamma_gives_larger_gains(results, arm, big, small):
    loose, tight = results[(arm, big)], results[(arm, small)]
    assert np.all(np.array(tight.k) > np.array(loose.k))
    assert np.all(np.array(tight.b) > np.array(loose.b))


@pytest.mark.parametrize("arm, gamma", list(FILES))
def test_paper_gains_verified_on_our_models(arm, gamma):
    spec, base = load_spec(FILES[(arm, gamma)])
    problem = build_problem(spec, base)
    k, b = (PAPER_GAINS if arm == "two_link" else PAPER_IIWA)[gamma]
    report = verify_gains(problem.plants, k, b, gamma)
    assert report.passed, report.summary()
    # DESIGN note: LMI 2 is conservative, the true norm sits well below γ
    assert report.worst_norm < 0.6 * gamma


def test_two_link_operation_space_inertia_at_qb_by_hand():
    """Λ(q_b*) for point masses: x moves only the tip mass (3 kg), y moves both (6 kg)."""
    spec, base = load_spec(FILES[("two_link", 10.0)])
    plant = build_problem(spec, base).plants[1]
    np.testing.assert_allclose(plant.Lambda, np.diag([3.0, 6.0]), atol=1e-12)


def test_iiwa_reference_matches_paper(results):
    """r = h_c(q*) = (0.68, 0, 0.54, 0.7, 0, -0.5, 0) as printed (two digits)."""
    z = results[("iiwa", 10.0)].poses[0].z_c
    np.testing.assert_allclose(z, [0.68, 0, 0.54, 0.7, 0, -0.5, 0], atol=0.005)
