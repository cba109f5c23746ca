"""Foxglove's scene primitives (foxglove-sdk's message objects) from vectors and MuJoCo's
geoms: what `pidexp.log.foxglove`'s channels are made of.

The SDK's message objects are immutable, so one object can appear in any number of
messages: the constant ones (colours, a cone's size and its orientation on a given
terrain normal, sphere sizes) are built once and reused; vectors are read into Python
floats by `tolist` (the same floats, several times cheaper than one float() each).
"""

from __future__ import annotations

import math
from functools import lru_cache

import mujoco
import numpy as np
from foxglove.messages import (
    ArrowPrimitive, Color, CubePrimitive, CylinderPrimitive, Duration, Pose, Quaternion,
    SceneEntity, SpherePrimitive, Timestamp, Vector3,
)

from pidexp.log.overlays import usage_color

CONE_HEIGHT = 0.14  # [m]
_X, _Z = (1.0, 0.0, 0.0), (0.0, 0.0, 1.0)


def stamp(t: float) -> Timestamp:
    """Simulated time [s] -> Foxglove's Timestamp."""
    ns = int(round(t * 1e9))
    return Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)


@lru_cache(maxsize=64)
def color(rgba: tuple) -> Color:
    """Foxglove's Color of an RGBA tuple (the scene's constant colours: each built once;
    the SDK's messages are immutable, so one object serves every message)."""
    r, g, b, a = (float(c) for c in rgba)
    return Color(r=r, g=g, b=b, a=a)


def _floats(p) -> list:
    """The components of a vector (a numpy array or a sequence) as Python floats."""
    return p.tolist() if isinstance(p, np.ndarray) else [float(c) for c in p]


def vec(p) -> Vector3:
    x, y, z = _floats(p)
    return Vector3(x=float(x), y=float(y), z=float(z))


def quat_wxyz(q) -> Quaternion:
    """MuJoCo's (w, x, y, z) quaternion -> Foxglove's."""
    w, x, y, z = _floats(q)
    return Quaternion(x=float(x), y=float(y), z=float(z), w=float(w))


_IDENTITY = quat_wxyz((1.0, 0.0, 0.0, 0.0))


def pose(position, q_wxyz=None) -> Pose:
    return Pose(position=vec(position),
                orientation=_IDENTITY if q_wxyz is None else quat_wxyz(q_wxyz))


def rotation_between(a, b) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) rotating unit vector `a` onto the direction of `b`
    (plain floats: a few of these per scene message)."""
    ax, ay, az = _floats(a)
    bx, by, bz = _floats(b)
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


def arrow(tail, vector, rgba, diameter: float = 0.02) -> ArrowPrimitive | None:
    """An arrow from `tail` along `vector` [m]; None when it is too short to draw."""
    vx, vy, vz = _floats(vector)
    length = math.sqrt(vx * vx + vy * vy + vz * vz)
    if length < 1e-4:
        return None
    head = min(0.3 * length, 2.5 * diameter)
    return ArrowPrimitive(pose=pose(tail, rotation_between(_X, vector)),
                          shaft_length=length - head, shaft_diameter=diameter,
                          head_length=head, head_diameter=2 * diameter, color=color(rgba))


def sphere(centre, diameter: float, rgba) -> SpherePrimitive:
    return SpherePrimitive(pose=pose(centre), size=_sphere_size(diameter), color=color(rgba))


@lru_cache(maxsize=16)
def _sphere_size(diameter: float) -> Vector3:
    return vec((diameter,) * 3)


def cone(apex, normal, mu: float, usage: float) -> CylinderPrimitive:
    """The friction cone as a cylinder with a zero bottom radius at the contact point,
    coloured by its usage (`pidexp.log.overlays.usage_color`), translucent."""
    normal = np.asarray(normal, dtype=float)
    r, g, b = usage_color(usage)  # (a colour per usage: not `color`'s cache)
    x, y, z = (apex + 0.5 * CONE_HEIGHT * normal).tolist()
    return CylinderPrimitive(pose=Pose(position=Vector3(x=x, y=y, z=z),
                                       orientation=_cone_orientation(tuple(normal.tolist()))),
                             size=_cone_size(mu), bottom_scale=0.0,
                             top_scale=1.0, color=Color(r=r, g=g, b=b, a=0.35))


@lru_cache(maxsize=64)
def _cone_orientation(normal: tuple[float, float, float]) -> Quaternion:
    """A cone's axis along the terrain normal (a few normals per run: each built once)."""
    return quat_wxyz(rotation_between(_Z, normal))


@lru_cache(maxsize=8)
def _cone_size(mu: float) -> Vector3:
    width = 2 * mu * CONE_HEIGHT
    return vec((width, width, CONE_HEIGHT))


def entity(t: float, frame_id: str, eid: str, frame_locked: bool = False,
           **primitives) -> SceneEntity:
    return SceneEntity(timestamp=stamp(t), frame_id=frame_id, id=eid,
                       lifetime=Duration(sec=0, nsec=0), frame_locked=frame_locked,
                       **primitives)


def geom_primitives(model: mujoco.MjModel, geoms: list[int], rgba) -> dict[str, list]:
    """Cubes / spheres / cylinders of MuJoCo primitive geoms, in their body's frame."""
    out: dict[str, list] = {"cubes": [], "spheres": [], "cylinders": []}
    c = color(rgba)
    for g in geoms:
        kind, size = int(model.geom_type[g]), model.geom_size[g]
        p = pose(model.geom_pos[g], model.geom_quat[g])
        if kind == mujoco.mjtGeom.mjGEOM_BOX:
            out["cubes"].append(CubePrimitive(pose=p, size=vec(2 * size), color=c))
        elif kind == mujoco.mjtGeom.mjGEOM_SPHERE:
            out["spheres"].append(SpherePrimitive(pose=p, size=vec([2 * size[0]] * 3), color=c))
        elif kind == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
            out["spheres"].append(SpherePrimitive(pose=p, size=vec(2 * size), color=c))
        elif kind in (mujoco.mjtGeom.mjGEOM_CYLINDER, mujoco.mjtGeom.mjGEOM_CAPSULE):
            d = 2 * size[0]
            out["cylinders"].append(CylinderPrimitive(pose=p, size=vec((d, d, 2 * size[1])),
                                                      bottom_scale=1.0, top_scale=1.0, color=c))
            if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
                R = np.empty(9)
                mujoco.mju_quat2Mat(R, model.geom_quat[g])
                axis = R.reshape(3, 3)[:, 2] * size[1]
                for end in (model.geom_pos[g] + axis, model.geom_pos[g] - axis):
                    out["spheres"].append(SpherePrimitive(pose=pose(end), size=vec([d] * 3),
                                                          color=c))
        elif kind == mujoco.mjtGeom.mjGEOM_PLANE:
            thick = 0.01
            R = np.empty(9)
            mujoco.mju_quat2Mat(R, model.geom_quat[g])
            centre = model.geom_pos[g] - 0.5 * thick * R.reshape(3, 3)[:, 2]
            out["cubes"].append(CubePrimitive(pose=pose(centre, model.geom_quat[g]),
                                              size=vec((16.0, 16.0, thick)), color=c))
    return out
