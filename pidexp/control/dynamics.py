"""Rigid-body terms of the controller's model, from pinocchio, in one pass per tick.

Velocities are pinocchio's (base twist in the base frame); Jacobians map them to
world-frame point velocities (feet) and to the torso twist [v_world; omega_world].
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from pidexp.model.robot import FEET, PinocchioRobot

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class RobotTerms(NamedTuple):
    """Everything the controller needs from the model at one state."""

    M: np.ndarray  # (n, n) joint-space inertia
    h: np.ndarray  # (n,) Coriolis + centrifugal + scaled gravity (the model's h-hat)
    g: np.ndarray  # (n,) generalised gravity at full scale
    foot_pos: dict[str, np.ndarray]  # contact points [m], world
    J_foot: dict[str, np.ndarray]  # (3, n) contact-point Jacobians
    drift_foot: dict[str, np.ndarray]  # (3,) J-dot q-dot of each contact point
    base_pos: np.ndarray  # (3,) [m]
    base_rot: np.ndarray  # (3, 3)
    J_base: np.ndarray  # (6, n) torso twist, world-aligned
    drift_base: np.ndarray  # (6,) J-dot q-dot of the torso (classical)


@dataclass
class ModelErrors:
    """Controller-model error knobs; the simulated robot is not changed."""

    mass_scale: float = 1.0
    com_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)  # [m], base body frame


def perturbed_model(robot: PinocchioRobot, errors: ModelErrors) -> pin.Model:
    """A copy of the model with every body's mass (and inertia) scaled and the base CoM moved."""
    model = pin.Model(robot.model)
    for i in range(1, model.njoints):
        inertia = model.inertias[i]
        lever = np.array(inertia.lever)
        if i == 1:
            lever = lever + np.asarray(errors.com_offset, dtype=float)
        model.inertias[i] = pin.Inertia(
            inertia.mass * errors.mass_scale, lever, np.array(inertia.inertia) * errors.mass_scale
        )
    return model


class TermsComputer:
    """Computes `RobotTerms` for a state; holds the pinocchio data it reuses."""

    def __init__(self, robot: PinocchioRobot, model: pin.Model | None = None):
        self.robot = robot
        self.model = model if model is not None else robot.model
        self.data = self.model.createData()
        self._zero = np.zeros(self.model.nv)

    def compute(
        self,
        q: np.ndarray,
        v: np.ndarray,
        normals: dict[str, np.ndarray],
        gravity_scale: float = 1.0,
    ) -> RobotTerms:
        """Terms at (q, v); `normals[leg]` is the terrain normal under each foot.

        The contact point is the foot sphere's lowest point along the normal,
        d = -r n from its centre; its Jacobian is J_centre - [d]x J_omega
        (the material point of a rolling sphere).
        """
        model, data = self.model, self.data
        pin.computeAllTerms(model, data, q, v)
        M = np.triu(data.M) + np.triu(data.M, 1).T
        g = data.g.copy()
        h = data.nle - (1.0 - gravity_scale) * g
        pin.forwardKinematics(model, data, q, v, self._zero)
        pin.updateFramePlacements(model, data)
        foot_pos, J_foot, drift_foot = {}, {}, {}
        r = self.robot.foot_radius
        for leg in FEET:
            fid = self.robot.foot_frames[leg]
            d = -r * np.asarray(normals[leg], dtype=float)
            J6 = pin.getFrameJacobian(model, data, fid, LWA)
            acc = pin.getFrameClassicalAcceleration(model, data, fid, LWA)
            foot_pos[leg] = data.oMf[fid].translation + d
            J_foot[leg] = J6[:3] - skew(d) @ J6[3:]
            drift_foot[leg] = acc.linear + np.cross(acc.angular, d)
        bid = self.robot.base_frame
        J_base = pin.getFrameJacobian(model, data, bid, LWA)
        acc = pin.getFrameClassicalAcceleration(model, data, bid, LWA)
        return RobotTerms(
            M=M,
            h=h,
            g=g,
            foot_pos=foot_pos,
            J_foot=J_foot,
            drift_foot=drift_foot,
            base_pos=data.oMf[bid].translation.copy(),
            base_rot=data.oMf[bid].rotation.copy(),
            J_base=J_base,
            drift_base=np.concatenate([acc.linear, acc.angular]),
        )


def skew(x: np.ndarray) -> np.ndarray:
    """[x]x, the cross-product matrix."""
    return np.array([[0.0, -x[2], x[1]], [x[2], 0.0, -x[0]], [-x[1], x[0], 0.0]])
