"""The controller's pinocchio model and the simulated MuJoCo model are the same robot.

Cross-library agreement at seeded random states: mass, mass matrix, bias
forces, forward dynamics, contact points and their Jacobians; the state
conversion at the boundary; names (never indices) between joints and
actuators; and the hand-assembled drift J-dot q-dot against finite
differences of J(q(t)) q-dot.

Conventions (pidexp.model.state): qvel = T v with T = StateMap.velocity_transform,
so M_pin = T^T M_mj T and h_pin = T^T (qfrc_bias + M_mj T-dot v), where
T-dot v has R (omega x v_local) in its first three rows.
"""


import mujoco
import numpy as np
import pinocchio as pin
import pytest

from pidexp.control.dynamics import ModelErrors, TermsComputer, perturbed_model
from pidexp.model.robot import FEET, JOINTS, load_pinocchio
from pidexp.sim.config import SimConfig
from pidexp.sim.terrain import Terrain
from pidexp.sim.world import World

AGREE_TOL = 1e-8  # cross-library agreement, relative to the quantity's scale (>= 1)
ROUND_TRIP_TOL = 1e-14  # state conversion; only a rotation and its transpose round off
FD_STEP = 1e-5  # [s] central-difference step along q(t) = q (+) t v
FD_TOL = 1e-6  # [m/s^2] central differences at FD_STEP are good to ~1e-8 here
SEEDS = range(6)
UP = np.array([0.0, 0.0, 1.0])
TILT_15 = np.array([-np.sin(np.radians(15.0)), 0.0, np.cos(np.radians(15.0))])


@pytest.fixture(scope="module")
def robot():
    return load_pinocchio()


@pytest.fixture(scope="module")
def world(robot):
    sim = SimConfig(friction=0.8, dt=0.0005, noslip_iterations=10, impratio=10.0)
    return World(robot, Terrain(), sim)


@pytest.fixture(scope="module")
def terms(robot):
    return TermsComputer(robot)


