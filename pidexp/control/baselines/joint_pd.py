r"""``joint_pd``: joint-space PD with gravity compensation, what a position-controlled
quadruped does, as a baseline.

    tau = K_q (q_d - q) + D_q (qdot_d - qdot) + tau_ff,   clipped to the effort limits

- Joint targets q_d: inverse kinematics (pinocchio, damped Newton per leg) of the same
  references as the paper's controller. A stance leg puts its foot where it was when it
  entered stance, with the torso at its reference pose; the swing leg puts its foot at
  the swing reference from the torso's measured pose (its world target, as a walking
  controller places a foot). qdot_d: the legs' joint rates of the reference velocities.
- Gains K_q, D_q: the one gain rule (`gains`): the stance legs' joints together give the
  torso the paper's torso K and D, the swing leg's its foot the swing task's, at the
  nominal pose.
- Feed-forward tau_ff = g_j - J_cj^T F_ff, F_ff = (J_cb^T)^+ g_b: the joint torques that
  hold the robot's (model's, scaled by the references' gravity share) weight on the
  stance feet at the measured state, F_ff the least-norm stance forces that balance it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from pidexp.control import projections as pj
from pidexp.control.baselines.gains import (
    cross,
    leg_columns,
    leg_geometry,
    leg_joint_gain,
    skew,
    torso_joint_gain,
)
from pidexp.control.fast.terms import TermsComputer
from pidexp.control.interface import ControlOutput, References, Signal, SignalLayout
from pidexp.control.tasks import ImpedanceTask
from pidexp.model.robot import FEET, PinocchioRobot

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class JointPDSettings:
    torso: ImpedanceTask
    swing: ImpedanceTask
    ik_iterations: int = 20  # Newton steps per leg and tick at most
    ik_tolerance: float = 1e-6  # [m] foot position error at which a leg's IK stops
    ik_damping: float = 1e-3  # [m] damping of the Newton step (near a stretched leg)


class LegIK:
    """Joint angles that put feet at targets for a given torso pose (pinocchio)."""

    def __init__(self, robot: PinocchioRobot, settings: JointPDSettings):
        self.robot, self.settings = robot, settings
        self.model = robot.model
        self.data = self.model.createData()
        self.v_cols = {leg: leg_columns(robot, leg) for leg in FEET}
        self.q_cols = {leg: cols + 1 for leg, cols in self.v_cols.items()}  # free flyer: nq = nv + 1

    def solve(self, q: np.ndarray, base_pos: np.ndarray, base_rot: np.ndarray,
              targets: dict[str, np.ndarray], normals: dict[str, np.ndarray]
              ) -> tuple[np.ndarray, dict[str, np.ndarray], float]:
        """q (nq,) with the base at (base_pos, base_rot) and each leg of `targets` solved
        from its angles in `q` so that its contact point (the sphere bottom along its
        normal) is at the target [m]; the legs' (3, 3) Jacobians there; the largest error [m]."""
        model, data, s = self.model, self.data, self.settings
        q = q.copy()
        q[:3] = base_pos
        q[3:7] = pin.Quaternion(base_rot).coeffs()
        lam2 = s.ik_damping**2
        r = self.robot.foot_radius
        offsets = {leg: -r * np.asarray(normals[leg], float) for leg in targets}
        jacobians: dict[str, np.ndarray] = {}
        worst = np.inf
        for _ in range(s.ik_iterations + 1):
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacements(model, data)
            worst = 0.0
            for leg, target in targets.items():
                fid, d = self.robot.foot_frames[leg], offsets[leg]
                J6 = pin.getFrameJacobian(model, data, fid, LWA)
                J = (J6[:3] - skew(d) @ J6[3:])[:, self.v_cols[leg]]  # (3, 3)
                jacobians[leg] = J
                error = target - (data.oMf[fid].translation + d)
                worst = max(worst, float(np.abs(error).max()))
                if worst > s.ik_tolerance:
                    q[self.q_cols[leg]] += np.linalg.solve(J.T @ J + lam2 * np.eye(3), J.T @ error)
            if worst <= s.ik_tolerance:
                break
        return q, jacobians, worst


