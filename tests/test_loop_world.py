"""The loop's faster World paths compute what the step-by-step ones did, bit for bit.

The references below are the straightforward forms of each computation (one Python
object per MuJoCo contact, pushes set before every physics step); the World's fast
paths must agree with them exactly, since every value ends up in the CSV at full
precision.
"""

from pathlib import Path

import mujoco
import numpy as np
import pytest

from pidexp.config import load_config, load_config_dict
from pidexp.model.robot import FEET
from pidexp.orchestration.runner import Simulation
from pidexp.sim.contacts import FootContactBlock

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def reference_foot_contacts(world) -> dict:
    """Contact by contact: sum each foot's contact forces, first contact's frame; the cone
    usage of a foot with several contacts the largest of those carrying a force, each in
    its own frame."""
    force = {leg: np.zeros(3) for leg in FEET}
    frame = {}
    own = {leg: [] for leg in FEET}  # each contact's usage, where it carries a force
    local = np.zeros(6)
    for i in range(world.data.ncon):
        con = world.data.contact[i]
        for geom, sign in ((con.geom2, 1.0), (con.geom1, -1.0)):
            leg = world._leg_of_geom.get(int(geom))
            if leg is None:
                continue
            mujoco.mj_contactForce(world.model, world.data, i, local)
            R = con.frame.reshape(3, 3)
            force[leg] += sign * (R.T @ local[:3])
            carries = local[0] > 1e-9 or np.hypot(local[1], local[2]) > 1e-9
            own[leg].append(None if not carries else
                            float(np.hypot(local[1], local[2]) / (world.friction * local[0]))
                            if local[0] > 1e-9 else float("inf"))
            if leg not in frame:
                frame[leg] = np.vstack([sign * R[1], R[2], sign * R[0]])
    out = {}
    for leg in FEET:
        if leg in frame:
            f = frame[leg] @ force[leg]
            usage = (float(np.hypot(f[0], f[1]) / (world.friction * f[2]))
                     if f[2] > 1e-9 else float("inf"))
            carrying = [u for u in own[leg] if u is not None]
            if len(own[leg]) >= 2 and carrying:
                usage = max(carrying)
            out[leg] = (True, force[leg], frame[leg], usage)
        else:
            out[leg] = (False, np.zeros(3), np.eye(3), float("nan"))
    return out


def reference_step(world, tau, n_steps, pushes) -> None:
    """Pushes set before every physics step, with numpy arithmetic throughout; the time
    the world's count of steps over its rate."""
    data = world.data
    world.map.joint_torques_to_ctrl(tau, data.ctrl)
    for _ in range(n_steps):
        t = world.steps / world.rate
        data.xfrc_applied[:] = 0.0
        for push in pushes:
            if not push.active(t):
                continue
            bid = mujoco.mj_name2id(world.model, mujoco.mjtObj.mjOBJ_BODY, push.body)
            point = data.xpos[bid] + data.xmat[bid].reshape(3, 3) @ push.offset
            lx, ly, lz = point - data.xipos[bid]
            fx, fy, fz = push.force
            data.xfrc_applied[bid, :3] += push.force
            data.xfrc_applied[bid, 3:] += push.torque + np.array(
                [ly * fz - lz * fy, lz * fx - lx * fz, lx * fy - ly * fx])
        mujoco.mj_step(world.model, data)
        world.steps += 1
        data.time = world.steps / world.rate


@pytest.fixture(scope="module")
def walk_on_blocks():
    """Fig. 9's walk among blocks, its first steps."""
    return load_config(CONFIGS / "fig09_rough_terrain.yaml", ["duration=1.5"])


def test_foot_contacts_match_the_contact_by_contact_sum(walk_on_blocks):
    sim = Simulation(walk_on_blocks)
    seen = 0
    for _ in range(sim.ticks):
        sim.tick()
        fast, ref = sim.world.foot_contacts(), reference_foot_contacts(sim.world)
        for leg in FEET:
            got = fast[leg]
            assert (got.in_contact, got.force.tobytes(), got.frame.tobytes(), repr(got.cone_usage)) \
                == (ref[leg][0], ref[leg][1].tobytes(), ref[leg][2].tobytes(), repr(ref[leg][3]))
            seen += got.in_contact
    assert seen > 0


