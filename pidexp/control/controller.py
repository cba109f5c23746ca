r"""The paper's hierarchical controller: one tick from state to joint torques.

tau = M_g [P (J_1^T F_1 + N_1 J_2^T F_2)] + M_g J_c^T F_c        (Eq. 12, 15)
      \_____________ tau_u ______________/   \__ tau_c __/

with F_1 the swing-foot impedance force (primary task), F_2 the torso impedance
wrench (secondary task), and F_c from the contact QP (Eq. 25) fed with the
impedance-error estimate of the external force (Eq. 21).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from pidexp.control import projections as pj
from pidexp.control.contact_qp import (
    ConeSpec,
    build_contact_qp,
    contact_frame,
    solve_contact_qp,
)
from pidexp.control.dynamics import RobotTerms, TermsComputer
from pidexp.control.estimator import ExternalForceEstimator
from pidexp.control.tasks import (
    ImpedanceTask,
    TaskReference,
    point_task_state,
    pose_task_state,
)
from pidexp.errors import QPFailure
from pidexp.model.robot import PinocchioRobot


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
    solver: str = "piqp"


class References(NamedTuple):
    """What the scenario asks of the controller this tick."""

    stance: tuple[str, ...]  # stance legs, in pidexp.robot.FEET order
    torso: TaskReference
    swing_leg: str | None
    swing: TaskReference | None
    normals: dict[str, np.ndarray]  # terrain normal under each foot
    gravity_scale: float = 1.0


class ControlOutput(NamedTuple):
    tau: np.ndarray  # (n,) full torque, base rows ~ 0
    tau_joints: np.ndarray  # (12,) pinocchio joint order
    tau_u: np.ndarray
    tau_c: np.ndarray
    F_1: np.ndarray | None  # (3,) swing-foot force
    F_2: np.ndarray  # (6,) torso wrench
    fext_hat: np.ndarray  # (6,) estimated wrench on the torso
    fext_hat_swing: np.ndarray | None  # (3,) estimated force on the swing foot
    contact_force: dict[str, np.ndarray]  # predicted lambda per stance foot, world
    eta: np.ndarray
    F_c: np.ndarray
    slack: np.ndarray
    qp_status: str  # solved | off | fallback
    gravity_norm: float  # |gravity part of the torso's h_c| [N, Nm]
    terms: RobotTerms
    v: np.ndarray  # (n,) the velocity the tick was computed at
    timing_us: dict[str, float]


class HierarchicalController:
    """Stateful (estimator filters, last QP solution); call `step` every control tick."""

    def __init__(self, robot: PinocchioRobot, settings: ControllerSettings, model=None):
        self.robot = robot
        self.settings = settings
        self.terms = TermsComputer(robot, model)
        s = settings
        self.est_torso = ExternalForceEstimator(
            s.torso, s.dt, s.estimator_cutoff_hz, s.estimator_acceleration
        )
        self.est_swing = ExternalForceEstimator(
            s.swing, s.dt, s.estimator_cutoff_hz, s.estimator_acceleration
        )
        self._swing_leg: str | None = None
        self._last_F_c: dict[tuple[str, ...], np.ndarray] = {}
        self.qp_failures = 0

    def step(self, q: np.ndarray, v: np.ndarray, ref: References) -> ControlOutput:
        s = self.settings
        timing = {}
        t0 = time.perf_counter()
        terms = self.terms.compute(q, v, ref.normals, ref.gravity_scale)
        n = terms.M.shape[0]
        t1 = time.perf_counter()
        timing["dynamics_us"] = (t1 - t0) * 1e6

        J_c = np.vstack([terms.J_foot[leg] for leg in ref.stance])  # (k, n)
        drift_c = np.concatenate([terms.drift_foot[leg] for leg in ref.stance])
        P = pj.compute_P(J_c)
        Mc = pj.compute_Mc(terms.M, P)
        Mc_inv = np.linalg.inv(Mc)
        Mc_inv_P = Mc_inv @ P
        Pdq = pj.compute_Pdot_qdot(J_c, drift_c)

        torso_state = pose_task_state(
            terms.base_pos, terms.base_rot, terms.J_base, terms.drift_base, v, ref.torso
        )
        Lambda_2 = pj.compute_task_inertia(torso_state.J, Mc_inv_P)
        h_c2 = pj.compute_task_bias(
            torso_state.J, torso_state.drift, Lambda_2, Mc_inv, P, terms.h, Pdq
        )
        F_2 = s.torso.compute_force(torso_state, Lambda_2, h_c2, ref.torso.acc)
        gravity = ref.gravity_scale * terms.g
        gravity_norm = float(np.linalg.norm(Lambda_2 @ (torso_state.J @ Mc_inv @ (P @ gravity))))

        if ref.swing_leg is not None and ref.swing is not None:
            swing_state = point_task_state(
                terms.foot_pos[ref.swing_leg], terms.J_foot[ref.swing_leg],
                terms.drift_foot[ref.swing_leg], v, ref.swing,
            )
            J_1 = swing_state.J
            Lambda_1 = pj.compute_task_inertia(J_1, Mc_inv_P)
            h_c1 = pj.compute_task_bias(J_1, swing_state.drift, Lambda_1, Mc_inv, P, terms.h, Pdq)
            F_1 = s.swing.compute_force(swing_state, Lambda_1, h_c1, ref.swing.acc)
            N_1 = pj.compute_N1(J_1, Mc_inv_P, consistent=s.consistent_nullspace)
            tau_star = J_1.T @ F_1 + N_1 @ (torso_state.J.T @ F_2)
            J_a = np.vstack([J_1, torso_state.J])
        else:
            swing_state, F_1, J_1, Lambda_1 = None, None, None, None
            tau_star = torso_state.J.T @ F_2
            J_a = torso_state.J

        N_u = pj.compute_Nu(J_a, Mc_inv_P)
        M_g = pj.compute_Mg(N_u)
        tau_u = M_g @ (P @ tau_star)
        t2 = time.perf_counter()
        timing["tasks_us"] = (t2 - t1) * 1e6

        fext_hat = self.est_torso.update(
            torso_state, torso_state.J @ v, ref.torso.acc, Lambda_2
        )
        if ref.swing_leg != self._swing_leg:
            self.est_swing.reset()
            self._swing_leg = ref.swing_leg
        fext_hat_swing = None
        if swing_state is not None:
            fext_hat_swing = self.est_swing.update(
                swing_state, J_1 @ v, ref.swing.acc, Lambda_1
            )
        Jx_F = np.zeros(n)
        if s.use_fext_hat:
            Jx_F = torso_state.J.T @ fext_hat
            if fext_hat_swing is not None:
                Jx_F = Jx_F + J_1.T @ fext_hat_swing
        t3 = time.perf_counter()
        timing["estimate_us"] = (t3 - t2) * 1e6

        Jc_T_pinv = pj.pinv(J_c.T)  # (k, n)
        tau_map = M_g @ J_c.T  # (n, k): tau_c = tau_map F_c
        if s.consistent_prediction:
            qdd = Mc_inv @ (P @ (tau_u + Jx_F - terms.h) + Pdq)
            eta = Jc_T_pinv @ (terms.M @ qdd + terms.h - tau_u - Jx_F)
            R = Jc_T_pinv @ (tau_map - terms.M @ (Mc_inv_P @ tau_map))
        else:
            qdd = Mc_inv @ (tau_u - P @ terms.h + Pdq)
            eta = Jc_T_pinv @ ((np.eye(n) - P) @ (terms.M @ qdd + terms.h - Jx_F))
            R = Jc_T_pinv @ tau_map
        frames = [contact_frame(ref.normals[leg]) for leg in ref.stance]

        k = J_c.shape[0]
        F_c = np.zeros(k)
        slack = np.zeros(len(ref.stance))
        qp_status = "off"
        timing["qp_build_us"] = 0.0
        timing["qp_solve_us"] = 0.0
        if s.constrained_space:
            t4 = time.perf_counter()
            qp = build_contact_qp(
                eta, R, tau_map, frames, s.cone, s.epsilon, s.tangential_weight, s.slack_weight
            )
            t5 = time.perf_counter()
            timing["qp_build_us"] = (t5 - t4) * 1e6
            try:
                sol = solve_contact_qp(qp, s.solver)
                F_c, slack = sol.F_c, sol.slack
                qp_status = "solved"
                self._last_F_c[ref.stance] = F_c
            except QPFailure:
                self.qp_failures += 1
                F_c = self._last_F_c.get(ref.stance, np.zeros(k))
                qp_status = "fallback"
            timing["qp_solve_us"] = (time.perf_counter() - t5) * 1e6
        return assemble_output(
            self.robot, ref, tau_u, tau_map, eta, R, F_c, slack, qp_status, F_1, F_2,
            fext_hat, fext_hat_swing, gravity_norm, terms, v, timing, t0,
        )


def assemble_output(
    robot: PinocchioRobot, ref: References, tau_u: np.ndarray, tau_map: np.ndarray,
    eta: np.ndarray, R: np.ndarray, F_c: np.ndarray, slack: np.ndarray, qp_status: str,
    F_1, F_2, fext_hat, fext_hat_swing, gravity_norm: float, terms: RobotTerms,
    v: np.ndarray, timing: dict[str, float], t0: float,
) -> ControlOutput:
    """tau = tau_u + M_g J_c^T F_c, the predicted lambda = eta - R F_c, and the tick's record."""
    tau_c = tau_map @ F_c
    lam = eta - R @ F_c
    contact_force = {leg: lam[3 * i : 3 * i + 3] for i, leg in enumerate(ref.stance)}
    tau = tau_u + tau_c
    tau_joints = np.clip(tau[6:], -robot.effort_limit, robot.effort_limit)
    timing["tick_us"] = (time.perf_counter() - t0) * 1e6
    return ControlOutput(
        tau=tau, tau_joints=tau_joints, tau_u=tau_u, tau_c=tau_c, F_1=F_1, F_2=F_2,
        fext_hat=fext_hat, fext_hat_swing=fext_hat_swing, contact_force=contact_force,
        eta=eta, F_c=F_c, slack=slack, qp_status=qp_status, gravity_norm=gravity_norm,
        terms=terms, v=v, timing_us=timing,
    )
