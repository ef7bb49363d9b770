"""Task maps and the operation-space linearisation (Larby & Forni §IV-A, eq. (7))."""

import numpy as np
import pytest

from impedance_synth.core.errors import SingularPoseError, SpecError, UnknownFrameError
from impedance_synth.opspace import build_map, linearize
from impedance_synth.robots import iiwa14, planar_2link
from two_link_reference import two_link_closed_form

FD_STEP = 1e-6
FD_TOL = 1e-6
TIGHT = 1e-10


@pytest.fixture(scope="module")
def arm():
    return planar_2link()


@pytest.fixture(scope="module")
def iiwa_hybrid():
    r = iiwa14()
    r.add_point_frame("iiwa_link_4_com", "iiwa_link_4", [0.0, 0.067, 0.034])
    h_c = build_map(r, [{"type": "frame_position", "frame": "iiwa_link_ee"},
                        {"type": "frame_height", "frame": "iiwa_link_4_com"},
                        {"type": "joints", "joints": [5, 6, 7]}])
    h_d = build_map(r, [{"type": "frame_position", "frame": "iiwa_link_ee"},
                        {"type": "joints", "joints": [5, 6, 7]}])
    return r, h_c, h_d


@pytest.mark.parametrize("q", [[-1.0, np.pi / 2 + 1.0], [0.0, np.pi / 2], [1.0, np.pi / 2 - 1.0], [0.3, -2.0]])
def test_two_link_plant_matches_closed_form(arm, q):
    h = build_map(arm, [{"type": "frame_position", "frame": "ee", "axes": ["x", "y"]}])
    W1, W2 = np.diag([1.0, 10.0]), np.diag([0.01, 0.1])
    p = linearize(h, h, q, [1.0, 10.0], [0.01, 0.1])
    M, J = two_link_closed_form(np.array(q))
    Lam = np.linalg.inv(J).T @ M @ np.linalg.inv(J)
    np.testing.assert_allclose(p.Lambda, Lam, rtol=1e-9, atol=TIGHT)
    Z, I = np.zeros((2, 2)), np.eye(2)
    np.testing.assert_allclose(p.A, np.block([[Z, I], [Z, Z]]))
    np.testing.assert_allclose(p.B1, np.vstack([Z, np.linalg.inv(Lam)]), atol=TIGHT)
    np.testing.assert_allclose(p.B2, np.vstack([Z, np.linalg.inv(Lam)]), atol=TIGHT)  # J_d = J_c
    np.testing.assert_allclose(p.C, np.block([[W1, Z], [Z, W2]]), atol=TIGHT)


def test_paper_pose_b_reaches_reference(arm):
    """Larby & Forni §V-A: q_b* = (0, π/2) puts the end effector at r = (1, 1)."""
    h = build_map(arm, [{"type": "frame_position", "frame": "ee", "axes": ["x", "y"]}])
    np.testing.assert_allclose(h.value([0.0, np.pi / 2]), [1.0, 1.0], atol=1e-12)


def _fd_jacobian(h, q):
    cols = []
    for i in range(len(q)):
        e = np.zeros(len(q))
        e[i] = FD_STEP
        cols.append((h.value(q + e) - h.value(q - e)) / (2 * FD_STEP))
    return np.array(cols).T


def test_hybrid_map_jacobians_by_finite_differences(iiwa_hybrid):
    r, h_c, _ = iiwa_hybrid
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(r.lower_limits, r.upper_limits) * 0.8
        qd = rng.normal(size=r.n)
        np.testing.assert_allclose(h_c.jacobian(q), _fd_jacobian(h_c, q), atol=FD_TOL)
        Jdot_fd = (h_c.jacobian(q + FD_STEP * qd) - h_c.jacobian(q - FD_STEP * qd)) / (2 * FD_STEP)
        np.testing.assert_allclose(h_c.jacobian_dot(q, qd), Jdot_fd, atol=FD_TOL)


def test_hybrid_space_labels_and_reference(iiwa_hybrid):
    """Larby & Forni §V-B: r = (0.68, 0, 0.54, 0.7, 0, -0.5, 0) at q* (printed to 2 digits)."""
    _, h_c, h_d = iiwa_hybrid
    q = np.array([0, 0.5, 0, -1.5708, 0, -0.5, 0])
    assert h_c.labels == ["iiwa_link_ee.x", "iiwa_link_ee.y", "iiwa_link_ee.z", "iiwa_link_4_com.height",
                          "iiwa_joint_5", "iiwa_joint_6", "iiwa_joint_7"]
    assert h_d.dim == 6
    np.testing.assert_allclose(h_c.value(q), [0.68, 0, 0.54, 0.7, 0, -0.5, 0], atol=0.005)


