"""The contact force a torque will produce, Eq. (24) (reference implementation).

With the contacts rigid, the contact force of a commanded torque tau is
lambda = (J_c^T)^+ [M qdd + h - tau - J_x^T F_x], the acceleration qdd from the
constrained dynamics M_c qdd = P (tau + J_x^T F_x - h) + P-dot q-dot. Split as
tau = tau_u + tau_c with tau_c = M_g J_c^T F_c (linear in F_c):

    lambda = eta - rho,   eta = lambda at F_c = 0,   rho = R F_c.

"consistent" is this form (docs/DERIVATIONS.md: why it already contains the push
in steady state); "printed" is the paper's Eq. (20)/(24) as printed, whose
acceleration ignores what F_x itself does to the robot.
"""

from __future__ import annotations

import numpy as np


def predict_contact_force(
    M: np.ndarray, h: np.ndarray, P: np.ndarray, Mc_inv: np.ndarray, Jc_T_pinv: np.ndarray,
    tau_u: np.ndarray, Jx_F: np.ndarray, Pdot_qdot: np.ndarray, consistent: bool = True,
) -> np.ndarray:
    """eta (k,) [N]: the contact force with F_c = 0 (Eq. 24); Jx_F = J_x^T F-hat_x (n,)."""
    if consistent:
        qdd = Mc_inv @ (P @ (tau_u + Jx_F - h) + Pdot_qdot)
        return Jc_T_pinv @ (M @ qdd + h - tau_u - Jx_F)
    qdd = Mc_inv @ (tau_u - P @ h + Pdot_qdot)
    return Jc_T_pinv @ ((np.eye(M.shape[0]) - P) @ (M @ qdd + h - Jx_F))


def compute_rho_map(
    M: np.ndarray, Mc_inv_P: np.ndarray, Jc_T_pinv: np.ndarray, tau_c_map: np.ndarray,
    consistent: bool = True,
) -> np.ndarray:
    """R (k, k) with rho = R F_c (Eq. 24): the contact force that tau_c = tau_c_map F_c
    takes away; consistent: (J_c^T)^+ (I - M M_c^-1 P) tau_c_map, printed: (J_c^T)^+
    tau_c_map."""
    if consistent:
        return Jc_T_pinv @ (tau_c_map - M @ (Mc_inv_P @ tau_c_map))
    return Jc_T_pinv @ tau_c_map