def random_state(robot, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A seeded state well above the ground (no contacts): any orientation, joints
    within +-1.2 rad, velocities of order 1."""
    rng = np.random.default_rng(seed)
    q = pin.neutral(robot.model)
    q[:3] = rng.uniform(-1.0, 1.0, 3) + np.array([0.0, 0.0, 3.0])
    q[3:7] = pin.Quaternion(pin.exp3(rng.normal(size=3))).normalized().coeffs()
    q[7:] = rng.uniform(-1.2, 1.2, 12)
    v = rng.normal(size=18)
    return q, v


def load_state(world, q, v):
    """Write a pinocchio state into MuJoCo and run its forward pass."""
    mujoco.mj_resetData(world.model, world.data)
    world.map.to_mujoco(q, v, world.data.qpos, world.data.qvel)
    mujoco.mj_forward(world.model, world.data)


def full_mass_matrix(world) -> np.ndarray:
    m, d = world.model, world.data
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    return M


def Tdot_v(q, v, nv) -> np.ndarray:
    """T-dot v: d/dt (R v_local) - R v_local-dot = R (omega x v_local) in the base rows."""
    R = pin.Quaternion(np.array(q[3:7])).normalized().toRotationMatrix()
    out = np.zeros(nv)
    out[:3] = R @ np.cross(v[3:6], v[:3])
    return out


def mujoco_contact_point(world, leg, normal):
    """Centre of the `<leg>_foot` sphere minus r n, and MuJoCo's (3, nv) Jacobian there."""
    m, d = world.model, world.data
    gid = world.foot_geom[leg]
    radius = m.geom_size[gid][0]
    point = d.geom_xpos[gid] - radius * normal
    jacp = np.zeros((3, m.nv))
    mujoco.mj_jac(m, d, jacp, None, point, int(m.geom_bodyid[gid]))
    return point, jacp


def scale(a) -> float:
    return max(1.0, float(np.abs(a).max()))


def test_total_mass_agrees(robot, world):
    m_mj = float(np.sum(world.model.body_mass))
    m_pin = float(pin.computeTotalMass(robot.model))
    assert abs(m_mj - m_pin) < AGREE_TOL
    assert abs(robot.total_mass - m_pin) < AGREE_TOL
    assert 25.0 < m_pin < 40.0  # ANYmal B: about 30 kg


def test_foot_geoms_are_the_urdf_spheres(robot, world):
    for leg in FEET:
        gid = world.foot_geom[leg]
        assert gid >= 0
        assert world.model.geom_type[gid] == mujoco.mjtGeom.mjGEOM_SPHERE
        assert abs(world.model.geom_size[gid][0] - robot.foot_radius) < 1e-12


@pytest.mark.parametrize("seed", SEEDS)
def test_mass_matrix_agrees(robot, world, terms, seed):
    q, v = random_state(robot, seed)
    load_state(world, q, v)
    T = world.map.velocity_transform(q, world.model.nv)
    M_pin = terms.compute(q, v, dict.fromkeys(FEET, UP)).M
    M_from_mj = T.T @ full_mass_matrix(world) @ T
    assert np.abs(M_pin - M_from_mj).max() < AGREE_TOL * scale(M_pin)
    assert np.abs(M_pin - M_pin.T).max() < AGREE_TOL * scale(M_pin)


@pytest.mark.parametrize("seed", SEEDS)
def test_bias_forces_agree(robot, world, terms, seed):
    q, v = random_state(robot, seed)
    load_state(world, q, v)
    m, d = world.model, world.data
    T = world.map.velocity_transform(q, m.nv)
    h_pin = terms.compute(q, v, dict.fromkeys(FEET, UP)).h
    h_from_mj = T.T @ (d.qfrc_bias + full_mass_matrix(world) @ Tdot_v(q, v, m.nv))
    assert np.abs(h_pin - h_from_mj).max() < AGREE_TOL * scale(h_pin)
    # without T-dot v the base rows disagree: the test can tell the conventions apart
    assert np.abs(h_pin - T.T @ d.qfrc_bias).max() > 1e3 * AGREE_TOL


@pytest.mark.parametrize("seed", SEEDS)
def test_forward_dynamics_agree(robot, world, seed):
    """Random joint torques through MuJoCo's actuators accelerate both models alike."""
    q, v = random_state(robot, seed)
    rng = np.random.default_rng(100 + seed)
    tau_joints = rng.uniform(-20.0, 20.0, 12)  # pinocchio joint order, inside the 80 Nm limits
    load_state(world, q, v)
    m, d = world.model, world.data
    world.map.joint_torques_to_ctrl(tau_joints, d.ctrl)
    mujoco.mj_forward(m, d)
    assert d.nefc == 0  # in the air, no joint limit active: unconstrained dynamics
    T = world.map.velocity_transform(q, m.nv)
    a_pin = pin.aba(robot.model, robot.model.createData(), q, v, np.concatenate([np.zeros(6),
                                                                                tau_joints]))
    a_from_pin = T @ a_pin + Tdot_v(q, v, m.nv)
    assert np.abs(d.qacc - a_from_pin).max() < AGREE_TOL * scale(d.qacc)


@pytest.mark.parametrize("normal", [UP, TILT_15], ids=["flat", "tilt15"])
@pytest.mark.parametrize("seed", SEEDS)
def test_contact_points_and_jacobians_agree(robot, world, terms, seed, normal):
    q, v = random_state(robot, seed)
    load_state(world, q, v)
    T = world.map.velocity_transform(q, world.model.nv)
    pin_terms = terms.compute(q, v, dict.fromkeys(FEET, normal))
    for leg in FEET:
        point, jacp = mujoco_contact_point(world, leg, normal)
        assert np.abs(pin_terms.foot_pos[leg] - point).max() < AGREE_TOL, leg
        J_from_mj = jacp @ T
        assert np.abs(pin_terms.J_foot[leg] - J_from_mj).max() < AGREE_TOL, leg
        # the same material point moves alike in both simulators
        assert np.abs(pin_terms.J_foot[leg] @ v - jacp @ world.data.qvel).max() < AGREE_TOL


@pytest.mark.parametrize("seed", SEEDS)
def test_torso_pose_and_jacobian_agree(robot, world, terms, seed):
    q, v = random_state(robot, seed)
    load_state(world, q, v)
    m, d = world.model, world.data
    bid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "base")
    T = world.map.velocity_transform(q, m.nv)
    pin_terms = terms.compute(q, v, dict.fromkeys(FEET, UP))
    assert np.abs(pin_terms.base_pos - d.xpos[bid]).max() < AGREE_TOL
    assert np.abs(pin_terms.base_rot - d.xmat[bid].reshape(3, 3)).max() < AGREE_TOL
    jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    mujoco.mj_jac(m, d, jacp, jacr, d.xpos[bid], bid)
    assert np.abs(pin_terms.J_base - np.vstack([jacp, jacr]) @ T).max() < AGREE_TOL


