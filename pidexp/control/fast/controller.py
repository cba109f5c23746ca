"""The fast hierarchical controller: the reference's tick (`pidexp.control.controller`)
with the compiled stages of `pidexp.control.fast`.

A tick is one pinocchio call (`computeAllTerms`), one compiled `tick` (terms,
projections, tasks, M_g, tau_u, the estimates, the contact-force prediction) and,
when F_c = 0 does not already solve the contact QP: with daqp, the QP built and solved
in that same compiled call (`fast.contact_qp.solve_contact_qp`, DAQP's C API); with
another solver, the reference's `solve_contact_qp` on the `ContactQP` that the compiled
`build_contact_qp` filled, then the compiled `assemble_output`. Its `ControlOutput` is
the reference's, to 1e-9 before the QP (tests/test_fast_path.py,
tests/test_fast_stages.py). A factorisation that fails (a singular J_c, a task at a
singularity) hands the tick to the reference.
"""

from __future__ import annotations

import time
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from pidexp.control.contact_qp import ContactQP, solve_contact_qp
from pidexp.control.controller import (
    _CODE,
    ControllerSettings,
    HierarchicalController,
    record_solution,
)
from pidexp.control.fast import daqp_c
from pidexp.control.fast import tick as kernel
from pidexp.control.fast.contact_qp import build_contact_qp
from pidexp.control.fast.structs import (
    load_state,
    new_estimator_state,
    reset_state,
    settings_dtype,
    store_state,
)
from pidexp.control.fast.terms import TermsComputer
from pidexp.control.interface import ControlOutput, References
from pidexp.control.outputs import TIMING
from pidexp.model.robot import FEET, PinocchioRobot


_F0, _F1, _F2, _F3 = FEET


class _Singular(Exception):
    """A factorisation failed: the fast path hands the tick to the reference."""


class _Stance(NamedTuple):
    """What a tick needs of its stance set and terrain normals, made once per pair."""

    normals: dict  # the References.normals it was made for
    arrays: tuple  # their arrays, FEET order
    rows: np.ndarray  # FEET indices of the stance feet
    contact_offsets: np.ndarray  # (4, 3) d = -r n per foot, FEET order
    qp: ContactQP  # Eq. (25) of this stance (its A, b also tell whether F_c = 0 solves it)
    zero_force: np.ndarray  # (k,) F_c = 0, read-only: the QP's answer when it is skipped
    workspace: np.ndarray  # its `DaqpWorkspace.mem` (the QP solved in the tick), else unused


def tick_settings(settings: ControllerSettings, robot: PinocchioRobot, terms: TermsComputer,
                  alpha: float, nullspace_basis: bool, offsets: np.ndarray) -> np.ndarray:
    """The compiled tick's (1,) settings record (read-only)."""
    rec = np.zeros(1, settings_dtype(terms.model.nv, offsets.shape[0]))
    rec["K_torso"], rec["D_torso"] = settings.torso.K, settings.torso.D
    rec["K_swing"], rec["D_swing"] = settings.swing.K, settings.swing.D
    rec["alpha"], rec["dt"] = alpha, settings.dt
    rec["use_acceleration"] = settings.estimator_acceleration
    rec["consistent_nullspace"] = settings.consistent_nullspace
    rec["consistent_prediction"] = settings.consistent_prediction
    rec["use_fext_hat"] = settings.use_fext_hat
    rec["constrained_space"] = settings.constrained_space
    rec["nullspace_basis"] = nullspace_basis
    rec["tangential_weight"] = settings.tangential_weight
    rec["effort_limit"] = robot.effort_limit
    rec["local"] = terms.local
    rec["offsets"] = offsets
    rec["status_off"], rec["status_skipped"] = _CODE["off"], _CODE["skipped"]
    rec["status_solved"] = _CODE["solved"]
    rec["solve_in_tick"] = solves_in_tick(settings)
    rec["epsilon"] = settings.epsilon
    tol = settings.qp_tolerance
    rec["tol_primal"], rec["tol_dual"], rec["tol_gap"] = tol.primal, tol.dual, tol.gap
    rec.setflags(write=False)
    return rec


