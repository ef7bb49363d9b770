"""The MuJoCo model of a Robot has the robot's dynamics.

References are independent of the code under test: Pinocchio's CRBA and RNEA
for M(q) and the bias forces, Pinocchio's frame placements for the sites, and a
second integrator (Pinocchio's ABA with a fixed-step classical Runge–Kutta
scheme written here) for a trajectory.
"""

import numpy as np
import pinocchio as pin
import pytest

from impedance_synth.core.errors import SpecError, UnknownFrameError
from impedance_synth.robots import iiwa14, panda, planar_2link
from impedance_synth.sim.model import MIN_INERTIA, build_model, mjcf_from_robot

#: Agreement of M(q) and of the bias forces, relative to their size (double precision, 7 bodies).
DYN_RTOL = 1e-12
N_STATES = 20


def _robots():
    return [
        ("2link_point", planar_2link, "pinocchio"),
        ("2link_rod", lambda: planar_2link(mass_distribution="rod"), "pinocchio"),
        ("2link_horizontal", lambda: planar_2link(plane="horizontal", l1=0.7, m2=1.5), "pinocchio"),
        ("panda_pinocchio", panda, "pinocchio"),
        ("panda_urdf", panda, "urdf"),
        ("panda_open_fingers_urdf", lambda: panda(finger_width=0.08), "urdf"),
        ("iiwa14_pinocchio", iiwa14, "pinocchio"),
        ("iiwa14_urdf", iiwa14, "urdf"),
    ]


@pytest.fixture(scope="module", params=_robots(), ids=[r[0] for r in _robots()])
def built(request):
    _, make, source = request.param
    robot = make()
    return robot, build_model(robot, source=source)


def test_source_is_the_one_asked_for(built):
    robot, sm = built
    assert sm.source in ("pinocchio", "urdf")
    assert sm.model.nv == robot.n


def test_mass_matrix_and_bias_agree_with_pinocchio(built):
    robot, sm = built
    rng = np.random.default_rng(7)
    data = sm.make_data()
    for _ in range(N_STATES):
        q = rng.uniform(-np.pi, np.pi, robot.n)
        qd = rng.uniform(-3.0, 3.0, robot.n)
        M_ref = pin.crba(robot.model, robot.model.createData(), q)
        M_ref = np.triu(M_ref) + np.triu(M_ref, 1).T
        b_ref = pin.rnea(robot.model, robot.model.createData(), q, qd, np.zeros(robot.n))
        M = sm.mass_matrix(q, data)
        b = sm.bias_forces(q, qd, data)
        # the floor on zero rotational inertias (point masses) adds at most n·MIN_INERTIA
        atol = robot.n * MIN_INERTIA
        np.testing.assert_allclose(M, M_ref, rtol=0, atol=DYN_RTOL * np.abs(M_ref).max() + atol)
        np.testing.assert_allclose(b, b_ref, rtol=0, atol=DYN_RTOL * max(1.0, np.abs(b_ref).max()) * 10)


def test_no_hidden_damping_armature_friction_limits_or_contacts(built):
    import mujoco

    robot, sm = built
    m = sm.model
    assert np.all(m.dof_damping == 0) and np.all(m.dof_armature == 0) and np.all(m.dof_frictionloss == 0)
    assert np.all(m.jnt_stiffness == 0) and not np.any(m.jnt_limited)
    assert m.ngeom == 0  # no collision geometry, hence no contact forces
    assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    np.testing.assert_array_equal(m.opt.gravity, robot.model.gravity.linear)
    assert np.all(m.actuator_gear[:, 0] == 1.0) and not np.any(m.actuator_ctrllimited)


def test_sites_sit_at_the_frames(built):
    import mujoco

    robot, sm = built
    rng = np.random.default_rng(3)
    q = rng.uniform(-2, 2, robot.n)
    d = sm.make_data()
    sm.set_state(d, q)
    mujoco.mj_forward(sm.model, d)
    pdata = robot.model.createData()
    pin.framesForwardKinematics(robot.model, pdata, q)
    for f in robot.model.frames:
        if f.name not in sm.site_ids:
            continue
        oMf = pdata.oMf[robot.model.getFrameId(f.name, f.type)]
        sid = sm.site_ids[f.name]
        np.testing.assert_allclose(d.site_xpos[sid], oMf.translation, atol=1e-12)
        np.testing.assert_allclose(d.site_xmat[sid].reshape(3, 3), oMf.rotation, atol=1e-12)


