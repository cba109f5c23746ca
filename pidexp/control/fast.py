"""Fast path of the hierarchical controller: the same tick as `controller.py`, computed faster.

`FastHierarchicalController.step` returns what `HierarchicalController.step`
returns (tests/test_fast_path.py checks it to 1e-9 on bench and random states);
only the arithmetic differs:

- one pinocchio call (`computeAllTerms`) and one compiled call (`kernel.tick`, numba)
  per tick: foot and torso Jacobians and drifts from the joint Jacobians and their
  time variation, then the arithmetic below, the estimate (Eq. 21) and the
  contact-force prediction, in plain loops over 18 x 18 matrices.
- no SVD pseudo-inverses: every inverse is a Cholesky factorisation.
  With G_c = J_c J_cᵀ: J_c^+ = J_cᵀ G_c⁻¹, (J_cᵀ)^+ = G_c⁻¹ J_c, P = I - J_c^+ J_c.
- W = M_c⁻¹ P without M_c: the constrained inverse inertia Z (Zᵀ M Z)⁻¹ Zᵀ for
  the null-space basis Z of J_c that keeps the base and the joints off the stance
  legs free (each stance leg's rows are -B_f⁻¹ J_c[f, free], B_f its 3 x 3 block:
  a 6 x 6 factorisation with four feet down). When a leg block is ill-conditioned
  (condition number over 1e6: a straight knee) it is M⁻¹ - M⁻¹ J_cᵀ (J_c M⁻¹
  J_cᵀ)⁻¹ J_c M⁻¹, the same matrix; M_c⁻¹ x = W x + (I - W M)(I - P) x for any x.
- M_g from the 6 non-zero rows E = (N_u)[:6] of (I - B) N_u:
  [(I - B) N_u]^+ = Eᵀ (E Eᵀ)⁻¹ S, so M_g x = x - N_u Eᵀ (E Eᵀ)⁻¹ x[:6];
  with N_u = I - J_aᵀ Y, neither M_g nor N_u is formed.
- the QP's map: (J_cᵀ)^+ (τ_map - M W τ_map) = S⁻¹ X τ_map with S = J_c M⁻¹ J_cᵀ,
  X = J_c M⁻¹ (since M W = I - J_cᵀ S⁻¹ X).
- the contact QP uses piqp's own `DenseSolver`, one per stance set, set up once
  and then updated; the cone rows and contact frames are cached per stance and
  normals. When the unconstrained optimum (F_c = 0, s = 0, no tangential cost)
  already satisfies the cones it is the exact solution and the solver is skipped.

Any factorisation that fails (a singular J_c, a task at a singularity) hands the
tick to the reference implementation.
"""

from __future__ import annotations

import math
import time
from typing import NamedTuple

import numpy as np
import piqp
import pinocchio as pin

from pidexp.control import kernel
from pidexp.control.contact_qp import (
    build_contact_qp,
    cone_rows,
    contact_frame,
    solve_contact_qp,
)
from pidexp.control.controller import (
    ControllerSettings,
    ControlOutput,
    HierarchicalController,
    References,
)
from pidexp.control.dynamics import RobotTerms
from pidexp.control.tasks import TaskReference
from pidexp.errors import QPFailure
from pidexp.model.robot import FEET, PinocchioRobot


_F0, _F1, _F2, _F3 = FEET


class _Singular(Exception):
    """A Cholesky factorisation failed: the fast path hands the tick to the reference."""


