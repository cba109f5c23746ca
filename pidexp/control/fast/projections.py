"""`pidexp.control.projections`, compiled: the same names, the same matrices.

Every inverse is a Cholesky factorisation instead of an SVD pseudo-inverse, and
each function also returns ok (False when a factorisation fails: the controller then
hands the tick to the reference). Two steps take another route than the reference
(docs/DERIVATIONS.md derives both):

- `compute_Mc_inv_P`: W = M_c^-1 P without forming M_c, from a null-space basis Z of
  J_c, W = Z (Z^T M Z)^-1 Z^T (or from M^-1 when a leg is near-singular);
- `compute_Mg`: M_g from the 6 base rows E of N_u: [(I - B) N_u]^+ = E^T (E E^T)^-1 S,
  so M_g = I - N_u E^T (E E^T)^-1 S differs from I in its first 6 columns only.

Where the reference applies M_c^-1 (the task bias) the compiled path uses
M_c^-1 x = W x + (I - W M)(I - P) x.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pidexp.control.fast.linalg import (
    OPTS,
    cho_inverse,
    cho_solve,
    cholesky,
    gram,
    inverse3,
    lower_solve,
    mm,
    mm_t,
    mtv,
    mv,
    t_mm,
    tr,
)

N_BASE = 6


@njit(**OPTS)
def compute_contact_pinv(J_c):
    """(J_c^T)^+ = (J_c J_c^T)^-1 J_c (k, n), and ok."""
    L, ok = cholesky(mm_t(J_c, J_c))
    if not ok:
        return np.zeros(J_c.shape), False
    return cho_solve(L, J_c), True


@njit(**OPTS)
def compute_P(J_c, Jc_T_pinv):
    """P = I - J_c^+ J_c = I - J_c^T (J_c^T)^+ (n, n) (Section II-A); symmetric, so each
    entry above the diagonal is computed once (zero entries of J_c skipped)."""
    k, n = J_c.shape
    P = np.zeros((n, n))
    for r in range(k):
        for i in range(n):
            a = J_c[r, i]
            if a != 0.0:
                for j in range(i, n):
                    P[i, j] -= a * Jc_T_pinv[r, j]
    for i in range(n):
        P[i, i] += 1.0
        for j in range(i + 1, n):
            P[j, i] = P[i, j]
    return P


@njit(**OPTS)
def leg_columns(masks, stance_rows):
    """The joint columns (past the 6 base ones) of each stance foot's chain, 3 per foot in
    stance order, and whether every stance foot has exactly 3 of its own."""
    m = stance_rows.shape[0]
    n = masks.shape[1]
    cols = np.zeros(3 * m, dtype=np.int64)
    used = np.zeros(n, dtype=np.bool_)
    for i in range(m):
        c = 0
        for j in range(N_BASE, n):
            if masks[stance_rows[i], j]:
                if c == 3 or used[j]:
                    return cols, False
                cols[3 * i + c] = j
                used[j] = True
                c += 1
        if c != 3:
            return cols, False
    return cols, True


@njit(**OPTS)
def _nullspace_inverse(M, J_c, cols):
    """W = Z (Z^T M Z)^-1 Z^T for the null-space basis Z of J_c that keeps the base and
    every joint off a stance leg free: a stance foot's row block reads
    J_c[f, free] v_free + B_f v_leg = 0 (B_f the 3 x 3 block of its own leg joints,
    zero off its chain), so its leg rows of Z are -B_f^-1 J_c[f, free]. ok False when a
    B_f is ill-conditioned or Z^T M Z not positive definite."""
    n = M.shape[0]
    k = J_c.shape[0]
    nf = n - k
    owner = np.full(n, -1)
    for i in range(k):
        owner[cols[i]] = i
    free = np.empty(nf, dtype=np.int64)
    p = 0
    for j in range(n):
        if owner[j] < 0:
            free[p] = j
            p += 1
    ZT = np.zeros((nf, n))  # Z^T
    for p in range(nf):
        ZT[p, free[p]] = 1.0
    B = np.empty((3, 3))
    for f in range(k // 3):
        for r in range(3):
            for c in range(3):
                B[r, c] = J_c[3 * f + r, cols[3 * f + c]]
        Binv, ok = inverse3(B)
        if not ok:
            return ZT, False
        for c in range(3):
            col = cols[3 * f + c]
            for p in range(nf):
                acc = 0.0
                for r in range(3):
                    acc += Binv[c, r] * J_c[3 * f + r, free[p]]
                ZT[p, col] = -acc
    La, ok = cholesky(mm_t(mm(ZT, M), ZT))  # Z^T M Z
    if not ok:
        return ZT, False
    return gram(lower_solve(La, ZT)), True  # (La^-1 Z^T)^T (La^-1 Z^T)


@njit(**OPTS)
def _inverse_inertia_route(M, J_c):
    """W = M^-1 - X S^-1 X^T with X = M^-1 J_c^T, S = J_c X: the same matrix by M^-1."""
    Lm, ok = cholesky(M)
    if not ok:
        return M, False
    X = cho_solve(Lm, tr(J_c))
    Ls, ok = cholesky(mm(J_c, X))
    if not ok:
        return M, False
    return cho_inverse(Lm) - gram(lower_solve(Ls, tr(X))), True


@njit(**OPTS)
def compute_Mc_inv_P(M, J_c, leg_cols, use_basis):
    """W = M_c^-1 P (n, n), the constrained inverse inertia (Eq. 5), and ok: by the
    null-space basis of J_c when `use_basis` (each stance foot with its own 3 leg
    columns `leg_cols`, `leg_columns`) and no leg block is near-singular, else by M^-1."""
    if use_basis:
        W, ok = _nullspace_inverse(M, J_c, leg_cols)
        if ok:
            return W, True
    return _inverse_inertia_route(M, J_c)


@njit(**OPTS)
def compute_Pdot_qdot(Jc_T_pinv, drift_c):
    """P-dot q-dot = -J_c^+ J_c-dot q-dot (n,), while the contacts hold."""
    return -mtv(Jc_T_pinv, drift_c)


@njit(**OPTS)
def compute_task_inertia(J, W):
    """Lambda_c = (J M_c^-1 P J^T)^-1 (d, d) (Eq. 5), and ok."""
    L, ok = cholesky(mm_t(mm(J, W), J))
    if not ok:
        return np.zeros((J.shape[0], J.shape[0])), False
    return cho_inverse(L), True


@njit(**OPTS)
def compute_task_bias(J, drift, Lambda, M, W, h, Pdot_qdot):
    """h_c = Lambda_c [J M_c^-1 (P h - P-dot q-dot) - J-dot q-dot] (d,) (Eq. 5), with
    M_c^-1 (P h - P-dot q-dot) = W h - P-dot q-dot + W M P-dot q-dot (P-dot q-dot lies
    in the range of J_c^T, where M_c^-1 = I - W M)."""
    bias = mv(W, h) - Pdot_qdot + mv(W, mv(M, Pdot_qdot))
    return mv(Lambda, mv(J, bias) - drift)


@njit(**OPTS)
def _consistent_nullspace(J, W):
    """I - J^T (J W J^T)^-1 J W (n, n), and ok: one Cholesky solve, the task inertia
    (J W J^T)^-1 not formed."""
    N = np.eye(W.shape[0])
    JW = mm(J, W)
    L, ok = cholesky(mm_t(JW, J))
    if not ok:
        return N, False
    X = cho_solve(L, JW)  # (J W J^T)^-1 J W
    for r in range(J.shape[0]):  # N -= J^T X in place, row by row of J and X
        for i in range(N.shape[0]):
            a = J[r, i]
            if a != 0.0:
                for j in range(N.shape[1]):
                    N[i, j] -= a * X[r, j]
    return N, True


@njit(**OPTS)
def compute_N1(J_1, W, consistent):
    """N_1 (n, n), and ok: I - J_1^T Lambda_1 J_1 M_c^-1 P (consistent) or I - J_1^+ J_1
    (printed); I when J_1 has no rows."""
    if J_1.shape[0] == 0:
        return np.eye(W.shape[0]), True
    if consistent:
        return _consistent_nullspace(J_1, W)
    L, ok = cholesky(mm_t(J_1, J_1))
    if not ok:
        return np.eye(W.shape[0]), False
    return np.eye(W.shape[0]) - t_mm(J_1, cho_solve(L, J_1)), True  # J_1^+ = J_1^T (J_1 J_1^T)^-1


@njit(**OPTS)
def compute_Nu(J_a, W):
    """N_u = I - J_a^T Lambda_a J_a M_c^-1 P (n, n) (Section II-B), and ok."""
    return _consistent_nullspace(J_a, W)


@njit(**OPTS)
def compute_Mg(N_u):
    """M_g = I - N_u [(I - B) N_u]^+ (n, n) (Eq. 12), and ok. (I - B) N_u has the 6 base
    rows E = N_u[:6] and zeros below, so its pseudo-inverse is E^T (E E^T)^-1 S (S the
    first 6 components) and M_g = I except its first 6 columns, I - N_u E^T (E E^T)^-1."""
    n = N_u.shape[0]
    E = np.ascontiguousarray(N_u[:N_BASE])
    L, ok = cholesky(mm_t(E, E))
    M_g = np.eye(n)
    if not ok:
        return M_g, False
    NE = mm(N_u, tr(cho_solve(L, E)))  # (n, 6) N_u E^T (E E^T)^-1
    for i in range(n):
        for j in range(N_BASE):
            M_g[i, j] -= NE[i, j]
    return M_g, True


@njit(**OPTS)
def compute_tau_u(M_g, P, J_1, F_1, N_1, J_2, F_2):
    """tau_u = M_g P (J_1^T F_1 + N_1 J_2^T F_2) (n,) [N, Nm] (Eq. 15)."""
    tau_star = mtv(J_1, F_1) + mv(N_1, mtv(J_2, F_2))
    return mv(M_g, mv(P, tau_star))


@njit(**OPTS)
def compute_tau_c_map(M_g, J_c, out=None):
    """M_g J_c^T (n, k): tau_c = M_g J_c^T F_c (Eq. 12). M_g is I past its first 6 columns
    (`compute_Mg`), so each entry is a 6-term sum and, below the base rows, J_c's own.
    Written into `out` (n, k) when given (the stance's `ContactQP.tau_map`), else new."""
    n = M_g.shape[0]
    k = J_c.shape[0]
    if out is None:
        out = np.empty((n, k))
    for i in range(n):
        for c in range(k):
            acc = 0.0
            for j in range(N_BASE):
                acc += M_g[i, j] * J_c[c, j]
            if i >= N_BASE:
                acc += J_c[c, i]
            out[i, c] = acc
    return out