def compute_weight_feedforward(g: np.ndarray, J_c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(tau_ff (n - 6,) [Nm], F_ff (k,) [N]): the least-norm stance forces F_ff with
    J_cb^T F_ff = g_b (they carry the weight and its moment) and the joint torques
    g_j - J_cj^T F_ff that hold the robot still on them (S^T tau + J_c^T F = g)."""
    F = pj.pinv(J_c[:, :6].T) @ g[:6]
    return g[6:] - J_c[:, 6:].T @ F, F


def joint_pd_signals(nv: int) -> tuple[Signal, ...]:
    nj, nf = nv - 6, len(FEET)
    return (
        Signal("tau_joints", (nj,), "Nm", "joint torques applied (PD + feed-forward, "
               "clipped to the effort limits; pinocchio joint order)"),
        Signal("tau", (nv,), "N, Nm", "S^T tau_joints: zero base rows"),
        Signal("q_des", (nj,), "rad", "joint targets of the inverse kinematics"),
        Signal("qd_des", (nj,), "rad/s", "joint-rate targets"),
        Signal("tau_ff", (nj,), "Nm", "feed-forward holding the weight on the stance feet"),
        Signal("ff_force", (nf, 3), "N", "the stance forces the feed-forward assumes, world"),
        Signal("ik_error", (), "m", "largest foot-position error left by the IK"),
        Signal("tick_us", (), "us", "wall time of the tick"),
    )


class JointPDController:
    """The joint-space PD baseline; stateful (the stance feet's positions, the last joint
    targets as the IK's start). Implements `pidexp.control.interface.Controller`."""

    def __init__(self, robot: PinocchioRobot, settings: JointPDSettings, model=None):
        self.robot = robot
        self.settings = settings
        self.terms = TermsComputer(robot, model)
        nv = self.terms.model.nv
        self.layout = SignalLayout(joint_pd_signals(nv))
        self.ik = LegIK(robot, settings)
        self.geometry = leg_geometry(robot)
        self._feet: dict[str, np.ndarray] = {}  # stance leg -> its contact point at stance entry
        self._q_des: np.ndarray | None = None  # (nq,) last targets
        self._gains: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}
        self.ik_misses = 0

    def run_metrics(self) -> dict[str, float]:
        return {"ik_misses_controller": self.ik_misses}

    def gains(self, stance: tuple[str, ...], swing_leg: str | None
              ) -> tuple[np.ndarray, np.ndarray]:
        """Block-diagonal K_q, D_q (nj, nj) of this stance set (`gains` module)."""
        key = (stance, swing_leg)
        hit = self._gains.get(key)
        if hit is None:
            nj = self.terms.model.nv - 6
            K, D = np.zeros((nj, nj)), np.zeros((nj, nj))
            s, g = self.settings, self.geometry
            stance_joints = np.concatenate([g.columns[leg] - 6 for leg in stance])
            idx = np.ix_(stance_joints, stance_joints)
            K[idx] = torso_joint_gain(g, stance, s.torso.K)
            D[idx] = torso_joint_gain(g, stance, s.torso.D)
            for leg in FEET:  # the swing leg (and a leg with no task: held as a swing leg)
                if leg not in stance:
                    idx = np.ix_(g.columns[leg] - 6, g.columns[leg] - 6)
                    K[idx] = leg_joint_gain(g.J[leg], s.swing.K)
                    D[idx] = leg_joint_gain(g.J[leg], s.swing.D)
            hit = self._gains[key] = (K, D)
        return hit

    def step(self, q: np.ndarray, v: np.ndarray, ref: References, t: float = 0.0
             ) -> ControlOutput:
        layout = self.layout
        values = layout.new_values()
        view = layout.view
        t0 = time.perf_counter()
        terms = self.terms.compute(q, v, ref.normals, ref.gravity_scale)
        for leg in list(self._feet):
            if leg not in ref.stance:
                del self._feet[leg]
        for leg in ref.stance:
            if leg not in self._feet:
                self._feet[leg] = terms.foot_pos[leg].copy()
        start = q if self._q_des is None else self._q_des
        p_des, R_des = ref.torso.pos
        q_des, J_stance, worst = self.ik.solve(start, np.asarray(p_des, float), R_des,
                                               {leg: self._feet[leg] for leg in ref.stance},
                                               ref.normals)
        nv = v.shape[0]
        qd_des = np.zeros(nv)
        v_des, w_des = ref.torso.vel[:3], ref.torso.vel[3:]
        for leg in ref.stance:  # the foot stays; the torso moves at its reference twist
            lever = self._feet[leg] - p_des
            cols = self.ik.v_cols[leg]
            qd_des[cols] = -np.linalg.solve(J_stance[leg], v_des + cross(w_des, lever))
        swing = ref.swing_leg if ref.swing is not None else None
        if swing is not None:  # from the torso's measured pose: the foot's world target
            q_swing, J_swing, err = self.ik.solve(start, terms.base_pos, terms.base_rot,
                                                  {swing: np.asarray(ref.swing.pos, float)},
                                                  ref.normals)
            cols = self.ik.q_cols[swing]
            q_des[cols] = q_swing[cols]
            twist = terms.J_base @ v  # [v; omega] of the torso, world
            lever = terms.foot_pos[swing] - terms.base_pos
            rel = np.asarray(ref.swing.vel, float) - twist[:3] - cross(twist[3:], lever)
            qd_des[self.ik.v_cols[swing]] = np.linalg.solve(J_swing[swing], rel)
            worst = max(worst, err)
        for leg in FEET:  # a leg with no task keeps its last target
            if leg not in ref.stance and leg != swing and self._q_des is not None:
                q_des[self.ik.q_cols[leg]] = self._q_des[self.ik.q_cols[leg]]
        if worst > 1e-3:
            self.ik_misses += 1
        self._q_des = q_des
        J_c = np.vstack([terms.J_foot[leg] for leg in ref.stance])
        tau_ff, F_ff = compute_weight_feedforward(ref.gravity_scale * terms.g, J_c)
        K, D = self.gains(ref.stance, swing)
        tau = K @ (q_des[7:] - q[7:]) + D @ (qd_des[6:] - v[6:]) + tau_ff
        limit = self.robot.effort_limit
        tau = np.clip(tau, -limit, limit)
        view(values, "tau_joints")[:] = tau
        view(values, "tau")[:6] = 0.0
        view(values, "tau")[6:] = tau
        view(values, "q_des")[:] = q_des[7:]
        view(values, "qd_des")[:] = qd_des[6:]
        view(values, "tau_ff")[:] = tau_ff
        forces = view(values, "ff_force")
        for i, leg in enumerate(ref.stance):
            forces[FEET.index(leg)] = F_ff[3 * i : 3 * i + 3]
        values[layout.slices["ik_error"]] = worst
        values[layout.slices["tick_us"]] = (time.perf_counter() - t0) * 1e6
        return ControlOutput(view(values, "tau_joints"), values, layout)