def solves_in_tick(settings: ControllerSettings) -> bool:
    """Whether the compiled tick solves the contact QP itself: DAQP chosen, and its C
    structs' layouts known for the installed daqp (else `solve_contact_qp` in Python)."""
    return settings.solver == "daqp" and daqp_c.available()


_NO_WORKSPACE = np.zeros(1, dtype=np.int64)  # the tick's workspace argument when unused


class FastHierarchicalController(HierarchicalController):
    """`HierarchicalController` with the compiled stages; same constructor, same `step`."""

    kernel_stop: int = kernel.FULL  # pidexp bench: cut the compiled work short (kernel.STAGES)
    nullspace_basis: bool = True  # M_c^-1 P from a null-space basis of J_c (else from M^-1)

    def __init__(self, robot: PinocchioRobot, settings: ControllerSettings, model=None):
        super().__init__(robot, settings, model)
        self.fast_terms = TermsComputer(robot, model)
        self._offsets = np.array([self.layout.slices[name].start
                                  for name in kernel.KERNEL_SIGNALS], dtype=np.int64)
        self._tick_settings()
        self.est_torso_state = new_estimator_state(settings.torso.dim)
        self.est_swing_state = new_estimator_state(settings.swing.dim)
        self._stances: dict[tuple, _Stance] = {}
        self._tau_u = self.layout.slices["tau_u"]
        self._tau_joints = self.layout.slices["tau_joints"]
        self._timing = [self.layout.slices[name].start for name in TIMING]
        self._status = self.layout.slices["qp_status"].start
        z3 = np.zeros(3)
        self._no_swing = (z3, z3, z3)
        self._absent = self.layout.new_values()  # a tick's values before it writes them

    @property
    def settings(self) -> ControllerSettings:
        return self._settings

    @settings.setter
    def settings(self, value: ControllerSettings) -> None:
        """New settings (e.g. another QP tolerance) reach the compiled tick's record too."""
        self._settings = value
        if "_offsets" in self.__dict__:  # after __init__ made what the record needs
            self._tick_settings()
            self._stances.clear()  # their solver workspaces follow the settings

    def _tick_settings(self) -> None:
        self.tick_settings = tick_settings(self._settings, self.robot, self.fast_terms,
                                           self.est_torso.alpha, self.nullspace_basis,
                                           self._offsets)

    def step(self, q: np.ndarray, v: np.ndarray, ref: References, t: float = 0.0
             ) -> ControlOutput:
        if ref.stance:
            try:
                return self._step(q, v, ref)
            except _Singular:
                pass
        return self.reference_step(q, v, ref, t)

    def reference_step(self, q: np.ndarray, v: np.ndarray, ref: References, t: float = 0.0
                       ) -> ControlOutput:
        """This tick by the reference implementation, on this controller's state."""
        load_state(self.est_torso_state, self.est_torso.state)
        load_state(self.est_swing_state, self.est_swing.state)
        out = super().step(q, v, ref, t)
        store_state(self.est_torso.state, self.est_torso_state)
        store_state(self.est_swing.state, self.est_swing_state)
        return out

    def _stance(self, ref: References) -> _Stance:
        """The plan of this stance and normals, found by the identity of `ref.normals` and
        of its arrays (scenarios keep one dict and hand a new one, or a new array, when a
        normal changes; an array changed in place is not seen)."""
        normals = ref.normals
        stance = self._stances.get((ref.stance, id(normals)))
        if stance is not None and stance.normals is normals:
            a0, a1, a2, a3 = stance.arrays  # FEET order
            if (a0 is normals[_F0] and a1 is normals[_F1] and a2 is normals[_F2]
                    and a3 is normals[_F3]):
                return stance
        rows = np.array([FEET.index(leg) for leg in ref.stance], dtype=np.int64)
        rows.setflags(write=False)
        zero_force = np.zeros(3 * len(ref.stance))
        zero_force.setflags(write=False)
        qp = self.contact_qp(ref)
        workspace = _NO_WORKSPACE
        if self.tick_settings["solve_in_tick"][0]:
            if qp.workspace is None:
                qp.workspace = daqp_c.DaqpWorkspace(qp.H.shape[0], qp.G.shape[0])
            workspace = qp.workspace.mem
        stance = _Stance(normals=normals, arrays=tuple(normals[leg] for leg in FEET), rows=rows,
                         contact_offsets=self.fast_terms.offsets(normals), qp=qp,
                         zero_force=zero_force, workspace=workspace)
        self._stances[(ref.stance, id(normals))] = stance
        return stance

    def _step(self, q: np.ndarray, v: np.ndarray, ref: References) -> ControlOutput:
        s = self.settings
        ft = self.fast_terms
        t0 = time.perf_counter()
        pin.computeAllTerms(ft.model, ft.data, q, v)
        t1 = time.perf_counter()
        if ref.swing_leg != self._swing_leg:
            reset_state(self.est_swing_state)
            self._swing_leg = ref.swing_leg
        if ref.swing_leg is not None:
            swing_row, (pos_1, vel_1, acc_1) = FEET.index(ref.swing_leg), ref.swing
        else:
            swing_row, (pos_1, vel_1, acc_1) = -1, self._no_swing
        stance = self._stance(ref)
        qp = stance.qp
        p_des, R_des = ref.torso.pos
        values = self._absent.copy()
        result = kernel.tick(
            ft.addresses, v, self.tick_settings, ft.masks, self.est_torso_state,
            self.est_swing_state, stance.rows, stance.contact_offsets, swing_row,
            ref.gravity_scale, p_des, R_des, ref.torso.vel, ref.torso.acc, pos_1, vel_1, acc_1,
            qp.data, stance.workspace, values, self.kernel_stop,
        )
        if result == kernel.FAILED:
            raise _Singular
        t2 = t3 = t4 = time.perf_counter()
        in_tick = result == kernel.SOLVED or result == kernel.UNSOLVED
        if result == kernel.DONE:  # qp_status and its iterations written by the tick
            if s.constrained_space:
                self._last_F_c[ref.stance] = stance.zero_force
        elif in_tick:  # built, solved and checked in the tick; the output assembled if solved
            if result == kernel.SOLVED:
                self._last_F_c[ref.stance] = qp.x[: qp.k].copy()
            else:
                F_c, slack = self._fallback(ref.stance, qp.k)
                kernel.assemble_output(values, self._offsets, stance.rows,
                                       values[self._tau_u].copy(), qp.tau_map, qp.eta, qp.R,
                                       F_c, slack, self.robot.effort_limit)
                values[self._status] = _CODE["fallback"]
            qp.workspace.check_layout()
        else:
            build_contact_qp(qp.eta, qp.R, qp.tau_map, qp.A, qp.b, qp.T, s.epsilon,
                             s.tangential_weight, qp.H, qp.q, qp.G, qp.h)
            t3 = time.perf_counter()
            sol = solve_contact_qp(qp, s.solver, s.qp_tolerance)
            t4 = time.perf_counter()
            record_solution(self.layout, values, sol)
            F_c, slack, status = self._accept(ref.stance, sol)
            if status != "fallback":
                self._last_F_c[ref.stance] = F_c
            kernel.assemble_output(values, self._offsets, stance.rows, values[self._tau_u].copy(),
                                   qp.tau_map, qp.eta, qp.R, F_c, slack,
                                   self.robot.effort_limit)
            values[self._status] = _CODE[status]
        t5 = time.perf_counter()
        dyn, tasks, est, build, solve, total = self._timing
        values[dyn] = (t1 - t0) * 1e6  # pinocchio; the compiled rest is in tasks_us
        values[tasks] = (t2 - t1) * 1e6  # with the estimate and the force prediction
        values[est] = np.nan  # not timed apart: in tasks_us (a 0 would say it took none)
        if in_tick:  # the compiled build in tasks_us; qp_solve_us by DAQP's timer (the tick's)
            values[tasks] -= values[solve]
            values[build] = np.nan
        else:
            values[build] = (t3 - t2) * 1e6
            values[solve] = (t4 - t3) * 1e6
        values[total] = (t5 - t0) * 1e6
        return ControlOutput(values[self._tau_joints], values, self.layout)
