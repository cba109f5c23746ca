"""Fast path of the hierarchical controller: the same tick as `controller.py`, computed faster.

`FastHierarchicalController.step` returns what `HierarchicalController.step`
returns (tests/test_fast_path.py checks it to 1e-9 on bench and random states);
only the arithmetic differs:

- no SVD pseudo-inverses: every inverse is a Cholesky factorisation (raw LAPACK
  through scipy, about 10x less call overhead than `numpy.linalg` here).
  With G_c = J_c J_cᵀ: J_c^+ = J_cᵀ G_c⁻¹, (J_cᵀ)^+ = G_c⁻¹ J_c, P = I - J_c^+ J_c.
- W = M_c⁻¹ P without M_c: W = M⁻¹ - M⁻¹ J_cᵀ (J_c M⁻¹ J_cᵀ)⁻¹ J_c M⁻¹ (the
  constrained inverse inertia, = Z (Zᵀ M Z)⁻¹ Zᵀ for a null-space basis Z of
  J_c), and M_c⁻¹ x = W x + (I - W M)(I - P) x for any x.
- M_g from the 6 non-zero rows E = (N_u)[:6] of (I - B) N_u:
  [(I - B) N_u]^+ = Eᵀ (E Eᵀ)⁻¹ S, so M_g x = x - N_u Eᵀ (E Eᵀ)⁻¹ x[:6]
  and M_g is never formed.
- the contact QP uses piqp's own `DenseSolver`, one per stance set, set up once
  and then updated; the cone rows and contact frames are cached per stance and
  normals. When the unconstrained optimum (F_c = 0, s = 0, no tangential cost)
  already satisfies the cones it is the exact solution and the solver is skipped.

Any factorisation that fails (a singular J_c, a task at a singularity) hands the
tick to the reference implementation.
"""

from __future__ import annotations

import time

import numpy as np
import piqp
import pinocchio as pin
from scipy.linalg import lapack

from pidexp.control.contact_qp import (
    build_contact_qp,
    cone_rows,
    contact_frame,
    solve_contact_qp,
)
from pidexp.control.controller import (
    ControllerSettings,
    assemble_output,
    ControlOutput,
    HierarchicalController,
    References,
)
from pidexp.control.dynamics import LWA, RobotTerms, skew
from pidexp.control.tasks import TaskState
from pidexp.errors import QPFailure
from pidexp.robot import FEET, PinocchioRobot


class _Singular(Exception):
    """A Cholesky factorisation failed: the fast path hands the tick to the reference."""


def _chol(A: np.ndarray) -> np.ndarray:
    """Upper Cholesky factor of a symmetric positive-definite A (its upper triangle is read)."""
    c, info = lapack.dpotrf(A, lower=0, clean=0)
    if info != 0:
        raise _Singular
    return c


def _cho_solve(c: np.ndarray, B: np.ndarray) -> np.ndarray:
    """A⁻¹ B from the upper Cholesky factor of A."""
    x, info = lapack.dpotrs(c, B, lower=0)
    if info != 0:
        raise _Singular
    return x


class FastTerms:
    """`RobotTerms` as `TermsComputer.compute` gives them, with fewer calls and cached foot offsets."""

    def __init__(self, robot: PinocchioRobot, model: pin.Model | None = None):
        self.robot = robot
        self.model = model if model is not None else robot.model
        self.data = self.model.createData()
        self._zero = np.zeros(self.model.nv)
        self._lower = np.tril_indices(self.model.nv, -1)
        self._feet = [(leg, robot.foot_frames[leg]) for leg in FEET]
        self._offsets: dict[bytes, tuple] = {}  # normal -> (d, [d]x, d as floats)

    def _offset(self, normal: np.ndarray) -> tuple:
        key = np.asarray(normal, dtype=float).tobytes()
        hit = self._offsets.get(key)
        if hit is None:
            d = -self.robot.foot_radius * np.asarray(normal, dtype=float)
            hit = (d, skew(d), tuple(float(x) for x in d))
            self._offsets[key] = hit
        return hit

    def compute(
        self, q: np.ndarray, v: np.ndarray, normals: dict[str, np.ndarray], gravity_scale: float
    ) -> RobotTerms:
        model, data = self.model, self.data
        pin.computeAllTerms(model, data, q, v)
        M = data.M.copy()
        M[self._lower] = M.T[self._lower]
        g = data.g.copy()
        h = data.nle - (1.0 - gravity_scale) * g
        pin.forwardKinematics(model, data, q, v, self._zero)
        pin.updateFramePlacements(model, data)
        foot_pos, J_foot, drift_foot = {}, {}, {}
        oMf = data.oMf
        for leg, fid in self._feet:
            d, d_skew, (d0, d1, d2) = self._offset(normals[leg])
            J6 = pin.getFrameJacobian(model, data, fid, LWA)
            acc = pin.getFrameClassicalAcceleration(model, data, fid, LWA)
            foot_pos[leg] = oMf[fid].translation + d
            J_foot[leg] = J6[:3] - d_skew @ J6[3:]
            w0, w1, w2 = acc.angular
            a = acc.linear
            a[0] += w1 * d2 - w2 * d1
            a[1] += w2 * d0 - w0 * d2
            a[2] += w0 * d1 - w1 * d0
            drift_foot[leg] = a
        bid = self.robot.base_frame
        J_base = pin.getFrameJacobian(model, data, bid, LWA)
        acc = pin.getFrameClassicalAcceleration(model, data, bid, LWA)
        base = oMf[bid]
        return RobotTerms(
            M=M, h=h, g=g, foot_pos=foot_pos, J_foot=J_foot, drift_foot=drift_foot,
            base_pos=base.translation.copy(), base_rot=base.rotation.copy(), J_base=J_base,
            drift_base=acc.vector.copy(),
        )


