r"""The one gain rule of the baselines: the paper's K and D, mapped so that each baseline
has the closed-loop stiffness and damping of the hierarchical controller in the same
config (docs/BASELINES.md).

- ``wbqp`` (acceleration tasks): the impedance Lambda (xdd - xdd_d) + D xd~ + K x~ = F_ext
  of the paper's task force is, for an acceleration task xdd* = xdd_d - K_p x~ - K_d xd~
  that the QP tracks, the same closed loop with K_p = Lambda^-1 K and K_d = Lambda^-1 D,
  Lambda the task's constraint-consistent inertia (Eq. 5) at the tick's state.
- ``joint_pd`` (joint gains): with the stance feet fixed, a small torso twist dx (6,)
  moves the stance legs' joints by dq = B dx (3m,), B stacking -J_i^-1 A_i per leg (J_i
  the leg's foot Jacobian over its three joints, A_i = [I, -[r_i]x] with r_i the foot's
  lever from the torso, both at the nominal SRDF standing pose). The stance joints' gain
  K_q = B^+T K B^+ (3m, 3m) then gives the torso exactly the stiffness K of the paper's
  torso task (B^T K_q B = K: `torso_joint_gain`); the joint motions that move the feet
  against each other get each leg's share K_lin / m. The swing leg's J^T K_swing J gives its
  foot the swing task's. The same for D. (Each leg with its share K_lin / m alone would
  couple the torso's translation with its tilt through the legs' length: a 30 N push on
  the base yields 4.6 cm instead of 2.0.)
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


def lever_map(lever: np.ndarray) -> np.ndarray:
    """A = [I, -[r]x] (3, 6): the foot's displacement relative to a torso that moves by a
    small twist (dp, dtheta) while the foot, at lever r, stays."""
    return np.hstack([np.eye(3), -skew(lever)])


def torso_joint_map(geometry: LegGeometry, legs: tuple[str, ...]) -> np.ndarray:
    """B (3m, 6): the joint angles of `legs` (three each, in order) that a small torso
    twist moves while their feet stay, dq_i = -J_i^-1 A_i dx."""
    return np.vstack([-np.linalg.solve(geometry.J[leg], lever_map(geometry.lever[leg]))
                      for leg in legs])


def torso_joint_gain(geometry: LegGeometry, legs: tuple[str, ...], K: np.ndarray
                     ) -> np.ndarray:
    """K_q = B^+T K B^+ + N^T K_share N (3m, 3m) [Nm/rad]: the joint-space gain of the stance
    legs that gives the torso the 6-D stiffness K (6, 6) (or damping) at the nominal pose.
    N = I - B B^+ keeps the joint motions that move the feet against each other (the torso
    still): there each leg holds its foot with its share K[:3, :3] / m, J_i^T K_share J_i,
    so that a stance foot that finds no ground is still held (B^T N = 0: the torso's
    stiffness is unchanged)."""
    B = torso_joint_map(geometry, legs)  # (3m, 6)
    B_pinv = np.linalg.pinv(B)  # (6, 3m)
    N = np.eye(B.shape[0]) - B @ B_pinv
    share = np.asarray(K, float)[:3, :3] / len(legs)
    K_share = np.zeros_like(N)
    for i, leg in enumerate(legs):
        K_share[3 * i : 3 * i + 3, 3 * i : 3 * i + 3] = leg_joint_gain(geometry.J[leg], share)
    return B_pinv.T @ np.asarray(K, float) @ B_pinv + N.T @ K_share @ N


def leg_joint_gain(J: np.ndarray, K_leg: np.ndarray) -> np.ndarray:
    """J^T K_leg J (3, 3) [Nm/rad]: the joint stiffness (or damping) of a leg that gives
    its foot the Cartesian stiffness K_leg at the pose of J."""
    return J.T @ K_leg @ J


def achieved_torso_stiffness(geometry: LegGeometry, legs: tuple[str, ...], K_q: np.ndarray
                             ) -> np.ndarray:
    """B^T K_q B (6, 6): the torso's stiffness when the joints of `legs` have the gain K_q
    (3m, 3m) and their feet do not move."""
    B = torso_joint_map(geometry, legs)
    return B.T @ K_q @ B


def skew(x: np.ndarray) -> np.ndarray:
    """[x]x, the cross-product matrix."""
    return np.array([[0.0, -x[2], x[1]], [x[2], 0.0, -x[0]], [-x[1], x[0], 0.0]])


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b of two 3-vectors (numpy's cross costs ~20 us of argument handling)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])
