"""The crawl's planner: where the torso goes and where each foot lands.

It holds what a plan needs and the rules that make one:

- the commanded nominal path (`pidexp.gait.command`) and the timing law
  (`pidexp.gait.timing`);
- the torso target at the end of a phase (`torso_target`): the nominal path's point
  at that time moved into the coming support triangle, shrunk by the support margin
  (`pidexp.gait.support`; seen along gravity), the centre of mass placed vertically
  above it at the torso's height over the stance plane, the torso parallel to that
  plane and turned to the nominal heading (`pidexp.gait.posture`). If a stance leg
  could reach its foot from there only with its knee bent less than the knee margin,
  the torso is lowered (by bisection, down to MIN_HEIGHT_SHARE of its height) until
  every stance leg can;
- the foothold of a swing (`pidexp.gait.footholds.plan_foothold`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from pidexp.gait.command import BodyCommand, NominalPath, footprint
from pidexp.gait.footholds import Foothold, plan_foothold
from pidexp.gait.posture import StancePlane, torso_orientation, torso_position
from pidexp.gait.support import SupportRegion, support_polygon
from pidexp.gait.swing import SwingTrajectory
from pidexp.gait.timing import GaitTiming, start_ramp, timing_law
from pidexp.gait.wedge import held_point
from pidexp.gait.workspace import LegGeometry, foot_in_base, leg_geometries
from pidexp.model.robot import FEET, PinocchioRobot

MIN_HEIGHT_SHARE = 0.8  # the reach correction lowers the torso to no less than this share
RESTEP_DISTANCE = 0.06  # [m] a foot stepping again lands this far from where it slid to


class TorsoTarget(NamedTuple):
    pos: np.ndarray  # (3,) [m] base position
    vel: np.ndarray  # (3,) [m/s]
    yaw: float  # [rad]
    yaw_rate: float  # [rad/s]
    tilt: np.ndarray  # (3, 3) the stance plane's tilt
    support: np.ndarray  # (2,) [m] the point the centre of mass stands over
    height: float  # [m] above the plane (lowered by the reach correction if needed)


class CrawlPlanner:
    def __init__(self, walk, robot: PinocchioRobot, feet0: dict[str, np.ndarray],
                 com0: np.ndarray, height: float):
        """`feet0`: contact points [m] and `com0`: centre of mass [m] of the flat standing
        pose, from which the feet's nominal offsets come;
        `height` [m]: the torso's height above the stance plane."""
        self.walk = walk
        self.robot = robot
        self.radius = robot.foot_radius
        self.legs: dict[str, LegGeometry] = leg_geometries(robot)
        self.offsets = {leg: (feet0[leg] - com0)[:2] for leg in FEET}  # heading frame, flat
        self.commanded = BodyCommand(np.asarray(walk.velocity, dtype=float), walk.yaw_rate)
        self.margin = walk.support_margin
        self.sway = nominal_sway(self.offsets, self.margin, tuple(walk.sequence))
        speed = self.commanded.foot_speed(list(self.offsets.values()))
        self.timing: GaitTiming = timing_law(speed, self.sway, walk)
        # the command the crawl can do: its stride capped, the cycle's pace at most
        self.speed_share = min(1.0, self.timing.stride / (speed * self.timing.cycle)) if (
            speed > 0) else 1.0
        self.command = BodyCommand(self.speed_share * self.commanded.velocity,
                                   self.speed_share * self.commanded.yaw_rate)
        self.height = height
        self.knee_margin = walk.knee_margin
        self.path: NominalPath | None = None
        self._data = robot.model.createData()

    def start_path(self, t0: float, xy0, yaw0: float) -> None:
        self.path = NominalPath(self.command, t0, xy0, yaw0, self.walk.leash,
                                ramp=start_ramp(self.timing, tuple(self.walk.sequence)))

    def follow(self, t: float, feet: dict[str, np.ndarray]) -> bool:
        """Keep the nominal path within the leash of the footprint (`NominalPath.follow`)."""
        xy, yaw = footprint([feet[leg] for leg in FEET], [self.offsets[leg] for leg in FEET])
        return self.path.follow(t, xy, yaw)

    def com_offset(self, q: np.ndarray) -> np.ndarray:
        """(3,) [m] whole-body centre of mass minus base position at q, world."""
        return pin.centerOfMass(self.robot.model, self._data, q) - q[:3]

    def torso_target(self, t_end: float, support: list[list[np.ndarray]],
                     stance: dict[str, np.ndarray], plane: StancePlane,
                     com_offset: np.ndarray, moving: bool = True,
                     anchor: np.ndarray | None = None,
                     held: np.ndarray | None = None) -> TorsoTarget:
        """The torso target at t_end [s] (module docstring): `support` are sets of contact
        points [m] whose polygons must all hold the centre of mass (with the margin; the
        first alone if they cannot), `stance` the legs' contact points to keep in reach;
        `moving`: end with the nominal velocity (else at rest). `anchor`: where the centre
        of mass stands now (x, y) [m]; when no torso height down to MIN_HEIGHT_SHARE lets
        every stance leg reach its foot from the support point, the point moves back
        towards the anchor (inside the region) until one does (`_reachable_point`).
        `held`: a unit direction (2,) the torso should not move in (over a wedged foot,
        `pidexp.gait.wedge`): the path's point loses its lead over the anchor along it (by
        at most `walk.leash`) and the end velocity its component along it."""
        xy, yaw = self.path.pose(t_end)
        if held is not None and anchor is not None:
            xy = held_point(xy, anchor, held, self.walk.leash)
        polygons = [support_polygon(points) for points in support]
        region = SupportRegion(polygons[0], self.margin, *polygons[1:])
        if region.empty and len(polygons) > 1:
            region = SupportRegion(polygons[0], self.margin)
        point = region.project(xy)
        tilt = torso_orientation(plane.normal, 0.0)
        R = torso_orientation(plane.normal, yaw)
        if anchor is not None:
            point = self._reachable_point(point, region.project(anchor), plane, com_offset, R,
                                          stance)
        height = self._reachable_height(point, plane, com_offset, R, stance)
        pos = torso_position(point, plane, height, com_offset)
        vel = np.zeros(3)
        yaw_rate = 0.0
        if moving:
            vxy, yaw_rate = self.path.velocity(t_end)
            if held is not None:
                vxy = vxy - max(float(vxy @ held), 0.0) * held
            vel = np.array([vxy[0], vxy[1], plane.slope @ vxy])
        return TorsoTarget(pos, vel, yaw, yaw_rate, tilt, point, height)

    def _in_reach(self, pos, R, stance: dict[str, np.ndarray], normal) -> bool:
        for leg, contact in stance.items():
            g = self.legs[leg]
            if g.distance(foot_in_base(pos, R, contact, self.radius, normal)) > g.reach(
                    self.knee_margin):
                return False
        return True

    def _reachable_point(self, point, anchor, plane, com_offset, R, stance) -> np.ndarray:
        """The support point: `point` if every stance leg reaches its foot from the torso
        over it at MIN_HEIGHT_SHARE of its height, else the point nearest to it on the line
        to `anchor` (bisection) from which they do; `point` if not even the anchor does."""
        def ok(p) -> bool:
            return self._in_reach(torso_position(p, plane, MIN_HEIGHT_SHARE * self.height,
                                                 com_offset), R, stance, plane.normal)

        if ok(point) or not ok(anchor):
            return point
        lo, hi = 0.0, 1.0  # share of the way from the anchor to the point: lo reaches
        for _ in range(20):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if ok(anchor + mid * (point - anchor)) else (lo, mid)
        return anchor + lo * (point - anchor)

    def _reachable_height(self, point, plane, com_offset, R, stance) -> float:
        """The torso height [m]: the nominal one if every stance leg reaches its foot from
        there, else the highest (by bisection) that they do, not below MIN_HEIGHT_SHARE."""
        def ok(h: float) -> bool:
            return self._in_reach(torso_position(point, plane, h, com_offset), R, stance,
                                  plane.normal)

        hi, lo = self.height, MIN_HEIGHT_SHARE * self.height
        if ok(hi) or not ok(lo):
            return hi if ok(hi) else lo
        for _ in range(20):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if ok(mid) else (lo, mid)
        return lo

    def restep(self, leg: str, t_liftoff: float, feet: dict[str, np.ndarray],
               direction: np.ndarray, com_offset: np.ndarray) -> tuple[Foothold, float]:
        """The foothold of a foot stepping again after it slid off where it landed, and its
        swing time [s]: RESTEP_DISTANCE from where it is along the unit horizontal
        `direction` (away from the edge it slides off: `pidexp.gait.restep.Restep`), at the
        ground's height as the feet tell it, pulled back into the leg's reach as every
        foothold is (`plan_foothold`)."""
        xy = feet[leg][:2] + RESTEP_DISTANCE * np.asarray(direction, dtype=float)[:2]
        return self.foothold(leg, t_liftoff, feet, com_offset, target_xy=xy)

    def foothold(self, leg: str, t_liftoff: float, feet: dict[str, np.ndarray],
                 com_offset: np.ndarray, target_xy: np.ndarray | None = None
                 ) -> tuple[Foothold, float]:
        """The foothold of `leg` lifting off at t_liftoff [s] from `feet` (the four contact
        points) and its swing time [s]: the law's, or longer if the step the foothold asks
        for is longer or higher than the law's (`SwingTrajectory.duration_between`)."""
        support = list(feet.values())
        swing = self.timing.swing
        for _ in range(2):
            foothold = plan_foothold(self.legs[leg], self.offsets[leg], t_liftoff, swing,
                                     self.timing, self.path, support, self.height,
                                     com_offset, self.radius, self.knee_margin, target_xy)
            swing = max(self.timing.swing, SwingTrajectory.duration_between(
                feet[leg], foothold.point, self.walk.apex_height, self.walk.swing_acceleration))
        return foothold, swing


def nominal_sway(offsets: dict[str, np.ndarray], margin: float, sequence: tuple[str, ...]) -> float:
    """[m] how far the centre of mass moves between the support regions of two steps on
    opposite sides, in the nominal footprint (the feet at their offsets around the origin):
    the largest distance between the origin's projections into consecutive steps' regions."""
    points = []
    for leg in sequence:
        support = [np.append(offsets[other], 0.0) for other in offsets if other != leg]
        points.append(SupportRegion(support_polygon(support), margin).project(np.zeros(2)))
    return max(float(np.linalg.norm(points[i] - points[i - 1])) for i in range(len(points)))
