"""Compiled (numba) arithmetic of the fast controller tick.

`tick` does the work of a tick after pinocchio's `computeAllTerms`, reading
pinocchio's arrays by address (`data_addresses`):

- `robot_terms`: contact-point and torso Jacobians and drifts from pinocchio's
  joint Jacobians `data.J` and their time variation `data.dJ` (both world frame,
  at the world origin), without a frame call per foot.
- `tick_algebra`: projections (M_c⁻¹P by `_nullspace_inverse`, or from M⁻¹), the
  two impedance tasks, M_g, the estimate F-hat_x (Eq. 21) and the contact-force
  prediction, the formulas of `pidexp.control.fast` (its docstring derives them).

`qp_arrays` and `apply_contact_force` are the QP tick's compiled parts around
piqp; `foot_centres` gives the walk's foot positions and velocities.

Everything here is plain loops over small dense matrices (n = 18): for these
sizes a compiled loop beats a numpy call, whose overhead (~2 µs) exceeds its
arithmetic. Compiled once per machine (numba's cache, next to this file).
A failed Cholesky factorisation returns ok = False; the caller then hands
the tick to the reference implementation.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import njit, types
from numba.extending import intrinsic

_OPTS = dict(cache=True, fastmath={'reassoc', 'contract'}, nogil=True)

# Where `tick` may stop early (for `pidexp bench`'s breakdown of the compiled work); in order.
ENTRY, TERMS, PROJECTIONS, TASKS, ADMISSIBLE, ESTIMATE, FULL = range(7)
STAGES = {  # bench name -> the stage its work ends with
    "call": ENTRY, "robot_terms": TERMS, "projections": PROJECTIONS, "tasks": TASKS,
    "admissible": ADMISSIBLE, "estimate": ESTIMATE, "prediction_output": FULL,
}


@njit(**_OPTS)
def cholesky(A):
    """Lower Cholesky factor L of a symmetric positive-definite A (lower triangle read)."""
    n = A.shape[0]
    L = np.zeros((n, n))
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 0.0:
            return L, False
        d = np.sqrt(s)
        L[j, j] = d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / d
    return L, True


@njit(**_OPTS)
def cho_solve(L, B):
    """A⁻¹ B for A = L Lᵀ; B is (n, m). Row operations, so the inner loops run along rows."""
    X = lower_solve(L, B)  # L Y = B
    n, m = B.shape
    for i in range(n - 1, -1, -1):  # Lᵀ X = Y
        Xi = X[i]
        for k in range(i + 1, n):
            f = L[k, i]
            Xk = X[k]
            for c in range(m):
                Xi[c] -= f * Xk[c]
        f = 1.0 / L[i, i]
        for c in range(m):
            Xi[c] *= f
    return X


@njit(**_OPTS)
def lower_solve(L, B):
    """L⁻¹ B for a lower-triangular L; B is (n, m)."""
    n, m = B.shape
    X = np.empty((n, m))
    for i in range(n):
        Xi = X[i]
        Bi = B[i]
        for c in range(m):
            Xi[c] = Bi[c]
        for k in range(i):
            f = L[i, k]
            Xk = X[k]
            for c in range(m):
                Xi[c] -= f * Xk[c]
        f = 1.0 / L[i, i]
        for c in range(m):
            Xi[c] *= f
    return X


@njit(**_OPTS)
def gram(V):
    """Vᵀ V, summed row by row of V (exactly symmetric: C[i, j] and C[j, i] add the same
    products in the same order)."""
    return t_mm(V, V)


@njit(**_OPTS)
def cho_inverse(L):
    return cho_solve(L, np.eye(L.shape[0]))


@njit(**_OPTS)
def mv(A, x):
    """A @ x as a plain loop: for these sizes a BLAS call costs more than its arithmetic."""
    n, m = A.shape
    y = np.empty(n)
    for i in range(n):
        acc = 0.0
        for k in range(m):
            acc += A[i, k] * x[k]
        y[i] = acc
    return y


@njit(**_OPTS)
def mtv(A, x):
    """Aᵀ @ x, row by row of A (the inner loop runs along A's rows)."""
    n, m = A.shape
    y = np.zeros(m)
    for k in range(n):
        a = x[k]
        row = A[k]
        for j in range(m):
            y[j] += row[j] * a
    return y


@njit(**_OPTS)
def mm(A, B):
    """A @ B in i-k-j order (the inner loop runs along rows of B and of the result);
    zero entries of A are skipped."""
    m, p = A.shape
    n = B.shape[1]
    C = np.zeros((m, n))
    for i in range(m):
        for k in range(p):
            a = A[i, k]
            if a != 0.0:  # the Jacobians' columns off a foot's chain
                for j in range(n):
                    C[i, j] += a * B[k, j]
    return C


@njit(**_OPTS)
def mm_t(A, B):
    """A @ Bᵀ: dot products of the rows of A and B."""
    m, p = A.shape
    n = B.shape[0]
    C = np.empty((m, n))
    for i in range(m):
        Ai = A[i]
        for j in range(n):
            Bj = B[j]
            acc = 0.0
            for k in range(p):
                acc += Ai[k] * Bj[k]
            C[i, j] = acc
    return C


@njit(**_OPTS)
def t_mm(A, B):
    """Aᵀ @ B in k-i-j order (the inner loop runs along rows of B and of the result)."""
    p, m = A.shape
    n = B.shape[1]
    C = np.zeros((m, n))
    for k in range(p):
        Ak = A[k]
        Bk = B[k]
        for i in range(m):
            a = Ak[i]
            Ci = C[i]
            for j in range(n):
                Ci[j] += a * Bk[j]
    return C


@njit(**_OPTS)
def tr(A):
    """Aᵀ, contiguous."""
    return np.ascontiguousarray(A.T)


@njit(**_OPTS)
def _point(J, dJ, v, mask, p_frame, p_point):
    """Jacobian and drift (J-dot q-dot, q-dd = 0) of a point p_point that moves with the
    frame at p_frame in translation only (a world-fixed offset, as the foot sphere's
    lowest point): drift = a_frame + alpha x (p_point - p_frame). Scalar accumulators:
    a small array per vector cost more than the arithmetic."""
    n = J.shape[1]
    Jp = np.zeros((3, n))
    px, py, pz = p_point[0], p_point[1], p_point[2]
    w0 = w1 = w2 = 0.0  # omega
    b0 = b1 = b2 = 0.0  # alpha
    u0 = u1 = u2 = 0.0  # origin-based linear velocity of the supporting chain
    c0 = c1 = c2 = 0.0  # its acceleration
    for j in range(n):
        if mask[j]:
            a0, a1, a2 = J[3, j], J[4, j], J[5, j]
            Jp[0, j] = J[0, j] - (py * a2 - pz * a1)
            Jp[1, j] = J[1, j] - (pz * a0 - px * a2)
            Jp[2, j] = J[2, j] - (px * a1 - py * a0)
            vj = v[j]
            w0 += a0 * vj
            w1 += a1 * vj
            w2 += a2 * vj
            b0 += dJ[3, j] * vj
            b1 += dJ[4, j] * vj
            b2 += dJ[5, j] * vj
            u0 += J[0, j] * vj
            u1 += J[1, j] * vj
            u2 += J[2, j] * vj
            c0 += dJ[0, j] * vj
            c1 += dJ[1, j] * vj
            c2 += dJ[2, j] * vj
    fx, fy, fz = p_frame[0], p_frame[1], p_frame[2]
    f0 = u0 - (fy * w2 - fz * w1)  # v_frame = vel - p_frame x omega
    f1 = u1 - (fz * w0 - fx * w2)
    f2 = u2 - (fx * w1 - fy * w0)
    drift = np.empty(3)  # acc - p_point x alpha + omega x v_frame
    drift[0] = c0 - (py * b2 - pz * b1) + (w1 * f2 - w2 * f1)
    drift[1] = c1 - (pz * b0 - px * b2) + (w2 * f0 - w0 * f2)
    drift[2] = c2 - (px * b1 - py * b0) + (w0 * f1 - w1 * f0)
    alpha = np.empty(3)
    alpha[0], alpha[1], alpha[2] = b0, b1, b2
    return Jp, drift, alpha


@njit(**_OPTS)
def robot_terms(M_upper, J, dJ, v, rots, trans, local, masks, offsets):
    """M (symmetric), the contact points and the torso of one state.

    rots, trans: (5, 3, 3), (5, 3) world placement of the parent joint of each foot
    frame (FEET order) and of the base frame (last); local: (5, 3) frame origins in
    their joint; masks: (5, n) the columns of each frame's supporting chain;
    offsets: (4, 3) contact point minus foot centre, world (d = -r n).
    """
    n = M_upper.shape[0]
    M = np.empty((n, n))
    for i in range(n):
        for j in range(i, n):
            M[i, j] = M_upper[i, j]
            M[j, i] = M_upper[i, j]
    foot_pos = np.empty((4, 3))
    J_feet = np.empty((4, 3, n))
    drift_feet = np.empty((4, 3))
    for f in range(4):
        centre = mv(rots[f], local[f]) + trans[f]
        point = centre + offsets[f]
        Jp, drift, _ = _point(J, dJ, v, masks[f], centre, point)
        foot_pos[f] = point
        J_feet[f] = Jp
        drift_feet[f] = drift
    base_rot = rots[4].copy()
    base_pos = mv(rots[4], local[4]) + trans[4]
    Jp, drift, alpha = _point(J, dJ, v, masks[4], base_pos, base_pos)
    J_base = np.zeros((6, n))
    J_base[:3] = Jp
    for j in range(n):
        if masks[4, j]:
            J_base[3:, j] = J[3:, j]
    drift_base = np.concatenate((drift, alpha))
    return M, foot_pos, J_feet, drift_feet, base_pos, base_rot, J_base, drift_base


@njit(**_OPTS)
def _estimate(K, D, Lam, error, error_dot, vel, acc_des, prev_vel, acc, has_prev, alpha, dt,
              use_acc):
    """Eq. (21) as `ExternalForceEstimator.update`: returns (force, filtered acceleration)."""
    acc = acc.copy()
    if has_prev:
        raw = (vel - prev_vel) / dt
        acc = acc + alpha * (raw - acc)
    force = mv(D, error_dot) + mv(K, error)
    if use_acc:
        force = force + mv(Lam, acc - acc_des)
    return force, acc


@njit(**_OPTS)
def _impedance(J, JW, drift, error, vel_des, acc_des, K, D, bias, v):
    """One Cartesian impedance task in the unconstrained space (JW = J M_c^-1 P): ok,
    Lambda_c, F = h_c + Lambda_c xdd_d - D xd~ - K x~, the task velocity J v and xd~."""
    vel = mv(J, v)
    error_dot = vel - vel_des
    L, ok = cholesky(mm_t(JW, J))
    if not ok:
        return False, L, vel, vel, error_dot
    Lambda = cho_inverse(L)  # (J M_c^-1 P J^T)^-1
    h_c = mv(Lambda, mv(J, bias) - drift)
    F = h_c + mv(Lambda, acc_des) - mv(D, error_dot) - mv(K, error)
    return True, Lambda, F, vel, error_dot


@njit(**_OPTS)
def leg_columns(masks, stance_rows):
    """The joint columns (past the 6 base ones) of each stance foot's chain, 3 per foot in
    stance order, and whether every stance foot has exactly 3 of its own."""
    m = stance_rows.shape[0]
    n = masks.shape[1]
    cols = np.zeros(3 * m, dtype=np.int64)
    used = np.zeros(n, dtype=np.bool_)
    for i in range(m):
        c = 0
        for j in range(6, n):
            if masks[stance_rows[i], j]:
                if c == 3 or used[j]:
                    return cols, False
                cols[3 * i + c] = j
                used[j] = True
                c += 1
        if c != 3:
            return cols, False
    return cols, True


@njit(**_OPTS)
def _inverse3(B):
    """B⁻¹ of a 3 x 3 block by its adjugate, and whether B is well conditioned
    (Frobenius condition number below 1e6; else the caller takes the M⁻¹ route)."""
    adj = np.empty((3, 3))
    adj[0, 0] = B[1, 1] * B[2, 2] - B[1, 2] * B[2, 1]
    adj[0, 1] = B[0, 2] * B[2, 1] - B[0, 1] * B[2, 2]
    adj[0, 2] = B[0, 1] * B[1, 2] - B[0, 2] * B[1, 1]
    adj[1, 0] = B[1, 2] * B[2, 0] - B[1, 0] * B[2, 2]
    adj[1, 1] = B[0, 0] * B[2, 2] - B[0, 2] * B[2, 0]
    adj[1, 2] = B[0, 2] * B[1, 0] - B[0, 0] * B[1, 2]
    adj[2, 0] = B[1, 0] * B[2, 1] - B[1, 1] * B[2, 0]
    adj[2, 1] = B[0, 1] * B[2, 0] - B[0, 0] * B[2, 1]
    adj[2, 2] = B[0, 0] * B[1, 1] - B[0, 1] * B[1, 0]
    det = B[0, 0] * adj[0, 0] + B[0, 1] * adj[1, 0] + B[0, 2] * adj[2, 0]
    nb = np.sqrt(np.sum(B * B))
    na = np.sqrt(np.sum(adj * adj))
    if not nb * na < 1e6 * abs(det):
        return adj, False
    return adj / det, True


@njit(**_OPTS)
def _nullspace_inverse(M, J_c, cols):
    """M_c⁻¹ P = Z (Zᵀ M Z)⁻¹ Zᵀ for the null-space basis Z of J_c that keeps the base
    and every joint off a stance leg free: a stance foot's row block reads
    J_c[f, free] v_free + B_f v_leg = 0 (B_f the 3 x 3 block of its own leg joints,
    zero off its chain), so its leg rows of Z are -B_f⁻¹ J_c[f, free]. Returns
    (W, ok); ok False when a B_f is ill-conditioned or Zᵀ M Z not positive definite."""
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
    ZT = np.zeros((nf, n))  # Zᵀ
    for p in range(nf):
        ZT[p, free[p]] = 1.0
    B = np.empty((3, 3))
    for f in range(k // 3):
        for r in range(3):
            for c in range(3):
                B[r, c] = J_c[3 * f + r, cols[3 * f + c]]
        Binv, ok = _inverse3(B)
        if not ok:
            return ZT, False
        for c in range(3):
            col = cols[3 * f + c]
            for p in range(nf):
                acc = 0.0
                for r in range(3):
                    acc += Binv[c, r] * J_c[3 * f + r, free[p]]
                ZT[p, col] = -acc
    A = mm_t(mm(ZT, M), ZT)  # Zᵀ M Z
    La, ok = cholesky(A)
    if not ok:
        return ZT, False
    return gram(lower_solve(La, ZT)), True  # (La⁻¹ Zᵀ)ᵀ (La⁻¹ Zᵀ)


@njit(**_OPTS)
def _inverse_inertia_terms(M, J_c):
    """The Cholesky factor Lm of M, X = M⁻¹ J_cᵀ and the Cholesky factor Ls of
    S = J_c X (the QP's map R, and M_c⁻¹ P when the null-space route is not taken);
    ok False when a factorisation fails."""
    n = M.shape[0]
    k = J_c.shape[0]
    Lm, ok = cholesky(M)
    if not ok:
        return Lm, np.zeros((n, k)), Lm[:k, :k].copy(), False
    X = cho_solve(Lm, tr(J_c))
    Ls, ok = cholesky(mm(J_c, X))
    return Lm, X, Ls, ok


@njit(**_OPTS)
def _failed(n):
    z = np.zeros(3)
    return (False, np.zeros(n), z, z, z, z, z, z, z, z, z, 0.0, False, np.zeros((n, 1)),
            np.zeros((1, 1)))


@njit(**_OPTS)
def tick_algebra(
    M, h, gravity, J_c, drift_c, v,
    J_2, drift_2, err_2, vel_des_2, acc_des_2, K_2, D_2, est_2, est_acc_2, est_prev_2,
    swing, J_1, drift_1, err_1, vel_des_1, acc_des_1, K_1, D_1, est_1, est_acc_1, est_prev_1,
    consistent_nullspace, consistent_prediction, use_fext_hat, cone_A, cone_b, qp_on,
    always_qp, leg_cols, legs, stop=FULL,
):
    """One tick's arithmetic from the model terms to tau_u, tau_map, eta and R.

    leg_cols: the 3 joint columns of each stance foot's leg (`leg_columns`), legs:
    whether they were found; M_c^-1 P then comes from a null-space basis of J_c
    (`_nullspace_inverse`), else from M^-1.

    est_*: (has previous velocity, alpha, dt, use acceleration) of each estimator,
    with its filtered acceleration and previous task velocity. Returns ok = False
    when a factorisation fails, and when the work is cut short at `stop` (one of
    STAGES: the benchmark times the stages from their cumulative costs).
    """
    n = M.shape[0]
    k = J_c.shape[0]
    none3 = np.zeros(3)
    Jc_T = tr(J_c)
    L, ok = cholesky(mm(J_c, Jc_T))
    if not ok:
        return _failed(n)
    Jc_T_pinv = cho_solve(L, J_c)  # (k, n) = (J_c^T)^+
    W, have_W = _nullspace_inverse(M, J_c, leg_cols) if legs else (M, False)
    X = np.zeros((n, k))  # X and Ls: made by the M^-1 route, else only for the QP's R
    Ls = np.zeros((k, k))
    if not have_W:  # M_c^-1 P = M^-1 - X S^-1 X^T
        Lm, X, Ls, ok_x = _inverse_inertia_terms(M, J_c)
        if not ok_x:
            return _failed(n)
        W = cho_inverse(Lm) - gram(lower_solve(Ls, tr(X)))
    if stop == PROJECTIONS:
        return _failed(n)

    Pdq = -mtv(Jc_T_pinv, drift_c)  # Pt = Jc_T_pinv^T
    bias = mv(W, h) - Pdq + mv(W, mv(M, Pdq))  # M_c^-1 (P h - P-dot q-dot)

    JW_2 = mm(J_2, W)
    ok2, Lambda_2, F_2, vel_2, err_dot_2 = _impedance(
        J_2, JW_2, drift_2, err_2, vel_des_2, acc_des_2, K_2, D_2, bias, v
    )
    if not ok2:
        return _failed(n)
    gw = mv(Lambda_2, mv(JW_2, gravity))
    gravity_norm = np.sqrt(np.sum(gw * gw))
    JT_F2 = mtv(J_2, F_2)

    F_1 = none3
    vel_1 = none3
    Lambda_1 = np.zeros((3, 3))
    err_dot_1 = none3
    if swing:
        JW_1 = mm(J_1, W)
        ok1, Lambda_1, F_1, vel_1, err_dot_1 = _impedance(
            J_1, JW_1, drift_1, err_1, vel_des_1, acc_des_1, K_1, D_1, bias, v
        )
        if not ok1:
            return _failed(n)
        if consistent_nullspace:
            N1_JT_F2 = JT_F2 - mtv(J_1, mv(Lambda_1, mv(JW_1, JT_F2)))
        else:
            L11, ok11 = cholesky(mm_t(J_1, J_1))
            if not ok11:
                return _failed(n)
            y = cho_solve(L11, mv(J_1, JT_F2).reshape(3, 1))[:, 0]
            N1_JT_F2 = JT_F2 - mtv(J_1, y)
        tau_star = mtv(J_1, F_1) + N1_JT_F2
        J_a = np.vstack((J_1, J_2))
        J_a_W = np.vstack((JW_1, JW_2))
    else:
        tau_star = JT_F2
        J_a = J_2.copy()
        J_a_W = JW_2
    if stop == TASKS:
        return _failed(n)

    La, oka = cholesky(mm_t(J_a_W, J_a))
    if not oka:
        return _failed(n)
    Y = cho_solve(La, J_a_W)  # N_u = I - J_a^T Y
    E = -t_mm(np.ascontiguousarray(J_a[:, :6]), Y)  # the non-zero rows N_u[:6] of (I - B) N_u
    for i in range(6):
        E[i, i] += 1.0
    Le, oke = cholesky(mm_t(E, E))
    if not oke:
        return _failed(n)
    Z = tr(cho_solve(Le, E))  # (n, 6) = E^T (E E^T)^-1
    NE = Z - t_mm(J_a, mm(Y, Z))  # (n, 6) = N_u Z: M_g x = x - NE x[:6]
    x = tau_star - mtv(Jc_T_pinv, mv(J_c, tau_star))  # P tau*
    tau_u = x - mv(NE, x[:6])
    if stop == ADMISSIBLE:
        return _failed(n)

    fext_2, acc_2 = _estimate(K_2, D_2, Lambda_2, err_2, err_dot_2, vel_2, acc_des_2,
                              est_prev_2, est_acc_2, est_2[0] > 0.5, est_2[1], est_2[2],
                              est_2[3] > 0.5)
    fext_1 = none3
    acc_1 = est_acc_1
    if swing:
        fext_1, acc_1 = _estimate(K_1, D_1, Lambda_1, err_1, err_dot_1, vel_1, acc_des_1,
                                  est_prev_1, est_acc_1, est_1[0] > 0.5, est_1[1], est_1[2],
                                  est_1[3] > 0.5)
    Jx_F = np.zeros(n)
    if use_fext_hat:
        Jx_F = mtv(J_2, fext_2)
        if swing:
            Jx_F = Jx_F + mtv(J_1, fext_1)
    if stop == ESTIMATE:
        return _failed(n)

    if consistent_prediction:
        r = tau_u + Jx_F - h
        p = r - mtv(Jc_T_pinv, mv(J_c, r)) + Pdq  # P (tau_u + Jx_F - h) + P-dot q-dot
        y = mtv(Jc_T_pinv, mv(J_c, p))
        qdd = mv(W, p) + y - mv(W, mv(M, y))  # M_c^-1 p
        eta = mv(Jc_T_pinv, mv(M, qdd) + h - tau_u - Jx_F)
    else:
        p = tau_u - (h - mtv(Jc_T_pinv, mv(J_c, h))) + Pdq
        y = mtv(Jc_T_pinv, mv(J_c, p))
        qdd = mv(W, p) + y - mv(W, mv(M, y))
        u = mv(M, qdd) + h - Jx_F
        eta = mv(Jc_T_pinv, mtv(Jc_T_pinv, mv(J_c, u)))
    inside = True  # eta satisfies the cones: F_c = 0 is feasible
    for i in range(cone_A.shape[0]):
        s = 0.0
        for j in range(k):
            s += cone_A[i, j] * eta[j]
        if s > cone_b[i]:
            inside = False
            break
    if qp_on and (always_qp or not inside):  # the QP's maps, only for a QP to solve
        tau_map = Jc_T - mm_t(NE, np.ascontiguousarray(J_c[:, :6]))  # (n, k) = M_g J_c^T
        if consistent_prediction and have_W:
            _, X, Ls, ok_x = _inverse_inertia_terms(M, J_c)
            if not ok_x:
                return _failed(n)
        if consistent_prediction:
            # Jc_T_pinv (tau_map - M W tau_map), with M W = I - J_c^T S^-1 X^T and
            # Jc_T_pinv J_c^T = I: R = S^-1 X^T tau_map
            R = cho_solve(Ls, t_mm(X, tau_map))
        else:
            R = mm(Jc_T_pinv, tau_map)
    else:  # not computed: NaN, never a plausible value
        tau_map = np.full((n, k), np.nan)
        R = np.full((k, k), np.nan)
    return (True, tau_u, eta, F_2, F_1, fext_2, fext_1, acc_2, acc_1, vel_2, vel_1,
            gravity_norm, inside, tau_map, R)


@intrinsic
def _float_pointer(typingctx, address):
    """The float64 pointer at an integer address (for `pinocchio_arrays`)."""
    sig = types.CPointer(types.float64)(types.int64)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(signature.return_type))

    return sig, codegen


# data_addresses: M, J, dJ, nle, g, then the rotations and the translations of the
# placements of the joints of the four foot frames (FEET order) and the base frame.
N_ADDRESSES = 15


def data_addresses(M, J, dJ, nle, g, rots, trans) -> np.ndarray:
    """The addresses of pinocchio's own arrays (`data.M` and the others are views of
    them, fixed for the life of `data`), so that `tick` reads them without a Python
    argument each: one (15,) int64 array instead of fifteen arrays to unbox per call."""
    arrays = (M, J, dJ, nle, g, *rots, *trans)
    for a in arrays:
        if a.dtype != np.float64 or not a.flags.f_contiguous:
            raise ValueError("pinocchio arrays must be column-major float64")
    return np.array([a.ctypes.data for a in arrays], dtype=np.int64)


@njit(**_OPTS)
def pinocchio_arrays(addresses, n):
    """M (upper triangle), J, dJ, nle, g, the (5, 3, 3) rotations and (5, 3) translations
    at `data_addresses` (column-major, as Eigen stores them)."""
    M_upper = numba.farray(_float_pointer(addresses[0]), (n, n))
    J = numba.farray(_float_pointer(addresses[1]), (6, n))
    dJ = numba.farray(_float_pointer(addresses[2]), (6, n))
    nle = numba.farray(_float_pointer(addresses[3]), (n,))
    g = numba.farray(_float_pointer(addresses[4]), (n,))
    rots = np.empty((5, 3, 3))
    trans = np.empty((5, 3))
    for f in range(5):
        rots[f] = numba.farray(_float_pointer(addresses[5 + f]), (3, 3))
        trans[f] = numba.farray(_float_pointer(addresses[10 + f]), (3,))
    return M_upper, J, dJ, nle, g, rots, trans


@njit(**_OPTS)
def robot_terms_at(addresses, v, local, masks, offsets):
    """`robot_terms` of the pinocchio data at `addresses`."""
    M_upper, J, dJ, _, _, rots, trans = pinocchio_arrays(addresses, v.shape[0])
    return robot_terms(M_upper, J, dJ, v, rots, trans, local, masks, offsets)


@njit(**_OPTS)
def log3(R):
    """Rotation vector of R (pinocchio's log3) and whether the angle is below 3 rad
    (near pi the axis is ill-conditioned; the caller then uses the reference path)."""
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    c = min(1.0, max(-1.0, c))
    theta = np.arccos(c)
    if theta < 1e-6:
        t = 0.5 + theta * theta / 12.0
    else:
        t = theta / (2.0 * np.sin(theta))
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) * t
    return w, theta < 3.0


