"""`pidexp.control.prediction`, compiled: eta and R of Eq. (24).

M_c^-1 is applied as M_c^-1 x = W x + (I - W M)(I - P) x (docs/DERIVATIONS.md), and
the consistent R = (J_c^T)^+ (I - M W) tau_c_map as the reference writes it.
"""

from __future__ import annotations

from numba import njit

from pidexp.control.fast.linalg import OPTS, mm, mv


@njit(**OPTS)
def apply_Mc_inv(M, W, P, x):
    """M_c^-1 x (n,) = W x + (I - W M)(I - P) x, from W = M_c^-1 P (no M_c formed)."""
    y = x - mv(P, x)  # (I - P) x
    return mv(W, x) + y - mv(W, mv(M, y))


@njit(**OPTS)
def predict_contact_force(M, h, P, W, Jc_T_pinv, tau_u, Jx_F, Pdot_qdot, consistent):
    """eta (k,) [N]: the contact force with F_c = 0 (Eq. 24); Jx_F = J_x^T F-hat_x (n,)."""
    if consistent:
        qdd = apply_Mc_inv(M, W, P, mv(P, tau_u + Jx_F - h) + Pdot_qdot)
        return mv(Jc_T_pinv, mv(M, qdd) + h - tau_u - Jx_F)
    qdd = apply_Mc_inv(M, W, P, tau_u - mv(P, h) + Pdot_qdot)
    u = mv(M, qdd) + h - Jx_F
    return mv(Jc_T_pinv, u - mv(P, u))


@njit(**OPTS)
def compute_rho_map(M, W, Jc_T_pinv, tau_c_map, consistent, out=None):
    """R (k, k) with rho = R F_c (Eq. 24); written into `out` when given (the stance's
    `ContactQP.R`), else new."""
    if consistent:
        return mm(Jc_T_pinv, tau_c_map - mm(M, mm(W, tau_c_map)), out)
    return mm(Jc_T_pinv, tau_c_map, out)
