"""The static walk (Figs. 9 and 11(b), the turning and lateral walks): a crawl, one swing
leg at a time, at a commanded body velocity (docs/WALKING.md).

Each step (pidexp.gait.schedule, times from pidexp.gait.timing's law): four feet down,
the torso moves into the support triangle of the three feet that stay down (shift);
the step's leg swings to its foothold (pidexp.gait.footholds) along
pidexp.gait.swing's trajectory under the swing-foot impedance (primary task) while
the torso goes on inside that triangle (secondary task); the leg becomes a stance
foot at the tick its touch-down is detected from its velocity error
(pidexp.gait.touchdown); four feet then carry the robot while the new foot takes its
load, and the torso is already on its way to the next triangle. A new foot that slides
off where it landed steps again (pidexp.gait.restep).

The torso's reference is a chain of segments (pidexp.gait.torso), each planned at the
start of a swing (to its end) or at a touch-down (to the end of the next shift) by
pidexp.gait.crawl: from the reference's own state to the planner's target for that
time, so it stays smooth when a touch-down comes early or late. The robot starts in
the standing pose of `experiments.standing`; during the `walk.start` seconds of
standing its centre of mass moves over the middle of its feet (on the slope, 0.13 m
uphill of where the standing pose puts it).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from experiments.standing import standing_configuration
from pidexp.control.controller import References
from pidexp.control.tasks import TaskReference
from pidexp.gait.crawl import CrawlPlanner
from pidexp.gait.feet import FeetKinematics, FeetState
from pidexp.gait.metrics import walking_metrics
from pidexp.gait.posture import fit_plane, lowest_plane, tilt, yaw_of
from pidexp.gait.restep import RestepWatch
from pidexp.gait.schedule import GaitPhase, GaitSchedule
from pidexp.gait.strikes import block_strike_metrics
from pidexp.gait.swing import DOWN, SwingTrajectory
from pidexp.gait.timing import transfer_time
from pidexp.gait.torso import TorsoSegment, TorsoState, search_drop
from pidexp.gait.touchdown import Touchdown, TouchdownDetector, velocity_departure
from pidexp.gait.wedge import WedgeWatch
from pidexp.gait.workspace import LegState
from pidexp.log.columns import ScenarioColumns
from pidexp.model.robot import FEET, PinocchioRobot
from pidexp.scenarios import register_scenario
from pidexp.sim.terrain import Terrain


SEARCH_DROP_SHARE = 0.2  # the torso drops behind a searching foot by at most this share
_STANCE_WITHOUT = {swing: tuple(leg for leg in FEET if leg != swing) for swing in FEET}
_TEXT_KEYS = ("gait_phase", *(f"touchdown_{leg}" for leg in FEET), "restep")
_TICK_KEYS = ("gait_phase", "gait_step", "swing_verr", "torso_des_yaw",
              *(f"touchdown_{leg}" for leg in FEET), "foothold_x", "foothold_y", "foothold_z",
              "foothold_pulled", "restep")  # `columns`' keys, in the log's order
_PHASE_KEYS = ("gait_step", "foothold_x", "foothold_y", "foothold_z", "foothold_pulled")
_LEG_KEYS = tuple((leg, f"knee_{leg}", f"reach_{leg}") for leg in FEET)


@register_scenario("walk")
class WalkScenario:
    """References for `scenario: walk`; `references(t, q, v)` advances the gait."""

    metrics = (walking_metrics, block_strike_metrics)  # added to metrics.json (pidexp.scenarios)

    def __init__(self, cfg, robot: PinocchioRobot, terrain: Terrain):
        self.cfg = cfg
        self.walk = walk = cfg.walk
        self.robot = robot
        self.terrain = terrain
        self.q0 = standing_configuration(robot, terrain)
        self._kinematics = FeetKinematics(robot)  # the feet's positions and velocities
        normal = terrain.normal(0.0, 0.0)
        self.normals = {leg: normal.copy() for leg in FEET}
        zero_v = np.zeros(robot.model.nv)
        flat_q = standing_configuration(robot, Terrain())
        flat_feet, _ = self._feet(flat_q, zero_v, normals={leg: np.array([0, 0, 1.0])
                                                            for leg in FEET})
        feet0, _ = self._feet(self.q0, zero_v)
        plane0 = fit_plane(list(feet0.values()))
        height = walk.height
        if height is None:  # the standing pose's on flat ground
            height = float(flat_q[2] - np.mean([p[2] for p in flat_feet.values()]))
        data = robot.model.createData()
        self.planner = CrawlPlanner(walk, robot, flat_feet, pin.centerOfMass(
            robot.model, data, flat_q), height)
        timing = self.planner.timing
        self.schedule = GaitSchedule.from_timing(walk.sequence, walk.start, timing)
        self.detector = TouchdownDetector(
            walk.touchdown_threshold, walk.touchdown_tolerance, walk.search_depth
        )
        self.legs = LegState(self.planner.legs)
        pin.framesForwardKinematics(robot.model, data, self.q0)
        R0 = data.oMf[robot.base_frame].rotation.copy()
        com_offset = self.planner.com_offset(self.q0)
        support0 = np.mean(list(feet0.values()), axis=0)
        self.planner.start_path(walk.start, support0[:2], yaw_of(R0))
        self.plane = plane0
        state0 = TorsoState(self.q0[:3].copy(), np.zeros(3), np.zeros(3), yaw_of(R0), 0.0, 0.0,
                            tilt(R0[:, 2]))
        target = self.planner.torso_target(walk.start, [list(feet0.values())], feet0, plane0,
                                           com_offset, moving=False)
        self.segment = TorsoSegment.plan(0.0, max(walk.start, 1e-3), state0, target.pos,
                                         target.vel, target.yaw, target.yaw_rate, target.tilt)
        self.phase: GaitPhase = self.schedule.first_phase()
        self.swing: SwingTrajectory | None = None
        self.foothold = None
        self.touchdowns: list[Touchdown] = []
        self._tick_touchdown: Touchdown | None = None
        self._swing_ref: tuple = (None, None, None)  # (trajectory, tau, its reference)
        self._verr: float | None = None
        self._q = self.q0
        self._v = np.zeros(robot.model.nv)
        self._torso_yaw = 0.0  # [rad] the torso reference's heading this tick
        self._shift: float | None = None  # [s] the coming shift's duration, set at the load
        # the newest stance foot, and whether it slid off where it landed
        self._resteps = RestepWatch(walk.touchdown_threshold, walk.support_margin)
        self._t_last: float | None = None  # [s] the previous tick's time
        self._restep: np.ndarray | None = None  # `Restep.direction` while it steps again
        self._tick_restep = ""
        self._landed: TorsoState | None = None  # the reference at a touch-down, while planning
        self._wedges = WedgeWatch()  # stance feet turning in place against a block's face
        self.tick_feet: tuple | None = None  # the feet at the last `references`' state
        self.columns = ScenarioColumns(_TICK_KEYS, _TEXT_KEYS)  # (`_show_columns`)
        self._phase_shown: GaitPhase | None = None  # the phase `columns` show
        self._event_shown = False  # they show a touch-down or a re-step

    def initial_state(self) -> tuple[np.ndarray, np.ndarray]:
        return self.q0.copy(), np.zeros(self.robot.model.nv)

    def _feet(self, q: np.ndarray, v: np.ndarray, normals: dict | None = None
              ) -> tuple[dict, dict]:
        """Contact points [m] and their velocities [m/s] (`pidexp.gait.feet`)."""
        return self._kinematics.contacts(q, v, self.normals if normals is None else normals)

    def _plan_torso(self, t: float, t_end: float, support: list, stance: dict) -> None:
        """A new torso segment from the reference at t to the planner's target at t_end (from
        the reference of the touch-down's tick, a search's drop included, at a touch-down)."""
        start = self._landed if self._landed is not None else self._torso_state(t)
        com_offset = self.planner.com_offset(self._q)
        self.planner.follow(t, self._feet_now)
        target = self.planner.torso_target(t_end, support, stance, self.plane, com_offset,
                                           anchor=(start.pos + com_offset)[:2],
                                           held=self._held(t))
        self.segment = TorsoSegment.plan(t, t_end - t, start, target.pos, target.vel,
                                         target.yaw, target.yaw_rate, target.tilt)

    def _transfer_window(self, t: float, window: float, support: list, stance: dict) -> float:
        """[s] the four-feet time (load + shift) from t: the schedule's `window`, or longer if
        the torso must stray further (sideways, or up and down with a new stance plane) from
        the nominal path's motion than the sway acceleration allows in it
        (`pidexp.gait.timing.transfer_time`)."""
        start = self._torso_state(t)
        com_offset = self.planner.com_offset(self._q)
        path = self.planner.path
        target = self.planner.torso_target(t + window, support, stance, self.plane, com_offset,
                                           anchor=(start.pos + com_offset)[:2],
                                           held=self._held(t))
        drift = path.pose(t + window)[0] - path.pose(t)[0]
        drift = np.append(drift, self.plane.slope @ drift)  # along the plane
        stray = np.linalg.norm(target.pos - start.pos - drift)
        return max(window, transfer_time(stray, self.walk.sway_acceleration))

    def _enter(self, phase: GaitPhase, previous: GaitPhase, feet: dict, t: float) -> None:
        """Start `phase` at t [s]."""
        s = self.schedule
        self.phase = phase
        self._feet_now = feet
        if phase.kind == "swing":
            stance = {leg: feet[leg] for leg in FEET if leg != phase.leg}
            if self._restep is None:
                self.foothold, duration = self.planner.foothold(
                    phase.leg, t, feet, self.planner.com_offset(self._q))
            else:
                self.foothold, duration = self.planner.restep(
                    phase.leg, t, feet, self._restep, self.planner.com_offset(self._q))
                self._restep = None
            self.phase = phase = phase._replace(duration=duration)
            self.swing = SwingTrajectory(
                start=feet[phase.leg].copy(), foothold=self.foothold.point,
                apex_height=self.walk.apex_height, duration=phase.duration,
                touchdown_speed=self.walk.touchdown_speed,
            )
            support = [list(stance.values())]
            nxt = s.leg(phase.step + 1)
            if not s.transfer(phase.step + 1):  # prepare the next (same-side) step's support
                after = dict(feet, **{phase.leg: self.foothold.point})
                support.append([after[leg] for leg in FEET if leg != nxt])
            # the swing leg must reach its foothold from the torso at touch-down too
            reach = dict(stance, **{phase.leg: self.foothold.point})
            self._plan_torso(t, t + phase.duration, support, reach)
            return
        self.swing, self.foothold = None, None
        if phase.kind == "load":
            self.plane = lowest_plane(list(feet.values()))
            step = phase.step + 1
            support = [[feet[leg] for leg in FEET if leg != s.leg(step)]]
            window = self._transfer_window(t, s.load_time + s.shift_time(step), support, feet)
            self._shift = window - s.load_time
            self._plan_torso(t, t + window, support, dict(feet))
        elif previous.kind == "stand":
            self.plane = lowest_plane(list(feet.values()))
            support = [[feet[leg] for leg in FEET if leg != phase.leg]]
            self._plan_torso(t, phase.t_end, support, dict(feet))

    def _advance(self, t: float, now: FeetState) -> None:
        """Move the gait on to the phase of time t [s] (at most one phase change per tick),
        the feet as `now` has them."""
        self._tick_touchdown, self._verr, self._tick_restep = None, None, ""
        phase = self.phase
        dt = 0.0 if self._t_last is None else t - self._t_last
        self._t_last = t
        if phase.kind != "stand":  # the feet's sliding velocities (the material points')
            newest = self._resteps.newest
            if phase.kind == "load" and newest is not None:
                self._resteps.track(dt, now.slip[FEET.index(newest[0])])
            self._wedges.update(dt, now.slip, now.vel,
                                phase.leg if phase.kind == "swing" else None,
                                phase.leg if phase.kind == "load" else None)
        if phase.kind == "swing":
            tau = t - phase.t_start
            ref = self.swing.reference(tau)
            self._swing_ref = (self.swing, tau, ref)
            leg = phase.leg
            k = FEET.index(leg)
            error, self._verr = velocity_departure(now.vel[k], ref.vel)
            touchdown = self.detector.judge(
                leg, t, self._descending(tau, ref), now.pos[k], error, self._verr,
                float(ref.pos[2]), float(self.swing.foothold[2]), tau >= phase.duration,
            )
            if touchdown is not None:
                feet = dict(zip(FEET, now.pos))
                self.touchdowns.append(touchdown)
                self._tick_touchdown = touchdown
                self._resteps.land(leg, feet[leg], phase.step)
                # the next segment starts from the reference as it is, a search's drop in it
                self._landed = self._torso_state(t)
                self._enter(self.schedule.next_phase(phase, t), phase, feet, t)
                self._landed = None
        elif phase.kind == "load" and self._resteps.due(feet := dict(zip(FEET, now.pos)),
                                                        self._com):
            self._step_again(t, feet)
        elif t >= phase.t_end - 1e-9:
            self._enter(self.schedule.next_phase(phase, t, self._shift), phase,
                        dict(zip(FEET, now.pos)), t)

    def _held(self, t: float):
        """The direction the torso should not move in at t (over a foot wedged against a
        block's face: `pidexp.gait.wedge`), or None. Only a foot on the side of the coming
        swing counts (it lifts before the torso crosses to the other side), and never in a
        shift that crosses (held there, the torso reaches the coming hind swing at the
        back edge of its triangle)."""
        phase = self.phase
        coming = self.schedule.leg(phase.step + 1) if phase.kind == "load" else phase.leg
        if coming is None or (phase.kind == "load" and self.schedule.transfer(phase.step + 1)):
            return None
        side = [leg for leg in FEET if leg[0] == coming[0] and not (
            phase.kind == "swing" and leg == coming)]  # a swing leg stands no longer
        return self._wedges.wedged(self.planner.path.velocity(t)[0], side)

    def _descending(self, tau: float, ref) -> bool:
        """Whether a touch-down may be detected: the swing is in its down blend and its
        target comes down at half the touch-down speed or more (at the apex nothing is
        expected underfoot; a push there is not a touch-down), or it is searching."""
        if tau >= self.phase.duration:
            return True
        return (tau >= DOWN[0] * self.phase.duration
                and float(ref.vel[2]) <= -0.5 * self.walk.touchdown_speed)

    def _com(self) -> np.ndarray:
        """[m] the centre of mass of this tick's state."""
        return self._q[:3] + self.planner.com_offset(self._q)

    def _step_again(self, t: float, feet: dict) -> None:
        """The newest foot slid off where it landed (a block's edge) while the new foot takes
        its load (`pidexp.gait.restep`): it swings again at once, along its `Restep`'s
        direction from where it is (on the way it slid when it slides fast, back when slowly:
        away from the edge either way)."""
        leg, step, self._restep = self._resteps.step_again(t)
        self._tick_restep = leg
        self._enter(GaitPhase("swing", step, leg, t, self.schedule.swing_time), self.phase,
                    feet, t)

    def _search_drop(self, t: float) -> tuple[float, float, float]:
        """The torso's drop behind a swing foot searching below its plan (`search_drop`)."""
        phase = self.phase
        if phase.kind != "swing" or t <= phase.t_start + phase.duration:
            return 0.0, 0.0, 0.0
        return search_drop(t - phase.t_start - phase.duration, self.walk.touchdown_speed,
                           SEARCH_DROP_SHARE * self.planner.height)

    def _torso_state(self, t: float) -> TorsoState:
        """The torso reference's state at t, with the drop of a search (`_search_drop`)."""
        state = self.segment.state(t)
        drop, rate, acc = self._search_drop(t)
        if not drop:
            return state
        return state._replace(pos=state.pos - [0.0, 0.0, drop],
                              vel=state.vel - [0.0, 0.0, rate], acc=state.acc - [0.0, 0.0, acc])

    def references(self, t: float, q: np.ndarray | None = None,
                   v: np.ndarray | None = None) -> References:
        """References at time t [s] from the state (q, v) (pinocchio) of this tick."""
        if q is None:
            q = self.q0
        if v is None:
            v = np.zeros(self.robot.model.nv)
        self._q, self._v = q, v
        now = self._kinematics.feet(q, v, self.normals)
        self.tick_feet = (q, v, self.normals, now.pos, now.material)  # (pidexp.scenarios)
        self._advance(t, now)
        phase = self.phase
        torso_state, torso = self.segment.sample(t)
        drop, rate, acc = self._search_drop(t)
        if drop:
            p, R = torso.pos
            torso = TaskReference(pos=(p - [0.0, 0.0, drop], R),
                                  vel=torso.vel - [0, 0, rate, 0, 0, 0],
                                  acc=torso.acc - [0, 0, acc, 0, 0, 0])
        self._torso_yaw = torso_state.yaw
        self._show_columns()
        swing_leg, swing, stance = None, None, FEET
        if phase.kind == "swing":
            swing_leg = phase.leg
            swing = self._swing_reference(t - phase.t_start)
            stance = _STANCE_WITHOUT[swing_leg]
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

    def _show_columns(self) -> None:
        """This tick's gait columns in `columns` (the CSV's and /tick's): the phase's kind,
        step and swing foothold when a phase begins (`_enter`), the swing's velocity error
        and the torso's heading every tick, a touch-down's and a re-step's on their tick
        (blank again on the next)."""
        c, phase, td = self.columns, self.phase, self._tick_touchdown
        event = td is not None or bool(self._tick_restep)
        c.set_number("swing_verr", self._verr)
        c.set_number("torso_des_yaw", self._torso_yaw)
        if phase is not self._phase_shown:
            self._phase_shown = phase
            planned = self.swing.foothold if self.swing is not None else (None, None, None)
            pulled = int(self.foothold.pulled) if self.foothold is not None else None
            for key, x in zip(_PHASE_KEYS, (phase.step, *planned, pulled)):
                c.set_number(key, x)
        elif not (event or self._event_shown):  # the texts as they were
            return
        touched = td.leg if td is not None else None
        c.text = (phase.kind, *(td.kind if leg == touched else "" for leg in FEET),
                  self._tick_restep)
        self._event_shown = event

    def run_metrics(self) -> dict[str, float]:
        """What the gait planned of the commanded body velocity (metrics.json): the crawl's
        stride is capped at `walk.stride` and its cycle by the timing law, so a faster
        command is scaled down (`CrawlPlanner.speed_share`), never silently."""
        planned = self.planner.command
        return {"walk_speed_share": float(self.planner.speed_share),
                "walk_speed_planned": float(np.linalg.norm(planned.velocity)),
                "walk_yaw_rate_planned": float(planned.yaw_rate)}

    def plan_notes(self) -> tuple[str, ...]:
        """What the reader should know before the run (`pidexp run` prints it): that the
        gait plans less than the command (`run_metrics`' walk_speed_share < 1)."""
        share, timing = self.planner.speed_share, self.planner.timing
        if share >= 1.0:
            return ()
        asked, planned = self.planner.commanded, self.planner.command
        turn = (f", {planned.yaw_rate:.3g} rad/s of walk.yaw_rate = {asked.yaw_rate:g} rad/s"
                if asked.yaw_rate else "")
        return (f"the gait plans {share:.0%} of the command (walk_speed_share {share:.3g}): "
                f"{np.linalg.norm(planned.velocity):.3g} m/s of walk.velocity = "
                f"{list(map(float, asked.velocity))} m/s{turn}; a foot steps at most "
                f"walk.stride = {self.walk.stride:g} m per {timing.cycle:.3g}-s cycle",)

    BLOCK_COLUMNS = tuple(key for _, knee, reach in _LEG_KEYS for key in (knee, reach))
    """`block_columns`' keys, after `columns`' in the log."""

    def block_columns(self, q: np.ndarray) -> np.ndarray:
        """Each leg's knee bend [rad] and reach margin [m] (`BLOCK_COLUMNS`' order) at
        the states q (n, nq) (pinocchio) of a block of the run's log: (n, 8)."""
        return self.legs.bends_and_margins(q)