# est, the two estimators' state that `tick` updates in place: [0] torso has a previous
# velocity, [1:7] that velocity, [7:13] its filtered acceleration; [13], [14:17], [17:20]
# the same for the swing foot.
EST_SIZE = 20
EST_SWING = slice(13, 20)  # the swing estimator's part (Python side only)


def out_layout(n: int, k: int) -> tuple[list[tuple[str, int, int, tuple]], int]:
    """Where `tick` writes each result in its output buffer: (name, start, stop, shape)
    in writing order, and the buffer's size; n: velocity dimension, k: 3 x stance feet."""
    shapes = [
        ("M", (n, n)), ("h", (n,)), ("g", (n,)), ("foot_pos", (4, 3)), ("J_feet", (4, 3, n)),
        ("drift_feet", (4, 3)), ("base_pos", (3,)), ("base_rot", (3, 3)), ("J_base", (6, n)),
        ("drift_base", (6,)), ("tau_u", (n,)), ("eta", (k,)), ("F_2", (6,)), ("F_1", (3,)),
        ("fext_hat", (6,)), ("fext_hat_swing", (3,)), ("gravity_norm", ()),
        ("tau_map", (n, k)), ("R", (k, k)), ("tau", (n,)), ("tau_joints", (n - 6,)),
    ]
    layout, start = [], 0
    for name, shape in shapes:
        stop = start + int(np.prod(shape))
        layout.append((name, start, stop, shape))
        start = stop
    return layout, start


