"""Foxglove's well-known schemas (JSON encoding) and the 3D scene of a run in run.mcap.

Foxglove opens an MCAP channel as a 3D scene when its schema name is one of its
well-known schemas (``foxglove.FrameTransforms``, ``foxglove.SceneUpdate``); the
JSON schemas below have the field layout of Foxglove's own (foxglove/schemas,
``schemas/jsonschema``), written out for the types used here.

Channels written by `FoxgloveScene` (alongside the ``pidexp.*`` time series):

- ``/tf`` (foxglove.FrameTransforms), every tick: world -> each robot body, from
  MuJoCo's body positions and orientations at the tick's state.
- ``/scene/robot`` (foxglove.SceneUpdate), at t = 0 and every `STATIC_PERIOD`:
  the robot's primitive geoms (cubes, spheres, cylinders) as frame-locked
  entities attached to the body frames, and the terrain in ``world``.
- ``/scene/forces`` (foxglove.SceneUpdate), every `FORCES_PERIOD`: measured contact-force
  arrows, the friction cone at each stance foot (a cylinder with a zero bottom
  radius, coloured by usage), push arrows, actual and desired torso / swing-foot
  spheres.
"""

from __future__ import annotations

import json
import math
from functools import lru_cache
from typing import Any

import mujoco
import numpy as np
import orjson

from pidexp.log.overlays import foot_overlays, push_arrows, usage_color
from pidexp.model.robot import FEET

TOPIC_TF = "/tf"
TOPIC_ROBOT = "/scene/robot"
TOPIC_FORCES = "/scene/forces"
STATIC_PERIOD = 1.0  # [s] between repeats of the static geometry
FORCES_PERIOD = 0.01  # [s] between force scenes (100 Hz: smooth playback at a quarter of the ticks)
FORCE_SCALE = 0.003  # [m/N] contact-force arrows
PUSH_SCALE = 0.006  # [m/N] push arrows
CONE_HEIGHT = 0.14  # [m]
DIGITS = 5  # decimals of positions and quaternions in the scene messages

# ----------------------------------------------------------------------------- schemas

_NUM = {"type": "number"}
_STR = {"type": "string"}
_BOOL = {"type": "boolean"}


def _obj(title: str, fields: dict[str, Any], description: str = "") -> dict:
    schema: dict[str, Any] = {"title": title, "type": "object", "properties": fields,
                              "required": list(fields)}
    if description:
        schema["description"] = description
    return schema


def _array(items: dict) -> dict:
    return {"type": "array", "items": items}


