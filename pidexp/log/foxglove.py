"""The run's 3D channels in Foxglove's well-known protobuf schemas (foxglove-sdk).

Channels written by `FoxgloveScene` (alongside pidexp's own, `pidexp.log.mcapfile`):

- ``/tf`` (foxglove.FrameTransforms), every `SceneRates.tf_period`: the kinematic tree,
  world -> base -> each link from its parent (MuJoCo's bodies, named as the URDF's
  links), at the tick's state; written with each block of the tick log;
- ``/joint_states`` (foxglove.JointStates), at the same rate: each joint by name, its
  angle [rad], rate [rad/s] and applied torque [Nm];
- ``/scene/robot`` (foxglove.SceneUpdate), at t = 0 and every `SceneRates.robot_period`:
  the robot's collision primitives attached to the link frames, and the terrain;
- ``/scene/forces`` (foxglove.SceneUpdate), every `SceneRates.forces_period`: measured
  contact-force arrows, the friction cone at each stance foot (a cylinder with a zero
  bottom radius, coloured by usage), push arrows, actual and desired torso / swing-foot
  spheres.

The primitives they are made of: `pidexp.log.primitives`.
"""

from __future__ import annotations

from typing import NamedTuple

import foxglove
import mujoco
import numpy as np
from foxglove.channels import FrameTransformsChannel, JointStatesChannel, SceneUpdateChannel
from foxglove.messages import (
    FrameTransform, FrameTransforms, JointState, JointStates, Quaternion, SceneUpdate, Vector3,
)

from pidexp.log.overlays import foot_overlays, push_arrows
from pidexp.model.robot import FEET
from pidexp.sim.world import FootContact
from pidexp.log.primitives import (
    arrow, cone, entity, geom_primitives, sphere, stamp, vec,
)

TOPIC_TF = "/tf"
TOPIC_JOINTS = "/joint_states"
TOPIC_ROBOT = "/scene/robot"
TOPIC_FORCES = "/scene/forces"
WORLD = "world"
FORCE_SCALE = 0.003  # [m/N] contact-force arrows
PUSH_SCALE = 0.006  # [m/N] push arrows


class SceneBlock(NamedTuple):
    """What the scene messages show of a block of the tick log (rows: ticks, feet in
    FEET order): the references and MuJoCo's foot contacts of each tick."""

    stance: np.ndarray  # (n, 4) bool: a stance foot
    swing_leg: list  # (n,) the swing leg's name, None without one
    swing_target: np.ndarray  # (n, 3) [m] the swing-foot reference (NaN without one)
    torso_target: np.ndarray  # (n, 3) [m] the torso position reference
    in_contact: np.ndarray  # (n, 4) bool
    force: np.ndarray  # (n, 4, 3) [N] measured, world
    frame: np.ndarray  # (n, 4, 3, 3) first contact's frame, rows t1, t2, n
    cone: np.ndarray  # (n, 4) measured cone usage (NaN without contact)


class SceneRates(NamedTuple):
    """[s] between messages of each 3D channel."""

    tf_period: float = 0.01  # 100 Hz: /tf and /joint_states
    forces_period: float = 0.04  # 25 Hz
    robot_period: float = 1.0  # the static geometry, repeated for viewers that seek


ROBOT_RGBA = {"base": (0.86, 0.42, 0.20, 0.6), "FOOT": (0.08, 0.08, 0.08, 1.0),
              "ADAPTER": (0.50, 0.50, 0.53, 0.5)}
LINK_RGBA = (0.32, 0.32, 0.35, 1.0)
TERRAIN_RGBA = (0.75, 0.75, 0.72, 1.0)
GRF_RGBA = (0.0, 0.8, 1.0, 1.0)
PUSH_RGBA = (0.9, 0.05, 0.85, 1.0)
ACTUAL_RGBA = (0.12, 0.47, 0.71, 1.0)
DESIRED_RGBA = (0.84, 0.15, 0.16, 1.0)
SHELL_RGBA = (0.12, 0.47, 0.71, 0.45)


