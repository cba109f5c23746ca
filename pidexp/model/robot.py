"""One robot description, two libraries: the ANYmal B model for pinocchio and MuJoCo.

Both models are built from the same URDF of the PyPI package `example-robot-data`.
The pinocchio model (free-flyer root) is the controller's model; the MuJoCo spec
(free joint, torque actuators with the URDF's effort limits, visuals stripped,
the dummy `base` inertia repaired, robot self-collisions filtered) is the
simulated robot. Names map the two: legs and joints are never matched by index.
"""

from __future__ import annotations

import re
import site
import sys
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from pidexp.errors import PidexpError

FEET = ("LF", "RF", "LH", "RH")
JOINT_KINDS = ("HAA", "HFE", "KFE")
JOINTS = tuple(f"{leg}_{kind}" for leg in FEET for kind in JOINT_KINDS)

# Standing pose of the package's SRDF (`standing` group state) [rad].
STANDING_JOINTS = {
    "LF_HAA": -0.1, "LF_HFE": 0.7, "LF_KFE": -1.0,
    "RF_HAA": 0.1, "RF_HFE": 0.7, "RF_KFE": -1.0,
    "LH_HAA": -0.1, "LH_HFE": -0.7, "LH_KFE": 1.0,
    "RH_HAA": 0.1, "RH_HFE": -0.7, "RH_KFE": 1.0,
}

_URDF_RELATIVE = Path(
    "cmeel.prefix/share/example-robot-data/robots/anymal_b_simple_description/robots/anymal.urdf"
)

# Robot geoms collide with terrain geoms only (contype/conaffinity bits).
ROBOT_CONTYPE, ROBOT_CONAFFINITY = 1, 0
TERRAIN_CONTYPE, TERRAIN_CONAFFINITY = 0, 1


def find_urdf() -> Path:
    """Path of ANYmal B's URDF inside the installed `example-robot-data` package."""
    roots = [*site.getsitepackages(), site.getusersitepackages(), *sys.path]
    for root in roots:
        path = Path(root) / _URDF_RELATIVE
        if path.is_file():
            return path
    raise PidexpError(
        "ANYmal URDF not found: install the project (pip install -e .) so that "
        "example-robot-data is present"
    )


@dataclass(frozen=True)
class FootGeometry:
    """Foot sphere of one leg: centre in the URDF foot frame [m] and radius [m]."""

    centre: np.ndarray  # (3,) in the foot link's frame
    radius: float


def _parse_foot_geometry(urdf_text: str) -> FootGeometry:
    match = re.search(
        r'<link name="LF_FOOT">\s*<collision>\s*<origin xyz="([^"]+)"/>\s*<geometry>\s*'
        r'<sphere radius="([^"]+)"/>',
        urdf_text,
    )
    if match is None:
        raise PidexpError("ANYmal URDF: LF_FOOT collision sphere not found")
    centre = np.array([float(v) for v in match.group(1).split()])
    centre.setflags(write=False)
    return FootGeometry(centre=centre, radius=float(match.group(2)))


@dataclass(frozen=True)
class PinocchioRobot:
    """The controller's rigid-body model.

    `foot_frames` are frames at the centre of each foot sphere; the contact
    point is the sphere's lowest point along the terrain normal (see
    `pidexp.control.kinematics`).
    """

    model: pin.Model
    foot_frames: dict[str, int]
    foot_radius: float
    base_frame: int
    joint_names: tuple[str, ...]  # pinocchio order of the 12 actuated joints
    joint_v_index: dict[str, int]  # joint name -> index in v (6..17)
    effort_limit: np.ndarray  # (12,) [Nm], pinocchio joint order

    @property
    def total_mass(self) -> float:
        return float(sum(inertia.mass for inertia in self.model.inertias))


_BASE_INERTIA = re.compile(r'(<link name="base">.*?<inertia )[^/]*(/>)', re.S)


@lru_cache(maxsize=None)
def _urdf_text() -> str:
    """The URDF with the dummy `base` inertia (not positive definite) made diagonal.

    Both libraries read this same text, so their models agree exactly.
    """
    text = find_urdf().read_text()
    repaired, count = _BASE_INERTIA.subn(
        r'\1ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"\2', text, count=1
    )
    if count != 1:
        raise PidexpError("ANYmal URDF: base link inertia not found")
    return repaired


def load_pinocchio() -> PinocchioRobot:
    """Build the free-flyer pinocchio model with frames at the foot-sphere centres."""
    text = _urdf_text()
    model = pin.buildModelFromXML(text, pin.JointModelFreeFlyer())
    foot = _parse_foot_geometry(text)
    foot_frames = {}
    for leg in FEET:
        parent = model.getFrameId(f"{leg}_FOOT")
        frame = model.frames[parent]
        placement = frame.placement * pin.SE3(np.eye(3), np.array(foot.centre))
        foot_frames[leg] = model.addFrame(
            pin.Frame(f"{leg}_FOOT_CENTRE", frame.parentJoint, parent, placement,
                      pin.FrameType.OP_FRAME)
        )
    joint_names = tuple(model.names[j] for j in range(2, model.njoints))
    joint_v_index = {model.names[j]: model.joints[j].idx_v for j in range(2, model.njoints)}
    effort = np.array([model.effortLimit[joint_v_index[name]] for name in joint_names])
    effort.setflags(write=False)
    return PinocchioRobot(
        model=model,
        foot_frames=foot_frames,
        foot_radius=foot.radius,
        base_frame=model.getFrameId("base"),
        joint_names=joint_names,
        joint_v_index=joint_v_index,
        effort_limit=effort,
    )


def mujoco_robot_spec(friction: float = 0.8) -> mujoco.MjSpec:
    """ANYmal as an MjSpec: free joint, motor actuators, contact settings; no terrain.

    Visual meshes (.dae) are stripped (MuJoCo cannot read them) and every robot geom
    collides with terrain only (self-collisions filtered).
    """
    text = re.sub(r"<visual>.*?</visual>", "", _urdf_text(), flags=re.S)
    spec = mujoco.MjSpec.from_string(text)
    spec.body("base").add_freejoint(name="root")
    for geom in spec.geoms:
        geom.contype = ROBOT_CONTYPE
        geom.conaffinity = ROBOT_CONAFFINITY
        geom.condim = 3
        geom.friction = np.array([friction, 0.005, 0.0001])
    pin_robot = load_pinocchio()
    for name in JOINTS:
        limit = float(pin_robot.effort_limit[pin_robot.joint_names.index(name)])
        spec.add_actuator(
            name=name,
            target=name,
            trntype=mujoco.mjtTrn.mjTRN_JOINT,
            ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE,
            ctrlrange=np.array([-limit, limit]),
            gear=np.array([1.0, 0, 0, 0, 0, 0]),
        )
    spec.compiler.discardvisual = True
    return spec
