"""`pidexp.control.tasks`, compiled: the torso's pose error and the impedance force."""

from __future__ import annotations

import numpy as np
from numba import njit

from pidexp.control.fast.linalg import OPTS, mm_t, mv


@njit(**OPTS)
def log3(R):
    """Rotation vector (3,) [rad] of R (pinocchio's log3), and whether the angle is below
    3 rad (near pi the axis is ill-conditioned; the caller then uses the reference path)."""
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    c = min(1.0, max(-1.0, c))
    theta = np.arccos(c)
    if theta < 1e-6:
        t = 0.5 + theta * theta / 12.0
    else:
        t = theta / (2.0 * np.sin(theta))
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) * t
    return w, theta < 3.0


@njit(**OPTS)
def pose_task_error(pos, rot, p_des, R_des):
    """x~ (6,) of the torso: position error [m], then log3(R R_d^T) [rad], world; and ok."""
    w, ok = log3(mm_t(rot, R_des))
    return np.concatenate((pos - p_des, w)), ok


@njit(**OPTS)
def compute_task_force(K, D, Lambda, h_c, acc_des, error, error_dot):
    """F = h_c + Lambda_c xdd_d - D xd~ - K x~ (d,) [N, Nm] (Section III-B)."""
    return h_c + mv(Lambda, acc_des) - mv(D, error_dot) - mv(K, error)
