"""The orientation task map ``frame_orientation``: e = log(R(q) R_refᵀ) in world axes.

Reference values come from computations that share nothing with the map's own formulas:
central finite differences of h(q) and J(q), SciPy's rotation-vector conversion (not
Pinocchio's log3), the nonlinear closed loop differentiated numerically, Hooke's law in MuJoCo.
"""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from impedance_synth.core.errors import SingularPoseError, SpecError
from impedance_synth.methods.schema import parse_spec
from impedance_synth.opspace import MAX_ROTATION, FrameOrientation, build_map, linearize
from impedance_synth.opspace.batch import linearize_batch
from impedance_synth.robots import iiwa14, panda
from impedance_synth.robots.named import example_robot, from_urdf
from paths import PROBLEMS

STEP = 1e-6


@pytest.fixture(scope="module")
def robots():
    """(robot, tool frame, extra joint making a 6-D pose task square) for the Panda, the iiwa, the UR5."""
    return {
        "panda": (panda(), "panda_hand_tcp", [3]),
        "iiwa14": (iiwa14(), "iiwa_link_ee", [3]),
        "ur5": (from_urdf(example_robot("ur5"), name="ur5"), "tool0", []),
    }


POSES = {  # a pose well inside the limits and away from singularities, rad
    "panda": [0.1, -0.5, 0.2, -2.0, 0.3, 1.6, 0.6],
    "iiwa14": [0.2, 0.6, -0.3, -1.4, 0.4, 0.8, -0.2],
    "ur5": [0.1, -1.2, 1.5, -1.9, -1.4, 0.3],
}


def _fd_jacobian(h, q):
    n = len(q)
    E = np.eye(n) * STEP
    return np.column_stack([(h.value(q + E[i]) - h.value(q - E[i])) / (2 * STEP) for i in range(n)])


def _rel(a, b):
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


@pytest.mark.parametrize("name", ["panda", "iiwa14", "ur5"])
def test_value_is_the_rotation_vector_of_R_Rref_transposed(robots, name):
    robot, frame, _ = robots[name]
    q = np.array(POSES[name])
    rng = np.random.default_rng(3)
    for _ in range(5):
        q_ref = q + rng.uniform(-0.6, 0.6, q.size)
        h = FrameOrientation(robot, frame, {"pose": q_ref.tolist()})
        R = robot.frame_placement(q, frame).rotation
        R_ref = robot.frame_placement(q_ref, frame).rotation
        np.testing.assert_allclose(h.value(q), Rotation.from_matrix(R @ R_ref.T).as_rotvec(), atol=1e-12)
    np.testing.assert_allclose(FrameOrientation(robot, frame, {"pose": q.tolist()}).value(q), 0.0, atol=1e-12)


@pytest.mark.parametrize("name", ["panda", "iiwa14", "ur5"])
def test_jacobian_and_its_rate_match_finite_differences(robots, name):
    """J against central differences of h, J̇ against those of J along q̇, and ë = J q̈ + J̇ q̇ against
    second differences of h along q(t) = q + t q̇ + t² q̈ / 2, at rotations from R_ref of up to ~2 rad."""
    robot, frame, _ = robots[name]
    q0 = np.array(POSES[name])
    rng = np.random.default_rng(7)
    worst = {"J": 0.0, "Jdot": 0.0, "edd": 0.0}
    angles = []
    for shift in (0.1, 0.3, 0.5, 0.7):
        h = FrameOrientation(robot, frame, {"pose": (q0 + shift).tolist()})
        for _ in range(3):
            q = q0 + rng.uniform(-0.2, 0.2, q0.size)
            qd, qdd = rng.normal(size=q.size), rng.normal(size=q.size)
            angles.append(np.linalg.norm(h.value(q)))
            J = h.jacobian(q)
            Jd = h.jacobian_dot(q, qd)
            Jd_fd = (h.jacobian(q + STEP * qd) - h.jacobian(q - STEP * qd)) / (2 * STEP)
            t = 1e-4
            path = lambda s: q + s * qd + 0.5 * s * s * qdd  # noqa: E731
            edd = (h.value(path(t)) - 2 * h.value(path(0.0)) + h.value(path(-t))) / t**2
            worst["J"] = max(worst["J"], _rel(J, _fd_jacobian(h, q)))
            worst["Jdot"] = max(worst["Jdot"], _rel(Jd, Jd_fd))
            worst["edd"] = max(worst["edd"], _rel(J @ qdd + Jd @ qd, edd))
    print(name, worst, f"rotations {min(angles):.3f}..{max(angles):.3f} rad")
    assert max(angles) > 1.0 and max(angles) < MAX_ROTATION
    assert worst["J"] < 1e-8 and worst["Jdot"] < 1e-8 and worst["edd"] < 1e-5