def test_a_port_applies_a_world_wrench_at_its_frame_and_changes_no_dynamics(built):
    """xfrc_applied on the massless port = the joint torques J(q)ᵀ[f; τ] of Pinocchio's frame Jacobian."""
    import mujoco

    robot, sm = built
    frame = robot.model.frames[-1].name  # the tip frame
    sp = sm.with_ports([frame])
    assert sp is sm.with_ports([frame]) and sp.with_ports([frame]) is sp  # built once
    assert sp.model.nbody == sm.model.nbody + 1 and sp.model.body_mass[sp.port_body(frame)] == 0.0
    rng = np.random.default_rng(11)
    for _ in range(5):
        q, qd = rng.uniform(-2, 2, robot.n), rng.uniform(-1, 1, robot.n)
        np.testing.assert_array_equal(sp.mass_matrix(q), sm.mass_matrix(q))
        np.testing.assert_array_equal(sp.bias_forces(q, qd), sm.bias_forces(q, qd))
        w = rng.normal(size=6)
        d = sp.make_data()
        sp.set_state(d, q, qd)
        d.xfrc_applied[sp.port_body(frame)] = w
        mujoco.mj_forward(sp.model, d)
        tau = robot.frame_jacobian(q, frame).T @ w  # LOCAL_WORLD_ALIGNED: [linear; angular] in world axes
        M_ref = pin.crba(robot.model, robot.model.createData(), q)
        M_ref = np.triu(M_ref) + np.triu(M_ref, 1).T
        qdd_ref = np.linalg.solve(M_ref, tau - pin.rnea(robot.model, robot.model.createData(), q, qd, 0 * qd))
        qdd = np.array(d.qacc[sp.dof_adr])
        np.testing.assert_allclose(qdd, qdd_ref, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(qdd_ref).max()))
    with pytest.raises(UnknownFrameError, match="no disturbance port"):
        sm.port_body(frame)
    with pytest.raises(UnknownFrameError, match="nowhere"):
        sm.with_ports(["nowhere"])


def test_point_mass_floor_is_reported_and_tiny():
    sm = build_model(planar_2link())
    assert 0 < sm.inertia_added <= MIN_INERTIA
    assert build_model(planar_2link(mass_distribution="rod")).inertia_added == 0.0


def test_joint_damping_and_armature_only_when_asked():
    import mujoco

    robot = iiwa14()
    d_j = np.linspace(0.1, 0.7, 7)
    a_j = np.linspace(0.01, 0.07, 7)
    for source in ("pinocchio", "urdf"):
        sm = build_model(robot, source=source, joint_damping=d_j, armature=a_j)
        q, qd = np.full(7, 0.3), np.linspace(-1, 1, 7)
        M_ref = robot.mass_matrix(q) + np.diag(a_j)
        np.testing.assert_allclose(sm.mass_matrix(q), M_ref, atol=1e-12)
        d = sm.make_data()
        sm.set_state(d, q, qd)
        mujoco.mj_forward(sm.model, d)
        np.testing.assert_allclose(d.qfrc_passive[sm.dof_adr], -d_j * qd, atol=1e-12)


def test_bad_options_name_the_field():
    robot = planar_2link()
    with pytest.raises(SpecError, match="physics_dt"):
        build_model(robot, timestep=0.0)
    with pytest.raises(SpecError, match="integrator"):
        build_model(robot, integrator="Verlet")
    with pytest.raises(SpecError, match="model_source"):
        build_model(robot, source="sdf")
    with pytest.raises(SpecError, match="not loaded from a URDF"):
        build_model(robot, source="urdf")
    sm = build_model(robot)
    with pytest.raises(UnknownFrameError, match="available frames"):
        sm.site_id("gripper")