def test_paper_hybrid_space_with_link4_origin_is_singular():
    """At q* the arm lies in the x-z plane: with the link-4 origin as elbow, J_c loses rank."""
    r = iiwa14()
    h_c = build_map(r, [{"type": "frame_position", "frame": "iiwa_link_ee"},
                        {"type": "frame_height", "frame": "iiwa_link_4"},
                        {"type": "joints", "joints": [5, 6, 7]}])
    with pytest.raises(SingularPoseError, match=r"pose 1.*condition number") as info:
        linearize(h_c, h_c, [0, 0.5, 0, -1.5708, 0, -0.5, 0], 1.0, 0.1, pose_index=0)
    assert info.value.condition_number > 1e12


def test_linearisation_with_subset_disturbance(iiwa_hybrid):
    r, h_c, h_d = iiwa_hybrid
    q = np.array([0, 0.5, 0, -1.5708, 0, -0.5, 0])
    p = linearize(h_c, h_d, q, np.ones(6), 0.1 * np.ones(6))
    assert p.B2.shape == (14, 6) and p.C.shape == (12, 14)
    # Independent: Λ⁻¹ = J_c M⁻¹ J_cᵀ and B2's lower block = J_c M⁻¹ J_dᵀ.
    Jc, Jd, M = h_c.jacobian(q), h_d.jacobian(q), r.mass_matrix(q)
    np.testing.assert_allclose(np.linalg.inv(p.Lambda), Jc @ np.linalg.inv(M) @ Jc.T, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(p.B2[7:], Jc @ np.linalg.inv(M) @ Jd.T, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(p.C[:6, :7] @ Jc, Jd, atol=1e-9)  # W1 = I: C11 J_c = J_d


def test_non_square_jc_names_pose(arm):
    h = build_map(arm, [{"type": "frame_position", "frame": "ee", "axes": ["x"]}])
    with pytest.raises(SingularPoseError, match=r"pose 2.*not square"):
        linearize(h, h, [0.1, 0.2], 1.0, 1.0, pose_index=1)


def test_straight_arm_is_singular(arm):
    h = build_map(arm, [{"type": "frame_position", "frame": "ee", "axes": ["x", "y"]}])
    with pytest.raises(SingularPoseError, match="condition number"):
        linearize(h, h, [0.4, 0.0], 1.0, 1.0)


def test_bad_components(arm):
    with pytest.raises(UnknownFrameError, match="available frames"):
        build_map(arm, [{"type": "frame_position", "frame": "nope"}])
    with pytest.raises(SpecError, match="axes"):
        build_map(arm, [{"type": "frame_position", "frame": "ee", "axes": ["x", "x"]}])
    with pytest.raises(UnknownFrameError, match="1..2"):
        build_map(arm, [{"type": "joints", "joints": [3]}])
    with pytest.raises(SpecError, match="repeats"):
        build_map(arm, [{"type": "joints", "joints": [1]}, {"type": "joints", "joints": ["joint1"]}])
    with pytest.raises(SpecError, match="unknown type"):
        build_map(arm, [{"type": "orientation", "frame": "ee"}])


_SLIDER_URDF = """<robot name="slider_arm">
  <link name="base"/>
  <link name="l1"><inertial><mass value="1"/><origin xyz="0 0 0.1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l2"><inertial><mass value="1"/><origin xyz="0 0 0.1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="turn" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
  <joint name="slide" type="prismatic"><parent link="l1"/><child link="l2"/><origin xyz="0.2 0 0"/><axis xyz="1 0 0"/><limit lower="0" upper="0.5" effort="10" velocity="1"/></joint>
</robot>
"""


def test_joint_coordinates_of_a_prismatic_joint_are_linear(tmp_path):
    from impedance_synth.opspace import JointCoordinates
    from impedance_synth.robots import from_urdf

    path = tmp_path / "slider_arm.urdf"
    path.write_text(_SLIDER_URDF)
    robot = from_urdf(path)
    assert robot.joint_kinds == ["revolute", "prismatic"]
    assert JointCoordinates(robot, ["turn", "slide"]).kinds == ["angular", "linear"]