def _pose_task(robot, frame, joints, q_ref):
    comps = [{"type": "frame_position", "frame": frame},
             {"type": "frame_orientation", "frame": frame, "reference": {"pose": list(q_ref)}}]
    if joints:
        comps.append({"type": "joints", "joints": joints})
    return build_map(robot, comps)


@pytest.mark.parametrize("name", ["panda", "iiwa14", "ur5"])
def test_linearised_plant_matches_the_nonlinear_closed_loop(robots, name):
    """Plant (7) of [position; orientation (; a joint)] at q*, against central differences of the
    nonlinear loop τ = g − J_fdᵀ(K (h − z*) + B J_fd q̇) + J_fdᵀF_d, q̈ = ABA(q, q̇, τ), in z coordinates.

    The loop is differentiated in joint space with the torque built from finite-difference
    Jacobians J_fd of h (not the map's J), then carried to x = [z − z*; ż] by T = blkdiag(J_fd, J_fd).
    The orientation's reference is 0.5 rad from q* on every joint, so A = Jlog3(E)Eᵀ ≠ I there."""
    robot, frame, joints = robots[name]
    q_star = np.array(POSES[name])
    h = _pose_task(robot, frame, joints, q_star + 0.5)
    N, n = h.dim, robot.n
    assert N == n
    rng = np.random.default_rng(11)
    k, b = rng.uniform(50, 500, N), rng.uniform(5, 50, N)
    W1, W2 = np.ones(N), 0.1 * np.ones(N)
    p = linearize(h, h, q_star, W1, W2)
    K = np.hstack([np.diag(k), np.diag(b)])
    z_star = h.value(q_star)
    J_fd_star = _fd_jacobian(h, q_star)

    def qdd(q, qd, F):
        Jq = _fd_jacobian(h, q)
        tau = robot.gravity(q) - Jq.T @ (k * (h.value(q) - z_star) + b * (Jq @ qd)) + Jq.T @ F
        return robot.forward_dynamics(q, qd, tau)

    eps = 1e-6
    A_q = np.zeros((2 * n, 2 * n))
    x0 = np.concatenate([q_star, np.zeros(n)])
    for i in range(2 * n):
        dx = np.zeros(2 * n)
        dx[i] = eps
        fp = np.concatenate([(x0 + dx)[n:], qdd((x0 + dx)[:n], (x0 + dx)[n:], np.zeros(N))])
        fm = np.concatenate([(x0 - dx)[n:], qdd((x0 - dx)[:n], (x0 - dx)[n:], np.zeros(N))])
        A_q[:, i] = (fp - fm) / (2 * eps)
    B_q = np.zeros((2 * n, N))
    for i in range(N):
        dF = np.zeros(N)
        dF[i] = eps
        B_q[n:, i] = (qdd(q_star, np.zeros(n), dF) - qdd(q_star, np.zeros(n), -dF)) / (2 * eps)
    T = np.kron(np.eye(2), J_fd_star)
    A_z = T @ A_q @ np.linalg.inv(T)
    B_z = T @ B_q
    errs = {"A-B1K": _rel(p.A - p.B1 @ K, A_z), "B2": _rel(p.B2, B_z),
            "C": _rel(p.C, np.kron(np.diag([1.0, 0.1]), np.eye(N)))}  # J_d = J_c: C = blkdiag(W1, W2)
    print(name, errs)
    assert max(errs.values()) < 1e-5
    batch = linearize_batch(h, h, [q_star], W1, W2)
    np.testing.assert_allclose(batch.B1[0], p.B1, rtol=1e-12, atol=1e-12 * np.max(np.abs(p.B1)))


