"""The walk's foot kinematics (pidexp.gait's FeetKinematics, the walk scenario's feet):
contact points and foot velocities against pinocchio's frames, the slip velocity of the
material point (a rolling foot does not slide) and the walk's one feet call against its
separate calls."""

from __future__ import annotations

import numpy as np

from pidexp.model.robot import FEET
from pidexp.orchestration.runner import Simulation
from _gait_inputs import walk_config


def test_walk_feet_match_pinocchio_frames():
    """The walk's contact points and foot velocities (one computeJointJacobians and a
    compiled call) against pinocchio's frame placements and LOCAL_WORLD_ALIGNED frame
    velocities, on random states and tilted normals."""
    import pinocchio as pin

    sim = Simulation(walk_config(1.0))
    scenario, robot = sim.scenario, sim.robot
    model, data = robot.model, robot.model.createData()
    rng = np.random.default_rng(2)
    for _ in range(10):
        q = scenario.q0.copy()
        q[7:] += rng.normal(0.0, 0.3, 12)
        q[3:7] = pin.Quaternion(pin.exp3(rng.normal(0.0, 0.3, 3))).coeffs()
        v = rng.normal(0.0, 2.0, model.nv)
        n = rng.normal([0.0, 0.0, 1.0], 0.2)
        scenario.normals = {leg: n / np.linalg.norm(n) for leg in FEET}
        pos, vel = scenario._feet(q, v)
        pin.forwardKinematics(model, data, q, v)
        pin.updateFramePlacements(model, data)
        for leg in FEET:
            fid = robot.foot_frames[leg]
            expected = data.oMf[fid].translation - robot.foot_radius * scenario.normals[leg]
            twist = pin.getFrameVelocity(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            np.testing.assert_allclose(pos[leg], expected, rtol=0, atol=1e-13)
            np.testing.assert_allclose(vel[leg], twist.linear, rtol=0, atol=1e-12)


def test_slip_velocity_is_the_material_points_not_the_lowest_points():
    """A foot that rolls does not slide: the whole robot turning about LF's contact point
    (about a horizontal axis, as a foot sphere rolls) moves LF's lowest point by
    omega x r n but its material point there not at all; the robot translating
    horizontally slides every foot at that speed, vertical motion not counted."""
    import pinocchio as pin

    sim = Simulation(walk_config(1.0))
    scenario, robot = sim.scenario, sim.robot
    q = scenario.q0.copy()
    n = np.array([0.0, 0.0, 1.0])
    normals = {leg: n for leg in FEET}
    feet, _ = scenario._feet(q, np.zeros(robot.model.nv), normals=normals)
    R = pin.Quaternion(q[3:7]).toRotationMatrix()
    omega = np.array([0.0, 0.8, 0.0])  # [rad/s] world
    v = np.zeros(robot.model.nv)
    v[:3] = R.T @ np.cross(omega, q[:3] - feet["LF"])  # pinocchio: base-frame twist
    v[3:6] = R.T @ omega
    _, vel = scenario._feet(q, v, normals=normals)
    rolling = np.cross(omega, robot.foot_radius * n)
    np.testing.assert_allclose(vel["LF"], rolling, atol=1e-12)  # the lowest point moves
    assert np.linalg.norm(rolling) > 0.02
    slip = scenario._kinematics.slip_velocity(q, v, "LF", normals)
    np.testing.assert_allclose(slip, 0.0, atol=1e-12)  # the material point does not
    v = np.zeros(robot.model.nv)
    v[:3] = R.T @ np.array([0.05, -0.02, 0.3])
    for leg in FEET:
        np.testing.assert_allclose(scenario._kinematics.slip_velocity(q, v, leg, normals),
                                   [0.05, -0.02, 0.0], atol=1e-12)


def _random_state(scenario, robot, rng, joint_sd: float, normal_sd: float):
    """q (the walk's start with its joints moved by N(0, joint_sd) rad), v ~ N(0, 0.5) and
    a unit terrain normal per foot tilted by N(0, normal_sd) per component."""
    q = scenario.q0.copy()
    q[7:] += rng.normal(0.0, joint_sd, 12)
    v = rng.normal(0.0, 0.5, robot.model.nv)
    normals = {}
    for leg in FEET:
        n = np.array([0.0, 0.0, 1.0]) + rng.normal(0.0, normal_sd, 3)
        normals[leg] = n / np.linalg.norm(n)
    return q, v, normals

def test_slip_velocity_matches_pinocchios_frame_velocity():
    """The slip velocity (from the TermsComputer's compiled contact kinematics) is, at a
    random state and tilted normals, pinocchio's own: the foot frame's velocity (LOCAL_WORLD_
    ALIGNED, at the sphere centre) plus omega x d to the point d = -r n, less its part along n."""
    import pinocchio as pin

    sim = Simulation(walk_config(1.0))
    scenario, robot = sim.scenario, sim.robot
    q, v, normals = _random_state(scenario, robot, np.random.default_rng(3), 0.1, 0.2)
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q, v)
    pin.updateFramePlacements(robot.model, data)
    for leg in FEET:
        twist = pin.getFrameVelocity(robot.model, data, robot.foot_frames[leg],
                                     pin.LOCAL_WORLD_ALIGNED)
        n = normals[leg]
        point = twist.linear + np.cross(twist.angular, -robot.foot_radius * n)
        expected = point - (point @ n) * n
        assert np.linalg.norm(expected) > 0.05
        np.testing.assert_allclose(scenario._kinematics.slip_velocity(q, v, leg, normals),
                                   expected, atol=1e-12)


