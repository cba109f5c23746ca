"""Robot state in one convention (pinocchio's), converted at the MuJoCo boundary only.

pinocchio free-flyer: q = [p_world (3), quat xyzw (4), joints (12, pinocchio order)],
v = [v_base in the base frame (3), omega in the base frame (3), joint rates].
MuJoCo free joint:    qpos = [p_world (3), quat wxyz (4), joints (MuJoCo order)],
qvel = [v_base in the world frame (3), omega in the base frame (3), joint rates].

So v_mj = T v_pin with T = blockdiag(R, I_3, Perm), R the base orientation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np
import pinocchio as pin


@dataclass(frozen=True)
class StateMap:
    """Index maps between the pinocchio and MuJoCo generalised coordinates."""

    qpos_of_pin_joint: np.ndarray  # (12,) MuJoCo qpos index of each pinocchio joint
    dof_of_pin_joint: np.ndarray  # (12,) MuJoCo dof index of each pinocchio joint
    actuator_of_pin_joint: np.ndarray  # (12,) MuJoCo actuator id of each pinocchio joint
    free_qpos: int  # start of the free joint in qpos
    free_dof: int  # start of the free joint in qvel
    q_from_qpos: np.ndarray = field(init=False, repr=False, compare=False)
    """(19,) qpos index of each entry of q: position, quaternion x y z w, joints."""
    v_from_qvel: np.ndarray = field(init=False, repr=False, compare=False)
    """(15,) qvel index of each entry of v[3:]: base angular rate, joint rates."""
    _rotation: np.ndarray = field(init=False, repr=False, compare=False)
    """(9,) `to_pin`'s buffer for the base rotation (MuJoCo writes it in place)."""

    def __post_init__(self) -> None:
        fq, fv = self.free_qpos, self.free_dof
        q_from = np.concatenate([np.arange(fq, fq + 3), fq + np.array([4, 5, 6, 3]),
                                 self.qpos_of_pin_joint])
        v_from = np.concatenate([np.arange(fv + 3, fv + 6), self.dof_of_pin_joint])
        for name, index in (("q_from_qpos", q_from), ("v_from_qvel", v_from)):
            index.setflags(write=False)
            object.__setattr__(self, name, index)  # derived once; the dataclass is frozen
        object.__setattr__(self, "_rotation", np.empty(9))

    @classmethod
    def build(cls, model: pin.Model, mj_model: mujoco.MjModel) -> StateMap:
        names = [model.names[j] for j in range(2, model.njoints)]
        qpos, dofs, acts = [], [], []
        for name in names:
            jid = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, name)
            aid = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
            if jid < 0 or aid < 0:
                raise ValueError(f"joint or actuator {name!r} missing in the MuJoCo model")
            qpos.append(mj_model.jnt_qposadr[jid])
            dofs.append(mj_model.jnt_dofadr[jid])
            acts.append(aid)
        root = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, "root")
        arrays = [np.array(a, dtype=int) for a in (qpos, dofs, acts)]
        for a in arrays:
            a.setflags(write=False)
        return cls(*arrays, int(mj_model.jnt_qposadr[root]), int(mj_model.jnt_dofadr[root]))

    def to_pin(self, qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """MuJoCo (qpos, qvel) -> pinocchio (q, v)."""
        fv, fq, R = self.free_dof, self.free_qpos, self._rotation
        q = qpos[self.q_from_qpos]  # position, quaternion as x y z w, joints
        mujoco.mju_quat2Mat(R, qpos[fq + 3 : fq + 7])  # `quat_wxyz_to_matrix`, in place
        v = np.empty(18)
        v[:3] = R.reshape(3, 3).T.dot(qvel[fv : fv + 3])  # matmul's BLAS call, less dispatch
        v[3:] = qvel[self.v_from_qvel]  # base angular rate, joint rates
        return q, v

    def to_mujoco(self, q: np.ndarray, v: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """pinocchio (q, v) -> MuJoCo (qpos, qvel), written in place."""
        fv = self.free_dof
        qpos[self.q_from_qpos] = q
        R = pin.Quaternion(np.array(q[3:7])).normalized().toRotationMatrix()
        qvel[fv : fv + 3] = R @ v[:3]
        qvel[self.v_from_qvel] = v[3:]

    def velocity_transform(self, q: np.ndarray, nv_mj: int) -> np.ndarray:
        """T with qvel = T v (shape (nv_mj, 18)); Jacobians map as J_pin = J_mj T."""
        T = np.zeros((nv_mj, 18))
        R = pin.Quaternion(np.array(q[3:7])).normalized().toRotationMatrix()
        fv = self.free_dof
        T[fv : fv + 3, 0:3] = R
        T[fv + 3 : fv + 6, 3:6] = np.eye(3)
        T[self.dof_of_pin_joint, np.arange(6, 18)] = 1.0
        return T

    def joint_torques_to_ctrl(self, tau_joints: np.ndarray, ctrl: np.ndarray) -> None:
        """Write 12 joint torques (pinocchio joint order) into MuJoCo's ctrl."""
        ctrl[self.actuator_of_pin_joint] = tau_joints


def quat_wxyz_to_matrix(quat: np.ndarray) -> np.ndarray:
    """Rotation matrix of a MuJoCo (w, x, y, z) quaternion."""
    mat = np.empty(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, dtype=float))
    return mat.reshape(3, 3)


def roll_pitch_of_quat_xyzw(x: float, y: float, z: float, w: float) -> tuple[float, float]:
    """Roll and pitch [rad] of a unit pinocchio (x, y, z, w) quaternion, read off its
    rotation matrix R as pinocchio.rpy.matrixToRpy reads them: atan2(R21, R22) and
    atan2(-R20, |(R00, R10)|) (scalar math: the fall check's per-tick call)."""
    r00, r10 = 1 - 2 * (y * y + z * z), 2 * (x * y + z * w)
    r20, r21, r22 = 2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)
    return math.atan2(r21, r22), math.atan2(-r20, math.hypot(r00, r10))


def rpy_of_quat_xyzw(quat: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw [rad] of a pinocchio (x, y, z, w) quaternion."""
    R = pin.Quaternion(np.array(quat)).normalized().toRotationMatrix()
    return pin.rpy.matrixToRpy(R)