def test_near_pi_raises_naming_the_frame_and_the_angle(robots):
    robot, frame, _ = robots["ur5"]
    q = np.array(POSES["ur5"])
    R = robot.frame_placement(q, frame).rotation
    R_ref = Rotation.from_rotvec([0.0, 0.0, 3.1]).as_matrix().T @ R  # R R_refᵀ = rotation by 3.1 rad about z
    xyzw = Rotation.from_matrix(R_ref).as_quat()
    h = FrameOrientation(robot, frame, {"quaternion": xyzw.tolist()})
    with pytest.raises(SingularPoseError, match=r"'tool0'.*3\.1 rad \(177\.6°\)"):
        h.value(q)
    with pytest.raises(SingularPoseError, match=r"pose 1.*'tool0'"):
        linearize(build_map(robot, [{"type": "frame_position", "frame": frame},
                                    {"type": "frame_orientation", "frame": frame,
                                     "reference": {"quaternion": xyzw.tolist()}}]),
                  h, q, 1.0, 1.0, pose_index=0)
    # 2.9 rad (166°) is still inside
    R_ref = Rotation.from_rotvec([0.0, 0.0, 2.9]).as_matrix().T @ R
    h = FrameOrientation(robot, frame, {"quaternion": Rotation.from_matrix(R_ref).as_quat().tolist()})
    np.testing.assert_allclose(h.value(q), [0.0, 0.0, 2.9], atol=1e-10)


def test_a_batch_marks_poses_past_the_cut_and_keeps_the_others(robots):
    robot, frame, _ = robots["ur5"]
    q = np.array(POSES["ur5"])
    h = _pose_task(robot, frame, [], q)
    far = q.copy()
    far[5] += 3.05  # the wrist's last joint turns the tool by 3.05 rad about its axis
    batch = linearize_batch(h, h, [q, far], 1.0, 0.1)
    assert list(batch.singular) == [False, True] and np.isinf(batch.cond_Jc[1])
    assert batch.notes[0] == "" and "'tool0'" in batch.notes[1]
    assert np.all(np.isnan(batch.B1[1])) and np.all(np.isfinite(batch.B1[0]))
    with pytest.raises(SingularPoseError, match=r"pose 2: frame_orientation of 'tool0'"):
        batch.plant(1)


def test_reference_forms_agree(robots):
    """The same R_ref as a pose, as roll-pitch-yaw (SciPy's extrinsic xyz) and as a quaternion."""
    robot, frame, _ = robots["panda"]
    q_ref = np.array(POSES["panda"]) + 0.3
    R_ref = robot.frame_placement(q_ref, frame).rotation
    rpy = Rotation.from_matrix(R_ref).as_euler("xyz")  # extrinsic x, then y, then z
    quat = Rotation.from_matrix(R_ref).as_quat()  # x, y, z, w
    q = np.array(POSES["panda"])
    e = FrameOrientation(robot, frame, {"pose": q_ref.tolist()}).value(q)
    np.testing.assert_allclose(FrameOrientation(robot, frame, {"rpy": rpy.tolist()}).value(q), e, atol=1e-12)
    np.testing.assert_allclose(FrameOrientation(robot, frame, {"quaternion": (3 * quat).tolist()}).value(q), e,
                               atol=1e-12)
    # the default: the orientation at the neutral configuration
    np.testing.assert_allclose(FrameOrientation(robot, frame).value(robot.neutral()), 0.0, atol=1e-12)


