r"""The one gain rule of the baselines: the paper's K and D, mapped so that each baseline
has the closed-loop stiffness and damping of the hierarchical controller in the same
config (docs/BASELINES.md).

- ``wbqp`` (acceleration tasks): the impedance Lambda (xdd - xdd_d) + D xd~ + K x~ = F_ext
  of the paper's task force is, for an acceleration task xdd* = xdd_d - K_p x~ - K_d xd~
  that the QP tracks, the same closed loop with K_p = Lambda^-1 K and K_d = Lambda^-1 D,
  Lambda the task's constraint-consistent inertia (Eq. 5) at the tick's state.
- ``joint_pd`` (joint gains): a stance leg holds its foot relative to the torso with the
  Cartesian stiffness K_leg = K_lin / m (m stance legs in parallel carry the torso's
  translational K exactly) and the swing leg with the swing foot's K; a leg's joint gains
  are J^T K_leg J with J its foot Jacobian over its three joints at the nominal (SRDF
  standing) pose. The torso's rotational stiffness then follows from the legs' lever
  arms (`achieved_torso_stiffness`); the same for D.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from pidexp.model.robot import FEET, STANDING_JOINTS, PinocchioRobot

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def compute_task_gains(K: np.ndarray, D: np.ndarray, Lambda: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray]:
    """K_p = Lambda^-1 K [1/s^2], K_d = Lambda^-1 D [1/s] (d, d): the acceleration gains of
    a task whose closed loop has stiffness K and damping D under the task inertia Lambda."""
    return np.linalg.solve(Lambda, K), np.linalg.solve(Lambda, D)


def nominal_configuration(robot: PinocchioRobot) -> np.ndarray:
    """q (nq,) of the SRDF standing pose, base at the origin, level."""
    model = robot.model
    q = pin.neutral(model)
    for name, angle in STANDING_JOINTS.items():
        q[model.joints[model.getJointId(name)].idx_q] = angle
    return q


class LegGeometry(NamedTuple):
    """Each foot at the nominal pose, in the base frame (= world: the base is level at 0)."""

    lever: dict[str, np.ndarray]  # (3,) contact point (sphere bottom) relative to the base [m]
    J: dict[str, np.ndarray]  # (3, 3) d(contact point)/d(the leg's joint angles) [m/rad]
    columns: dict[str, np.ndarray]  # the leg's three indices in v (pinocchio order)


def leg_geometry(robot: PinocchioRobot) -> LegGeometry:
    """`LegGeometry` of the nominal pose (flat ground: the contact point is r below the
    foot centre)."""
    model = robot.model
    data = model.createData()
    q = nominal_configuration(robot)
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    lever, J, columns = {}, {}, {}
    d = np.array([0.0, 0.0, -robot.foot_radius])
    for leg in FEET:
        fid = robot.foot_frames[leg]
        J6 = pin.getFrameJacobian(model, data, fid, LWA)
        cols = leg_columns(robot, leg)
        Jp = J6[:3] - skew(d) @ J6[3:]
        lever[leg] = data.oMf[fid].translation + d - q[:3]
        J[leg] = Jp[:, cols]
        columns[leg] = cols
    return LegGeometry(lever, J, columns)


def leg_columns(robot: PinocchioRobot, leg: str) -> np.ndarray:
    """The indices in v of the leg's HAA, HFE, KFE joints."""
    return np.array([robot.joint_v_index[f"{leg}_{kind}"] for kind in ("HAA", "HFE", "KFE")])


def stance_leg_gain(K_torso: np.ndarray, stance: int) -> np.ndarray:
    """K_leg (3, 3) of each of `stance` legs in parallel: the torso's translational block
    shared equally (the same rule for D)."""
    return np.asarray(K_torso, float)[:3, :3] / stance


def leg_joint_gain(J: np.ndarray, K_leg: np.ndarray) -> np.ndarray:
    """J^T K_leg J (3, 3) [Nm/rad]: the joint stiffness (or damping) of a leg that gives
    its foot the Cartesian stiffness K_leg at the pose of J."""
    return J.T @ K_leg @ J


def achieved_torso_stiffness(geometry: LegGeometry, legs: tuple[str, ...], K_leg: np.ndarray
                             ) -> np.ndarray:
    """sum_i A_i^T K_leg A_i (6, 6), A_i = [I, -[r_i]x]: the torso's stiffness when each of
    `legs` holds its foot (lever r_i) with K_leg and the feet do not move."""
    out = np.zeros((6, 6))
    for leg in legs:
        A = np.hstack([np.eye(3), -skew(geometry.lever[leg])])
        out += A.T @ K_leg @ A
    return out


def skew(x: np.ndarray) -> np.ndarray:
    """[x]x, the cross-product matrix."""
    return np.array([[0.0, -x[2], x[1]], [x[2], 0.0, -x[0]], [-x[1], x[0], 0.0]])


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b of two 3-vectors (numpy's cross costs ~20 us of argument handling)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])
