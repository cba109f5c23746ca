r"""``wbqp``: a weighted whole-body QP, the formulation of TSID and placo, as a baseline.

One QP per tick over x = [qdd (n); F (k); tau (n - 6)] (joint accelerations, the stance
feet's contact forces, joint torques):

    minimise    sum_t w_t |J_t qdd + Jdot_t qdot - xdd*_t|^2
                + w_a |qdd|^2 + w_f |F - F_ref|^2 + w_tau |tau|^2
    subject to  M qdd + h = S^T tau + J_c^T F (+ J_x^T F-hat_x)   floating-base dynamics
                J_c qdd + Jdot_c qdot = 0                            stance feet hold
                A_i F_i <= b_i                                       the friction pyramid
                -tau_max <= tau <= tau_max                           actuator limits

The tasks t are the torso (6-D) and the swing foot (3-D), with the acceleration
references xdd* = xdd_d - K_p x~ - K_d xd~ of the same K, D and references as the paper's
controller (`gains.compute_task_gains`: the same closed-loop stiffness). F_ref shares the
robot's weight equally over the stance feet, vertically (TSID's force reference). The
pyramid is the paper's (`contact_qp.cone_rows`: same mu, margin, inscribed edges, minimum
normal force). With ``use_fext_hat`` the estimate of Eq. (21) (the same estimator) enters
the dynamics, and each task's reference is the impedance's response to it,
xdd* + Lambda^-1 F-hat: the QP then predicts the contact forces under the push while the
closed loop stays Lambda (xdd - xdd_d) + D xd~ + K x~ = F_ext (F-hat in the dynamics alone
would reject the push instead: an algebraic loop through the estimate, which is built
from the same errors). The weights (`WBQPWeights`) and why: docs/BASELINES.md.

`wbqp_qp.build_wbqp` returns the problem as a `qpsolvers.Problem`; `wbqp_qp.solve_wbqp`
solves it through qpsolvers (warm-started from the last solution where the solver takes
one) and checks its residuals; `WholeBodyQPController` implements
`pidexp.control.interface.Controller`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from pidexp.control import projections as pj
from pidexp.control.baselines.gains import compute_task_gains
from pidexp.control.baselines.wbqp_qp import (
    AccelerationTask,
    WBQPWeights,
    build_wbqp,
    compute_constrained_inverse_inertia,
    cone_block,
    solve_wbqp,
)
from pidexp.control.contact_qp import ConeSpec, contact_frame
from pidexp.control.estimator import ExternalForceEstimator
from pidexp.control.fast.terms import TermsComputer
from pidexp.control.interface import ControlOutput, References, Signal, SignalLayout
from pidexp.control.qp_solvers import QPTolerance
from pidexp.control.tasks import ImpedanceTask, TaskState, point_task_state, pose_task_state
from pidexp.model.robot import FEET, PinocchioRobot

QP_STATUS = ("solved", "fallback")  # labels of wbqp's qp_status signal
TIMING = ("dynamics_us", "tasks_us", "estimate_us", "qp_build_us", "qp_solve_us", "tick_us")


@dataclass(frozen=True)
class WBQPSettings:
    torso: ImpedanceTask
    swing: ImpedanceTask
    cone: ConeSpec
    weights: WBQPWeights = WBQPWeights()
    dt: float = 0.0025
    use_fext_hat: bool = True
    estimator_cutoff_hz: float = 30.0
    estimator_acceleration: bool = True
    solver: str = "daqp"
    qp_tolerance: QPTolerance = QPTolerance()


def compute_task_acceleration(task: ImpedanceTask, state: TaskState, Lambda: np.ndarray,
                              acc_des: np.ndarray, fext: np.ndarray | None = None
                              ) -> np.ndarray:
    """xdd* = xdd_d - K_p x~ - K_d xd~ (+ Lambda^-1 F-hat) (d,) with K_p = Lambda^-1 K,
    K_d = Lambda^-1 D: the paper's impedance as an acceleration task (its response to the
    estimated external force `fext` [N, Nm] when the dynamics include it)."""
    K_p, K_d = compute_task_gains(task.K, task.D, Lambda)
    acc = acc_des - K_p @ state.error - K_d @ state.error_dot
    return acc if fext is None else acc + np.linalg.solve(Lambda, fext)


def wbqp_signals(nv: int) -> tuple[Signal, ...]:
    """The signals `WholeBodyQPController` logs (the hierarchical controller's names where
    the quantity is the same; its other signals have no meaning here and are absent)."""
    nj, nf = nv - 6, len(FEET)
    return (
        Signal("tau_joints", (nj,), "Nm", "joint torques of the QP (pinocchio joint order), "
               "within the effort limits"),
        Signal("tau", (nv,), "N, Nm", "S^T tau: the QP's joint torques, zero base rows"),
        Signal("contact_force", (nf, 3), "N", "the QP's contact force F per stance foot, "
               "world: the force it predicts the ground applies"),
        Signal("qdd", (nv,), "m/s^2, rad/s^2", "the QP's generalised acceleration"),
        Signal("torso_acc_des", (6,), "m/s^2, rad/s^2", "torso task reference "
               "xdd_d - K_p x~ - K_d xd~ (+ Lambda^-1 F-hat with use_fext_hat), world"),
        Signal("torso_acc_error", (6,), "m/s^2, rad/s^2", "J_2 qdd + Jdot_2 qdot - "
               "torso_acc_des: what the weighted cost gave up of the torso task"),
        Signal("swing_acc_des", (3,), "m/s^2", "swing-foot task reference; NaN on four feet"),
        Signal("swing_acc_error", (3,), "m/s^2", "J_1 qdd + Jdot_1 qdot - swing_acc_des; "
               "NaN on four feet"),
        Signal("fext_hat", (6,), "N, Nm", "estimated external wrench on the torso, Eq. 21 "
               "(in the dynamics with use_fext_hat)"),
        Signal("fext_hat_swing", (3,), "N", "estimated external force on the swing foot, "
               "Eq. 21; NaN on four feet"),
        Signal("qp_status", (), "", "solved: the solver's answer, residuals within "
               "tolerance; fallback: none, the last torques kept", labels=QP_STATUS),
        Signal("qp_primal_residual", (), "N, Nm", "largest equality / inequality violation"),
        Signal("qp_dual_residual", (), "", "qpsolvers' dual residual relative to its scale"),
        Signal("qp_duality_gap", (), "", "qpsolvers' duality gap relative to its scale"),
        *(Signal(name, (), "us", f"wall time of the tick's {name[:-3].replace('_', ' ')}")
          for name in TIMING),
    )


class WholeBodyQPController:
    """The weighted whole-body QP baseline; stateful (estimators, the last solution for
    the warm start and the fallback). Implements `pidexp.control.interface.Controller`."""

    def __init__(self, robot: PinocchioRobot, settings: WBQPSettings, model=None):
        self.robot = robot
        self.settings = settings
        self.terms = TermsComputer(robot, model)
        nv = self.terms.model.nv
        self.layout = SignalLayout(wbqp_signals(nv))
        self.weight = float(sum(i.mass for i in self.terms.model.inertias)) * 9.81  # [N]
        s = settings
        self.est_torso = ExternalForceEstimator(s.torso, s.dt, s.estimator_cutoff_hz,
                                                s.estimator_acceleration)
        self.est_swing = ExternalForceEstimator(s.swing, s.dt, s.estimator_cutoff_hz,
                                                s.estimator_acceleration)
        self._swing_leg: str | None = None
        self._last_x: dict[tuple[str, ...], np.ndarray] = {}  # stance -> last solution
        self._last_tau = np.zeros(nv - 6)
        self._cones: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}  # stance, normals
        self.qp_failures = 0

    def run_metrics(self) -> dict[str, float]:
        return {"qp_failures_controller": self.qp_failures}

    def cones(self, ref: References) -> tuple[np.ndarray, np.ndarray]:
        """`cone_block` of this stance set and its normals (made once)."""
        key = (ref.stance, b"".join(np.asarray(ref.normals[leg], float).tobytes()
                                    for leg in ref.stance))
        hit = self._cones.get(key)
        if hit is None:
            frames = [contact_frame(ref.normals[leg]) for leg in ref.stance]
            hit = self._cones[key] = cone_block(frames, self.settings.cone)
        return hit

    def step(self, q: np.ndarray, v: np.ndarray, ref: References, t: float = 0.0
             ) -> ControlOutput:
        s, layout = self.settings, self.layout
        values = layout.new_values()
        view = layout.view
        t0 = time.perf_counter()
        terms = self.terms.compute(q, v, ref.normals, ref.gravity_scale)
        M, h = terms.M, terms.h
        J_c = np.vstack([terms.J_foot[leg] for leg in ref.stance])  # (k, n)
        drift_c = np.concatenate([terms.drift_foot[leg] for leg in ref.stance])
        W = compute_constrained_inverse_inertia(M, J_c)
        t1 = time.perf_counter()

        torso = pose_task_state(terms.base_pos, terms.base_rot, terms.J_base, terms.drift_base,
                                v, ref.torso)
        Lambda_2 = pj.compute_task_inertia(torso.J, W)
        swing = None
        if ref.swing_leg is not None and ref.swing is not None:
            leg = ref.swing_leg
            swing = point_task_state(terms.foot_pos[leg], terms.J_foot[leg],
                                     terms.drift_foot[leg], v, ref.swing)
            Lambda_1 = pj.compute_task_inertia(swing.J, W)
        t2 = time.perf_counter()

        fext_hat = self.est_torso.update(torso, torso.J @ v, ref.torso.acc, Lambda_2)
        if ref.swing_leg != self._swing_leg:
            self.est_swing.reset()
            self._swing_leg = ref.swing_leg
        if swing is not None:
            fext_hat_swing = self.est_swing.update(swing, swing.J @ v, ref.swing.acc, Lambda_1)
            view(values, "fext_hat_swing")[:] = fext_hat_swing
        t3 = time.perf_counter()

        use = s.use_fext_hat
        torso_acc = compute_task_acceleration(s.torso, torso, Lambda_2, ref.torso.acc,
                                              fext_hat if use else None)
        tasks = [AccelerationTask(torso.J, torso.drift, torso_acc, s.weights.torso)]
        Jx_F = torso.J.T @ fext_hat if use else np.zeros_like(v)
        if swing is not None:
            swing_acc = compute_task_acceleration(s.swing, swing, Lambda_1, ref.swing.acc,
                                                  fext_hat_swing if use else None)
            tasks.append(AccelerationTask(swing.J, swing.drift, swing_acc, s.weights.swing))
            if use:
                Jx_F = Jx_F + swing.J.T @ fext_hat_swing

        F_ref = np.tile([0.0, 0.0, self.weight * ref.gravity_scale / len(ref.stance)],
                        len(ref.stance))
        qp = build_wbqp(M, h, J_c, drift_c, tasks, self.cones(ref), s.weights,
                        self.robot.effort_limit, F_ref, Jx_F)
        t4 = time.perf_counter()
        sol = solve_wbqp(qp, s.solver, self._last_x.get(ref.stance), s.qp_tolerance)
        t5 = time.perf_counter()
        if sol.found:
            self._last_x[ref.stance] = sol.x
            self._last_tau = sol.tau
            status = "solved"
        else:
            self.qp_failures += 1
            status = "fallback"
        tau = self._last_tau
        view(values, "tau_joints")[:] = tau
        view(values, "tau")[6:] = tau
        view(values, "tau")[:6] = 0.0
        view(values, "fext_hat")[:] = fext_hat
        view(values, "torso_acc_des")[:] = torso_acc
        if sol.found:
            view(values, "qdd")[:] = sol.qdd
            view(values, "torso_acc_error")[:] = torso.J @ sol.qdd + torso.drift - torso_acc
            forces = view(values, "contact_force")
            for i, leg in enumerate(ref.stance):
                forces[FEET.index(leg)] = sol.F[3 * i : 3 * i + 3]
        if swing is not None:
            view(values, "swing_acc_des")[:] = swing_acc
            if sol.found:
                view(values, "swing_acc_error")[:] = swing.J @ sol.qdd + swing.drift - swing_acc
        for name, value in (("qp_status", QP_STATUS.index(status)),
                            ("qp_primal_residual", sol.primal_residual),
                            ("qp_dual_residual", sol.dual_residual),
                            ("qp_duality_gap", sol.duality_gap)):
            values[layout.slices[name]] = value
        t6 = time.perf_counter()
        for name, (a, b) in zip(TIMING, ((t0, t1), (t1, t2), (t2, t3), (t3, t4), (t4, t5),
                                         (t0, t6))):
            values[layout.slices[name]] = (b - a) * 1e6
        return ControlOutput(view(values, "tau_joints"), values, layout)