class _StanceQP:
    """The constant parts of Eq. (25) for one stance set, and its piqp solver."""

    def __init__(self, frames: list[np.ndarray], settings: ControllerSettings):
        m = len(frames)
        k = 3 * m
        self.frames = frames
        self.k, self.m = k, m
        self.A = np.zeros((5 * m, k))  # block-diagonal cone rows, A lambda <= b
        self.b = np.zeros(5 * m)
        self.T = np.zeros((2 * m, k))  # tangential rows of the contact frames
        for i, frame in enumerate(frames):
            A, b = cone_rows(frame, settings.cone)
            self.A[5 * i : 5 * i + 5, 3 * i : 3 * i + 3] = A
            self.b[5 * i : 5 * i + 5] = b
            self.T[2 * i : 2 * i + 2, 3 * i : 3 * i + 3] = frame[:2]
        self.H = np.zeros((k + m, k + m), order="F")
        self.H[k:, k:] = 2.0 * settings.slack_weight * np.eye(m)
        self.c = np.zeros(k + m)
        self.c[k:] = settings.slack_weight
        self.G = np.zeros((5 * m, k + m), order="F")
        for i in range(m):
            self.G[5 * i : 5 * i + 5, k + i] = -1.0
        self.lb = np.concatenate([np.full(k, -np.inf), np.zeros(m)])
        self.eps_eye = 2.0 * settings.epsilon * np.eye(k)
        self.solver: piqp.DenseSolver | None = None