TIME = {"type": "object", "title": "time",
        "properties": {"sec": {"type": "integer", "minimum": 0},
                       "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}}}
DURATION = {"type": "object", "title": "duration",
            "properties": {"sec": {"type": "integer"},
                           "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}}}
VECTOR3 = _obj("foxglove.Vector3", {"x": _NUM, "y": _NUM, "z": _NUM})
POINT3 = _obj("foxglove.Point3", {"x": _NUM, "y": _NUM, "z": _NUM})
QUATERNION = _obj("foxglove.Quaternion", {"x": _NUM, "y": _NUM, "z": _NUM, "w": _NUM})
COLOR = _obj("foxglove.Color", {"r": _NUM, "g": _NUM, "b": _NUM, "a": _NUM},
             "RGBA, each in [0, 1]")
POSE = _obj("foxglove.Pose", {"position": VECTOR3, "orientation": QUATERNION})
FRAME_TRANSFORM = _obj("foxglove.FrameTransform", {
    "timestamp": TIME, "parent_frame_id": _STR, "child_frame_id": _STR,
    "translation": VECTOR3, "rotation": QUATERNION,
}, "A transform between two reference frames in 3D space")
FRAME_TRANSFORMS = _obj("foxglove.FrameTransforms", {"transforms": _array(FRAME_TRANSFORM)},
                        "An array of FrameTransform messages")
ARROW = _obj("foxglove.ArrowPrimitive", {
    "pose": POSE, "shaft_length": _NUM, "shaft_diameter": _NUM, "head_length": _NUM,
    "head_diameter": _NUM, "color": COLOR,
}, "Arrow; identity orientation points along +x from the pose's position (the tail)")
CUBE = _obj("foxglove.CubePrimitive", {"pose": POSE, "size": VECTOR3, "color": COLOR})
SPHERE = _obj("foxglove.SpherePrimitive", {"pose": POSE, "size": VECTOR3, "color": COLOR},
              "Sphere or ellipsoid; size is the diameter along each axis")
CYLINDER = _obj("foxglove.CylinderPrimitive", {
    "pose": POSE, "size": VECTOR3, "bottom_scale": _NUM, "top_scale": _NUM, "color": COLOR,
}, "Cylinder or truncated cone along z; bottom / top radius = scale * size / 2")
LINE = _obj("foxglove.LinePrimitive", {
    "type": {"type": "integer", "enum": [0, 1, 2],
             "description": "0 LINE_STRIP, 1 LINE_LOOP, 2 LINE_LIST"},
    "pose": POSE, "thickness": _NUM, "scale_invariant": _BOOL, "points": _array(POINT3),
    "color": COLOR, "colors": _array(COLOR), "indices": _array({"type": "integer"}),
})
KEY_VALUE = _obj("foxglove.KeyValuePair", {"key": _STR, "value": _STR})
UNUSED = {name: _array({"title": f"foxglove.{title}", "type": "object",
                        "description": "not written by pidexp (always empty)"})
          for name, title in (("triangles", "TriangleListPrimitive"),
                              ("texts", "TextPrimitive"), ("models", "ModelPrimitive"))}
SCENE_ENTITY = _obj("foxglove.SceneEntity", {
    "timestamp": TIME, "frame_id": _STR, "id": _STR, "lifetime": DURATION,
    "frame_locked": _BOOL, "metadata": _array(KEY_VALUE), "arrows": _array(ARROW),
    "cubes": _array(CUBE), "spheres": _array(SPHERE), "cylinders": _array(CYLINDER),
    "lines": _array(LINE), **UNUSED,
}, "A visual element in a 3D scene, made of primitives sharing one frame of reference")
SCENE_ENTITY_DELETION = _obj("foxglove.SceneEntityDeletion", {
    "timestamp": TIME,
    "type": {"type": "integer", "enum": [0, 1], "description": "0 MATCHING_ID, 1 ALL"},
    "id": _STR,
})
SCENE_UPDATE = _obj("foxglove.SceneUpdate", {
    "deletions": _array(SCENE_ENTITY_DELETION), "entities": _array(SCENE_ENTITY),
}, "An update to the entities displayed in a 3D scene")

SCHEMAS = {"foxglove.FrameTransforms": FRAME_TRANSFORMS, "foxglove.SceneUpdate": SCENE_UPDATE}
TOPICS = {TOPIC_TF: "foxglove.FrameTransforms", TOPIC_ROBOT: "foxglove.SceneUpdate",
          TOPIC_FORCES: "foxglove.SceneUpdate"}

# ----------------------------------------------------------------------------- messages

ROBOT_RGBA = {"base": (0.86, 0.42, 0.20, 0.6), "FOOT": (0.08, 0.08, 0.08, 1.0),
              "ADAPTER": (0.50, 0.50, 0.53, 0.5)}
LINK_RGBA = (0.32, 0.32, 0.35, 1.0)
TERRAIN_RGBA = (0.75, 0.75, 0.72, 1.0)
GRF_RGBA = {"r": 0.0, "g": 0.8, "b": 1.0, "a": 1.0}
PUSH_RGBA = {"r": 0.9, "g": 0.05, "b": 0.85, "a": 1.0}
ACTUAL_RGBA = {"r": 0.12, "g": 0.47, "b": 0.71, "a": 1.0}
DESIRED_RGBA = {"r": 0.84, "g": 0.15, "b": 0.16, "a": 1.0}
SHELL_RGBA = {**ACTUAL_RGBA, "a": 0.45}
_IDENTITY = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}
_X, _Z = (1.0, 0.0, 0.0), (0.0, 0.0, 1.0)


def stamp(t: float) -> dict:
    """Simulated time [s] -> Foxglove ``time`` {sec, nsec}."""
    ns = int(round(t * 1e9))
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def color(rgba) -> dict:
    r, g, b, a = (float(c) for c in rgba)
    return {"r": r, "g": g, "b": b, "a": a}


def _plain(v):
    """A numpy vector's values as Python numbers (the same values; faster to take apart)."""
    return v.tolist() if type(v) is np.ndarray else v


def vec(p) -> dict:
    x, y, z = _plain(p)
    return {"x": round(float(x), DIGITS), "y": round(float(y), DIGITS),
            "z": round(float(z), DIGITS)}


def quat_wxyz(q) -> dict:
    """MuJoCo's (w, x, y, z) quaternion -> Foxglove's {x, y, z, w}."""
    w, x, y, z = _plain(q)
    return {"x": round(float(x), DIGITS), "y": round(float(y), DIGITS),
            "z": round(float(z), DIGITS), "w": round(float(w), DIGITS)}


def pose(position, q_wxyz=None) -> dict:
    return {"position": vec(position),
            "orientation": _IDENTITY if q_wxyz is None else quat_wxyz(q_wxyz)}


def rotation_between(a, b) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) rotating unit vector `a` onto the direction of `b`
    (plain floats: this runs a dozen times per tick)."""
    ax, ay, az = map(float, _plain(a))
    bx, by, bz = map(float, _plain(b))
    n = math.sqrt(bx * bx + by * by + bz * bz)
    bx, by, bz = bx / n, by / n, bz / n
    c = ax * bx + ay * by + az * bz
    if c < -1 + 1e-9:  # opposite: half a turn about an axis normal to a
        nx, ny, nz = (ay, -ax, 0.0) if abs(az) < 0.9 else (0.0, az, -ay)
        m = math.sqrt(nx * nx + ny * ny + nz * nz)
        return (0.0, nx / m, ny / m, nz / m)
    w, x, y, z = 1.0 + c, ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
    m = math.sqrt(w * w + x * x + y * y + z * z)
    return (w / m, x / m, y / m, z / m)


def entity(t: float, frame_id: str, eid: str, frame_locked: bool = False, **primitives) -> dict:
    out = {"timestamp": stamp(t), "frame_id": frame_id, "id": eid,
           "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": frame_locked, "metadata": []}
    for kind in ("arrows", "cubes", "spheres", "cylinders", "lines", *UNUSED):
        out[kind] = primitives.get(kind, [])
    return out


def arrow(tail: np.ndarray, vector: np.ndarray, rgba: dict, diameter: float = 0.02) -> dict | None:
    """An ArrowPrimitive from `tail` along `vector` [m]; None when it is too short to draw."""
    vx, vy, vz = map(float, _plain(vector))
    length = math.sqrt(vx * vx + vy * vy + vz * vz)
    if length < 1e-4:
        return None
    head = min(0.3 * length, 2.5 * diameter)
    return {"pose": pose(tail, rotation_between(_X, (vx, vy, vz))),
            "shaft_length": length - head, "shaft_diameter": diameter,
            "head_length": head, "head_diameter": 2 * diameter, "color": rgba}


def sphere(centre, diameter: float, rgba: dict) -> dict:
    return {"pose": pose(centre), "size": {"x": diameter, "y": diameter, "z": diameter},
            "color": rgba}


def usage_rgba(usage: float, alpha: float = 0.35) -> dict:
    """The cone's colour for a usage (`pidexp.log.overlays.usage_color`), translucent."""
    r, g, b = usage_color(usage)
    return {"r": r, "g": g, "b": b, "a": alpha}


def cone(apex: np.ndarray, normal: np.ndarray, mu: float, rgba: dict) -> dict:
    """The friction cone as a CylinderPrimitive with a zero bottom radius at the contact point."""
    orientation, size = _cone_shape(np.asarray(normal, dtype=float).tobytes(), mu)
    return {"pose": {"position": vec(apex + 0.5 * CONE_HEIGHT * normal),
                     "orientation": orientation},
            "size": size, "bottom_scale": 0.0, "top_scale": 1.0, "color": rgba}


@lru_cache(maxsize=64)
def _cone_shape(normal: bytes, mu: float) -> tuple[dict, dict]:
    """A cone's orientation and size, which depend on the terrain normal and mu only
    (the messages are encoded as they are logged: the dicts are never changed)."""
    q = rotation_between(_Z, np.frombuffer(normal))
    width = 2 * mu * CONE_HEIGHT
    return quat_wxyz(q), vec((width, width, CONE_HEIGHT))


def geom_primitives(model: mujoco.MjModel, geoms: list[int], rgba) -> dict[str, list]:
    """Cubes / spheres / cylinders of MuJoCo primitive geoms, in their body's frame."""
    out: dict[str, list] = {"cubes": [], "spheres": [], "cylinders": []}
    for g in geoms:
        kind, size = int(model.geom_type[g]), model.geom_size[g]
        p = pose(model.geom_pos[g], model.geom_quat[g])
        c = color(rgba)
        if kind == mujoco.mjtGeom.mjGEOM_BOX:
            out["cubes"].append({"pose": p, "size": vec(2 * size), "color": c})
        elif kind == mujoco.mjtGeom.mjGEOM_SPHERE:
            out["spheres"].append({"pose": p, "size": vec([2 * size[0]] * 3), "color": c})
        elif kind == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
            out["spheres"].append({"pose": p, "size": vec(2 * size), "color": c})
        elif kind in (mujoco.mjtGeom.mjGEOM_CYLINDER, mujoco.mjtGeom.mjGEOM_CAPSULE):
            d = 2 * size[0]
            out["cylinders"].append({"pose": p, "size": vec((d, d, 2 * size[1])),
                                     "bottom_scale": 1.0, "top_scale": 1.0, "color": c})
            if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
                R = np.empty(9)
                mujoco.mju_quat2Mat(R, model.geom_quat[g])
                axis = R.reshape(3, 3)[:, 2] * size[1]
                for end in (model.geom_pos[g] + axis, model.geom_pos[g] - axis):
                    out["spheres"].append({"pose": pose(end), "size": vec([d] * 3), "color": c})
        elif kind == mujoco.mjtGeom.mjGEOM_PLANE:
            thick = 0.01
            R = np.empty(9)
            mujoco.mju_quat2Mat(R, model.geom_quat[g])
            centre = model.geom_pos[g] - 0.5 * thick * R.reshape(3, 3)[:, 2]
            out["cubes"].append({"pose": pose(centre, model.geom_quat[g]),
                                 "size": vec((16.0, 16.0, thick)), "color": c})
    return out


_STAMP = "\x00"  # the timestamp's place in the /tf template (json.dumps escapes a NUL)


def tf_template(bodies: list[str]) -> str:
    """%-template of the ``/tf`` JSON text (as `json.dumps` writes it, no spaces): per body
    translation x y z and rotation x y z w as number texts; `_STAMP` marks the timestamp."""
    parts = []
    for name in bodies:
        child = json.dumps(name).replace("%", "%%")
        parts.append('{"timestamp":' + _STAMP + ',"parent_frame_id":"world","child_frame_id":'
                     + child
                     + ',"translation":{"x":%s,"y":%s,"z":%s},'
                     '"rotation":{"x":%s,"y":%s,"z":%s,"w":%s}}')
    return '{"transforms":[' + ",".join(parts) + "]}"


class FoxgloveScene:
    """Builds the ``/tf`` and ``/scene/*`` messages of each tick of a `Simulation`."""

    def __init__(self, sim):
        self.sim = sim
        world = sim.world
        self.model = world.model
        self.data = mujoco.MjData(self.model)
        self.bodies = [(i, self.model.body(i).name) for i in range(1, self.model.nbody)]
        self.body_ids = [i for i, _ in self.bodies]
        self.body_names = [name for _, name in self.bodies]
        self.foot_geom = dict(world.foot_geom)
        self.mu = sim.cfg.sim.friction
        self.base_id = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, "base")
        self.push_body = {p.body: mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, p.body)
                          for p in sim.pushes}
        self.next_static = self.next_forces = 0.0
        self._tf_template = tf_template(self.body_names).replace(_STAMP, "%s").encode()
        self._n_bodies = len(self.body_ids)
        self._tf_args: list = [b""] * (8 * self._n_bodies)
        self._tf_values = np.empty((self._n_bodies, 7))
        # the bodies' rows (all but the world's) of MuJoCo's pose arrays: views of its
        # buffers, fixed for the life of the data
        bodies = slice(1, self.model.nbody)
        self._poses = (self.data.xpos[bodies], self.data.xquat[bodies])

    def register(self, recorder) -> None:
        """Give the recorder the Foxglove channels (schema names and JSON schemas)."""
        for topic, name in TOPICS.items():
            recorder.add_channel(topic, name, SCHEMAS[name], plain=True)

    def messages(self, t: float, ref, contacts, q=None, v=None,
                 encoded: bool = False) -> dict[str, dict | bytes]:
        """The tick's messages at time `t` [s]; body poses of the state (q, v) the tick was
        computed at (pinocchio convention, default ``sim.state_at_tick``).

        `encoded`: ``/tf`` as its JSON payload (bytes, what the recorder would write for
        the dict), built from a template that reformats only the numbers that changed."""
        if q is None and getattr(self.sim, "qpos_at_tick", None) is not None:
            self.data.qpos[:] = self.sim.qpos_at_tick  # = to_mujoco(state_at_tick)'s qpos
        else:
            if q is None:
                q, v = self.sim.state_at_tick
            self.sim.world.map.to_mujoco(q, v, self.data.qpos, self.data.qvel)
        mujoco.mj_kinematics(self.model, self.data)  # positions only: qvel is not read
        tf = self._tf_payload(t) if encoded else None
        out = {TOPIC_TF: tf if tf is not None else self.transforms(t)}
        if t + 1e-9 >= self.next_forces:
            out[TOPIC_FORCES] = self.forces(t, ref, contacts)
            self.next_forces += FORCES_PERIOD
        if t + 1e-9 >= self.next_static:
            out[TOPIC_ROBOT] = self.static_scene(t)
            self.next_static += STATIC_PERIOD
        return out

    def transforms(self, t: float) -> dict:
        ts = stamp(t)
        ids = self.body_ids
        pos = np.round(self.data.xpos[ids], DIGITS).tolist()
        quat = np.round(self.data.xquat[ids], DIGITS).tolist()
        return {"transforms": [
            {"timestamp": ts, "parent_frame_id": "world", "child_frame_id": name,
             "translation": {"x": p[0], "y": p[1], "z": p[2]},
             "rotation": {"x": q[1], "y": q[2], "z": q[3], "w": q[0]}}
            for name, p, q in zip(self.body_names, pos, quat)
        ]}

    def _tf_payload(self, t: float) -> bytes | None:
        """The JSON of ``self.transforms(t)`` as bytes (orjson's numbers: shortest
        round-trip texts, so it decodes to the same message), or None when a pose is not
        finite (the caller then logs the dict, which the recorder rejects).

        The 7 numbers per body (translation x y z, rotation x y z w) are rounded as in
        `transforms` and written into a template of the message's text."""
        xpos, xquat = self._poses  # views of MuJoCo's buffers, the bodies' rows
        values = self._tf_values
        values[:, :3] = xpos
        values[:, 3:6] = xquat[:, 1:]  # x, y, z
        values[:, 6] = xquat[:, 0]  # w
        text = orjson.dumps(np.round(values, DIGITS).ravel().tolist())
        if b"null" in text:  # a NaN or inf (orjson writes null)
            return None
        numbers = text[1:-1].split(b",")
        args, n = self._tf_args, self._n_bodies  # per body: its stamp, its 7 numbers
        args[0::8] = [b'{"sec":%d,"nsec":%d}' % tuple(stamp(t).values())] * n
        for j in range(7):
            args[1 + j::8] = numbers[j::7]
        return self._tf_template % tuple(args)

    def static_scene(self, t: float) -> dict:
        model = self.model
        entities = []
        world_geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == 0]
        entities.append(entity(t, "world", "terrain", True,
                               **geom_primitives(model, world_geoms, TERRAIN_RGBA)))
        for i, name in self.bodies:
            geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == i]
            if not geoms:
                continue
            part = "base" if name == "base" else name.split("_")[-1]
            rgba = ROBOT_RGBA.get(part, LINK_RGBA)
            prims = geom_primitives(model, geoms, rgba)
            feet = [g for g in geoms if g in self.foot_geom.values()]
            if feet:  # the foot sphere is merged into the shank body
                foot_prims = geom_primitives(model, feet, ROBOT_RGBA["FOOT"])
                rest = geom_primitives(model, [g for g in geoms if g not in feet], rgba)
                prims = {k: rest[k] + foot_prims[k] for k in rest}
            entities.append(entity(t, name, f"robot/{name}", True, **prims))
        return {"deletions": [], "entities": entities}

    def forces(self, t: float, ref, contacts) -> dict:
        arrows, cylinders, spheres = [], [], []
        for foot in foot_overlays(self.sim, self.data, self.foot_geom, ref, contacts):
            if foot.stance:
                cylinders.append(cone(foot.point, foot.normal, self.mu, usage_rgba(foot.usage)))
                if foot.force is not None:
                    a = arrow(foot.point, FORCE_SCALE * foot.force, GRF_RGBA)
                    if a is not None:
                        arrows.append(a)
            if foot.swing:  # a translucent shell around the foot, the target inside
                spheres.append(sphere(foot.centre, 0.084, SHELL_RGBA))
                if foot.target is not None:
                    spheres.append(sphere(foot.target, 0.036, DESIRED_RGBA))
        base = self.data.xpos[self.base_id]
        spheres.append(sphere(base, 0.06, ACTUAL_RGBA))
        spheres.append(sphere(ref.torso.pos[0], 0.06, DESIRED_RGBA))
        for at, force in push_arrows(self.sim, self.data, t, self.push_body):
            a = arrow(at - PUSH_SCALE * force, PUSH_SCALE * force, PUSH_RGBA, 0.03)
            if a is not None:
                arrows.append(a)
        return {"deletions": [], "entities": [
            entity(t, "world", "forces", arrows=arrows, cylinders=cylinders, spheres=spheres)
        ]}
