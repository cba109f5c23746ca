"""Projections of the projected-inverse-dynamics controller (paper Sections II-III).

Notation as in the paper and `docs/NOTATION.md`: n generalised velocities,
k stacked contact constraints. These are the reference implementations: plain,
readable, with pseudo-inverses where the paper writes them.
"""

from __future__ import annotations

import numpy as np

RCOND = 1e-10


def pinv(A: np.ndarray) -> np.ndarray:
    """Moore-Penrose pseudo-inverse."""
    return np.linalg.pinv(A, rcond=RCOND)


def compute_P(J_c: np.ndarray) -> np.ndarray:
    """Null-space projector of the constraints, P = I - J_c^+ J_c (Section II-A)."""
    n = J_c.shape[1]
    if J_c.shape[0] == 0:
        return np.eye(n)
    return np.eye(n) - pinv(J_c) @ J_c


def compute_Mc(M: np.ndarray, P: np.ndarray) -> np.ndarray:
    """Constraint-consistent inertia M_c = P M + I - P (below Eq. 5)."""
    return P @ M + np.eye(M.shape[0]) - P


def compute_Pdot_qdot(J_c: np.ndarray, drift_c: np.ndarray) -> np.ndarray:
    """P-dot q-dot = -J_c^+ J_c-dot q-dot, valid while the contacts hold."""
    if J_c.shape[0] == 0:
        return np.zeros(J_c.shape[1])
    return -pinv(J_c) @ drift_c


def compute_task_inertia(J: np.ndarray, Mc_inv_P: np.ndarray) -> np.ndarray:
    """Constraint-consistent task-space inertia Lambda_c = (J M_c^-1 P J^T)^-1 (Eq. 5)."""
    return np.linalg.inv(J @ Mc_inv_P @ J.T)


def compute_task_bias(
    J: np.ndarray,
    drift: np.ndarray,
    Lambda: np.ndarray,
    Mc_inv: np.ndarray,
    P: np.ndarray,
    h: np.ndarray,
    Pdot_qdot: np.ndarray,
) -> np.ndarray:
    """h_c = Lambda_c [J M_c^-1 (P h - P-dot q-dot) - J-dot q-dot] (Eq. 5)."""
    return Lambda @ (J @ Mc_inv @ (P @ h - Pdot_qdot) - drift)


def compute_N1(J_1: np.ndarray, Mc_inv_P: np.ndarray, consistent: bool = True) -> np.ndarray:
    """Torque-space null-space projector of the primary task.

    consistent: N_1 = I - J_1^T Lambda_1 J_1 M_c^-1 P (dynamically consistent,
    the default); printed: N_1 = I - J_1^+ J_1 (Section II-B as printed).
    """
    n = J_1.shape[1]
    if J_1.shape[0] == 0:
        return np.eye(n)
    if consistent:
        Lambda_1 = compute_task_inertia(J_1, Mc_inv_P)
        return np.eye(n) - J_1.T @ Lambda_1 @ J_1 @ Mc_inv_P
    return np.eye(n) - pinv(J_1) @ J_1


def compute_Nu(J_a: np.ndarray, Mc_inv_P: np.ndarray) -> np.ndarray:
    """Null space consistent with all tasks, N_u = I - J_a^T Lambda_a J_a M_c^-1 P (Sec. II-B)."""
    Lambda_a = compute_task_inertia(J_a, Mc_inv_P)
    return np.eye(J_a.shape[1]) - J_a.T @ Lambda_a @ J_a @ Mc_inv_P


def selection_B(n: int, n_base: int = 6) -> np.ndarray:
    """B = diag(0_6, I): only the joints are actuated (Eq. 1)."""
    B = np.eye(n)
    B[:n_base, :n_base] = 0.0
    return B


def compute_Mg(N_u: np.ndarray, n_base: int = 6) -> np.ndarray:
    """Admissible-torque map M_g = I - N_u [(I - B) N_u]^+ (Eq. 12)."""
    n = N_u.shape[0]
    I_minus_B = np.eye(n) - selection_B(n, n_base)
    return np.eye(n) - N_u @ pinv(I_minus_B @ N_u)