def test_the_walks_one_feet_call_gives_contacts_and_slips_as_their_own_calls():
    """`FeetKinematics.feet` (the walk's per tick: one computeJointJacobians) gives, at
    random states and tilted normals, exactly what `contacts` and `slip_velocities` give
    (the same floats: the walk's log must not change)."""
    sim = Simulation(walk_config(1.0))
    scenario, robot = sim.scenario, sim.robot
    kinematics = scenario._kinematics
    rng = np.random.default_rng(5)
    for _ in range(20):
        q, v, normals = _random_state(scenario, robot, rng, 0.2, 0.3)
        now = kinematics.feet(q, v, normals)
        pos, vel = kinematics.contacts(q, v, normals)
        slips = kinematics.slip_velocities(q, v, normals)
        for k, leg in enumerate(FEET):
            assert now.pos[k].tolist() == pos[leg].tolist()
            assert now.vel[k].tolist() == vel[leg].tolist()
            assert now.slip[k].tolist() == slips[leg].tolist()
        assert np.linalg.norm(now.slip - now.vel) > 0.01  # two different velocities
        # the log's feet (contact points, material points' velocities): the same floats
        points, velocities, _, _ = kinematics._terms.contact_kinematics(q, v, normals)
        assert now.pos.tolist() == points.tolist()
        assert now.material.tolist() == velocities.tolist()


def test_a_walks_log_copies_the_feet_its_references_computed(tmp_path):
    """The walk's tick log takes each tick's contact points and velocities from the walk's
    own feet call (`tick_feet`, at the logged state), and they equal what the log computes
    a block at a time from the logged states (`contact_kinematics_of`)."""
    from pidexp.config import load_config_dict
    from pidexp.log.recorder import RunFiles

    cfg = load_config_dict({"scenario": "walk", "duration": 1.2, "log": {"writer": "inline"}},
                           "walk_log_feet")
    sim = Simulation(cfg)
    with RunFiles(sim, tmp_path, sim.controller.layout.signals) as files:
        for i in range(sim.ticks):
            t, ref, out, _, wrench = sim.tick(contacts=False)
            files.record(t, ref, out.values, out.tau_joints, wrench)
            if i == 0:  # in the row at its tick, before any block is written
                pos = files.log.log.slot("feet", "pos").columns
                assert sim.scenario.tick_feet[0] is sim.state_at_tick[0]
                assert np.isfinite(files.log.log._block[0, pos]).all()
        files.flush()
        rows, _, _ = files.log.all_rows()
    files.close()  # (the `with` asks for the close; the run's `close` waits for it)
    view = files.log.view
    assert {"stand", "shift", "swing"} <= set(files.log._all_texts["gait_phase"])
    pos, vel = sim.kinematics.contact_kinematics_of(
        view(rows, "state", "q"), view(rows, "state", "v"), view(rows, "reference", "normal"))
    assert view(rows, "feet", "pos").tolist() == pos.tolist()
    assert view(rows, "feet", "vel").tolist() == vel.tolist()
