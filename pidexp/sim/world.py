"""The simulated world: ANYmal on a terrain in headless MuJoCo.

Elliptic friction cones with noslip iterations (MuJoCo's pyramidal cone is an L1
cone and let standing feet creep; READING-NOTES), torques held over the physics
steps of one control tick, pushes applied as body wrenches at a point.
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np

from pidexp.robot import FEET, PinocchioRobot, mujoco_robot_spec
from pidexp.sim.terrain import Terrain
from pidexp.state import StateMap


class Push(NamedTuple):
    """One disturbance: a wrench on a body over [start, start + duration) [s]."""

    start: float
    duration: float
    force: np.ndarray  # (3,) [N], world
    torque: np.ndarray  # (3,) [Nm], world
    body: str
    offset: np.ndarray  # (3,) [m], point of action in the body frame

    def active(self, t: float) -> bool:
        return self.start <= t < self.start + self.duration


class FootContact(NamedTuple):
    """MuJoCo's contact at one foot: force on the robot (world) and its frame."""

    in_contact: bool
    force: np.ndarray  # (3,) [N], world, on the robot
    frame: np.ndarray  # (3, 3) rows t1, t2, n (n out of the ground)
    cone_usage: float  # |f_t| / (mu f_n), nan when not in contact


class World:
    """MuJoCo model and data with the name maps to the controller's model."""

    def __init__(self, robot: PinocchioRobot, terrain: Terrain, sim_cfg):
        spec = mujoco_robot_spec(friction=sim_cfg.friction)
        for leg in FEET:
            spec.body(f"{leg}_FOOT").geoms[0].name = f"{leg}_foot"
        terrain.add_to_spec(spec, friction=sim_cfg.friction)
        spec.option.timestep = sim_cfg.dt
        spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
        spec.option.noslip_iterations = sim_cfg.noslip_iterations
        spec.option.impratio = sim_cfg.impratio
        spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self.terrain = terrain
        self.friction = sim_cfg.friction
        self.map = StateMap.build(robot.model, self.model)
        self.foot_geom = {
            leg: mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, f"{leg}_foot")
            for leg in FEET
        }
        self._leg_of_geom = {g: leg for leg, g in self.foot_geom.items()}
        self.body_names = tuple(self.model.body(i).name for i in range(1, self.model.nbody))
        self._body_ids: dict[str, int] = {}
        self._pushed = False  # whether xfrc_applied holds a push from the last step

    @property
    def time(self) -> float:
        return float(self.data.time)

    def reset(self, q: np.ndarray, v: np.ndarray) -> None:
        mujoco.mj_resetData(self.model, self.data)
        self._pushed = False
        self.map.to_mujoco(q, v, self.data.qpos, self.data.qvel)
        mujoco.mj_forward(self.model, self.data)

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """The robot's state in pinocchio's convention."""
        return self.map.to_pin(self.data.qpos, self.data.qvel)

    def step(self, tau_joints: np.ndarray, n_steps: int, pushes: list[Push]) -> None:
        """Hold `tau_joints` (pinocchio joint order) for n_steps physics steps."""
        self.map.joint_torques_to_ctrl(tau_joints, self.data.ctrl)
        for _ in range(n_steps):
            self._apply_pushes(pushes)
            mujoco.mj_step(self.model, self.data)

    def applied_wrench(self, pushes: list[Push], t: float | None = None) -> np.ndarray:
        """Sum of the active pushes' forces and torques [N, Nm], world (ground truth)."""
        t = self.time if t is None else t
        total = np.zeros(6)
        for push in pushes:
            if push.active(t):
                total[:3] += push.force
                total[3:] += push.torque
        return total

    def _apply_pushes(self, pushes: list[Push]) -> None:
        data = self.data
        t = data.time
        active = [push for push in pushes if push.active(t)]
        if not active and not self._pushed:
            return
        data.xfrc_applied[:] = 0.0
        self._pushed = bool(active)
        for push in active:
            bid = self._body_id(push.body)
            point = data.xpos[bid] + data.xmat[bid].reshape(3, 3) @ push.offset
            lx, ly, lz = point - data.xipos[bid]
            fx, fy, fz = push.force
            data.xfrc_applied[bid, :3] += push.force
            data.xfrc_applied[bid, 3:] += push.torque + np.array(
                [ly * fz - lz * fy, lz * fx - lx * fz, lx * fy - ly * fx]
            )

    def _body_id(self, name: str) -> int:
        bid = self._body_ids.get(name)
        if bid is None:
            bid = self._body_ids[name] = mujoco.mj_name2id(
                self.model, mujoco.mjtObj.mjOBJ_BODY, name
            )
        return bid

    def foot_contacts(self) -> dict[str, FootContact]:
        """Measured contact force at each foot (summed over its contacts)."""
        force = {leg: np.zeros(3) for leg in FEET}
        frame: dict[str, np.ndarray] = {}
        local = np.zeros(6)
        for i in range(self.data.ncon):
            con = self.data.contact[i]
            for geom, sign in ((con.geom2, 1.0), (con.geom1, -1.0)):
                leg = self._leg_of_geom.get(int(geom))
                if leg is None:
                    continue
                mujoco.mj_contactForce(self.model, self.data, i, local)
                R = con.frame.reshape(3, 3)  # rows: normal (geom1 -> geom2), t1, t2
                force[leg] += sign * (R.T @ local[:3])
                if leg not in frame:
                    n = sign * R[0]
                    frame[leg] = np.vstack([sign * R[1], R[2], n])
        out = {}
        for leg in FEET:
            if leg in frame:
                f_local = frame[leg] @ force[leg]
                usage = (
                    float(np.hypot(f_local[0], f_local[1]) / (self.friction * f_local[2]))
                    if f_local[2] > 1e-9 else float("inf")
                )
                out[leg] = FootContact(True, force[leg], frame[leg], usage)
            else:
                out[leg] = FootContact(False, np.zeros(3), np.eye(3), float("nan"))
        return out
