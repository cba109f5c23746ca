"""Projections of the projected-inverse-dynamics controller (paper Sections II-III).

Notation as in the paper and `docs/NOTATION.md`: n generalised velocities, k stacked
contact constraints, d a task's dimension. These are the reference implementations:
plain numpy, with pseudo-inverses where the paper writes them. `pidexp.control.fast`
has a compiled function of the same name for each (tests/test_fast_stages.py compares
them stage by stage).
"""

from __future__ import annotations

import numpy as np

RCOND = 1e-10
N_BASE = 6  # unactuated floating-base rows of B (Eq. 1)


def pinv(A: np.ndarray) -> np.ndarray:
    """Moore-Penrose pseudo-inverse."""
    return np.linalg.pinv(A, rcond=RCOND)


def compute_contact_pinv(J_c: np.ndarray) -> np.ndarray:
    """(J_c^T)^+ (k, n): maps a generalised force onto contact forces (Eq. 23-24)."""
    return pinv(J_c.T)


def compute_P(J_c: np.ndarray, Jc_T_pinv: np.ndarray) -> np.ndarray:
    """Null-space projector of the constraints, P = I - J_c^+ J_c (n, n) (Section II-A),
    with J_c^+ = ((J_c^T)^+)^T from `compute_contact_pinv`."""
    return np.eye(J_c.shape[1]) - Jc_T_pinv.T @ J_c


def compute_Mc(M: np.ndarray, P: np.ndarray) -> np.ndarray:
    """Constraint-consistent inertia M_c = P M + I - P (n, n) (below Eq. 5)."""
    return P @ M + np.eye(M.shape[0]) - P


def compute_Mc_inv_P(Mc_inv: np.ndarray, P: np.ndarray) -> np.ndarray:
    """W = M_c^-1 P (n, n): the constrained inverse inertia every task uses (Eq. 5).

    Symmetric, W J_c^T = 0 and W M W = W (docs/DERIVATIONS.md)."""
    return Mc_inv @ P


def compute_Pdot_qdot(Jc_T_pinv: np.ndarray, drift_c: np.ndarray) -> np.ndarray:
    """P-dot q-dot = -J_c^+ J_c-dot q-dot (n,) (units of v per second), while the contacts
    hold (J_c v = 0); drift_c (k,) = J_c-dot q-dot [m/s^2]."""
    return -Jc_T_pinv.T @ drift_c


def compute_task_inertia(J: np.ndarray, Mc_inv_P: np.ndarray) -> np.ndarray:
    """Constraint-consistent task-space inertia Lambda_c = (J M_c^-1 P J^T)^-1 (d, d) (Eq. 5)."""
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
    """h_c = Lambda_c [J M_c^-1 (P h - P-dot q-dot) - J-dot q-dot] (d,) [N, Nm] (Eq. 5)."""
    return Lambda @ (J @ Mc_inv @ (P @ h - Pdot_qdot) - drift)


def compute_N1(J_1: np.ndarray, Mc_inv_P: np.ndarray, consistent: bool = True) -> np.ndarray:
    """Torque-space null-space projector of the primary task (n, n).

    consistent: N_1 = I - J_1^T Lambda_1 J_1 M_c^-1 P (dynamically consistent,
    the default); printed: N_1 = I - J_1^+ J_1 (Section II-B as printed). I when
    there is no primary task (J_1 with no rows).
    """
    n = J_1.shape[1]
    if J_1.shape[0] == 0:
        return np.eye(n)
    if consistent:
        Lambda_1 = compute_task_inertia(J_1, Mc_inv_P)
        return np.eye(n) - J_1.T @ Lambda_1 @ J_1 @ Mc_inv_P
    return np.eye(n) - pinv(J_1) @ J_1


def compute_Nu(J_a: np.ndarray, Mc_inv_P: np.ndarray) -> np.ndarray:
    """Null space consistent with all tasks, N_u = I - J_a^T Lambda_a J_a M_c^-1 P (n, n)
    (Section II-B), J_a = [J_1; J_2] the stacked task Jacobians."""
    Lambda_a = compute_task_inertia(J_a, Mc_inv_P)
    return np.eye(J_a.shape[1]) - J_a.T @ Lambda_a @ J_a @ Mc_inv_P


def selection_B(n: int, n_base: int = N_BASE) -> np.ndarray:
    """B = diag(0_6, I): only the joints are actuated (Eq. 1)."""
    B = np.eye(n)
    B[:n_base, :n_base] = 0.0
    return B


def compute_Mg(N_u: np.ndarray, n_base: int = N_BASE) -> np.ndarray:
    """Admissible-torque map M_g = I - N_u [(I - B) N_u]^+ (n, n) (Eq. 12): M_g x has zero
    base rows for any x."""
    n = N_u.shape[0]
    I_minus_B = np.eye(n) - selection_B(n, n_base)
    return np.eye(n) - N_u @ pinv(I_minus_B @ N_u)


def compute_tau_u(
    M_g: np.ndarray, P: np.ndarray, J_1: np.ndarray, F_1: np.ndarray, N_1: np.ndarray,
    J_2: np.ndarray, F_2: np.ndarray,
) -> np.ndarray:
    """Motion torque tau_u = M_g P (J_1^T F_1 + N_1 J_2^T F_2) (n,) [N, Nm] (Eq. 15); J_1
    with no rows (and F_1 empty, N_1 = I) on four feet."""
    return M_g @ (P @ (J_1.T @ F_1 + N_1 @ (J_2.T @ F_2)))


def compute_tau_c_map(M_g: np.ndarray, J_c: np.ndarray) -> np.ndarray:
    """M_g J_c^T (n, k): the contact torque tau_c = M_g J_c^T F_c of a commanded F_c (Eq. 12,
    with (I - P) J_c^T = J_c^T)."""
    return M_g @ J_c.T