@pytest.mark.parametrize("seed", SEEDS)
def test_state_round_trip(robot, world, seed):
    q, v = random_state(robot, seed)
    qpos, qvel = np.zeros(world.model.nq), np.zeros(world.model.nv)
    world.map.to_mujoco(q, v, qpos, qvel)
    # quaternion order: pinocchio (x, y, z, w), MuJoCo (w, x, y, z), copied, not recomputed
    assert np.array_equal(qpos[3:7], np.r_[q[6], q[3:6]])
    assert np.array_equal(qpos[:3], q[:3])
    back_q, back_v = world.map.to_pin(qpos, qvel)
    assert np.array_equal(back_q, q)
    assert np.abs(back_v - v).max() < ROUND_TRIP_TOL * scale(v)
    again_qpos, again_qvel = np.zeros_like(qpos), np.zeros_like(qvel)
    world.map.to_mujoco(back_q, back_v, again_qpos, again_qvel)
    assert np.array_equal(again_qpos, qpos)
    assert np.abs(again_qvel - qvel).max() < ROUND_TRIP_TOL * scale(qvel)


@pytest.mark.parametrize("seed", SEEDS)
def test_base_velocity_world_vs_local(robot, world, seed):
    """MuJoCo's free-joint linear velocity is world-frame, pinocchio's is base-frame;
    both angular velocities are base-frame. Checked against MuJoCo's own kinematics."""
    q, v = random_state(robot, seed)
    load_state(world, q, v)
    m, d = world.model, world.data
    bid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "base")
    R = d.xmat[bid].reshape(3, 3)
    quat = d.xquat[bid]  # (w, x, y, z)
    assert np.abs(quat - np.r_[q[6], q[3:6]]).max() < AGREE_TOL or np.abs(
        quat + np.r_[q[6], q[3:6]]).max() < AGREE_TOL
    jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    mujoco.mj_jac(m, d, jacp, jacr, d.xpos[bid], bid)
    assert np.abs(jacp @ d.qvel - R @ v[:3]).max() < AGREE_TOL * scale(v)
    assert np.abs(jacr @ d.qvel - R @ v[3:6]).max() < AGREE_TOL * scale(v)
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q, v)
    twist = pin.getFrameVelocity(robot.model, data, robot.base_frame,
                                 pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    assert np.abs(twist.linear - jacp @ d.qvel).max() < AGREE_TOL * scale(v)
    assert np.abs(twist.angular - jacr @ d.qvel).max() < AGREE_TOL * scale(v)


@pytest.mark.parametrize("name", JOINTS)
def test_joint_torque_lands_on_the_named_actuator(robot, world, name):
    """A torque on pinocchio joint `name` drives MuJoCo's actuator and joint `name`."""
    m, d = world.model, world.data
    q, v = random_state(robot, 0)
    load_state(world, q, v)
    tau_joints = np.zeros(12)
    tau_joints[robot.joint_names.index(name)] = 1.0
    d.ctrl[:] = 0.0
    world.map.joint_torques_to_ctrl(tau_joints, d.ctrl)
    mujoco.mj_forward(m, d)
    (active,) = np.flatnonzero(d.ctrl)
    assert m.actuator(int(active)).name == name
    jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
    expected = np.zeros(m.nv)
    expected[m.jnt_dofadr[jid]] = 1.0
    assert np.abs(d.qfrc_actuator - expected).max() < 1e-12
    # and in pinocchio's coordinates it is the unit force at the joint's v index
    T = world.map.velocity_transform(q, m.nv)
    tau_pin = np.zeros(18)
    tau_pin[robot.joint_v_index[name]] = 1.0
    assert np.abs(T.T @ d.qfrc_actuator - tau_pin).max() < 1e-12
    # the joint angle too is found by name
    q2 = q.copy()
    q2[robot.model.joints[robot.model.getJointId(name)].idx_q] = 0.321
    qpos, qvel = np.zeros(m.nq), np.zeros(m.nv)
    world.map.to_mujoco(q2, v, qpos, qvel)
    assert qpos[m.jnt_qposadr[jid]] == 0.321


def test_pinocchio_and_mujoco_joint_orders_differ(robot, world):
    """The maps are not the identity (so the name tests above test something)."""
    mj_order = tuple(world.model.actuator(i).name for i in range(world.model.nu))
    assert sorted(mj_order) == sorted(robot.joint_names) == sorted(JOINTS)
    assert mj_order != robot.joint_names


def _material_point_velocity_fd(robot, q, v, leg, point):
    """d/dt of the point fixed to the foot body that is at `point` at t = 0."""
    model, data = robot.model, robot.model.createData()
    fid = robot.foot_frames[leg]
    pin.framesForwardKinematics(model, data, q)
    local = data.oMf[fid].actInv(point)
    ends = []
    for sign in (1.0, -1.0):
        pin.framesForwardKinematics(model, data, pin.integrate(model, q, sign * FD_STEP * v))
        ends.append(data.oMf[fid].act(local))
    return (ends[0] - ends[1]) / (2 * FD_STEP)


@pytest.mark.parametrize("normal", [UP, TILT_15], ids=["flat", "tilt15"])
@pytest.mark.parametrize("seed", SEEDS)
def test_drift_matches_finite_difference_of_J_v(robot, terms, seed, normal):
    """J-dot q-dot = d/dt [J(q(t)) v] along q(t) = q (+) t v (v constant, v-dot = 0)."""
    q, v = random_state(robot, seed)
    normals = dict.fromkeys(FEET, normal)
    now = terms.compute(q, v, normals)
    drift = {leg: now.drift_foot[leg].copy() for leg in FEET}
    drift_base = now.drift_base.copy()
    J_now = {leg: now.J_foot[leg].copy() for leg in FEET}
    points = {leg: now.foot_pos[leg].copy() for leg in FEET}
    ahead = terms.compute(pin.integrate(robot.model, q, FD_STEP * v), v, normals)
    Jv_ahead = {leg: ahead.J_foot[leg] @ v for leg in FEET}
    Jb_ahead = ahead.J_base @ v
    behind = terms.compute(pin.integrate(robot.model, q, -FD_STEP * v), v, normals)
    for leg in FEET:
        fd = (Jv_ahead[leg] - behind.J_foot[leg] @ v) / (2 * FD_STEP)
        assert np.abs(fd - drift[leg]).max() < FD_TOL, leg
        assert np.abs(drift[leg]).max() > 1e3 * FD_TOL  # a non-trivial drift
        # J_foot is the velocity of the material point at the contact
        fd_vel = _material_point_velocity_fd(robot, q, v, leg, points[leg])
        assert np.abs(fd_vel - J_now[leg] @ v).max() < FD_TOL, leg
    fd_base = (Jb_ahead - behind.J_base @ v) / (2 * FD_STEP)
    assert np.abs(fd_base - drift_base).max() < FD_TOL


@pytest.mark.parametrize("seed", SEEDS)
def test_drift_along_a_simulated_motion(robot, world, terms, seed):
    """Along MuJoCo's own integration (v changes): d/dt [J v] = J v-dot + J-dot v."""
    m, d = world.model, world.data
    q, v = random_state(robot, seed)
    load_state(world, q, v)
    normals = dict.fromkeys(FEET, UP)
    dt = 1e-5
    saved = m.opt.timestep, m.opt.integrator
    try:
        m.opt.timestep = dt
        m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
        states = []
        for _ in range(2):
            states.append(world.map.to_pin(d.qpos, d.qvel))
            mujoco.mj_step(m, d)
        states.append(world.map.to_pin(d.qpos, d.qvel))
    finally:
        m.opt.timestep, m.opt.integrator = saved
    (q0, v0), (q1, v1), (q2, v2) = states
    mid = terms.compute(q1, v1, normals)
    J_mid = {leg: mid.J_foot[leg].copy() for leg in FEET}
    drift = {leg: mid.drift_foot[leg].copy() for leg in FEET}
    vdot = (v2 - v0) / (2 * dt)
    Jv = {}
    for qs, vs in ((q0, v0), (q2, v2)):
        t = terms.compute(qs, vs, normals)
        for leg in FEET:
            Jv.setdefault(leg, []).append(t.J_foot[leg] @ vs)
    for leg in FEET:
        acc_fd = (Jv[leg][1] - Jv[leg][0]) / (2 * dt)
        assert np.abs(acc_fd - (J_mid[leg] @ vdot + drift[leg])).max() < FD_TOL, leg
        assert np.abs(acc_fd - J_mid[leg] @ vdot).max() > 1e3 * FD_TOL  # drift matters


@pytest.mark.parametrize("seed", SEEDS)
def test_model_error_knobs_change_the_controller_model_only(robot, seed):
    """mass_scale scales M and h (linear in the masses); com_offset moves the whole-body
    CoM by m_base / m offset; gravity_scale removes that share of g from h."""
    q, v = random_state(robot, seed)
    normals = dict.fromkeys(FEET, UP)
    nominal = TermsComputer(robot).compute(q, v, normals)
    scaled = TermsComputer(robot, perturbed_model(robot, ModelErrors(mass_scale=0.9)))
    terms = scaled.compute(q, v, normals)
    assert np.abs(terms.M - 0.9 * nominal.M).max() < AGREE_TOL * scale(nominal.M)
    assert np.abs(terms.h - 0.9 * nominal.h).max() < AGREE_TOL * scale(nominal.h)
    offset = np.array([0.02, -0.01, 0.005])
    moved = perturbed_model(robot, ModelErrors(com_offset=tuple(offset)))
    com0 = pin.centerOfMass(robot.model, robot.model.createData(), q)
    com1 = pin.centerOfMass(moved, moved.createData(), q)
    R = pin.Quaternion(np.array(q[3:7])).normalized().toRotationMatrix()
    share = robot.model.inertias[1].mass / robot.total_mass
    assert np.abs(com1 - com0 - share * R @ offset).max() < AGREE_TOL
    assert robot.model.inertias[1].mass == pytest.approx(moved.inertias[1].mass)
    half = TermsComputer(robot).compute(q, v, normals, gravity_scale=0.5)
    assert np.abs(half.h - (nominal.h - 0.5 * nominal.g)).max() < AGREE_TOL * scale(nominal.h)
    still = TermsComputer(robot).compute(q, np.zeros(18), normals, gravity_scale=0.0)
    assert np.abs(still.h).max() < AGREE_TOL
