"""The batched verification of an H∞ design against the pose-by-pose one.

``verify_design`` and ``verify_gains`` run the passivity test of every pose at once by default
(``positive_real_checks``: stacked frequency responses, stacked poles, the storage of Theorem 1
re-checked in one batch, the grids screened by a modal evaluation with LU where it decides, blocks
of poses in worker processes); ``batched=False`` runs ``is_positive_real`` pose by pose.  Both must
give the same report: the same verdict and the same claims (names, verdicts, templates, and values
within their own tolerances, as `verify` compares them: a grid minimum that is round-off is the
modal one on the batched path and LU's on the other), on the
2-link problems of Larby & Forni §V-A and on random poses of the iiwa 14 hybrid problem (§V-B),
for designs that pass and for gains that fail.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from impedance_synth.analysis.certificates import (is_positive_real, positive_real_checks, verify_design,
                                                   verify_gains)
from impedance_synth.analysis.positive_real import kyp_residual, kyp_residual_many
from impedance_synth.analysis.realization import frequency_response_grid, frequency_response_many, max_norm2
from impedance_synth.core.documents import compare_documents
from impedance_synth.design.hinf import synthesize
from impedance_synth.methods.build import build_problem
from impedance_synth.methods.schema import parse_spec
from test_working_set import LIMITS, iiwa_doc
from two_link_reference import PAPER_GAINS, two_link_plants

N_IIWA = 120


def claims_of(report):
    return [(c.name, c.holds, c.required, c.template or c.detail) for c in report.claims]


#: How far the modal minimum of λ_min(G + Gᴴ) may lie from LU's where both are round-off, relative to
#: the peak ‖G‖₂: twice the screen's error bound SCREEN_RTOL · max ‖G‖_F (‖·‖_F ≤ 3 ‖·‖₂ at m ≤ 9).
MODAL_MIN_RTOL = 2 * 3e-8


def assert_same_minimum(a, b):
    """Two PassivityChecks' grid minima: the same number and frequency, or both round-off.

    A minimum within ±δ/2·2 of 0 (``|freq_min_eig| ≤ δ``) has no frequency (None); the batched
    path then reports the modal minimum, which differs from LU's by the modal error only."""
    assert (a.omega_at_min is None) == (b.omega_at_min is None)
    if a.omega_at_min is None:
        assert abs(a.freq_min_eig) <= a.delta and abs(b.freq_min_eig) <= b.delta
        assert abs(a.freq_min_eig - b.freq_min_eig) <= MODAL_MIN_RTOL * max(a.freq_scale, b.freq_scale)
    else:  # nan (no minimum: an unstable loop) equals nan; results from a worker are other objects
        np.testing.assert_array_equal([a.freq_min_eig, a.omega_at_min], [b.freq_min_eig, b.omega_at_min])


def assert_same(batched, per_pose):
    assert batched.passed == per_pose.passed
    assert claims_of(batched) == claims_of(per_pose)
    assert compare_documents([c.to_dict() for c in batched.claims], [c.to_dict() for c in per_pose.claims]) == []
    np.testing.assert_array_equal(batched.gains.norms if hasattr(batched, "gains") else batched.norms,
                                  per_pose.gains.norms if hasattr(per_pose, "gains") else per_pose.norms)
    pa = batched.gains.passivity if hasattr(batched, "gains") else batched.passivity
    pb = per_pose.gains.passivity if hasattr(per_pose, "gains") else per_pose.passivity
    assert [(c.passive, c.stable, c.frequency, c.kyp, c.kyp_status) for c in pa] == \
        [(c.passive, c.stable, c.frequency, c.kyp, c.kyp_status) for c in pb]
    for a, b in zip(pa, pb):
        assert_same_minimum(a, b)
    np.testing.assert_allclose([c.freq_scale for c in pa], [c.freq_scale for c in pb], rtol=1e-12, atol=0)
    np.testing.assert_allclose([c.delta for c in pa], [c.delta for c in pb], rtol=1e-12, atol=0)


def both(fn, *args, **kw):
    return fn(*args, batched=True, **kw), fn(*args, batched=False, **kw)


@pytest.fixture(scope="module")
def two_link():
    return two_link_plants()


@pytest.fixture(scope="module")
def iiwa():
    plants = build_problem(parse_spec(iiwa_doc(N_IIWA, seed=3))).plants
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        design = synthesize(plants, "minimize", limits=LIMITS)
    return plants, design


@pytest.mark.parametrize("gamma", [10.0, 0.1])
def test_two_link_designs_agree(two_link, gamma):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        design = synthesize(two_link, gamma)
    b, p = both(verify_design, two_link, design)
    assert b.passed
    assert_same(b, p)


@pytest.mark.parametrize("gamma", sorted(PAPER_GAINS))
def test_two_link_paper_gains_agree(two_link, gamma):
    k, bgain = PAPER_GAINS[gamma]
    b, p = both(verify_gains, two_link, k, bgain, gamma)
    assert_same(b, p)