@njit(**_OPTS)
def _put(out, start, a):
    flat = np.ascontiguousarray(a).ravel()
    out[start : start + flat.size] = flat
    return start + flat.size


@njit(**_OPTS)
def tick(
    addresses, v, local, masks, offsets, stance_rows, swing_row, gravity_scale,
    p_des, R_des, vel_des_2, acc_des_2, pos_des_1, vel_des_1, acc_des_1,
    gains, est, params, cone_A, cone_b, effort_limit, out, stop=FULL,
):
    """A whole tick after `computeAllTerms`: `robot_terms`, the task errors, `tick_algebra`.

    addresses: `data_addresses` of pinocchio's data after `computeAllTerms`; local,
    masks, offsets, R_des and cone_A raveled (row-major): numba's dispatch costs ~1 µs
    more per 2-d argument than per 1-d one;
    stance_rows: FEET indices of the stance feet; swing_row: FEET index of the swing
    foot or -1; gains (90,): K and D of the torso (6 x 6 each), then of the swing foot
    (3 x 3 each), row-major; est (EST_SIZE,): estimator state, updated in place on success;
    params: (alpha, dt, use acceleration, consistent N_1, consistent prediction,
    use F-hat, QP on, QP solved every tick (a tangential cost): else only when F_c = 0
    violates a cone, tau_map and R are NaN when no QP needs them; the null-space route
    to M_c^-1 P); effort_limit: (n - 6,) joint torque limits [Nm], for tau_joints with
    F_c = 0; out: the results, written as `out_layout` says (one buffer: each
    array handed back to Python costs more than its arithmetic). Returns (ok,
    whether F_c = 0 satisfies the cones, the number of values written).
    """
    if stop == ENTRY:
        return False, False, 0
    n = v.shape[0]
    M_upper, J, dJ, nle, g_full, rots, trans = pinocchio_arrays(addresses, n)
    local = local.reshape((5, 3))
    masks = masks.reshape((5, n))
    offsets = offsets.reshape((4, 3))
    R_des = R_des.reshape((3, 3))
    cone_A = cone_A.reshape((cone_b.shape[0], 3 * stance_rows.shape[0]))
    K_2 = gains[0:36].copy().reshape((6, 6))
    D_2 = gains[36:72].copy().reshape((6, 6))
    K_1 = gains[72:81].copy().reshape((3, 3))
    D_1 = gains[81:90].copy().reshape((3, 3))
    M, foot_pos, J_feet, drift_feet, base_pos, base_rot, J_base, drift_base = robot_terms(
        M_upper, J, dJ, v, rots, trans, local, masks, offsets
    )
    if stop == TERMS:
        return False, False, 0
    g = g_full.copy()
    h = nle - (1.0 - gravity_scale) * g
    m = stance_rows.shape[0]
    leg_cols, legs = leg_columns(masks, stance_rows)
    nullspace = False
    if legs and params[8] > 0.5:
        nullspace = True
    J_c = np.empty((3 * m, n))
    drift_c = np.empty(3 * m)
    for i in range(m):
        J_c[3 * i : 3 * i + 3] = J_feet[stance_rows[i]]
        drift_c[3 * i : 3 * i + 3] = drift_feet[stance_rows[i]]
    w, ok_log = log3(mm_t(base_rot, R_des))
    err_2 = np.concatenate((base_pos - p_des, w))
    swing = swing_row >= 0
    if swing:
        J_1 = J_feet[swing_row].copy()
        drift_1 = drift_feet[swing_row].copy()
        err_1 = foot_pos[swing_row] - pos_des_1
    else:
        J_1 = np.zeros((3, n))
        drift_1 = np.zeros(3)
        err_1 = np.zeros(3)
    alpha, dt, use_acc = params[0], params[1], params[2]
    flags_2 = np.array([est[0], alpha, dt, use_acc])
    flags_1 = np.array([est[13], alpha, dt, use_acc])
    (ok, tau_u, eta, F_2, F_1, fext_2, fext_1, acc_2, acc_1, vel_2, vel_1, gravity_norm,
     inside, tau_map, R) = tick_algebra(
        M, h, gravity_scale * g, J_c, drift_c, v,
        J_base, drift_base, err_2, vel_des_2, acc_des_2, K_2, D_2, flags_2,
        est[7:13].copy(), est[1:7].copy(),
        swing, J_1, drift_1, err_1, vel_des_1, acc_des_1, K_1, D_1, flags_1,
        est[17:20].copy(), est[14:17].copy(),
        params[3] > 0.5, params[4] > 0.5, params[5] > 0.5, cone_A, cone_b, params[6] > 0.5,
        params[7] > 0.5, leg_cols, nullspace, stop,
    )
    ok = ok and ok_log
    if not ok:
        return False, False, 0
    est[0] = 1.0
    est[1:7] = vel_2
    est[7:13] = acc_2
    if swing:
        est[13] = 1.0
        est[14:17] = vel_1
        est[17:20] = acc_1
    o = _put(out, 0, M)
    o = _put(out, o, h)
    o = _put(out, o, g)
    o = _put(out, o, foot_pos)
    o = _put(out, o, J_feet)
    o = _put(out, o, drift_feet)
    o = _put(out, o, base_pos)
    o = _put(out, o, base_rot)
    o = _put(out, o, J_base)
    o = _put(out, o, drift_base)
    o = _put(out, o, tau_u)
    o = _put(out, o, eta)
    o = _put(out, o, F_2)
    o = _put(out, o, F_1)
    o = _put(out, o, fext_2)
    o = _put(out, o, fext_1)
    out[o] = gravity_norm
    o = _put(out, o + 1, tau_map)
    o = _put(out, o, R)
    o = _put(out, o, tau_u)  # tau with F_c = 0; the caller redoes it after a QP solve
    for j in range(n - 6):
        out[o + j] = min(max(tau_u[6 + j], -effort_limit[j]), effort_limit[j])
    return True, inside, o + n - 6