def test_build_map_describe_round_trip_and_errors(robots):
    robot, frame, _ = robots["ur5"]
    comps = [{"type": "frame_position", "frame": frame, "axes": ["x", "y", "z"]},
             {"type": "frame_orientation", "frame": frame, "reference": {"rpy": ["pi", 0, "pi/2"]}},
             {"type": "frame_orientation", "frame": "wrist_1_link"}]
    h = build_map(robot, comps)
    assert h.labels[3:6] == ["tool0.rx", "tool0.ry", "tool0.rz"] and h.kinds[3:] == ["angular"] * 6
    again = build_map(robot, h.describe())
    q = np.array(POSES["ur5"])
    np.testing.assert_array_equal(again.value(q), h.value(q))
    assert again.describe() == h.describe()
    with pytest.raises(SpecError, match="frame_position, frame_height, frame_orientation or joints"):
        build_map(robot, [{"type": "frame_rotation", "frame": frame}])
    with pytest.raises(SpecError, match=r"reference takes one of pose, rpy or quaternion"):
        FrameOrientation(robot, frame, {"rpy": [0, 0, 0], "quaternion": [0, 0, 0, 1]})
    with pytest.raises(SpecError, match=r"reference.rpy: expected 3 values"):
        FrameOrientation(robot, frame, {"rpy": [0, 0]})
    with pytest.raises(SpecError, match=r"non-zero norm"):
        FrameOrientation(robot, frame, {"quaternion": [0, 0, 0, 0]})
    with pytest.raises(SpecError, match=r"reference.pose: .*expected \(6,\), got \(3,\)"):
        FrameOrientation(robot, frame, {"pose": [0, 0, 0]})


def _spec(**over):
    spec = {"name": "t", "robot": {"example_robot_data": "ur5"},
            "operation_space": [{"type": "frame_position", "frame": "tool0"},
                                {"type": "frame_orientation", "frame": "tool0"}],
            "disturbance": {"at": "same", "W1": 1.0, "W2": 0.1}, "poses": [POSES["ur5"]], "gamma": 1.0}
    spec.update(over)
    return spec


def test_spec_schema_accepts_and_names_errors():
    s = parse_spec(_spec())
    assert s.operation_space[1].type == "frame_orientation" and s.operation_space[1].reference is None
    s = parse_spec(_spec(disturbance={"at": [{"type": "frame_orientation", "frame": "tool0",
                                              "reference": {"rpy": ["pi/2", 0, 0]}}], "W1": 1.0, "W2": 0.1}))
    assert s.disturbance.at[0].reference.rpy == pytest.approx([np.pi / 2, 0.0, 0.0])
    bad = _spec(operation_space=[{"type": "frame_orientation", "frame": "tool0",
                                  "reference": {"rpy": [0, 0, 0], "pose": [0] * 6}}])
    with pytest.raises(SpecError, match=r"operation_space\[1\]\.reference: .*exactly one of pose, rpy or quaternion"):
        parse_spec(bad)
    bad = _spec(operation_space=[{"type": "frame_orientation", "frame": "tool0", "axes": ["x"]}])
    with pytest.raises(SpecError, match=r"operation_space\[1\]\.axes: unknown field"):
        parse_spec(bad)


def test_task_force_on_an_orientation_is_a_world_moment_at_the_frame(robots):
    from impedance_synth.sim.disturbances import Pulse, TaskForce

    robot, frame, _ = robots["ur5"]
    h = _pose_task(robot, frame, [], POSES["ur5"])
    d = TaskForce(h, [Pulse([1, 2, 3, 4, 5, 6], 0.0, 1.0)])
    np.testing.assert_array_equal(d.wrench_at(d.value(0.5), frame), [1, 2, 3, 4, 5, 6])
    # at the reference orientation the moment is exactly J_dᵀF_d: J_ω-rows of J_d are those of the frame
    q = np.array(POSES["ur5"])
    np.testing.assert_allclose(h.jacobian(q)[3:], robot.frame_jacobian(q, frame)[3:], atol=1e-12)


