"""Each compiled stage of pidexp.control.fast against the reference function of the same
name, stage by stage, on random states and on a settled stance, for four, three (with a
swing task) and two stance feet.

Every stage gets the reference's inputs, so a difference is that stage's own. Tolerance:
EXACT = 1e-9 in the stage's units (N, Nm, or dimensionless for projections), relative
to the size of the quantity where it is large (task inertias, M^-1-like matrices).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from pidexp.config import load_config_dict
from pidexp.control import contact_qp as ref_qp
from pidexp.control import estimator as ref_est
from pidexp.control import prediction as ref_pred
from pidexp.control import projections as pj
from pidexp.control import tasks as ref_tasks
from pidexp.control.fast import contact_qp as fast_qp
from pidexp.control.fast import estimator as fast_est
from pidexp.control.fast import prediction as fast_pred
from pidexp.control.fast import projections as fp
from pidexp.control.fast import structs
from pidexp.control.fast import tasks as fast_tasks
from pidexp.control.fast import tick as fast_tick
from pidexp.control.outputs import assemble_output, hierarchical_layout
from pidexp.control.registry import controller_settings
from pidexp.model.robot import FEET
from pidexp.orchestration.runner import Simulation

EXACT = 1e-9
ERRORS: dict[str, float] = {}  # the largest relative difference seen per stage (for -s runs)
STANCES = {
    "four": (FEET, None),
    "three_swing": (("RF", "LH", "RH"), "LF"),
    "two_swing": (("RF", "LH"), "LF"),
}


def close(fast, reference, name):
    """Within EXACT, relative to the largest entry of `reference` when that is above 1."""
    tol = EXACT * max(1.0, float(np.abs(reference).max(initial=0.0)))
    np.testing.assert_allclose(fast, reference, rtol=0, atol=tol, err_msg=name)
    ERRORS[name] = max(ERRORS.get(name, 0.0), float(np.abs(fast - reference).max(initial=0.0))
                       / max(1.0, float(np.abs(reference).max(initial=0.0))))


@pytest.fixture(scope="module")
def sim():
    sim = Simulation(load_config_dict({"duration": 1.0}, "stages"))
    while sim.world.time < 0.5 - 1e-9:
        sim.tick()
    return sim


def states(sim):
    """The settled state, then four random ones near it with random velocities."""
    q0, v0 = sim.world.state()
    yield q0, v0
    rng = np.random.default_rng(7)
    for _ in range(4):
        q = q0.copy()
        q[:3] += rng.normal(0.0, 0.01, 3)
        R = pin.exp3(rng.normal(0.0, 0.05, 3)) @ pin.Quaternion(q0[3:7]).toRotationMatrix()
        q[3:7] = pin.Quaternion(R).coeffs()
        q[7:] += rng.normal(0.0, 0.05, 12)
        yield q, rng.normal(0.0, 0.3, 18)


class Stage:
    """The reference's quantities of one tick, from which each stage's inputs come."""

    def __init__(self, sim, q, v, stance, swing_leg):
        terms = sim.controller.terms.compute(q, v, sim.scenario.references(0.0).normals)
        self.terms, self.v = terms, v
        self.M, self.h, self.g = terms.M, terms.h, terms.g
        self.J_c = np.vstack([terms.J_foot[leg] for leg in stance])
        self.drift_c = np.concatenate([terms.drift_foot[leg] for leg in stance])
        self.Jc_T_pinv = pj.compute_contact_pinv(self.J_c)
        self.P = pj.compute_P(self.J_c, self.Jc_T_pinv)
        self.Mc_inv = np.linalg.inv(pj.compute_Mc(self.M, self.P))
        self.W = pj.compute_Mc_inv_P(self.Mc_inv, self.P)
        self.Pdq = pj.compute_Pdot_qdot(self.Jc_T_pinv, self.drift_c)
        self.J_2, self.drift_2 = terms.J_base, terms.drift_base
        if swing_leg is None:
            self.J_1, self.drift_1 = np.zeros((0, 18)), np.zeros(0)
        else:
            self.J_1, self.drift_1 = terms.J_foot[swing_leg], terms.drift_foot[swing_leg]
        self.rows = np.array([FEET.index(leg) for leg in stance])
        self.masks = sim.controller.fast_terms.masks


@pytest.fixture(params=list(STANCES))
def stages(request, sim):
    stance, swing_leg = STANCES[request.param]
    return [Stage(sim, q, v, stance, swing_leg) for q, v in states(sim)]


def test_projections_stage_by_stage(stages):
    for s in stages:
        Jc_T_pinv, ok = fp.compute_contact_pinv(s.J_c)
        assert ok
        close(Jc_T_pinv, s.Jc_T_pinv, "compute_contact_pinv")
        close(fp.compute_P(s.J_c, s.Jc_T_pinv), s.P, "compute_P")
        cols, legs = fp.leg_columns(s.masks, s.rows)
        assert legs
        for basis in (True, False):
            W, ok = fp.compute_Mc_inv_P(s.M, s.J_c, cols, basis)
            assert ok
            close(W, s.W, f"compute_Mc_inv_P basis={basis}")
        close(fp.compute_Pdot_qdot(s.Jc_T_pinv, s.drift_c), s.Pdq, "compute_Pdot_qdot")


def test_tasks_stage_by_stage(stages):
    for s in stages:
        for J, drift, d in ((s.J_2, s.drift_2, 6), (s.J_1, s.drift_1, s.J_1.shape[0])):
            if d == 0:
                continue
            Lambda = pj.compute_task_inertia(J, s.W)
            fast_Lambda, ok = fp.compute_task_inertia(J, s.W)
            assert ok
            close(fast_Lambda, Lambda, "compute_task_inertia")
            h_c = pj.compute_task_bias(J, drift, Lambda, s.Mc_inv, s.P, s.h, s.Pdq)
            close(fp.compute_task_bias(J, drift, Lambda, s.M, s.W, s.h, s.Pdq), h_c,
                  "compute_task_bias")
            rng = np.random.default_rng(d)
            K, D = np.diag(rng.uniform(100, 2000, d)), np.diag(rng.uniform(10, 200, d))
            acc, err, err_dot = (rng.normal(size=d) for _ in range(3))
            close(fast_tasks.compute_task_force(K, D, Lambda, h_c, acc, err, err_dot),
                  ref_tasks.compute_task_force(K, D, Lambda, h_c, acc, err, err_dot),
                  "compute_task_force")
        p_des = s.terms.base_pos + 0.01
        R_des = pin.exp3(np.array([0.02, -0.03, 0.1])) @ s.terms.base_rot
        err, ok = fast_tasks.pose_task_error(s.terms.base_pos, s.terms.base_rot, p_des, R_des)
        assert ok
        close(err, ref_tasks.pose_task_error(s.terms.base_pos, s.terms.base_rot, p_des, R_des),
              "pose_task_error")


def test_nullspaces_Mg_and_tau_u_stage_by_stage(stages):
    rng = np.random.default_rng(3)
    for s in stages:
        for consistent in (True, False):
            N_1, ok = fp.compute_N1(s.J_1, s.W, consistent)
            assert ok
            close(N_1, pj.compute_N1(s.J_1, s.W, consistent), f"compute_N1 {consistent}")
        J_a = np.vstack([s.J_1, s.J_2])
        N_u = pj.compute_Nu(J_a, s.W)
        fast_N_u, ok = fp.compute_Nu(J_a, s.W)
        assert ok
        close(fast_N_u, N_u, "compute_Nu")
        M_g = pj.compute_Mg(N_u)
        fast_M_g, ok = fp.compute_Mg(N_u)
        assert ok
        close(fast_M_g, M_g, "compute_Mg")
        N_1 = pj.compute_N1(s.J_1, s.W)
        F_1, F_2 = rng.normal(0, 50, s.J_1.shape[0]), rng.normal(0, 50, 6)
        close(fp.compute_tau_u(M_g, s.P, s.J_1, F_1, N_1, s.J_2, F_2),
              pj.compute_tau_u(M_g, s.P, s.J_1, F_1, N_1, s.J_2, F_2), "compute_tau_u")
        close(fp.compute_tau_c_map(M_g, s.J_c), pj.compute_tau_c_map(M_g, s.J_c),
              "compute_tau_c_map")


def test_estimate_stage_by_stage():
    """Eq. (21) and its filter over a few ticks: the compiled state record and the
    reference's `EstimatorState` evolve alike, and reset / load / store carry the state
    between them."""
    rng = np.random.default_rng(5)
    for d in (6, 3):
        state = ref_est.EstimatorState(d)
        record = structs.new_estimator_state(d)
        fast_state = record[0]
        K, D, Lambda = np.diag(rng.uniform(100, 900, d)), np.eye(d) * 40, np.eye(d) * 30
        for _ in range(4):
            vel, err, err_dot, acc_des = (rng.normal(size=d) for _ in range(4))
            acc = ref_est.filter_task_acceleration(state, vel, 0.3, 0.0025)
            fast_acc = fast_est.filter_task_acceleration(fast_state, vel, 0.3, 0.0025)
            close(fast_acc, acc, "filter_task_acceleration")
            ref_est.store_filter(state, vel, acc)
            fast_est.store_filter(fast_state, vel, fast_acc)
            for use in (True, False):
                close(fast_est.estimate_fext(K, D, Lambda, err, err_dot, acc, acc_des, use),
                      ref_est.estimate_fext(K, D, Lambda, err, err_dot, acc, acc_des, use),
                      "estimate_fext")
        copy = ref_est.EstimatorState(d)
        structs.load_state(record, copy)
        assert copy.has_prev and np.allclose(copy.prev_vel, state.prev_vel)
        structs.reset_state(record)
        assert not record["has_prev"][0] and not np.any(record["acc"])
        structs.store_state(state, record)
        np.testing.assert_array_equal(record["acc"][0], state.acc)
        assert record["has_prev"][0]


def test_prediction_stage_by_stage(stages):
    rng = np.random.default_rng(9)
    for s in stages:
        M_g = pj.compute_Mg(pj.compute_Nu(np.vstack([s.J_1, s.J_2]), s.W))
        tau_c_map = pj.compute_tau_c_map(M_g, s.J_c)
        tau_u = M_g @ rng.normal(0, 30, 18)
        Jx_F = s.J_2.T @ rng.normal(0, 20, 6)
        for consistent in (True, False):
            eta = ref_pred.predict_contact_force(s.M, s.h, s.P, s.Mc_inv, s.Jc_T_pinv, tau_u,
                                                 Jx_F, s.Pdq, consistent)
            close(fast_pred.predict_contact_force(s.M, s.h, s.P, s.W, s.Jc_T_pinv, tau_u, Jx_F,
                                                  s.Pdq, consistent), eta,
                  f"predict_contact_force {consistent}")
            R = ref_pred.compute_rho_map(s.M, s.W, s.Jc_T_pinv, tau_c_map, consistent)
            close(fast_pred.compute_rho_map(s.M, s.W, s.Jc_T_pinv, tau_c_map, consistent), R,
                  f"compute_rho_map {consistent}")


@pytest.mark.parametrize("tangential_weight", [0.0, 0.01])
def test_contact_qp_build_and_output_stage_by_stage(sim, stages, tangential_weight):
    """The compiled build fills a `ContactQP` as the reference's build does; F_c = 0 is
    judged optimal alike; both `assemble_output`s write the same values."""
    settings = controller_settings(sim.cfg)
    normals = sim.scenario.references(0.0).normals
    rng = np.random.default_rng(2)
    layout = hierarchical_layout(18)
    offsets = np.array([layout.slices[n].start for n in fast_tick.KERNEL_SIGNALS])
    for s in stages:
        stance = [FEET[r] for r in s.rows]
        frames = [ref_qp.contact_frame(normals[leg]) for leg in stance]
        k = 3 * len(stance)
        M_g = pj.compute_Mg(pj.compute_Nu(np.vstack([s.J_1, s.J_2]), s.W))
        tau_c_map = pj.compute_tau_c_map(M_g, s.J_c)
        R = ref_pred.compute_rho_map(s.M, s.W, s.Jc_T_pinv, tau_c_map)
        eta = np.tile([0.0, 0.0, 80.0], len(stance)) + rng.normal(0, 40, k)
        args = (settings.cone, settings.epsilon, tangential_weight, settings.slack_weight)
        a = ref_qp.build_contact_qp(eta, R, tau_c_map, frames, *args)
        b = ref_qp.ContactQP(frames, settings.cone, settings.slack_weight, 18)
        fast_qp.build_contact_qp(eta, R, tau_c_map, b.A, b.b, b.T, settings.epsilon,
                                 tangential_weight, b.H, b.q, b.G, b.h)
        for name in ("H", "q", "G", "h"):
            close(getattr(b, name), getattr(a, name), f"build_contact_qp {name}")
        assert fast_qp.zero_force_is_optimal(eta, a.A, a.b, tangential_weight) == (
            ref_qp.zero_force_is_optimal(eta, a.A, a.b, tangential_weight))
        F_c, slack = rng.normal(0, 5, k), rng.uniform(0, 1, len(stance))
        tau_u = M_g @ rng.normal(0, 30, 18)
        ref_values, fast_values = layout.new_values(), layout.new_values()
        assemble_output(layout, ref_values, list(s.rows), tau_u, tau_c_map, eta, R, F_c, slack,
                        sim.robot.effort_limit)
        fast_tick.assemble_output(fast_values, offsets, s.rows, tau_u, tau_c_map, eta, R, F_c,
                                  slack, sim.robot.effort_limit)
        np.testing.assert_array_equal(np.isnan(fast_values), np.isnan(ref_values))
        close(np.nan_to_num(fast_values), np.nan_to_num(ref_values), "assemble_output")


def teardown_module():
    for name, err in sorted(ERRORS.items()):
        print(f"{name:40s} {err:.1e}")