def test_foot_contacts_on_block_edges_match_too():
    """Standing among small blocks: the feet are geom1 of their block contacts (the
    frame flips) and some touch two geoms at once (a sum of several contacts)."""
    cfg = load_config_dict({"duration": 0.5, "terrain": {
        "kind": "blocks", "seed": 3, "blocks": {"count": 60, "height": [0.01, 0.03],
                                                "size": [0.05, 0.12],
                                                "region": [-0.6, 0.6, -0.4, 0.4]}}}, "edges")
    sim = Simulation(cfg)
    flipped = several = 0
    block = FootContactBlock(sim.world.data, sim.world._leg_index, sim.world.friction,
                             capacity=4)  # it grows
    per_tick = []
    for _ in range(sim.ticks):
        sim.tick()
        block.gather()
        per_tick.append(sim.world.foot_contacts())
        last = block.last()  # the tick just gathered: the same bits
        assert [a.tobytes() for a in last] == [a.tobytes() for a in (
            per_tick[-1].in_contact, per_tick[-1].force, per_tick[-1].frame,
            per_tick[-1].several_usage)]
        found = sim.world._foot_contact_list(sim.world.data.contact.geom)
        legs = [leg for _, leg, _ in found]
        flipped += any(sign < 0 for _, _, sign in found)
        several += len(set(legs)) < len(legs)
        fast, ref = sim.world.foot_contacts(), reference_foot_contacts(sim.world)
        for leg in FEET:
            got = fast[leg]
            assert (got.in_contact, got.force.tobytes(), got.frame.tobytes(), repr(got.cone_usage)) \
                == (ref[leg][0], ref[leg][1].tobytes(), ref[leg][2].tobytes(), repr(ref[leg][3]))
    assert flipped > 0 and several > 0
    # the tick log's block form: the same bits, tick by tick
    in_contact, force, frame, several = block.take()
    assert len(in_contact) == len(per_tick) == sim.ticks
    for k, one in enumerate(per_tick):
        assert (in_contact[k].tobytes(), force[k].tobytes(), frame[k].tobytes(),
                several[k].tobytes()) == (one.in_contact.tobytes(), one.force.tobytes(),
                                          one.frame.tobytes(), one.several_usage.tobytes())
    assert np.isfinite(several).any()  # feet on two faces are judged by their own contacts
    assert len(block.take()[0]) == 0  # a new block begun


def test_step_matches_pushes_set_every_physics_step():
    pushes = [{"start": 0.0113, "duration": 0.0101, "force": [40.0, -30.0, 5.0],
               "torque": [0.0, 1.0, 0.0], "offset": [0.1, 0.0, 0.05]},  # inside ticks
              {"start": 0.015, "duration": 0.004, "force": [-7.0, 3.0, 1.0],
               "torque": [0.5, 0.0, -0.2]},  # a second push on the base meanwhile
              {"start": 0.03, "duration": 0.0025, "force": [0.0, 60.0, 0.0],
               "body": "LF_SHANK", "offset": [0.1, 0.02, -0.298]}]  # one tick, on a foot
    cfg = load_config_dict({"duration": 0.06, "disturbances": pushes}, "push")
    fast, slow = Simulation(cfg), Simulation(cfg)
    tau = np.zeros(12)
    for _ in range(fast.ticks):
        fast.world.step(tau, fast.substeps, fast.pushes)
        reference_step(slow.world, tau, slow.substeps, slow.pushes)
        for name in ("qpos", "qvel", "xfrc_applied", "time"):
            assert np.asarray(getattr(fast.world.data, name)).tobytes() \
                == np.asarray(getattr(slow.world.data, name)).tobytes()


def test_state_is_converted_after_each_step_and_returned_as_copies():
    sim = Simulation(load_config_dict({"duration": 0.05}, "state"))
    world = sim.world
    for _ in range(3):
        sim.tick()
        q, v = world.state()
        q_ref, v_ref = world.map.to_pin(world.data.qpos, world.data.qvel)
        assert q.tobytes() == q_ref.tobytes() and v.tobytes() == v_ref.tobytes()
        q[:] = 0.0  # the caller's copy
        assert world.state()[0].tobytes() == q_ref.tobytes()
    world.data.qpos[0] += 0.1  # written directly: forget_state makes state() see it
    world.forget_state()
    assert world.state()[0][0] == world.data.qpos[0]


def test_the_logs_block_of_foot_kinematics_matches_the_per_tick_call(walk_on_blocks):
    """The tick log computes the feet's contact points and velocities a block at a time
    (`contact_kinematics_of`); each equals the per-tick call at that state, bit for bit,
    also where the normals under the feet change from tick to tick."""
    sim = Simulation(walk_on_blocks)
    tilts = [np.array([np.sin(a), 0.0, np.cos(a)]) for a in (0.0, 0.1, -0.2)]
    qs, vs, normals, per_tick = [], [], [], []
    for k in range(90):
        sim.tick()
        q, v = sim.world.state()
        n = np.array([tilts[(k // 20 + j) % 3] for j in range(len(FEET))])  # runs of 20
        qs.append(q)
        vs.append(v)
        normals.append(n)
        per_tick.append(sim.kinematics.contact_kinematics(q, v, dict(zip(FEET, n)))[:2])
    pos, vel = sim.kinematics.contact_kinematics_of(np.array(qs), np.array(vs),
                                                    np.array(normals))
    for k, (p, w) in enumerate(per_tick):
        assert (pos[k].tobytes(), vel[k].tobytes()) == (p.tobytes(), w.tobytes())
