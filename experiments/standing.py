"""Standing scenarios (Figs. 4-8, 10, 11a): four feet down, or three with a raised foot.

The robot starts in the SRDF standing pose, rotated with the terrain (on a
slope it stands parallel to the ground) and placed so that its feet just touch
it. The torso holds its initial pose (plus `stance.torso_offset`); with a swing
leg, the torso first shifts over the support triangle of the other three feet,
then the foot lifts to `stance.swing_lift` above its stance position along a
minimum-jerk path.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from pidexp.control.controller import References
from pidexp.control.tasks import TaskReference
from pidexp.scenarios import register_scenario
from pidexp.model.robot import FEET, STANDING_JOINTS, PinocchioRobot
from pidexp.sim.terrain import Terrain

ZERO3 = np.zeros(3)
ZERO6 = np.zeros(6)
PENETRATION = 0.0005  # [m] initial foot penetration: contact from the first step


def min_jerk(s: float) -> tuple[float, float, float]:
    """Minimum-jerk blend on s in [0, 1]: value, d/ds, d2/ds2."""
    s = min(max(s, 0.0), 1.0)
    return (
        10 * s**3 - 15 * s**4 + 6 * s**5,
        30 * s**2 - 60 * s**3 + 30 * s**4,
        60 * s - 180 * s**2 + 120 * s**3,
    )


def standing_configuration(robot: PinocchioRobot, terrain: Terrain) -> np.ndarray:
    """q of the SRDF standing pose with the feet on the terrain at the origin."""
    model, data = robot.model, robot.model.createData()
    q = pin.neutral(model)
    for name, angle in STANDING_JOINTS.items():
        q[model.joints[model.getJointId(name)].idx_q] = angle
    R = terrain.orientation()
    q[3:7] = pin.Quaternion(R).coeffs()
    pin.framesForwardKinematics(model, data, q)
    n = terrain.normal(0.0, 0.0)
    lowest = min(
        float(n @ data.oMf[robot.foot_frames[leg]].translation) - robot.foot_radius
        for leg in FEET
    )
    q[:3] = (-lowest - PENETRATION) * n
    q[2] += terrain.height(0.0, 0.0)
    return q


@register_scenario("stand")
class StandScenario:
    """References for the standing experiments."""

    def __init__(self, cfg, robot: PinocchioRobot, terrain: Terrain):
        self.cfg = cfg
        self.robot = robot
        self.terrain = terrain
        self.q0 = standing_configuration(robot, terrain)
        data = robot.model.createData()
        pin.framesForwardKinematics(robot.model, data, self.q0)
        self.normals = {}
        self.foot0 = {}
        for leg in FEET:
            centre = data.oMf[robot.foot_frames[leg]].translation
            n = terrain.normal(centre[0], centre[1])
            self.normals[leg] = n
            self.foot0[leg] = centre - robot.foot_radius * n
        self.base0 = self.q0[:3].copy() + np.asarray(cfg.stance.torso_offset, dtype=float)
        self.R0 = data.oMf[robot.base_frame].rotation.copy()
        stance = cfg.stance
        self.swing_leg = stance.swing_leg
        self._data = robot.model.createData()
        self._liftoff: np.ndarray | None = None
        self.shift = np.zeros(3)
        if self.swing_leg is not None:
            support = [self.foot0[leg] for leg in FEET if leg != self.swing_leg]
            centroid = np.mean(support, axis=0)
            all_feet = np.mean(list(self.foot0.values()), axis=0)
            self.shift = getattr(stance, "torso_shift", 1.0) * (centroid - all_feet)
            self.shift -= (self.shift @ self.normals[FEET[0]]) * self.normals[FEET[0]]

    def initial_state(self) -> tuple[np.ndarray, np.ndarray]:
        return self.q0.copy(), np.zeros(self.robot.model.nv)

    def _foot_point(self, q: np.ndarray, leg: str) -> np.ndarray:
        """Contact point [m] of `leg` at configuration q (sphere bottom along the normal)."""
        data = self._data
        pin.framesForwardKinematics(self.robot.model, data, q)
        centre = data.oMf[self.robot.foot_frames[leg]].translation
        return centre - self.robot.foot_radius * self.normals[leg]

    def references(
        self, t: float, q: np.ndarray | None = None, v: np.ndarray | None = None
    ) -> References:
        """References at time t [s]; q (pinocchio) fixes the swing foot's lift-off point
        (v, the velocity, is not needed while standing)."""
        stance_cfg = self.cfg.stance
        torso = TaskReference(pos=(self.base0.copy(), self.R0), vel=ZERO6, acc=ZERO6)
        swing_leg, swing = None, None
        stance = FEET
        if self.swing_leg is not None:
            shift_time = stance_cfg.swing_start
            s, ds, dds = min_jerk(t / shift_time) if shift_time > 0 else (1.0, 0.0, 0.0)
            T = max(shift_time, 1e-9)
            torso = TaskReference(
                pos=(self.base0 + s * self.shift, self.R0),
                vel=np.concatenate([ds / T * self.shift, ZERO3]),
                acc=np.concatenate([dds / T**2 * self.shift, ZERO3]),
            )
            if t >= stance_cfg.swing_start:
                swing_leg = self.swing_leg
                stance = tuple(leg for leg in FEET if leg != swing_leg)
                Ts = stance_cfg.swing_time
                s, ds, dds = min_jerk((t - stance_cfg.swing_start) / Ts)
                lift = np.asarray(stance_cfg.swing_lift, dtype=float)
                if self._liftoff is None:
                    # The foot sphere rolls while the torso shifts: lift off from where it is.
                    self._liftoff = (
                        self._foot_point(q, swing_leg) if q is not None else self.foot0[swing_leg]
                    )
                swing = TaskReference(
                    pos=self._liftoff + s * lift, vel=ds / Ts * lift, acc=dds / Ts**2 * lift
                )
        return References(
            stance=stance,
            torso=torso,
            swing_leg=swing_leg,
            swing=swing,
            normals=self.normals,
            gravity_scale=self.cfg.controller.gravity_comp.scale(t),
        )