@njit(**_OPTS)
def qp_arrays(tau_map, R, eta, A, b, eps2, H, G):
    """The parts of Eq. (25) that change every tick, written into the kept solver's
    arrays: H[:k, :k] = 2 tau_mapᵀ tau_map + eps2 I, G[:, :k] = -A R; returns
    h_u = b - A eta (the cone rows A lambda <= b at lambda = eta - R F_c)."""
    k = R.shape[0]
    TT = t_mm(tau_map, tau_map)
    for i in range(k):
        for j in range(k):
            H[i, j] = 2.0 * TT[i, j]
        H[i, i] += eps2
    AR = mm(A, R)
    for i in range(A.shape[0]):
        for j in range(k):
            G[i, j] = -AR[i, j]
    return b - mv(A, eta)


@njit(**_OPTS)
def apply_contact_force(tau_u, tau_map, eta, R, F_c, effort_limit):
    """tau_c = tau_map F_c, the predicted lambda = eta - R F_c, tau = tau_u + tau_c and
    the joint torques clipped to the effort limits."""
    tau_c = mv(tau_map, F_c)
    lam = eta - mv(R, F_c)
    tau = tau_u + tau_c
    n = tau.shape[0]
    tau_joints = np.empty(n - 6)
    for j in range(n - 6):
        tau_joints[j] = min(max(tau[6 + j], -effort_limit[j]), effort_limit[j])
    return tau_c, lam, tau, tau_joints


