"""`pidexp.control.contact_qp`'s build and solve, compiled: the same `ContactQP` arrays
filled, and solved by DAQP's C API (`pidexp.control.fast.daqp_c`) with the same residual
checks (`qp_residuals`, `QPTolerance`)."""

from __future__ import annotations

import numpy as np
from numba import njit

from pidexp.control.fast.daqp_c import EXIT_OPTIMAL, daqp_solve
from pidexp.control.fast.linalg import OPTS, mm, mv, t_mm
from pidexp.control.qp_solvers import qp_residuals


@njit(**OPTS)
def build_contact_qp(eta, R, tau_c_map, A, b, T, epsilon, tangential_weight, H, q, G, h):
    """Eq. (25) of this tick into the kept arrays of a `ContactQP`: H[:k, :k] =
    2 (tau_c_map^T tau_c_map + eps I) (+ the tangential cost), q[:k], G[:, :k] = -A R and
    h = b - A eta (the cones A lambda <= b at lambda = eta - R F_c). The slack parts of
    H, q and G are constant (set when the `ContactQP` was made)."""
    k = R.shape[0]
    for i in range(k):  # H[:k, :k] = 2 tau_c_map^T tau_c_map, upper triangle, mirrored
        for j in range(i, k):
            acc = 0.0
            for r in range(tau_c_map.shape[0]):
                acc += tau_c_map[r, i] * tau_c_map[r, j]
            H[i, j] = 2.0 * acc
            H[j, i] = 2.0 * acc
        H[i, i] += 2.0 * epsilon
        q[i] = 0.0
    if tangential_weight > 0.0:
        TR = mm(T, R)
        TRTR = t_mm(TR, TR)
        c = t_mm(TR, mv(T, eta).reshape(-1, 1))[:, 0]
        for i in range(k):
            for j in range(k):
                H[i, j] += 2.0 * tangential_weight * TRTR[i, j]
            q[i] = -2.0 * tangential_weight * c[i]
    for i in range(A.shape[0]):  # G[:, :k] = -A R, h = b - A eta (A's zeros skipped)
        for j in range(k):
            G[i, j] = 0.0
        acc = b[i]
        for c in range(k):
            a = A[i, c]
            if a != 0.0:
                acc -= a * eta[c]
                for j in range(k):
                    G[i, j] -= a * R[c, j]
        h[i] = acc


@njit(**OPTS)
def zero_force_is_optimal(eta, A, b, tangential_weight):
    """Whether F_c = 0, s = 0 solves Eq. (25) exactly (no tangential cost and A eta <= b)."""
    if tangential_weight != 0.0:
        return False
    Ae = mv(A, eta)
    for i in range(Ae.shape[0]):
        if Ae[i] > b[i]:
            return False
    return True


@njit(**OPTS)
def solve_contact_qp(workspace, H, q, G, h, lb, upper, lower, x, lam, tol_primal, tol_dual,
                     tol_gap):
    """`pidexp.control.contact_qp.solve_contact_qp` with DAQP: x (k + m,) = [F_c; s] and
    lam (DAQP's multipliers, the bounds' first) from the kept `DaqpWorkspace.mem`, warm
    from the last solve. Returns (found, exitflag, iterations, solve time [s] by DAQP's
    timer, primal residual [N], relative dual residual, relative duality gap); found: DAQP
    reports an optimum and every residual is within its tolerance (`QPTolerance`)."""
    nx = H.shape[0]
    upper[nx:] = h
    flag, iterations, solve_s = daqp_solve(workspace, H, q, G, upper, lower, x, lam)
    if flag < 0 and iterations == 0:  # DAQP refused the problem (setup / update): no answer
        x[:] = np.nan
    primal, dual, gap = qp_residuals(H, q, G, h, lb, x, lam[nx:], lam[:nx])
    found = (flag == EXIT_OPTIMAL and primal <= tol_primal and dual <= tol_dual
             and gap <= tol_gap)
    return found, flag, iterations, solve_s, primal, dual, gap
