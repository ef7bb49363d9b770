"""Regions of end-effector poses (position and orientation) in `certify`, and the pose IK behind them."""

import numpy as np
import pytest
from paths import PROBLEMS
from scipy.spatial.transform import Rotation

from impedance_synth.core.errors import SpecError
from impedance_synth.robots import example_robot_arm
from impedance_synth.robots.ik import pose_error, solve_ik
from impedance_synth.workflows.certify.region import parse_region, reach, sample_region

Q_STAR = np.array([0.0, -1.2, 1.5, -1.9, -np.pi / 2, 0.0])  # problems/ur5_cartesian.yaml


@pytest.fixture(scope="module")
def ur5():
    return example_robot_arm("ur5")


def test_an_oriented_region_boxes_rotations_from_the_reference_orientation(ur5):
    reg = parse_region("ee:x=0.55..0.65,rz=-0.3..0.3,frame=tool0", ur5, Q_STAR)
    assert reg.labels == ["x", "y", "z", "rx", "ry", "rz"]
    p0 = ur5.frame_position(Q_STAR, "tool0")
    assert reg.lo[1] == reg.hi[1] == p0[1] and reg.lo[3] == reg.hi[3] == 0.0
    assert (reg.lo[5], reg.hi[5]) == (-0.3, 0.3)
    np.testing.assert_allclose(reg.rotation_ref, ur5.frame_placement(Q_STAR, "tool0").rotation)
    # a position-only region keeps its three coordinates
    assert parse_region("ee:x=0.55..0.65,frame=tool0", ur5, Q_STAR).labels == ["x", "y", "z"]


def test_the_reached_pose_has_the_target_rotation_vector(ur5):
    reg = parse_region("ee:x=0.55..0.65,rx=-0.2..0.2,rz=-0.3..0.3,frame=tool0", ur5, Q_STAR)
    pts = sample_region(reg, 6, seed=3)
    for i, pt in enumerate(pts):
        q, e_p, e_r, ok = reach(ur5, reg, pt, Q_STAR, seed=i)
        assert ok and e_p <= 1e-6 and e_r <= 1e-6
        oMf = ur5.frame_placement(q, "tool0")
        np.testing.assert_allclose(oMf.translation, pt[:3], atol=1e-6)
        # independently of the map: scipy's rotation vector of R R_refᵀ (world axes)
        r = Rotation.from_matrix(oMf.rotation @ reg.rotation_ref.T).as_rotvec()
        np.testing.assert_allclose(r, pt[3:], atol=1e-6)


def test_pose_ik_reports_an_unreachable_orientation(ur5):
    target = ur5.frame_position(Q_STAR, "tool0")
    R = Rotation.from_rotvec([0.0, 0.0, 0.5]).as_matrix() @ ur5.frame_placement(Q_STAR, "tool0").rotation
    sol = solve_ik(ur5, "tool0", target, Q_STAR, rotation=R)
    assert sol.converged
    assert max(pose_error(ur5, "tool0", sol.q, target, R)) <= 1e-6
    far = target + np.array([5.0, 0.0, 0.0])  # 5 m away: out of reach
    sol = solve_ik(ur5, "tool0", far, Q_STAR, rotation=R, restarts=1, max_iter=30)
    assert not sol.converged and sol.error > 1.0
    with pytest.raises(Exception, match="rotation"):
        solve_ik(ur5, "tool0", target, Q_STAR, rotation=np.eye(3) * 2.0)


def test_rotations_near_pi_are_refused(ur5):
    with pytest.raises(SpecError, match="log map"):
        parse_region("ee:rz=-3.1..3.1,frame=tool0", ur5, Q_STAR)
    with pytest.raises(SpecError, match="rx, ry, rz"):
        parse_region("ee:yaw=0..1,frame=tool0", ur5, Q_STAR)


@pytest.mark.slow
def test_certify_an_orientation_design_over_poses_of_the_tool(tmp_path):
    import impedance_synth as isx

    result = isx.load(PROBLEMS / "ur5_cartesian.yaml").solve()
    rep = isx.certify(result, "ee:x=0.58..0.64,rz=-0.3..0.3,frame=tool0", n=6, out_dir=tmp_path, workers=1)
    assert rep.passed and len(rep.records) == 6
    for r in rep.records:
        assert r["ik_error"] <= 1e-6 and r["ik_rotation_error"] <= 1e-6
    header = (tmp_path / "ur5_cartesian.certify.csv").read_text().splitlines()[0]
    assert "target_rz" in header and "ik_rotation_error" in header


@pytest.mark.slow
def test_a_pose_past_the_log_maps_cut_is_reported_with_the_maps_reason(tmp_path):
    import impedance_synth as isx

    result = isx.load(PROBLEMS / "ur5_cartesian.yaml").solve()
    # turning the wrist by ≈ π rotates the tool by ≈ π from its reference orientation
    rep = isx.certify(result, "box:q6=pi-0.05..pi", n=2, out_dir=tmp_path, workers=1)
    assert not rep.passed
    assert [r["status"] for r in rep.records] == ["singular", "singular"]
    assert all("log map" in r["reason"] and "tool0" in r["reason"] for r in rep.records)