@njit(**_OPTS)
def foot_centres(addresses, v, local, masks):
    """Positions and velocities (4, 3) of the foot frames (FEET order) after pinocchio's
    `computeJointJacobians`: the frame origin c of joint placement (R, t) is R l + t and
    its velocity J_lin v + (J_ang v) x c over the foot's chain (data.J is expressed at
    the world origin). local: (15,) and masks: (5 n,) raveled as in `tick`. One (8, 3)
    result, the positions then the velocities (each returned array costs ~1 µs)."""
    n = v.shape[0]
    _, J, _, _, _, rots, trans = pinocchio_arrays(addresses, n)
    local = local.reshape((5, 3))
    masks = masks.reshape((5, n))
    out = np.empty((8, 3))
    pos = out[:4]
    vel = out[4:]
    for f in range(4):
        c = mv(rots[f], local[f]) + trans[f]
        u0 = u1 = u2 = w0 = w1 = w2 = 0.0
        for j in range(n):
            if masks[f, j]:
                vj = v[j]
                u0 += J[0, j] * vj
                u1 += J[1, j] * vj
                u2 += J[2, j] * vj
                w0 += J[3, j] * vj
                w1 += J[4, j] * vj
                w2 += J[5, j] * vj
        pos[f] = c
        vel[f, 0] = u0 + (w1 * c[2] - w2 * c[1])
        vel[f, 1] = u1 + (w2 * c[0] - w0 * c[2])
        vel[f, 2] = u2 + (w0 * c[1] - w1 * c[0])
    return out
