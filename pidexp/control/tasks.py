"""Cartesian impedance tasks in the unconstrained space (Section III-B).

A task knows its error, its Jacobian and its impedance; the controller combines
tasks in a hierarchy. The force is F = h_c + Lambda_c xdd_d - D xd~ - K x~,
with x~ = x - x_d (docs/DERIVATIONS.md, section 1).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin


class TaskReference(NamedTuple):
    """Desired position, velocity and acceleration of a task.

    For the 6-D torso task the position is (p [m], R (3, 3)); velocity and
    acceleration are [linear; angular] in the world frame.
    """

    pos: object
    vel: np.ndarray
    acc: np.ndarray


class TaskState(NamedTuple):
    """Error and Jacobian of a task at the current state."""

    J: np.ndarray  # (d, n)
    drift: np.ndarray  # (d,) J-dot q-dot
    error: np.ndarray  # (d,) x~ = x - x_d
    error_dot: np.ndarray  # (d,) xd~


@dataclass(frozen=True)
class ImpedanceTask:
    """A task with stiffness K and damping D (d x d, symmetric, from the config)."""

    name: str
    K: np.ndarray
    D: np.ndarray

    @property
    def dim(self) -> int:
        return self.K.shape[0]

    def compute_force(
        self, state: TaskState, Lambda: np.ndarray, h_c: np.ndarray, acc_des: np.ndarray
    ) -> np.ndarray:
        """`compute_task_force` with this task's K and D."""
        return compute_task_force(self.K, self.D, Lambda, h_c, acc_des, state.error,
                                  state.error_dot)


def compute_task_force(
    K: np.ndarray, D: np.ndarray, Lambda: np.ndarray, h_c: np.ndarray, acc_des: np.ndarray,
    error: np.ndarray, error_dot: np.ndarray,
) -> np.ndarray:
    """Impedance force F = h_c + Lambda_c xdd_d - D xd~ - K x~ (d,) [N, Nm] (Section III-B,
    the errors x~ = x - x_d [m, rad] and xd~ [m/s, rad/s])."""
    return h_c + Lambda @ acc_des - D @ error_dot - K @ error


def pose_task_error(pos: np.ndarray, rot: np.ndarray, p_des: np.ndarray, R_des: np.ndarray
                    ) -> np.ndarray:
    """x~ (6,) of the torso: position error [m], then the rotation vector log3(R R_d^T)
    [rad], world frame."""
    return np.concatenate([pos - p_des, pin.log3(rot @ R_des.T)])


def point_task_state(
    pos: np.ndarray, J: np.ndarray, drift: np.ndarray, v: np.ndarray, ref: TaskReference
) -> TaskState:
    """Error of a 3-D point task (the swing foot)."""
    return TaskState(J=J, drift=drift, error=pos - ref.pos, error_dot=J @ v - ref.vel)


def pose_task_state(
    pos: np.ndarray, rot: np.ndarray, J: np.ndarray, drift: np.ndarray, v: np.ndarray,
    ref: TaskReference,
) -> TaskState:
    """Error of the 6-D torso task: position and rotation log3(R R_d^T), world frame."""
    p_des, R_des = ref.pos
    error = pose_task_error(pos, rot, p_des, R_des)
    return TaskState(J=J, drift=drift, error=error, error_dot=J @ v - ref.vel)