def test_opspace_controller_torque_is_minus_the_potential_gradient(robots):
    """At rest, τ − g = −∂/∂q ½ (h − r)ᵀK(h − r), the gradient by finite differences of the potential."""
    from impedance_synth.sim.controllers import OpSpaceImpedance

    robot, frame, _ = robots["ur5"]
    q_star = np.array(POSES["ur5"])
    h = _pose_task(robot, frame, [], q_star)
    k = np.array([1000, 1500, 800, 60, 80, 40.0])
    ctrl = OpSpaceImpedance(robot, h, k, 0.0, h.value(q_star))
    q = q_star + np.array([0.2, -0.1, 0.15, 0.3, -0.25, 0.4])

    def V(x):
        e = h.value(x) - h.value(q_star)
        return 0.5 * e @ (k * e)

    grad = np.array([(V(q + STEP * u) - V(q - STEP * u)) / (2 * STEP) for u in np.eye(robot.n)])
    tau = ctrl.torque(0.0, q, np.zeros(robot.n)) - robot.gravity(q)
    np.testing.assert_allclose(tau, -grad, rtol=1e-6, atol=1e-6 * np.max(np.abs(grad)))


def test_task_space_damping_design_holds_a_moment_by_hookes_law(tmp_path):
    """Coleman et al. Remark 2 on the UR5 with the 6-D pose task: a constant 0.5 N·m moment about world
    z at the tool ends at the rotation 0.5 / K_rz about z (simulated in MuJoCo)."""
    from impedance_synth.api import load, simulate

    spec = {"name": "ur5_pose_damping", "method": "damping", "robot": {"example_robot_data": "ur5"},
            "q_star": POSES["ur5"], "space": "task",
            "task": [{"type": "frame_position", "frame": "tool0"},
                     {"type": "frame_orientation", "frame": "tool0", "reference": {"pose": POSES["ur5"]}}],
            "K": [2000, 2000, 2000, 100, 100, 50], "xi": 1.0}
    result = load(spec).solve()
    assert result.verify().passed
    sim = simulate(result, duration=1.5, disturbance=[{"frame": "tool0", "torque": [0, 0, 0.5], "start": 0.1}])
    assert sim.passed
    final = np.asarray(sim.metrics["coordinates"]["final_deviation"])
    assert final[5] == pytest.approx(0.5 / 50, rel=2e-3)
    assert np.max(np.abs(final[:5])) < 0.05 * final[5]


def test_ur5_cartesian_problem_solves_verifies_and_simulates(tmp_path):
    """The 6-D pose impedance of the UR5: γ minimised under the per-coordinate limits, verified
    from the written file, and simulated under a moment about world x at the tool."""
    from impedance_synth.api import simulate, solve, verify

    result = solve(PROBLEMS / "ur5_cartesian.yaml")
    path = result.write(tmp_path)
    report = verify(path)
    assert report.passed, [str(c) for c in report.claims if c.required and not c.holds]
    doc = result.to_dict()
    k, b = np.array(doc["gains"]["k"]), np.array(doc["gains"]["b"])
    tol = 1 + 1e-6
    assert np.all(k[:3] <= 2000 * tol) and np.all(k[3:] <= 200 * tol) and np.all(b[:3] <= 500 * tol)
    assert np.all(b[3:] <= 50 * tol) and np.all(k[:3] >= 200 / tol) and np.all(k[3:] >= 20 / tol)
    sim = simulate(result, duration=1.5, disturbance=[{"value": [0, 0, 0, 0.2, 0, 0], "start": 0.1}])
    assert sim.passed, [str(c) for c in sim.checks if not c.holds]
    final = np.asarray(sim.metrics["coordinates"]["final_deviation"])
    assert final[3] == pytest.approx(0.2 / k[3], rel=5e-3)  # Hooke's law about world x