class FastHierarchicalController(HierarchicalController):
    """`HierarchicalController` with the fast arithmetic; same constructor, same `step`."""

    piqp_settings: dict = {}  # piqp settings (e.g. eps_abs) for the tests; solver defaults if empty

    def __init__(self, robot: PinocchioRobot, settings: ControllerSettings, model=None):
        super().__init__(robot, settings, model)
        self.fast_terms = FastTerms(robot, model)
        self._qps: dict[tuple, _StanceQP] = {}
        self._eye = np.eye(self.fast_terms.model.nv)

    def _stance_qp(self, ref: References) -> _StanceQP:
        key = (ref.stance, tuple(np.asarray(ref.normals[leg], float).tobytes() for leg in ref.stance))
        qp = self._qps.get(key)
        if qp is None:
            qp = _StanceQP([contact_frame(ref.normals[leg]) for leg in ref.stance], self.settings)
            self._qps[key] = qp
        return qp

    def step(self, q: np.ndarray, v: np.ndarray, ref: References) -> ControlOutput:
        if not ref.stance:
            return super().step(q, v, ref)
        try:
            return self._step(q, v, ref)
        except _Singular:
            return super().step(q, v, ref)

    def _step(self, q: np.ndarray, v: np.ndarray, ref: References) -> ControlOutput:
        s = self.settings
        timing = {}
        t0 = time.perf_counter()
        terms = self.fast_terms.compute(q, v, ref.normals, ref.gravity_scale)
        M, h = terms.M, terms.h
        t1 = time.perf_counter()
        timing["dynamics_us"] = (t1 - t0) * 1e6

        J_c = np.vstack([terms.J_foot[leg] for leg in ref.stance])  # (k, n)
        drift_c = np.concatenate([terms.drift_foot[leg] for leg in ref.stance])
        Jc_T_pinv = _cho_solve(_chol(J_c @ J_c.T), J_c)  # (k, n) = (J_c^T)^+
        c_M = _chol(M)
        Minv = _cho_solve(c_M, self._eye)
        X = Minv @ J_c.T  # (n, k)
        W = Minv - X @ _cho_solve(_chol(J_c @ X), X.T)  # (n, n) = M_c^-1 P

        def P_dot(x):
            return x - Jc_T_pinv.T @ (J_c @ x)

        def Mc_inv_dot(x):
            y = Jc_T_pinv.T @ (J_c @ x)  # (I - P) x
            return W @ x + y - W @ (M @ y)

        Pdq = -Jc_T_pinv.T @ drift_c
        bias = W @ h - Pdq + W @ (M @ Pdq)  # M_c^-1 (P h - P-dot q-dot)

        torso_ref = ref.torso
        p_des, R_des = torso_ref.pos
        J_2 = terms.J_base
        error = np.concatenate([terms.base_pos - p_des, pin.log3(terms.base_rot @ R_des.T)])
        vel_2 = J_2 @ v
        torso_state = TaskState(J=J_2, drift=terms.drift_base, error=error,
                                error_dot=vel_2 - torso_ref.vel)
        W_J2T = W @ J_2.T  # (n, 6)
        c_2 = _chol(J_2 @ W_J2T)
        Lambda_2 = _cho_solve(c_2, np.eye(6))
        h_c2 = Lambda_2 @ (J_2 @ bias - terms.drift_base)
        F_2 = s.torso.compute_force(torso_state, Lambda_2, h_c2, torso_ref.acc)
        gravity = ref.gravity_scale * terms.g
        gravity_norm = float(np.linalg.norm(Lambda_2 @ (J_2 @ (W @ gravity))))

        JT_F2 = J_2.T @ F_2
        if ref.swing_leg is not None and ref.swing is not None:
            leg = ref.swing_leg
            J_1 = terms.J_foot[leg]
            vel_1 = J_1 @ v
            swing_state = TaskState(J=J_1, drift=terms.drift_foot[leg],
                                    error=terms.foot_pos[leg] - ref.swing.pos,
                                    error_dot=vel_1 - ref.swing.vel)
            c_1 = _chol(J_1 @ W @ J_1.T)
            Lambda_1 = _cho_solve(c_1, np.eye(3))
            h_c1 = Lambda_1 @ (J_1 @ bias - swing_state.drift)
            F_1 = s.swing.compute_force(swing_state, Lambda_1, h_c1, ref.swing.acc)
            if s.consistent_nullspace:
                N1_JT_F2 = JT_F2 - J_1.T @ (Lambda_1 @ (J_1 @ (W @ JT_F2)))
            else:
                N1_JT_F2 = JT_F2 - J_1.T @ _cho_solve(_chol(J_1 @ J_1.T), J_1 @ JT_F2)
            tau_star = J_1.T @ F_1 + N1_JT_F2
            J_a = np.vstack([J_1, J_2])
        else:
            swing_state, F_1, J_1, Lambda_1, vel_1 = None, None, None, None, None
            tau_star = JT_F2
            J_a = J_2

        J_a_W = J_a @ W  # (d, n)
        N_u = self._eye - J_a.T @ _cho_solve(_chol(J_a_W @ J_a.T), J_a_W)  # (n, n)
        E = N_u[:6]  # the non-zero rows of (I - B) N_u
        NE = N_u @ _cho_solve(_chol(E @ E.T), E).T  # (n, 6): M_g x = x - NE x[:6]
        x = P_dot(tau_star)
        tau_u = x - NE @ x[:6]
        t2 = time.perf_counter()
        timing["tasks_us"] = (t2 - t1) * 1e6

        fext_hat = self.est_torso.update(torso_state, vel_2, torso_ref.acc, Lambda_2)
        if ref.swing_leg != self._swing_leg:
            self.est_swing.reset()
            self._swing_leg = ref.swing_leg
        fext_hat_swing = None
        if swing_state is not None:
            fext_hat_swing = self.est_swing.update(swing_state, vel_1, ref.swing.acc, Lambda_1)
        if s.use_fext_hat:
            Jx_F = J_2.T @ fext_hat
            if fext_hat_swing is not None:
                Jx_F = Jx_F + J_1.T @ fext_hat_swing
        else:
            Jx_F = np.zeros(M.shape[0])
        t3 = time.perf_counter()
        timing["estimate_us"] = (t3 - t2) * 1e6

        tau_map = J_c.T - NE @ J_c[:, :6].T  # (n, k) = M_g J_c^T
        if s.consistent_prediction:
            qdd = Mc_inv_dot(P_dot(tau_u + Jx_F - h) + Pdq)
            eta = Jc_T_pinv @ (M @ qdd + h - tau_u - Jx_F)
            R = Jc_T_pinv @ (tau_map - M @ (W @ tau_map))
        else:
            qdd = Mc_inv_dot(tau_u - P_dot(h) + Pdq)
            u = M @ qdd + h - Jx_F
            eta = Jc_T_pinv @ (u - P_dot(u))
            R = Jc_T_pinv @ tau_map

        k = J_c.shape[0]
        F_c = np.zeros(k)
        slack = np.zeros(len(ref.stance))
        qp_status = "off"
        timing["qp_build_us"] = 0.0
        timing["qp_solve_us"] = 0.0
        if s.constrained_space:
            qp = self._stance_qp(ref)
            if s.tangential_weight == 0.0 and np.all(qp.A @ eta <= qp.b):
                qp_status = "solved"  # F_c = 0, s = 0 is feasible: the exact optimum
                self._last_F_c[ref.stance] = F_c
            else:
                F_c, slack, found = self._solve_qp(qp, eta, R, tau_map, timing)
                if found:
                    qp_status = "solved"
                    self._last_F_c[ref.stance] = F_c
                else:
                    self.qp_failures += 1
                    F_c = self._last_F_c.get(ref.stance, np.zeros(k))
                    slack = np.zeros(len(ref.stance))
                    qp_status = "fallback"
        return assemble_output(
            self.robot, ref, tau_u, tau_map, eta, R, F_c, slack, qp_status, F_1, F_2,
            fext_hat, fext_hat_swing, gravity_norm, terms, v, timing, t0,
        )

    def _solve_qp(
        self, qp: _StanceQP, eta: np.ndarray, R: np.ndarray, tau_map: np.ndarray, timing: dict
    ) -> tuple[np.ndarray, np.ndarray, bool]:
        """Eq. (25) as `build_contact_qp` builds it, solved by the stance's kept piqp solver."""
        s = self.settings
        t0 = time.perf_counter()
        if s.solver != "piqp":  # another qpsolvers back end: the reference build and solve
            problem = build_contact_qp(eta, R, tau_map, qp.frames, s.cone, s.epsilon,
                                       s.tangential_weight, s.slack_weight)
            t1 = time.perf_counter()
            timing["qp_build_us"] = (t1 - t0) * 1e6
            try:
                sol = solve_contact_qp(problem, s.solver)
                found = True
            except QPFailure:
                sol, found = None, False
            timing["qp_solve_us"] = (time.perf_counter() - t1) * 1e6
            return (sol.F_c, sol.slack, True) if found else (None, None, False)
        k = qp.k
        H, c = qp.H, qp.c
        H[:k, :k] = 2.0 * (tau_map.T @ tau_map) + qp.eps_eye
        if s.tangential_weight > 0.0:
            TR = qp.T @ R
            H[:k, :k] += 2.0 * s.tangential_weight * TR.T @ TR
            c[:k] = -2.0 * s.tangential_weight * TR.T @ (qp.T @ eta)
        qp.G[:, :k] = -qp.A @ R
        hu = qp.b - qp.A @ eta
        start = time.perf_counter()
        timing["qp_build_us"] = (start - t0) * 1e6
        if qp.solver is None:
            qp.solver = piqp.DenseSolver()
            for key, value in self.piqp_settings.items():
                setattr(qp.solver.settings, key, value)
            qp.solver.setup(H, c, np.zeros((0, k + qp.m)), np.zeros(0), qp.G, None, hu, qp.lb, None)
        else:
            qp.solver.update(P=H, c=c, G=qp.G, h_u=hu)
        status = qp.solver.solve()
        x = qp.solver.result.x
        timing["qp_solve_us"] = (time.perf_counter() - start) * 1e6
        found = status == piqp.PIQP_SOLVED and bool(np.all(np.isfinite(x)))
        return x[:k].copy(), x[k:].copy(), found


def make_controller(
    robot: PinocchioRobot, settings: ControllerSettings, model=None, fast: bool = True
) -> HierarchicalController:
    """The fast controller, or the reference one with `fast=False`."""
    cls = FastHierarchicalController if fast else HierarchicalController
    return cls(robot, settings, model)

