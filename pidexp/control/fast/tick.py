"""One compiled tick of the hierarchical controller, from pinocchio's terms to tau_u and
eta, calling the stage functions of `pidexp.control.fast` in the order of the reference's
`HierarchicalController.step`.

The settings and each estimator's state travel in the typed records of
`pidexp.control.fast.structs`, a stance's cone rows and its prediction of the tick in
its `ContactQP`'s buffer; the results are written into the tick's `values` (the
controller's `SignalLayout`) at the offsets of `KERNEL_SIGNALS`. Separate compiled calls from Python cost ~1 us each, so the stages
run inside one call; `stop` cuts the work short after a stage for `pidexp bench`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pidexp.control.contact_qp import cone_and_prediction, problem_arrays
from pidexp.control.fast.contact_qp import (
    build_contact_qp,
    solve_contact_qp,
    zero_force_is_optimal,
)
from pidexp.control.fast.estimator import estimate_fext, filter_task_acceleration, store_filter
from pidexp.control.fast.linalg import OPTS, mtv, mv
from pidexp.control.fast.prediction import compute_rho_map, predict_contact_force
from pidexp.control.fast.projections import (
    compute_contact_pinv,
    compute_Mc_inv_P,
    compute_Mg,
    compute_N1,
    compute_Nu,
    compute_P,
    compute_Pdot_qdot,
    compute_task_bias,
    compute_task_inertia,
    compute_tau_c_map,
    compute_tau_u,
    leg_columns,
)
from pidexp.control.fast.tasks import compute_task_force, pose_task_error
from pidexp.control.fast.terms import compute_robot_terms, pinocchio_arrays

# Where `tick` may stop early (pidexp bench's breakdown of the compiled work); in order.
ENTRY, TERMS, PROJECTIONS, TASKS, ADMISSIBLE, ESTIMATE, FULL = range(7)
STAGES = {  # bench name -> the stage its work ends with
    "call": ENTRY, "robot_terms": TERMS, "projections": PROJECTIONS, "tasks": TASKS,
    "admissible": ADMISSIBLE, "estimate": ESTIMATE, "prediction_output": FULL,
}
# What `tick` returns: FAILED (a factorisation failed), DONE (F_c = 0, no solver needed),
# NEEDS_QP (the QP's data filled, to be solved in Python), SOLVED (solved in the tick,
# the output assembled), UNSOLVED (solved in the tick, no acceptable answer: the caller
# assembles its fallback)
FAILED, DONE, NEEDS_QP, SOLVED, UNSOLVED = range(5)

# The signals `tick` and `assemble_output` write, in the order of their offsets.
KERNEL_SIGNALS = ("tau_joints", "tau", "tau_u", "tau_c", "F_1", "F_2", "fext_hat",
                  "fext_hat_swing", "eta", "contact_force", "F_c", "slack", "gravity_norm",
                  "qp_status", "qp_iterations", "qp_primal_residual", "qp_dual_residual",
                  "qp_duality_gap", "qp_solve_us")
_TAU_JOINTS, _TAU, _TAU_U, _TAU_C, _F_1, _F_2, _FEXT, _FEXT_SWING, _ETA, _LAMBDA, _F_C, \
    _SLACK, _GRAVITY, _STATUS, _ITERATIONS, _PRIMAL, _DUAL, _GAP, _SOLVE_US = \
    range(len(KERNEL_SIGNALS))


@njit(**OPTS)
def _put(values, start, a):
    """The vector `a` into `values` from `start` (no copy on the way)."""
    for i in range(a.shape[0]):
        values[start + i] = a[i]


@njit(**OPTS)
def assemble_output(values, offsets, stance_rows, tau_u, tau_c_map, eta, R, F_c, slack,
                    effort_limit):
    """tau = tau_u + tau_c with tau_c = M_g J_c^T F_c, the predicted lambda = eta - R F_c,
    and the joint torques clipped to `effort_limit`, written into `values`."""
    n = tau_u.shape[0]
    k = F_c.shape[0]
    for i in range(n):  # tau_c = tau_c_map F_c, written as it is summed (no temporaries)
        tau_c = 0.0
        for c in range(k):
            tau_c += tau_c_map[i, c] * F_c[c]
        values[offsets[_TAU_U] + i] = tau_u[i]
        values[offsets[_TAU_C] + i] = tau_c
        values[offsets[_TAU] + i] = tau_u[i] + tau_c
        if i >= 6:
            j = i - 6
            values[offsets[_TAU_JOINTS] + j] = min(max(tau_u[i] + tau_c, -effort_limit[j]),
                                                   effort_limit[j])
    for i in range(stance_rows.shape[0]):
        row = stance_rows[i]
        for c in range(3):
            r = 3 * i + c
            rho = 0.0  # (R F_c)[r]
            for j in range(k):
                rho += R[r, j] * F_c[j]
            values[offsets[_ETA] + 3 * row + c] = eta[r]
            values[offsets[_LAMBDA] + 3 * row + c] = eta[r] - rho
            values[offsets[_F_C] + 3 * row + c] = F_c[r]
        values[offsets[_SLACK] + row] = slack[i]


@njit(**OPTS)
def tick(addresses, v, settings, masks, est_torso, est_swing, stance_rows, contact_offsets,
         swing_row, gravity_scale, p_des, R_des, vel_des_2, acc_des_2, pos_des_1, vel_des_1,
         acc_des_1, qp_data, qp_workspace, values, stop=FULL):
    """The tick after pinocchio's `computeAllTerms` (its arrays at `addresses`).

    settings: the (1,) `settings_dtype` record; masks (5, n): the columns of the
    supporting chain of each foot frame and the base (`TermsComputer.masks`);
    est_torso, est_swing: (1,) `estimator_dtype` records, updated on success only;
    stance_rows: FEET index of each stance foot; contact_offsets (4, 3): d = -r n per
    foot; swing_row: FEET index of the swing foot or -1; p_des (3,), R_des (3, 3),
    vel/acc_des_2 (6,): the torso's reference; pos/vel/acc_des_1 (3,): the swing foot's;
    qp_data: the stance's `ContactQP.data` (`cone_and_prediction`, `problem_arrays`);
    qp_workspace: its `DaqpWorkspace.mem` when settings' `solve_in_tick`. Writes tau_u,
    F_1, F_2, the estimates and the gravity term into `values`; returns DONE when no
    solver is needed (the output assembled with F_c = 0), NEEDS_QP with eta, tau_c_map
    and R in qp_data, or, with `solve_in_tick`, the QP built and solved by DAQP here:
    SOLVED (the output assembled with its F_c) or UNSOLVED (its residuals written, x in
    qp_data, the fallback left to the caller); FAILED when a factorisation fails (nothing
    kept).
    """
    if stop == ENTRY:
        return FAILED
    s = settings[0]
    offsets = s.offsets
    n = v.shape[0]
    M_upper, J, dJ, nle, g_full, rots, trans = pinocchio_arrays(addresses, n)
    M, foot_pos, J_feet, drift_feet, base_pos, base_rot, J_2, drift_2 = compute_robot_terms(
        M_upper, J, dJ, v, rots, trans, s.local, masks, contact_offsets
    )
    if stop == TERMS:
        return FAILED
    h = nle - (1.0 - gravity_scale) * g_full
    m = stance_rows.shape[0]
    J_c = np.empty((3 * m, n))
    drift_c = np.empty(3 * m)
    for i in range(m):
        J_c[3 * i : 3 * i + 3] = J_feet[stance_rows[i]]
        drift_c[3 * i : 3 * i + 3] = drift_feet[stance_rows[i]]

    Jc_T_pinv, ok = compute_contact_pinv(J_c)
    if not ok:
        return FAILED
    P = compute_P(J_c, Jc_T_pinv)
    leg_cols, legs = leg_columns(masks, stance_rows)
    W, ok = compute_Mc_inv_P(M, J_c, leg_cols, legs and s.nullspace_basis)
    if not ok:
        return FAILED
    Pdq = compute_Pdot_qdot(Jc_T_pinv, drift_c)
    if stop == PROJECTIONS:
        return FAILED

    err_2, ok = pose_task_error(base_pos, base_rot, p_des, R_des)
    Lambda_2, ok2 = compute_task_inertia(J_2, W)
    if not (ok and ok2):
        return FAILED
    vel_2 = mv(J_2, v)
    err_dot_2 = vel_2 - vel_des_2
    h_c2 = compute_task_bias(J_2, drift_2, Lambda_2, M, W, h, Pdq)
    F_2 = compute_task_force(s.K_torso, s.D_torso, Lambda_2, h_c2, acc_des_2, err_2, err_dot_2)
    gw = mv(Lambda_2, mv(J_2, mv(W, gravity_scale * g_full)))
    gravity_norm = np.sqrt(np.sum(gw * gw))

    swing = swing_row >= 0
    n1 = 3 if swing else 0
    J_1 = np.zeros((n1, n))
    F_1 = np.zeros(n1)
    Lambda_1 = np.zeros((n1, n1))
    err_1 = np.zeros(n1)
    err_dot_1 = np.zeros(n1)
    vel_1 = np.zeros(n1)
    if swing:
        J_1[:] = J_feet[swing_row]
        Lambda_1, ok = compute_task_inertia(J_1, W)
        if not ok:
            return FAILED
        vel_1 = mv(J_1, v)
        err_1 = foot_pos[swing_row] - pos_des_1
        err_dot_1 = vel_1 - vel_des_1
        h_c1 = compute_task_bias(J_1, drift_feet[swing_row].copy(), Lambda_1, M, W, h, Pdq)
        F_1 = compute_task_force(s.K_swing, s.D_swing, Lambda_1, h_c1, acc_des_1, err_1,
                                 err_dot_1)
    N_1, ok = compute_N1(J_1, W, s.consistent_nullspace)
    if not ok:
        return FAILED
    if stop == TASKS:
        return FAILED
    N_u, ok = compute_Nu(np.vstack((J_1, J_2)), W)
    if not ok:
        return FAILED
    M_g, ok = compute_Mg(N_u)
    if not ok:
        return FAILED
    tau_u = compute_tau_u(M_g, P, J_1, F_1, N_1, J_2, F_2)
    if stop == ADMISSIBLE:
        return FAILED

    acc_2 = filter_task_acceleration(est_torso[0], vel_2, s.alpha, s.dt)
    fext_2 = estimate_fext(s.K_torso, s.D_torso, Lambda_2, err_2, err_dot_2, acc_2, acc_des_2,
                           s.use_acceleration)
    Jx_F = np.zeros(n)
    if s.use_fext_hat:
        Jx_F = mtv(J_2, fext_2)
    acc_1 = np.zeros(n1)
    fext_1 = np.zeros(n1)
    if swing:
        acc_1 = filter_task_acceleration(est_swing[0], vel_1, s.alpha, s.dt)
        fext_1 = estimate_fext(s.K_swing, s.D_swing, Lambda_1, err_1, err_dot_1, acc_1,
                               acc_des_1, s.use_acceleration)
        if s.use_fext_hat:
            Jx_F = Jx_F + mtv(J_1, fext_1)
    if stop == ESTIMATE:
        return FAILED

    eta = predict_contact_force(M, h, P, W, Jc_T_pinv, tau_u, Jx_F, Pdq,
                                s.consistent_prediction)
    store_filter(est_torso[0], vel_2, acc_2)
    if swing:
        store_filter(est_swing[0], vel_1, acc_1)
        _put(values, offsets[_F_1], F_1)
        _put(values, offsets[_FEXT_SWING], fext_1)
    _put(values, offsets[_F_2], F_2)
    _put(values, offsets[_FEXT], fext_2)
    values[offsets[_GRAVITY]] = gravity_norm
    k = 3 * m
    cone_A, cone_b, qp_eta, qp_R, qp_tau_c_map = cone_and_prediction(qp_data, n, k, m)
    if not s.constrained_space or zero_force_is_optimal(eta, cone_A, cone_b,
                                                         s.tangential_weight):
        assemble_output(values, offsets, stance_rows, tau_u, np.zeros((n, k)), eta,
                        np.zeros((k, k)), np.zeros(k), np.zeros(m), s.effort_limit)  # F_c = 0
        values[offsets[_STATUS]] = s.status_skipped if s.constrained_space else s.status_off
        if s.constrained_space:
            values[offsets[_ITERATIONS]] = 0.0
        return DONE
    tau_c_map = compute_tau_c_map(M_g, J_c, qp_tau_c_map)  # into the stance's buffer
    qp_eta[:] = eta
    compute_rho_map(M, W, Jc_T_pinv, tau_c_map, s.consistent_prediction, qp_R)
    _put(values, offsets[_TAU_U], tau_u)
    if not s.solve_in_tick:
        return NEEDS_QP
    H, q, G, h, lb, x, lam, upper, lower, T = problem_arrays(qp_data, n, k, m)
    build_contact_qp(qp_eta, qp_R, tau_c_map, cone_A, cone_b, T, s.epsilon,
                     s.tangential_weight, H, q, G, h)
    found, _, iterations, solve_s, primal, dual, gap = solve_contact_qp(
        qp_workspace, H, q, G, h, lb, upper, lower, x, lam, s.tol_primal, s.tol_dual,
        s.tol_gap)
    values[offsets[_PRIMAL]] = primal
    values[offsets[_DUAL]] = dual
    values[offsets[_GAP]] = gap
    values[offsets[_ITERATIONS]] = iterations
    values[offsets[_SOLVE_US]] = solve_s * 1e6
    if not found:
        return UNSOLVED
    assemble_output(values, offsets, stance_rows, tau_u, tau_c_map, eta, qp_R, x[:k], x[k:],
                    s.effort_limit)
    values[offsets[_STATUS]] = s.status_solved
    return SOLVED