def test_generated_mjcf_is_plain_text_with_every_joint():
    xml, _ = mjcf_from_robot(iiwa14(), timestep=5e-4, integrator="Euler")
    assert xml.count("<joint ") == 7 and 'timestep="0.0005"' in xml and 'integrator="Euler"' in xml


# --------------------------------------------------------------------------------------------
# A second integrator: Pinocchio ABA + classical RK4 with the torque held over each step
# --------------------------------------------------------------------------------------------


def _pd_torque(robot, data, q, qd, q_star, Kp, Kd):
    return pin.computeGeneralizedGravity(robot.model, data, q) - Kp * (q - q_star) - Kd * qd


def _rk4_pinocchio(robot, q0, dt, steps, torque):
    model, data = robot.model, robot.model.createData()
    q, v = q0.copy(), np.zeros_like(q0)
    out = [q.copy()]
    for _ in range(steps):
        tau = torque(q, v)

        def f(qq, vv):
            return vv, pin.aba(model, data, qq, vv, tau)

        k1q, k1v = f(q, v)
        k2q, k2v = f(q + 0.5 * dt * k1q, v + 0.5 * dt * k1v)
        k3q, k3v = f(q + 0.5 * dt * k2q, v + 0.5 * dt * k2v)
        k4q, k4v = f(q + dt * k3q, v + dt * k3v)
        q = q + dt / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
        v = v + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        out.append(q.copy())
    return np.array(out)


@pytest.mark.parametrize("make, source", [(planar_2link, "pinocchio"), (iiwa14, "urdf"), (panda, "urdf")],
                         ids=["2link", "iiwa14", "panda"])
def test_trajectory_matches_pinocchio_rk4(make, source):
    """A PD-controlled swing from a pose far from q*: MuJoCo RK4 and Pinocchio ABA + RK4 agree."""
    import mujoco

    robot = make()
    n = robot.n
    dt, steps = 1e-3, 1500
    sm = build_model(robot, source=source, timestep=dt, integrator="RK4")
    q_star = np.full(n, 0.3)
    q0 = q_star + np.linspace(-0.8, 0.8, n)
    Kp = np.full(n, 30.0)
    Kd = np.full(n, 1.0)
    pdata = robot.model.createData()
    torque = lambda q, v: _pd_torque(robot, pdata, q, v, q_star, Kp, Kd)  # noqa: E731
    ref = _rk4_pinocchio(robot, q0, dt, steps, torque)
    d = sm.make_data()
    sm.set_state(d, q0)
    traj = [q0.copy()]
    for _ in range(steps):
        q, v = sm.q(d), sm.qd(d)
        d.ctrl[:] = torque(q, v)
        mujoco.mj_step(sm.model, d)
        traj.append(sm.q(d))
    traj = np.array(traj)
    travel = np.abs(ref - ref[0]).max()
    assert travel > 0.1  # the arm really moved
    np.testing.assert_allclose(traj, ref, rtol=0, atol=1e-10 * max(1.0, travel))


def test_euler_converges_to_the_rk4_reference():
    """MuJoCo's semi-implicit Euler is first order: halving the step halves the error."""
    import mujoco

    robot = planar_2link()
    q_star, q0 = np.array([0.0, np.pi / 2]), np.array([-0.5, 2.0])
    pdata = robot.model.createData()
    torque = lambda q, v: _pd_torque(robot, pdata, q, v, q_star, np.full(2, 40.0), np.full(2, 2.0))  # noqa: E731
    T = 1.0
    ref = _rk4_pinocchio(robot, q0, 1e-4, int(T / 1e-4), torque)[-1]
    errs = []
    for dt in (2e-3, 1e-3):
        sm = build_model(robot, timestep=dt, integrator="Euler")
        d = sm.make_data()
        sm.set_state(d, q0)
        for _ in range(int(round(T / dt))):
            d.ctrl[:] = torque(sm.q(d), sm.qd(d))
            mujoco.mj_step(sm.model, d)
        errs.append(np.abs(sm.q(d) - ref).max())
    assert 1.6 < errs[0] / errs[1] < 2.4