class FastTerms:
    """`RobotTerms` as `TermsComputer.compute` gives them: one pinocchio call
    (`computeAllTerms`) and one compiled call (`kernel.robot_terms_at`) per tick.

    The frame Jacobians and classical accelerations come from pinocchio's joint
    Jacobians `data.J` and their time variation `data.dJ`, read by the kernel at
    the addresses of `data`'s arrays, taken at construction (pinocchio updates
    them in place).
    """

    def __init__(self, robot: PinocchioRobot, model: pin.Model | None = None):
        self.robot = robot
        self.model = model if model is not None else robot.model
        model = self.model
        self.data = data = model.createData()
        frames = [robot.foot_frames[leg] for leg in FEET] + [robot.base_frame]
        joints = [model.frames[f].parentJoint for f in frames]
        for f in frames:
            if not np.allclose(model.frames[f].placement.rotation, np.eye(3)):
                raise ValueError(f"frame {model.frames[f].name}: FastTerms needs frames "
                                 "parallel to their joint")
        self._local = np.array([model.frames[f].placement.translation for f in frames])
        self._masks = np.zeros((len(frames), model.nv), dtype=np.bool_)
        for row, joint in enumerate(joints):
            for j in model.supports[joint]:
                if j > 0:
                    idx, nv = model.joints[j].idx_v, model.joints[j].nv
                    self._masks[row, idx : idx + nv] = True
        pin.computeAllTerms(model, data, pin.neutral(model), np.zeros(model.nv))
        self._flat_local, self._flat_masks = self._local.ravel(), self._masks.ravel()
        self._nle, self._g = data.nle, data.g
        self._addresses = kernel.data_addresses(
            data.M, data.J, data.dJ, data.nle, data.g,
            [data.oMi[j].rotation for j in joints], [data.oMi[j].translation for j in joints],
        )
        self._offsets: dict[bytes, np.ndarray] = {}  # normals -> (4, 3) d = -r n per foot

    def offsets(self, normals: dict[str, np.ndarray], key: bytes | None = None) -> np.ndarray:
        """(4, 3) contact point minus foot centre, d = -r n, FEET order; `key`: the
        normals' bytes in FEET order when the caller has them."""
        if key is None:
            key = b"".join(np.asarray(normals[leg], dtype=float).tobytes() for leg in FEET)
        hit = self._offsets.get(key)
        if hit is None:
            hit = -self.robot.foot_radius * np.array([normals[leg] for leg in FEET], dtype=float)
            self._offsets[key] = hit
        return hit

    def foot_centres(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """(8, 3): positions [m], then velocities [m/s], of the foot frames (the sphere
        centres, FEET order), world: one `computeJointJacobians` and one compiled call
        instead of a frame velocity call per foot."""
        pin.computeJointJacobians(self.model, self.data, q)
        return kernel.foot_centres(self._addresses, v, self._flat_local, self._flat_masks)

    def compute(
        self, q: np.ndarray, v: np.ndarray, normals: dict[str, np.ndarray], gravity_scale: float
    ) -> RobotTerms:
        """The terms at (q, v) (the controller's tick computes them inside `kernel.tick`)."""
        pin.computeAllTerms(self.model, self.data, q, v)
        M, foot_pos, J_feet, drift_feet, base_pos, base_rot, J_base, drift_base = (
            kernel.robot_terms_at(self._addresses, v, self._local, self._masks,
                                  self.offsets(normals))
        )
        g = self._g.copy()
        return RobotTerms(
            M=M, h=self._nle - (1.0 - gravity_scale) * g, g=g, foot_pos=dict(zip(FEET, foot_pos)),
            J_foot=dict(zip(FEET, J_feet)), drift_foot=dict(zip(FEET, drift_feet)),
            base_pos=base_pos, base_rot=base_rot, J_base=J_base, drift_base=drift_base,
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
        self.solver: piqp.DenseSolver | None = None


class _StancePlan(NamedTuple):
    normals: dict  # the References.normals it was made for
    arrays: tuple  # their arrays, FEET order
    rows: np.ndarray  # FEET indices of the stance feet
    flat_offsets: np.ndarray  # (12,) d = -r n per foot, FEET order, raveled for kernel.tick
    qp: _StanceQP | None  # None: constrained_space off
    flat_cones: tuple  # (A raveled, b) of the cone rows, A lambda <= b (none without the QP)
    layout: tuple  # kernel.out_layout for this stance
    force_rows: tuple  # (leg, slice of its contact force in lambda), stance order
    fields: dict  # name -> (slice, shape or None) of each kernel result but the per-foot ones
    foot_rows: tuple  # for foot_pos, J_feet, drift_feet: (leg, slice) in FEET order
    zero_force: np.ndarray  # F_c = 0 of this stance (read-only), the QP's last solution


class FastHierarchicalController(HierarchicalController):
    """`HierarchicalController` with the fast arithmetic; same constructor, same `step`."""

    piqp_settings: dict = {}  # piqp settings (e.g. eps_abs) for the tests; solver defaults if empty
    kernel_stop: int = kernel.FULL  # pidexp bench: cut the compiled work short (see kernel.STAGES)
    nullspace_route: bool = True  # M_c^-1 P from a null-space basis of J_c (else from M^-1)

    def __init__(self, robot: PinocchioRobot, settings: ControllerSettings, model=None):
        super().__init__(robot, settings, model)
        self.fast_terms = FastTerms(robot, model)
        self._qps: dict[tuple, _StanceQP] = {}
        self._plans: dict[tuple, _StancePlan] = {}
        z3 = np.zeros(3)
        self._no_swing = TaskReference(z3, z3, z3)
        self._est = np.zeros(kernel.EST_SIZE)  # est_torso and est_swing, as `kernel.tick` keeps them
        est = self.est_torso
        self._params = np.array([est.alpha, est.dt, est.use_acceleration,
                                 settings.consistent_nullspace, settings.consistent_prediction,
                                 settings.use_fext_hat, settings.constrained_space,
                                 settings.tangential_weight != 0.0, self.nullspace_route],
                                dtype=float)
        gains = (settings.torso.K, settings.torso.D, settings.swing.K, settings.swing.D)
        self._gains = np.concatenate([np.asarray(x, dtype=float).ravel() for x in gains])

    def _stance_qp(self, ref: References, normal_bytes: dict[str, bytes] | None = None
                   ) -> _StanceQP:
        if normal_bytes is None:
            normal_bytes = {leg: np.asarray(n, float).tobytes() for leg, n in ref.normals.items()}
        key = (ref.stance, tuple(normal_bytes[leg] for leg in ref.stance))
        qp = self._qps.get(key)
        if qp is None:
            qp = _StanceQP([contact_frame(ref.normals[leg]) for leg in ref.stance], self.settings)
            self._qps[key] = qp
        return qp

    def step(self, q: np.ndarray, v: np.ndarray, ref: References) -> ControlOutput:
        if ref.stance:
            try:
                return self._step(q, v, ref)
            except _Singular:
                pass
        return self.reference_step(q, v, ref)

    def reference_step(self, q: np.ndarray, v: np.ndarray, ref: References) -> ControlOutput:
        """This tick by the reference implementation, on this controller's state."""
        self._load_estimators()  # the reference tick reads and updates their state
        out = super().step(q, v, ref)
        self._store_estimators()
        return out

    def _plan(self, ref: References) -> _StancePlan:
        """What a tick needs of its stance set and terrain normals, made once per pair.

        Found by the identity of `ref.normals` (scenarios keep one dict and hand a
        new one when a normal changes; a normal changed in place is not seen)."""
        normals = ref.normals
        plan = self._plans.get((ref.stance, id(normals)))
        if plan is not None and plan.normals is normals:
            a0, a1, a2, a3 = plan.arrays  # FEET order
            if (a0 is normals[_F0] and a1 is normals[_F1] and a2 is normals[_F2]
                    and a3 is normals[_F3]):
                return plan
        ft = self.fast_terms
        normal_bytes = {leg: np.asarray(normals[leg], float).tobytes() for leg in FEET}
        k = 3 * len(ref.stance)
        qp = self._stance_qp(ref, normal_bytes) if self.settings.constrained_space else None
        layout = kernel.out_layout(ft.model.nv, k)
        plan = _StancePlan(
            normals=normals,
            arrays=tuple(normals[leg] for leg in FEET),
            rows=np.array([FEET.index(leg) for leg in ref.stance]),
            flat_offsets=ft.offsets(normals, b"".join(normal_bytes.values())).ravel(),
            qp=qp,
            flat_cones=(qp.A.ravel(), qp.b) if qp is not None else (np.zeros(0), np.zeros(0)),
            layout=layout,
            force_rows=tuple((leg, slice(3 * i, 3 * i + 3)) for i, leg in enumerate(ref.stance)),
            fields={name: (slice(a, b), shape if len(shape) != 1 else None)
                    for name, a, b, shape in layout[0] if name not in _PER_FOOT},
            foot_rows=tuple(
                tuple((leg, slice(a + i * (b - a) // 4, a + (i + 1) * (b - a) // 4))
                      for i, leg in enumerate(FEET))
                for name, a, b, _ in layout[0] if name in _PER_FOOT
            ),
            zero_force=_read_only(np.zeros(k)),
        )
        self._plans[(ref.stance, id(normals))] = plan
        return plan

    def _step(self, q: np.ndarray, v: np.ndarray, ref: References) -> ControlOutput:
        s = self.settings
        ft = self.fast_terms
        t0 = time.perf_counter()
        pin.computeAllTerms(ft.model, ft.data, q, v)
        t1 = time.perf_counter()
        swing_leg = ref.swing_leg
        if swing_leg != self._swing_leg:
            self._est[kernel.EST_SWING] = 0.0  # est_swing.reset()
            self._swing_leg = swing_leg
        if swing_leg is not None:
            swing_row, swing_ref = FEET.index(swing_leg), ref.swing
        else:
            swing_row, swing_ref = -1, self._no_swing
        plan = self._plan(ref)
        p_des, R_des = ref.torso.pos
        buf = np.empty(plan.layout[1])
        ok, inside, _ = kernel.tick(
            ft._addresses, v, ft._flat_local, ft._flat_masks, plan.flat_offsets, plan.rows,
            swing_row, ref.gravity_scale, p_des, R_des.ravel(), ref.torso.vel, ref.torso.acc,
            swing_ref.pos, swing_ref.vel, swing_ref.acc, self._gains, self._est, self._params,
            *plan.flat_cones, self.robot.effort_limit, buf, self.kernel_stop,
        )
        if not ok:
            raise _Singular
        t2 = time.perf_counter()
        qp = plan.qp
        if qp is None or (s.tangential_weight == 0.0 and inside):
            # F_c = 0: with the QP on, s = 0 is feasible and this is its exact optimum
            if qp is not None:
                self._last_F_c[ref.stance] = plan.zero_force
            return _TickOutput(buf, plan, swing_row >= 0, "off" if qp is None else "solved", v,
                               (t0, t1, t2, time.perf_counter()))
        timing = _timing(t0, t1, t2)
        out = _TickOutput(buf, plan, swing_row >= 0, "solved", v, timing)
        eta, R, tau_map = out.eta, out.R, out.tau_map
        F_c, slack, found = self._solve_qp(qp, eta, R, tau_map, timing)
        if found:
            self._last_F_c[ref.stance] = F_c
        else:
            self.qp_failures += 1
            F_c = self._last_F_c.get(ref.stance, plan.zero_force)
            slack = np.zeros(len(ref.stance))
            out.qp_status = "fallback"
        tau_c, lam, tau, out.tau_joints = kernel.apply_contact_force(
            out.tau_u, tau_map, eta, R, F_c, self.robot.effort_limit
        )
        out.__dict__.update(
            tau=tau, tau_c=tau_c, F_c=F_c, slack=slack,
            contact_force={leg: lam[rows] for leg, rows in plan.force_rows},
        )
        timing["tick_us"] = (time.perf_counter() - t0) * 1e6
        return out

    def _load_estimators(self) -> None:
        """Copy the compiled tick's estimator state into `est_torso` and `est_swing`."""
        for est, (has, prev, acc) in ((self.est_torso, _TORSO), (self.est_swing, _SWING)):
            est._prev_vel = self._est[prev].copy() if self._est[has] else None
            est._acc = self._est[acc].copy()

    def _store_estimators(self) -> None:
        for est, (has, prev, acc) in ((self.est_torso, _TORSO), (self.est_swing, _SWING)):
            self._est[has] = est._prev_vel is not None
            self._est[prev] = est._prev_vel if est._prev_vel is not None else 0.0
            self._est[acc] = est._acc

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
        hu = kernel.qp_arrays(tau_map, R, eta, qp.A, qp.b, 2.0 * s.epsilon, H, qp.G)
        if s.tangential_weight > 0.0:
            TR = qp.T @ R
            H[:k, :k] += 2.0 * s.tangential_weight * TR.T @ TR
            c[:k] = -2.0 * s.tangential_weight * TR.T @ (qp.T @ eta)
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
        found = status == piqp.PIQP_SOLVED and math.isfinite(x @ x)  # inf or nan if any x is (or |x| overflows)
        return x[:k].copy(), x[k:].copy(), found


def _timing(t0: float, t1: float, t2: float) -> dict[str, float]:
    """A fast tick's `timing_us` from its perf_counter times (start, after pinocchio,
    after the kernel); the QP's times are added by `_solve_qp`, tick_us at the end."""
    return {
        "dynamics_us": (t1 - t0) * 1e6,  # pinocchio; the compiled rest is in tasks_us
        "tasks_us": (t2 - t1) * 1e6,  # with the estimate and the force prediction
        "estimate_us": 0.0, "qp_build_us": 0.0, "qp_solve_us": 0.0,
    }


def _read_only(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


class _Lazy:
    """A field of `_TickOutput` made by ``make(output, name)`` when first read, then kept
    in the output's __dict__ (which Python reads before a descriptor without __set__)."""

    __slots__ = ("name", "make")

    def __init__(self, make):
        self.make = make

    def __set_name__(self, owner, name: str) -> None:
        self.name = name

    def __get__(self, obj, owner=None):
        if obj is None:
            return self
        value = obj.__dict__[self.name] = self.make(obj, self.name)
        return value


def _view(out: "_TickOutput", name: str) -> np.ndarray:
    sl, shape = out._plan.fields[name]
    return out._buf[sl] if shape is None else out._buf[sl].reshape(shape)


def _swing_view(out: "_TickOutput", name: str) -> np.ndarray | None:
    return _view(out, name) if out._swing else None


def _contact_force(out: "_TickOutput", name: str) -> dict[str, np.ndarray]:
    eta = out.eta
    return {leg: eta[rows] for leg, rows in out._plan.force_rows}


def _timing_us(out: "_TickOutput", name: str) -> dict[str, float]:
    t0, t1, t2, t3 = out._times
    timing = _timing(t0, t1, t2)
    timing["tick_us"] = (t3 - t0) * 1e6
    return timing


def _terms(out: "_TickOutput", name: str) -> RobotTerms:
    buf, plan = out._buf, out._plan
    n = out.M.shape[0]
    foot_pos, J_foot, drift_foot = ({leg: buf[sl] for leg, sl in rows} for rows in plan.foot_rows)
    return RobotTerms(
        M=out.M, h=out.h, g=out.g, foot_pos=foot_pos,
        J_foot={leg: J.reshape(3, n) for leg, J in J_foot.items()}, drift_foot=drift_foot,
        base_pos=out.base_pos, base_rot=out.base_rot, J_base=out.J_base,
        drift_base=out.drift_base,
    )


class _TickOutput:
    """The `ControlOutput` of a fast tick, its fields made from the kernel's result buffer
    when first read.

    A tick's product is `tau_joints`; the other fields (views of the buffer, the
    `RobotTerms`, the zero F_c of a skipped QP) are for logs and tests, and making
    all of them every tick cost more than the projections. Same names, same values
    as `ControlOutput`; a QP tick sets tau, tau_c, F_c, slack and contact_force itself.
    The buffer's other results (M, tau_map, R, ...) read the same way."""

    __slots__ = ("tau_joints", "qp_status", "v", "_buf", "_plan", "_swing", "_times",
                 "__dict__")
    _fields = ControlOutput._fields

    def __init__(self, buf: np.ndarray, plan: _StancePlan, swing: bool, qp_status: str,
                 v: np.ndarray, timing: dict[str, float] | tuple[float, float, float, float]):
        """timing: the `timing_us` dict, or the tick's (start, after pinocchio, after the
        kernel, end) perf_counter times to make it from."""
        self._buf, self._plan, self._swing = buf, plan, swing
        self.tau_joints = buf[plan.fields["tau_joints"][0]]
        self.qp_status, self.v = qp_status, v
        if isinstance(timing, dict):
            self.__dict__["timing_us"] = timing
        else:
            self._times = timing

    tau, tau_u, F_2, fext_hat, eta = (_Lazy(_view) for _ in range(5))
    M, h, g, base_pos, base_rot, J_base, drift_base, tau_map, R = (_Lazy(_view) for _ in range(9))
    F_1, fext_hat_swing = _Lazy(_swing_view), _Lazy(_swing_view)
    gravity_norm = _Lazy(lambda out, name: float(out._buf[out._plan.fields[name][0].start]))
    tau_c = _Lazy(lambda out, name: np.zeros(out.tau.shape[0]))
    F_c = _Lazy(lambda out, name: np.zeros(out._plan.zero_force.shape[0]))
    slack = _Lazy(lambda out, name: np.zeros(len(out._plan.force_rows)))
    contact_force = _Lazy(_contact_force)
    timing_us = _Lazy(_timing_us)
    terms = _Lazy(_terms)


# (has a previous velocity, that velocity, the filtered acceleration) in kernel.tick's state
_PER_FOOT = ("foot_pos", "J_feet", "drift_feet")  # kernel results handed out per leg
_TORSO = (0, slice(1, 7), slice(7, 13))
_SWING = (13, slice(14, 17), slice(17, 20))


def make_controller(
    robot: PinocchioRobot, settings: ControllerSettings, model=None, fast: bool = True
) -> HierarchicalController:
    """The fast controller, or the reference one with `fast=False`."""
    cls = FastHierarchicalController if fast else HierarchicalController
    return cls(robot, settings, model)

