"""impedance_synth.testing: the assertions users put in their own test suites.

Reference values: Larby & Forni §V-A (the γ = 0.1 and γ = 10 gains of the 2-link arm), Coleman
et al. Table 1 C1 (Panda, ξ = 1) and Donaire et al. §IV-A (one flexible joint, −1 < K_F < J/M).
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from paths import PROBLEMS
from two_link_reference import PAPER_GAINS, two_link_plants

import impedance_synth as isx
from impedance_synth.analysis.certificates import verify_gains
from impedance_synth.core.claims import Claim, Report
from impedance_synth.core.errors import DimensionError, InputError
from impedance_synth.core.jsonio import read_json, write_json
from impedance_synth.design.damping import design_damping, naive_damping
from impedance_synth.testing import (Pose, assert_certified, assert_damping_ratio, assert_l2_gain, assert_passive,
                                     assert_positive_real, poses_of)

TWO_LINK = PROBLEMS / "larby_two_link_gamma0p1.yaml"
PANDA_C1 = PROBLEMS / "coleman_panda_C1.yaml"
DONAIRE = PROBLEMS / "donaire_1dof.yaml"
K_01, B_01 = PAPER_GAINS[0.1]
K_10, B_10 = PAPER_GAINS[10.0]  # the γ = 10 gains: too soft for γ = 0.1
K_C1 = np.diag([80.0, 40, 80, 40, 80, 80, 20])  # N·m/rad, Coleman et al. §3.1


# ----------------------------------------------------------------------------------- claim ids
def test_claims_are_found_by_id_and_the_id_is_not_stored():
    report = verify_gains(two_link_plants(), K_01, B_01, 0.1)
    c = report.claim("hinf_norm")
    assert c.name == "‖F_d → y‖∞ ≤ γ at every pose" and c.holds
    assert report.claim(c.name) is c  # the readable name still works
    assert {"stable", "hinf_norm", "positive_real", "control_rate", "k_positive", "b_positive"} <= {
        x.id for x in report.claims}
    assert "id" not in c.to_dict() and Claim(**c.to_dict()).id == ""  # stored documents keep their fields
    with pytest.raises(KeyError, match=r"hinf_norm \(‖F_d"):
        Report([c]).claim("nope")


# ----------------------------------------------------------------------------------- L2 gain
def test_the_papers_gains_meet_gamma_0p1():
    report = assert_l2_gain(TWO_LINK, K_01, B_01, 0.1)
    assert report.passed and report.claim("hinf_norm").holds
    assert [p.pose.label for p in report.poses] == ["a", "b", "c"]
    assert 0.0 < report.worst_norm < 0.1
    # the same numbers as the package's own check of diagonal gains
    np.testing.assert_allclose([p.hinf_norm for p in report.poses],
                               verify_gains(two_link_plants(), K_01, B_01, 0.1).hinf_norms, rtol=1e-6)


def test_too_soft_gains_fail_naming_the_pose_and_the_norm():
    with pytest.raises(AssertionError) as e:
        assert_l2_gain(TWO_LINK, K_10, B_10, 0.1)
    msg = str(e.value)
    assert "larby_two_link_gamma0p1.yaml" in msg and "[hinf_norm]" in msg and "3 of 3" in msg
    # pose a: label and joint values (rad), the norm and the bound
    assert re.search(r"'a' \(q = \[-1, 2\.5708\]\): ‖F_d → y‖∞ = 0\.149\d* vs γ = 0\.1 \(ratio 1\.5\)", msg), msg


def test_a_full_stiffness_matrix_and_a_whole_K_are_accepted():
    K1 = np.diag(K_01) + np.array([[0.0, 20.0], [20.0, 0.0]])  # symmetric coupling, N/m
    K2 = np.diag(B_01)
    a = assert_l2_gain(TWO_LINK, K1, K2, 0.1)
    b = assert_l2_gain(TWO_LINK, np.hstack([K1, K2]), None, 0.1)
    assert a.worst_norm == pytest.approx(b.worst_norm, rel=1e-12)
    assert a.worst_norm != pytest.approx(assert_l2_gain(TWO_LINK, K_01, B_01, 0.1).worst_norm, rel=1e-6)
    with pytest.raises(DimensionError, match=r"k: expected \(2,\) or \(2, 2\), got \(3,\)"):
        assert_l2_gain(TWO_LINK, (1.0, 2.0, 3.0), B_01, 0.1)


def test_extra_poses_and_poses_instead_of_the_specs():
    home = {"home": [0.3, 1.2]}
    report = assert_l2_gain(isx.load(TWO_LINK), K_01, B_01, 0.1, poses=home)
    assert [p.pose.label for p in report.poses] == ["a", "b", "c", "home"]
    only = assert_l2_gain(TWO_LINK, K_01, B_01, 0.1, at=Pose("b", (0.0, np.pi / 2)))
    assert [p.pose.label for p in only.poses] == ["b"]
    assert only.poses[0].hinf_norm == pytest.approx(report.poses[1].hinf_norm, rel=1e-9)
    with pytest.raises(AssertionError, match=r"'poses\[1\]' \(q = \[0\.3, 1\.2\]\): ‖F_d → y‖∞ = "):
        assert_l2_gain(TWO_LINK, K_10, B_10, 0.1, at=[[0.3, 1.2]])


def test_a_mapping_spec_and_tol():
    spec = read_json(TWO_LINK)  # YAML read as a mapping
    worst = assert_l2_gain(spec, K_10, B_10, 1.0).worst_norm
    with pytest.raises(AssertionError):
        assert_l2_gain(spec, K_10, B_10, worst * (1 - 1e-3))
    assert_l2_gain(spec, K_10, B_10, worst * (1 - 1e-3), tol=2e-3)


def test_a_control_rate_adds_the_sampled_loop():
    report = assert_l2_gain(TWO_LINK, K_01, B_01, 0.1, control_rate=1000.0)
    assert report.claim("sampled_data").holds and not report.claim("hinf_norm").required
    with pytest.raises(AssertionError, match=r"\[sampled_data\] .* at 50 Hz .*'a' .*ℓ2 gain 0\.13\d* vs γ = 0\.1"):
        assert_l2_gain(TWO_LINK, K_01, B_01, 0.1, control_rate=50.0)
    with pytest.raises(AssertionError, match=r"\[sampled_stable\] .*spectral radius 1\.0\d* \(must be < 1\)"):
        assert_l2_gain(TWO_LINK, K_01, B_01, 0.1, control_rate=20.0)


def test_wrong_method_and_missing_gamma_are_input_errors():
    with pytest.raises(InputError, match="method 'hinf', got method 'damping'"):
        assert_l2_gain(PANDA_C1, K_01, B_01, 0.1)
    with pytest.raises(InputError, match="gamma"):
        assert_l2_gain(TWO_LINK, K_01, B_01)


# ----------------------------------------------------------------------------------- passivity
def test_passive_for_diagonal_gains_and_not_for_a_skewed_stiffness():
    report = assert_passive(TWO_LINK, K_01, B_01)
    assert report.claim("positive_real").holds  # Theorem 1
    K1 = np.array([[K_01[0], 300.0], [0.0, K_01[1]]])  # not symmetric: no potential energy
    with pytest.raises(AssertionError, match=r"\[positive_real\] .*'a' \(q = \[-1, 2\.5708\]\): min λ_min\(G \+ Gᴴ\) = -"):
        assert_passive(TWO_LINK, K1, np.diag(B_01))


# ----------------------------------------------------------------------------------- damping ratio
def test_the_proposed_damping_passes_and_the_naive_one_fails_on_the_panda():
    M = isx.load(PANDA_C1).solve().M  # M(q*) of the spec
    D = design_damping(M, K_C1, 1.0).D
    report = assert_damping_ratio(PANDA_C1, K_C1, D, 1.0)
    assert report.claim("damping_ratio").holds and report.poses[0].error < 1e-6
    with pytest.raises(AssertionError) as e:
        assert_damping_ratio(PANDA_C1, np.diag(K_C1), naive_damping(K_C1, 1.0))  # ξ from the spec
    msg = str(e.value)
    assert "[damping_ratio]" in msg and "'q*' (q = [0.25, 0.25, 0.25, 0.25, 0.25, 0.25, 0.25])" in msg
    assert re.search(r"mode \d of 7 \(ω_n = [\d.]+ rad/s\) has ζ = [\d.]+ vs ξ = 1 ", msg), msg


def test_damping_designed_at_q_star_is_checked_at_other_poses():
    M = isx.load(PANDA_C1).solve().M
    D = design_damping(M, K_C1, 1.0).D
    with pytest.raises(AssertionError, match=r"fails at 1 of 2: 'far' \(q = \[0\.5, "):
        assert_damping_ratio(PANDA_C1, K_C1, D, 1.0, poses={"far": [0.5] * 7})


# ----------------------------------------------------------------------------------- positive real
def test_the_flexible_joint_is_passive_inside_its_region_only():
    assert_positive_real(DONAIRE).claim("positive_real").holds  # K_F = 0.9 < J/M = 1
    assert_positive_real(DONAIRE, design={"K_F": -0.9, "K_G": 1.0}, kyp=False)
    with pytest.raises(AssertionError, match=r"\[positive_real\] .*no pole in Re s > 0 \(2 pole"):
        assert_positive_real(DONAIRE, design={"K_F": 1.1, "K_G": 0.0}, kyp=False)  # K_F > J/M


def test_positive_real_of_a_linear_system():
    assert_positive_real((np.array([[-1.0]]), np.array([[1.0]]), np.array([[1.0]])), kyp=False)  # 1/(s+1)
    with pytest.raises(AssertionError, match=r"'system': Y\(jω\) \+ Y\(jω\)ᴴ ⪰ −2δ"):
        assert_positive_real((np.array([[-1.0]]), np.array([[1.0]]), np.array([[-1.0]])), kyp=False)


# ----------------------------------------------------------------------------------- certified
def test_a_stored_result_is_certified_and_a_tampered_one_is_not(tmp_path):
    result = isx.solve(PROBLEMS / "larby_two_link_gamma10.yaml")
    path = tmp_path / "r.json"
    write_json(path, result.to_dict())
    assert assert_certified(path).passed
    doc = read_json(path)
    doc["worst_hinf_norm"] *= 0.5
    with pytest.raises(AssertionError, match="worst_hinf_norm"):
        assert_certified(doc)
    with pytest.raises(AssertionError, match=r"\[hinf_norm\] .*vs γ = 0\.1 "):
        assert_certified(path, gamma=0.1)


def test_poses_of_gives_one_param_per_pose_with_its_label():
    params = poses_of(TWO_LINK, poses={"home": [0.3, 1.2]})
    assert [p.id for p in params] == ["a", "b", "c", "home"]
    assert params[3].values == (Pose("home", (0.3, 1.2)),)
    assert [p.id for p in poses_of(PANDA_C1)] == ["q*"]
