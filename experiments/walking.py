"""The static walk (Figs. 9 and 11(b)): a crawl, one swing leg at a time.

Each step (pidexp.gait.schedule): the torso shifts over the support triangle of
the three feet that stay down (its target is a weighted average of the feet's
positions, the paper's torso rule after its ref. [15]), the step's leg swings
to its foothold (pidexp.gait.footholds) along pidexp.gait.swing's trajectory
under the swing-foot impedance (primary task) while the torso holds (secondary
task), and it becomes a stance foot at the tick its touch-down is detected
from its velocity error (pidexp.gait.touchdown); four feet then carry the
robot for `walk.load_time` before the next shift.

The robot starts in the standing pose of `experiments.standing`. Its torso
keeps its initial orientation (parallel to the slope on the slope) and is held
vertically above the weighted average of the feet, at the initial distance from
the ground plane: support is about the gravity line, and on the 15° slope a
torso held along the normal would put its centre of mass 0.13 m downhill of the
support triangle's centroid. During the `walk.start` seconds of standing it
moves there from the initial pose (minimum jerk).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from experiments.standing import ZERO3, ZERO6, min_jerk, standing_configuration
from pidexp.control.controller import References
from pidexp.control.fast.terms import TermsComputer as FastTerms
from pidexp.control.tasks import TaskReference
from pidexp.gait.metrics import walking_metrics
from pidexp.gait.footholds import compute_foothold
from pidexp.gait.schedule import GaitPhase, GaitSchedule
from pidexp.gait.swing import SwingTrajectory
from pidexp.gait.touchdown import Touchdown, TouchdownDetector, velocity_error
from pidexp.model.robot import FEET, PinocchioRobot
from pidexp.scenarios import register_scenario
from pidexp.sim.terrain import Terrain



@register_scenario("walk")
class WalkScenario:
    """References for `scenario: walk`; `references(t, q, v)` advances the gait."""

    metrics = (walking_metrics,)  # added to metrics.json (pidexp.scenarios)

    def __init__(self, cfg, robot: PinocchioRobot, terrain: Terrain):
        self.cfg = cfg
        self.walk = cfg.walk
        self.robot = robot
        self.terrain = terrain
        self.q0 = standing_configuration(robot, terrain)
        self._data = robot.model.createData()
        self._kinematics = FastTerms(robot)  # the feet's positions and velocities each tick
        self._offsets_of: dict | None = None  # the normals self._offsets were made for
        normal = terrain.normal(0.0, 0.0)
        self.normals = {leg: normal.copy() for leg in FEET}
        feet0, _ = self._feet(self.q0, np.zeros(robot.model.nv))
        mean0 = np.mean(list(feet0.values()), axis=0)
        self.offsets = {leg: feet0[leg] - mean0 for leg in FEET}  # nominal, from the feet's mean
        self.base0 = self.q0[:3].copy()
        # vertically above the feet's weighted mean, at the initial normal distance
        self.height = np.array([0.0, 0.0, normal @ (self.base0 - mean0) / normal[2]])
        pin.framesForwardKinematics(robot.model, self._data, self.q0)
        self.R0 = self._data.oMf[robot.base_frame].rotation.copy()
        self.velocity = np.asarray(self.walk.velocity, dtype=float)
        self.schedule = GaitSchedule.from_config(self.walk)
        self.detector = TouchdownDetector(
            self.walk.touchdown_threshold, self.walk.touchdown_tolerance, self.walk.search_depth
        )
        self.phase: GaitPhase = self.schedule.first_phase()
        self.torso_from = self.base0.copy()
        self.torso_to = self.torso_target(feet0, None)
        self.swing: SwingTrajectory | None = None
        self.touchdowns: list[Touchdown] = []
        self._tick_touchdown: Touchdown | None = None
        self._swing_ref: tuple = (None, None, None)  # (trajectory, tau, its reference)
        self._verr: float | None = None

    def initial_state(self) -> tuple[np.ndarray, np.ndarray]:
        return self.q0.copy(), np.zeros(self.robot.model.nv)

    def _feet(self, q: np.ndarray, v: np.ndarray) -> tuple[dict, dict]:
        """Contact points [m] (the foot sphere's lowest point) and their velocities [m/s].

        The velocity is that of the lowest point as a geometric point (the sphere
        centre's), the derivative of the position the swing trajectory prescribes; the
        material point at the bottom of a rotating foot moves by omega x d more (about
        0.09 m/s in a swing here), which is not a departure from the trajectory."""
        state = self._kinematics.foot_centres(q, v)
        normals = self.normals
        if self._offsets_of is not normals:  # d = -r n per foot, made once per normals
            self._offsets = -self.robot.foot_radius * np.array([normals[leg] for leg in FEET])
            self._offsets_of = normals
        return dict(zip(FEET, state[:4] + self._offsets)), dict(zip(FEET, state[4:]))

    def torso_target(self, feet: dict[str, np.ndarray], swing_leg: str | None) -> np.ndarray:
        """Weighted average of the feet (the swing leg's weight shrunk by walk.torso_shift;
        equal weights without a swing leg), plus the torso's height."""
        a = self.walk.torso_shift if swing_leg is not None else 0.0
        w = {leg: (1 - a) / 4 + (a / 3 if leg != swing_leg else 0.0) for leg in FEET}
        return sum(w[leg] * feet[leg] for leg in FEET) + self.height

    def _enter(self, phase: GaitPhase, feet: dict[str, np.ndarray]) -> None:
        if phase.kind == "shift":
            self.torso_from = self.torso_to.copy()
            self.torso_to = self.torso_target(feet, phase.leg)
        elif phase.kind == "swing":
            foothold = compute_foothold(
                phase.leg, feet, self.offsets, self.velocity, self.schedule.cycle_time
            )
            self.swing = SwingTrajectory(
                start=feet[phase.leg].copy(), foothold=foothold,
                apex_height=self.walk.apex_height, duration=phase.duration,
                touchdown_speed=self.walk.touchdown_speed,
            )
        else:
            self.swing = None
        self.phase = phase

    def _advance(self, t: float, feet: dict, vel: dict) -> None:
        """Move the gait on to the phase of time t [s] (at most one phase change per tick)."""
        self._tick_touchdown, self._verr = None, None
        phase = self.phase
        if phase.kind == "swing":
            tau = t - phase.t_start
            ref = self.swing.reference(tau)
            self._swing_ref = (self.swing, tau, ref)
            leg = phase.leg
            self._verr = velocity_error(vel[leg], ref.vel)
            touchdown = self.detector.check(
                leg, t, armed=tau >= phase.duration / 2, pos=feet[leg], v_actual=vel[leg],
                z_desired=float(ref.pos[2]), v_desired=ref.vel,
                planned_z=float(self.swing.foothold[2]), searching=tau >= phase.duration,
            )
            if touchdown is not None:
                self.touchdowns.append(touchdown)
                self._tick_touchdown = touchdown
                self._enter(self.schedule.next_phase(phase, t), feet)
        elif t >= phase.t_end - 1e-9:
            self._enter(self.schedule.next_phase(phase, t), feet)

    def references(self, t: float, q: np.ndarray | None = None,
                   v: np.ndarray | None = None) -> References:
        """References at time t [s] from the state (q, v) (pinocchio) of this tick."""
        if q is None:
            q = self.q0
        if v is None:
            v = np.zeros(self.robot.model.nv)
        feet, vel = self._feet(q, v)
        self._advance(t, feet, vel)
        phase = self.phase
        if phase.kind in ("stand", "shift"):
            T = max(phase.duration, 1e-9)
            s, ds, dds = min_jerk((t - phase.t_start) / T)
            delta = self.torso_to - self.torso_from
            torso = TaskReference(
                pos=(self.torso_from + s * delta, self.R0),
                vel=np.concatenate([ds / T * delta, ZERO3]),
                acc=np.concatenate([dds / T**2 * delta, ZERO3]),
            )
        else:
            torso = TaskReference(pos=(self.torso_to.copy(), self.R0), vel=ZERO6, acc=ZERO6)
        swing_leg, swing, stance = None, None, FEET
        if phase.kind == "swing":
            swing_leg = phase.leg
            swing = self._swing_reference(t - phase.t_start)
            stance = tuple(leg for leg in FEET if leg != swing_leg)
        return References(
            stance=stance, torso=torso, swing_leg=swing_leg, swing=swing, normals=self.normals,
            gravity_scale=self.cfg.controller.gravity_comp.scale(t),
        )

    def _swing_reference(self, tau: float):
        """The swing trajectory at tau, as `_advance` computed it this tick if it did."""
        trajectory, tau_seen, ref = self._swing_ref
        if trajectory is self.swing and tau_seen == tau:
            return ref
        return self.swing.reference(tau)

    def tick_columns(self) -> dict:
        """Gait columns of this tick's CSV row (the same keys every tick)."""
        phase = self.phase
        td = self._tick_touchdown
        row = {"gait_phase": phase.kind, "gait_step": phase.step, "swing_verr": self._verr}
        for leg in FEET:
            row[f"touchdown_{leg}"] = td.kind if td is not None and td.leg == leg else ""
        planned = self.swing.foothold if self.swing is not None else (None, None, None)
        row.update(zip(("foothold_x", "foothold_y", "foothold_z"), planned))
        return row