class KinematicTree:
    """Each body's pose in its parent's frame from MuJoCo's qpos, as mj_kinematics
    composes it: the free base at (qpos[:3], qpos[3:7]); each other body at its
    body_pos, turned by body_quat times its hinge's rotation (qpos - qpos0 about
    jnt_axis; a hinge at the body's origin). The tree this robot has; another raises."""

    def __init__(self, model: mujoco.MjModel):
        bodies = range(2, model.nbody)
        for b in (1, *bodies):
            kind = mujoco.mjtJoint.mjJNT_FREE if b == 1 else mujoco.mjtJoint.mjJNT_HINGE
            j = model.body_jntadr[b]
            if model.body_jntnum[b] != 1 or model.jnt_type[j] != kind or (
                    b > 1 and np.any(model.jnt_pos[j])):
                raise ValueError(f"body {model.body(b).name}: not one hinge at its origin")
        joints = np.array([model.body_jntadr[b] for b in bodies])
        self.qposadr = model.jnt_qposadr[joints]
        self.qpos0 = model.qpos0[self.qposadr]
        self.axis = model.jnt_axis[joints]  # (m, 3)
        self.pos = model.body_pos[list(bodies)]  # (m, 3)
        self.quat = model.body_quat[list(bodies)]  # (m, 4) w x y z

    def poses(self, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Translations (n, nbody - 1, 3) and quaternions (n, nbody - 1, 4) w x y z of
        MuJoCo configurations `qpos` (n, nq), the base first."""
        half = 0.5 * (qpos[:, self.qposadr] - self.qpos0)  # (n, m)
        c = np.cos(half)[:, :, None]
        s = np.sin(half)[:, :, None] * self.axis  # (n, m, 3)
        w1, v1 = self.quat[:, :1], self.quat[:, 1:]
        # body_quat * (c, s): (w1 c - v1.s, w1 s + c v1 + v1 x s)
        ax, ay, az = v1[:, 0], v1[:, 1], v1[:, 2]
        bx, by, bz = s[..., 0], s[..., 1], s[..., 2]
        cross = np.stack([ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx], axis=-1)
        quat = np.concatenate([w1 * c - np.sum(v1 * s, axis=-1, keepdims=True),
                               w1 * s + c * v1 + cross], axis=-1)
        n = len(qpos)
        positions = np.concatenate([qpos[:, None, :3], np.broadcast_to(self.pos, (n, *self.pos.shape))],
                                   axis=1)
        return positions, np.concatenate([qpos[:, None, 3:7], quat], axis=1)


class FoxgloveScene:
    """The /tf, /joint_states and /scene/* messages of a `Simulation`'s ticks."""

    def __init__(self, sim, context: foxglove.Context, rates: SceneRates = SceneRates()):
        self.sim = sim
        self.rates = rates
        self.model = model = sim.world.model
        self.data = mujoco.MjData(model)
        self.bodies = [(i, model.body(i).name) for i in range(1, model.nbody)]
        self.parent = np.array([model.body_parentid[i] for i, _ in self.bodies])
        names = ["world", *(name for _, name in self.bodies)]
        self.frame_pairs = [(WORLD if p == 0 else names[p], name)
                            for p, (_, name) in zip(self.parent, self.bodies)]
        self.foot_geom = dict(sim.world.foot_geom)
        self.mu = sim.cfg.sim.friction
        self.base_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "base")
        self.push_body = {p.body: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, p.body)
                          for p in sim.pushes}
        self.joint_names = list(sim.robot.joint_names)
        self.tree = KinematicTree(model)
        # the links' translations in their parents' frames never change: built once (the
        # SDK's messages are immutable, so one object serves every /tf message)
        self._link_translations = [vec(p) for p in self.tree.pos]
        self.next_tf = self.next_forces = self.next_robot = 0.0
        self._static: list | None = None  # the static scene's entities (`static_scene`)
        self.tf = FrameTransformsChannel(TOPIC_TF, context=context)
        self.joints = JointStatesChannel(TOPIC_JOINTS, context=context)
        self.robot = SceneUpdateChannel(TOPIC_ROBOT, context=context)
        self.forces_channel = SceneUpdateChannel(TOPIC_FORCES, context=context)

    def log_block(self, times: list[float], q: np.ndarray, v: np.ndarray,
                  tau_joints: np.ndarray, scene: SceneBlock) -> None:
        """Every 3D message due in a block of the tick log (times [s]; the block's states
        (n, nq), (n, nv) in pinocchio's convention, torques (n, 12), what its scenes
        show): /tf and /joint_states, /scene/forces and /scene/robot, each at its rate,
        from the block's rows while their code and data are in cache (a tick of the loop
        does none of it)."""
        rates = self.rates
        tf, forces, robot = [], [], []
        for i, t in enumerate(times):
            due = t + 1e-9
            if due >= self.next_tf:
                tf.append(i)
                self.next_tf += rates.tf_period
            if due >= self.next_forces:
                forces.append(i)
                self.next_forces += rates.forces_period
            if due >= self.next_robot:
                robot.append(i)
                self.next_robot += rates.robot_period
        if not (tf or forces or robot):
            return
        scenes = sorted({*tf, *forces})
        qpos = np.empty((len(scenes), self.model.nq))  # MuJoCo's qpos: q's entries, permuted
        qpos[:, self.sim.world.map.q_from_qpos] = q[scenes]
        at = dict(zip(scenes, qpos))
        if tf:
            positions, quats = self.tree.poses(qpos[[scenes.index(i) for i in tf]])
            for k, i in enumerate(tf):
                t = times[i]
                ns = int(round(t * 1e9))
                self.tf.log(self.transforms(t, positions[k], quats[k]), log_time=ns)
                self.joints.log(self.joint_states(t, q[i], v[i], tau_joints[i]), log_time=ns)
        for i in forces:
            t = times[i]
            self.data.qpos[:] = at[i]
            mujoco.mj_kinematics(self.model, self.data)  # positions only: qvel is not read
            self.forces_channel.log(self.forces(t, scene, i), log_time=int(round(t * 1e9)))
        for i in robot:
            t = times[i]
            self.robot.log(self.static_scene(t), log_time=int(round(t * 1e9)))

    def transforms(self, t: float, positions: np.ndarray, quats: np.ndarray) -> FrameTransforms:
        """The kinematic tree from each body's pose in its parent's frame (`KinematicTree`)."""
        ts = stamp(t)
        x, y, z = positions[0].tolist()  # the base's; each link's is its constant body_pos
        translations = [Vector3(x=x, y=y, z=z), *self._link_translations]
        transforms = []
        for (parent, child), translation, (w, qx, qy, qz) in zip(
                self.frame_pairs, translations, quats.tolist()):
            transforms.append(FrameTransform(
                timestamp=ts, parent_frame_id=parent, child_frame_id=child,
                translation=translation, rotation=Quaternion(x=qx, y=qy, z=qz, w=w)))
        return FrameTransforms(transforms=transforms)

    def joint_states(self, t: float, q: np.ndarray, v: np.ndarray,
                     tau_joints: np.ndarray) -> JointStates:
        ts = stamp(t)
        return JointStates(timestamp=ts, joints=[
            JointState(name=name, position=a, velocity=w, effort=e)
            for name, a, w, e in zip(self.joint_names, q[7:].tolist(), v[6:].tolist(),
                                     tau_joints.tolist())])

    def static_scene(self, t: float) -> SceneUpdate:
        """The terrain and the robot's primitives on their frames (the primitives, which
        never change, built once per run: foxglove-sdk's message objects are immutable
        and can be logged in any number of messages)."""
        if self._static is None:
            self._static = self._static_entities()
        return SceneUpdate(entities=[entity(t, frame, eid, True, **prims)
                                     for frame, eid, prims in self._static])

    def _static_entities(self) -> list[tuple[str, str, dict[str, list]]]:
        """(frame, entity id, primitives) of the terrain and each robot body."""
        model = self.model
        world_geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == 0]
        entities = [(WORLD, "terrain", geom_primitives(model, world_geoms, TERRAIN_RGBA))]
        feet = set(self.foot_geom.values())
        for i, name in self.bodies:
            geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == i]
            if not geoms:
                continue
            part = "base" if name == "base" else name.split("_")[-1]
            prims = geom_primitives(model, [g for g in geoms if g not in feet],
                                    ROBOT_RGBA.get(part, LINK_RGBA))
            foot = geom_primitives(model, [g for g in geoms if g in feet], ROBOT_RGBA["FOOT"])
            prims = {k: prims[k] + foot[k] for k in prims}
            entities.append((name, f"robot/{name}", prims))
        return entities

    def forces(self, t: float, scene: SceneBlock, i: int) -> SceneUpdate:
        """The feet's contact forces and cones, the swing foot, the torso and the pushes
        of tick `i` of a block (the state in `self.data`, kinematics done)."""
        contacts = {leg: FootContact(bool(scene.in_contact[i, k]), scene.force[i, k],
                                     scene.frame[i, k], float(scene.cone[i, k]))
                    for k, leg in enumerate(FEET)}
        swing_leg = scene.swing_leg[i]
        target = scene.swing_target[i]
        stance = [leg for leg, on in zip(FEET, scene.stance[i].tolist()) if on]
        arrows, cylinders, spheres = [], [], []
        for foot in foot_overlays(self.sim, self.data, self.foot_geom, stance, swing_leg,
                                  target if np.isfinite(target).all() else None, contacts):
            if foot.stance:
                cylinders.append(cone(foot.point, foot.normal, self.mu, foot.usage))
                if foot.force is not None:
                    a = arrow(foot.point, FORCE_SCALE * foot.force, GRF_RGBA)
                    if a is not None:
                        arrows.append(a)
            if foot.swing:  # a translucent shell around the foot, the target inside
                spheres.append(sphere(foot.centre, 0.084, SHELL_RGBA))
                if foot.target is not None:
                    spheres.append(sphere(foot.target, 0.036, DESIRED_RGBA))
        spheres.append(sphere(self.data.xpos[self.base_id], 0.06, ACTUAL_RGBA))
        spheres.append(sphere(scene.torso_target[i], 0.06, DESIRED_RGBA))
        pushes = self.sim.pushes_during(swing_leg)
        for at, force in push_arrows(self.sim, self.data, t, self.push_body, pushes):
            a = arrow(at - PUSH_SCALE * force, PUSH_SCALE * force, PUSH_RGBA, 0.03)
            if a is not None:
                arrows.append(a)
        return SceneUpdate(entities=[entity(t, WORLD, "forces", arrows=arrows,
                                            cylinders=cylinders, spheres=spheres)])
