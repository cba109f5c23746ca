r"""The paper's hierarchical controller: one tick from state to joint torques (reference).

tau = M_g [P (J_1^T F_1 + N_1 J_2^T F_2)] + M_g J_c^T F_c        (Eq. 12, 15)
      \_____________ tau_u ______________/   \__ tau_c __/

with F_1 the swing-foot impedance force (primary task), F_2 the torso impedance
wrench (secondary task), and F_c from the contact QP (Eq. 25) fed with the
impedance-error estimate of the external force (Eq. 21). Each step is a function of
`projections`, `tasks`, `estimator`, `prediction` and `contact_qp`; the compiled
path (`pidexp.control.fast`) has a function of the same name for each.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from pidexp.control import projections as pj
from pidexp.control.contact_qp import (
    ConeSpec,
    ContactQP,
    build_contact_qp,
    contact_frame,
    solve_contact_qp,
    zero_force_is_optimal,
)
from pidexp.control.dynamics import TermsComputer
from pidexp.control.estimator import ExternalForceEstimator
from pidexp.control.interface import ControlOutput, References
from pidexp.control.outputs import QP_STATUS, TIMING, assemble_output, hierarchical_layout
from pidexp.control.prediction import compute_rho_map, predict_contact_force
from pidexp.control.qp_solvers import QPTolerance
from pidexp.control.tasks import ImpedanceTask, point_task_state, pose_task_state
from pidexp.model.robot import FEET, PinocchioRobot

__all__ = ["ControllerSettings", "HierarchicalController", "References"]

_CODE = {label: float(i) for i, label in enumerate(QP_STATUS)}


@dataclass(frozen=True)
class ControllerSettings:
    """Switches and parameters of the controller (from `controller:` in the config)."""

    torso: ImpedanceTask
    swing: ImpedanceTask
    cone: ConeSpec
    dt: float = 0.0025
    epsilon: float = 1e-10
    tangential_weight: float = 0.0
    slack_weight: float = 1e6
    use_fext_hat: bool = True
    constrained_space: bool = True
    consistent_nullspace: bool = True
    consistent_prediction: bool = True
    estimator_cutoff_hz: float = 30.0
    estimator_acceleration: bool = True
    solver: str = "daqp"
    qp_tolerance: QPTolerance = QPTolerance()


class HierarchicalController:
    """Stateful (estimator filters, last QP solution, the kept QPs); call `step` every
    control tick. Implements `pidexp.control.interface.Controller`."""

    def __init__(self, robot: PinocchioRobot, settings: ControllerSettings, model=None):
        self.robot = robot
        self.settings = settings
        self.terms = TermsComputer(robot, model)
        self.layout = hierarchical_layout(self.terms.model.nv)
        s = settings
        self.est_torso = ExternalForceEstimator(
            s.torso, s.dt, s.estimator_cutoff_hz, s.estimator_acceleration
        )
        self.est_swing = ExternalForceEstimator(
            s.swing, s.dt, s.estimator_cutoff_hz, s.estimator_acceleration
        )
        self._swing_leg: str | None = None
        self._last_F_c: dict[tuple[str, ...], np.ndarray] = {}
        self._qps: dict[tuple, ContactQP] = {}  # (stance, normals' bytes) -> its QP
        self.qp_failures = 0

    def run_metrics(self) -> dict[str, float]:
        return {"qp_failures_controller": self.qp_failures}

    def contact_qp(self, ref: References) -> ContactQP:
        """The kept QP of this stance set and its normals."""
        key = (ref.stance, b"".join(np.asarray(ref.normals[leg], float).tobytes()
                                    for leg in ref.stance))
        qp = self._qps.get(key)
        if qp is None:
            frames = [contact_frame(ref.normals[leg]) for leg in ref.stance]
            qp = self._qps[key] = ContactQP(frames, self.settings.cone,
                                            self.settings.slack_weight, self.terms.model.nv)
        return qp

    def step(self, q: np.ndarray, v: np.ndarray, ref: References, t: float = 0.0
             ) -> ControlOutput:
        s = self.settings
        layout = self.layout
        values = layout.new_values()
        t0 = time.perf_counter()
        terms = self.terms.compute(q, v, ref.normals, ref.gravity_scale)
        M, h = terms.M, terms.h
        n = M.shape[0]
        t1 = time.perf_counter()

        J_c = np.vstack([terms.J_foot[leg] for leg in ref.stance])  # (k, n)
        drift_c = np.concatenate([terms.drift_foot[leg] for leg in ref.stance])
        Jc_T_pinv = pj.compute_contact_pinv(J_c)  # (k, n)
        P = pj.compute_P(J_c, Jc_T_pinv)
        Mc_inv = np.linalg.inv(pj.compute_Mc(M, P))
        W = pj.compute_Mc_inv_P(Mc_inv, P)
        Pdq = pj.compute_Pdot_qdot(Jc_T_pinv, drift_c)

        torso = pose_task_state(terms.base_pos, terms.base_rot, terms.J_base, terms.drift_base,
                                v, ref.torso)
        J_2 = torso.J
        Lambda_2 = pj.compute_task_inertia(J_2, W)
        h_c2 = pj.compute_task_bias(J_2, torso.drift, Lambda_2, Mc_inv, P, h, Pdq)
        F_2 = s.torso.compute_force(torso, Lambda_2, h_c2, ref.torso.acc)
        gravity = ref.gravity_scale * terms.g
        gravity_norm = float(np.linalg.norm(Lambda_2 @ (J_2 @ W @ gravity)))

        swing = None
        if ref.swing_leg is not None and ref.swing is not None:
            leg = ref.swing_leg
            swing = point_task_state(terms.foot_pos[leg], terms.J_foot[leg],
                                     terms.drift_foot[leg], v, ref.swing)
            J_1 = swing.J
            Lambda_1 = pj.compute_task_inertia(J_1, W)
            h_c1 = pj.compute_task_bias(J_1, swing.drift, Lambda_1, Mc_inv, P, h, Pdq)
            F_1 = s.swing.compute_force(swing, Lambda_1, h_c1, ref.swing.acc)
        else:
            J_1, F_1 = np.zeros((0, n)), np.zeros(0)
        N_1 = pj.compute_N1(J_1, W, consistent=s.consistent_nullspace)
        N_u = pj.compute_Nu(np.vstack([J_1, J_2]), W)
        M_g = pj.compute_Mg(N_u)
        tau_u = pj.compute_tau_u(M_g, P, J_1, F_1, N_1, J_2, F_2)
        t2 = time.perf_counter()

        fext_hat = self.est_torso.update(torso, J_2 @ v, ref.torso.acc, Lambda_2)
        if ref.swing_leg != self._swing_leg:
            self.est_swing.reset()
            self._swing_leg = ref.swing_leg
        Jx_F = np.zeros(n)
        if s.use_fext_hat:
            Jx_F = J_2.T @ fext_hat
        if swing is not None:
            fext_hat_swing = self.est_swing.update(swing, J_1 @ v, ref.swing.acc, Lambda_1)
            layout.view(values, "fext_hat_swing")[:] = fext_hat_swing
            layout.view(values, "F_1")[:] = F_1
            if s.use_fext_hat:
                Jx_F = Jx_F + J_1.T @ fext_hat_swing
        t3 = time.perf_counter()

        eta = predict_contact_force(M, h, P, Mc_inv, Jc_T_pinv, tau_u, Jx_F, Pdq,
                                    s.consistent_prediction)
        tau_c_map = pj.compute_tau_c_map(M_g, J_c)
        R = compute_rho_map(M, W, Jc_T_pinv, tau_c_map, s.consistent_prediction)
        k, m = J_c.shape[0], len(ref.stance)
        F_c, slack = np.zeros(k), np.zeros(m)
        status, t4 = "off", time.perf_counter()
        t5 = t6 = t4
        if s.constrained_space:
            qp = self.contact_qp(ref)
            if zero_force_is_optimal(eta, qp.A, qp.b, s.tangential_weight):
                status = "skipped"
                values[layout.slices["qp_iterations"]] = 0.0
            else:
                build_contact_qp(eta, R, tau_c_map, qp.frames, s.cone, s.epsilon,
                                 s.tangential_weight, s.slack_weight, qp)
                t5 = time.perf_counter()
                sol = solve_contact_qp(qp, s.solver, s.qp_tolerance)
                t6 = time.perf_counter()
                record_solution(layout, values, sol)
                F_c, slack, status = self._accept(ref.stance, sol)
            if status != "fallback":
                self._last_F_c[ref.stance] = F_c
        stance_rows = [FEET.index(leg) for leg in ref.stance]
        assemble_output(layout, values, stance_rows, tau_u, tau_c_map, eta, R, F_c, slack,
                        self.robot.effort_limit)
        layout.view(values, "F_2")[:] = F_2
        layout.view(values, "fext_hat")[:] = fext_hat
        values[layout.slices["gravity_norm"]] = gravity_norm
        values[layout.slices["qp_status"]] = _CODE[status]
        t7 = time.perf_counter()
        for name, (a, b) in zip(TIMING, ((t0, t1), (t1, t2), (t2, t3), (t4, t5), (t5, t6),
                                         (t0, t7))):
            values[layout.slices[name]] = (b - a) * 1e6
        return ControlOutput(layout.view(values, "tau_joints"), values, layout)

    def _accept(self, stance: tuple[str, ...], sol) -> tuple[np.ndarray, np.ndarray, str]:
        """F_c, slack and status of a solved QP: its answer when found, else the last F_c
        of this stance (zero slack) as a fallback."""
        if sol.found:
            return sol.F_c, sol.slack, "solved"
        return (*self._fallback(stance, sol.F_c.shape[0]), "fallback")

    def _fallback(self, stance: tuple[str, ...], k: int) -> tuple[np.ndarray, np.ndarray]:
        """F_c and slack when the QP gave no acceptable answer: the last F_c of this stance
        (zero before any), zero slack; counted in `qp_failures`."""
        self.qp_failures += 1
        return self._last_F_c.get(stance, np.zeros(k)), np.zeros(k // 3)


def record_solution(layout, values: np.ndarray, sol) -> None:
    """The QP's residuals and iterations into the tick's values."""
    for name, value in (("qp_primal_residual", sol.primal_residual),
                        ("qp_dual_residual", sol.dual_residual),
                        ("qp_duality_gap", sol.duality_gap), ("qp_iterations", sol.iterations)):
        values[layout.slices[name]] = value