def test_two_link_full_gain_of_lmi1_agrees(two_link):
    """A full K from LMI 1, and the KYP LMI run at each pose instead of the physical storage."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        design = synthesize(two_link, 0.1, structure="full")
    b, p = both(verify_design, two_link, design)
    assert_same(b, p)
    many = positive_real_checks(two_link, design.K, physical=False)
    one = [is_positive_real(P, design.K, physical=False) for P in two_link]
    assert [(c.passive, c.kyp, c.kyp_status) for c in many] == [(c.passive, c.kyp, c.kyp_status) for c in one]
    for a, b in zip(many, one):
        assert_same_minimum(a, b)
    assert "physical storage blkdiag(K1, Λ)" not in {c.kyp_status for c in many}


def test_skew_stiffness_is_not_passive_alike(two_link):
    """A non-symmetric stiffness (a circulatory force) is not passive: both paths say so alike."""
    k, bgain = PAPER_GAINS[0.1]
    K = np.hstack([np.diag(k) + np.array([[0.0, 3000.0], [-3000.0, 0.0]]), np.diag(bgain)])
    many = positive_real_checks(two_link, K)
    one = [is_positive_real(P, K) for P in two_link]
    assert [(c.passive, c.stable, c.frequency, c.kyp, c.kyp_status, c.freq_min_eig) for c in many] == \
        [(c.passive, c.stable, c.frequency, c.kyp, c.kyp_status, c.freq_min_eig) for c in one]
    assert not all(c.passive for c in many)


def test_two_link_negative_damping_fails_alike(two_link):
    k, bgain = PAPER_GAINS[10.0]
    b, p = both(verify_gains, two_link, k, (-bgain[0], bgain[1]), 10.0)
    assert not b.passed
    assert_same(b, p)
    failed = {c.id for c in b.claims if not c.holds}
    assert {"b_positive", "stable", "positive_real"} <= failed


def test_iiwa_design_agrees_at_many_poses(iiwa):
    plants, design = iiwa
    b, p = both(verify_design, plants, design)
    assert b.passed, b.summary()
    assert_same(b, p)


def test_iiwa_unstable_gains_fail_alike(iiwa):
    plants, design = iiwa
    n = plants[0].n
    k = np.diag(design.K[:, :n]).copy()
    bgain = np.diag(design.K[:, n:]).copy()
    bgain[0] = -bgain[0]
    b, p = both(verify_gains, plants[:20], k, bgain, design.gamma, kyp=False)
    assert not b.passed
    assert_same(b, p)


def test_positive_real_checks_equal_is_positive_real(iiwa):
    plants, design = iiwa
    many = positive_real_checks(plants[:10], design.K)
    for P, c in zip(plants[:10], many):
        one = is_positive_real(P, design.K)
        assert (c.passive, c.kyp_status, c.delta) == (one.passive, one.kyp_status, one.delta)
        assert_same_minimum(c, one)


def test_frequency_response_many_equals_one_by_one():
    rng = np.random.default_rng(0)
    systems, omegas = [], []
    for n, m in [(3, 2), (3, 2), (4, 1), (3, 2), (0, 2)]:
        A = rng.standard_normal((n, n)) - 3.0 * np.eye(n)
        systems.append((A, rng.standard_normal((n, m)), rng.standard_normal((m, n)), rng.standard_normal((m, m))))
        omegas.append(np.logspace(-2, 2, int(rng.integers(3, 40))))
    for chunk in (1, 7, 10_000):
        got = frequency_response_many(systems, omegas, chunk=chunk)
        for sysm, w, G in zip(systems, omegas, got):
            np.testing.assert_array_equal(G, frequency_response_grid(*sysm, w))
    # a singular jωI − A (a pole on the axis at a grid frequency) gives None for that system only
    sing = (np.array([[0.0, 2.0], [-2.0, 0.0]]), np.eye(2), np.eye(2), np.zeros((2, 2)))
    got = frequency_response_many([sing, systems[0]], [np.array([1.0, 2.0]), omegas[0]])
    assert got[0] is None
    np.testing.assert_array_equal(got[1], frequency_response_grid(*systems[0], omegas[0]))


def test_max_norm2_equals_the_full_maximum():
    rng = np.random.default_rng(1)
    for shape in [(50, 3, 3), (20, 4, 2), (1, 2, 2)]:
        G = rng.standard_normal(shape) + 1j * rng.standard_normal(shape)
        G *= np.logspace(-3, 0, shape[0])[rng.permutation(shape[0])][:, None, None]
        assert max_norm2(G) == float(np.max(np.linalg.norm(G, 2, axis=(1, 2))))


def test_kyp_residual_many_equals_one_by_one():
    rng = np.random.default_rng(2)
    A = rng.standard_normal((4, 3, 3))
    B = rng.standard_normal((4, 3, 2))
    C = rng.standard_normal((4, 2, 3))
    Dsum = np.stack([np.eye(2)] * 4)
    P = rng.standard_normal((4, 3, 3))
    e, p = kyp_residual_many(A, B, C, Dsum, P, floor=0.0)
    for i in range(4):
        assert (e[i], p[i]) == kyp_residual(A[i], B[i], C[i], Dsum[i], P[i], floor=0.0)


def test_pose_blocks_do_not_change_the_report(iiwa, monkeypatch):
    import impedance_synth.analysis.certificates as certificates

    plants, design = iiwa
    whole = verify_design(plants[:30], design)
    monkeypatch.setattr(certificates, "POSE_BLOCK", 7)
    assert_same(verify_design(plants[:30], design), whole)
