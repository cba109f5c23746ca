"""A new stance foot that slides off where it landed, and when it steps again.

The footholds are blind: a foot sphere that lands within a radius of a block's edge slides
off it (docs/WALKING.md, "What limits it"). While the new foot takes its load, the walk
watches how far its material point has slid since its touch-down (the controller's own
contact kinematics, `FeetKinematics.slip_velocity`: a foot that rolls as its leg turns
over it does not slide). Past RESTEP_SLIP it slid off and swings again
(`CrawlPlanner.restep`), on from where it slid to in the direction it slid (away from the
edge, to the ground below):

- at once if it slides faster than the touch-down threshold (it holds nothing; left on
  the ground, the stance constraint on a foot that falls away makes the controller's
  forces diverge), wherever the centre of mass stands;
- else only while the centre of mass stands the support margin inside the triangle of
  the other three feet (a swing with it near an edge of its triangle tips the robot over
  that edge).

A foot already placed again is not placed a third time: it stays where it lands (a third
step from a block's corner cascades onto the next edge). An earlier re-step, once the
strike's skid has settled, was tried and taken out on out-of-sample seeds (docs/WALKING.md,
session 9).

- `RestepWatch.land(leg, point, step)`: a touch-down; `.track(dt, slip)`: a load tick.
- `.due(feet, com)`: whether the newest foot steps again now.
- `.step_again(t)`: that it does: its `Restep` (leg, step, direction).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from pidexp.gait.metrics import SLIP_EVENT
from pidexp.gait.support import margin_of, support_polygon
from pidexp.model.robot import FEET

# [m] a new stance foot that has slid this far since its touch-down slid off: step again (the
# slip claim's SLIP_EVENT, pidexp.gait.metrics: a landing's own slide on a block's top, up
# to about 9 mm at touch-down on Fig. 9's terrains, is not a slide off its edge)
RESTEP_SLIP = SLIP_EVENT


class Restep(NamedTuple):
    """A foot stepping again: its leg, the gait step it belongs to and the unit horizontal
    direction (2,) it slid, the way its new foothold lies from where it is."""

    leg: str
    step: int
    direction: np.ndarray


class RestepWatch:
    """The newest stance foot's slide [m] since its touch-down and the rule that lifts it
    again. `threshold` [m/s]: a foot sliding faster slides off (`walk.touchdown_threshold`,
    the speed at which a swing foot counts as stopped by the ground); `margin` [m]: how far
    inside the other three feet's triangle the centre of mass must stand for a slower one
    (`walk.support_margin`)."""

    def __init__(self, threshold: float, margin: float) -> None:
        self.threshold = threshold
        self.margin = margin
        self.newest: tuple[str, np.ndarray, int] | None = None  # (leg, touch-down point, step)
        self.slide = np.zeros(3)  # [m] how far the newest foot has slid since its touch-down
        self.speed = 0.0  # [m/s] how fast it slides this tick
        self.again = False  # the current swing places a foot again
        self.resteps: list[tuple[str, float]] = []  # (leg, t) of every foot stepping again

    def land(self, leg: str, point: np.ndarray, step: int) -> None:
        """`leg` touched down at `point` (3,) [m] in gait step `step`: it is the newest
        stance foot, unless this swing placed it again (then it stays where it lands)."""
        self.newest = None if self.again else (leg, np.array(point, dtype=float), step)
        self.slide, self.speed = np.zeros(3), 0.0
        self.again = False

    def track(self, dt: float, slip: np.ndarray) -> None:
        """Integrate the newest foot's sliding velocity `slip` (3,) [m/s] over dt [s] (its
        material point's, so a foot that rolls does not count)."""
        self.slide = self.slide + dt * slip
        self.speed = float(np.linalg.norm(slip))

    def slid(self) -> bool:
        """Whether the newest stance foot has slid off: RESTEP_SLIP since its touch-down."""
        return self.newest is not None and float(np.linalg.norm(self.slide)) > RESTEP_SLIP

    def sliding_off(self) -> bool:
        """Whether the newest stance foot slides faster than `threshold`: it holds nothing
        (it is dropping off a block's edge) and is lifted at once."""
        return self.speed > self.threshold

    def held_by_the_others(self, feet: dict[str, np.ndarray], com: np.ndarray) -> bool:
        """Whether the centre of mass `com` (3,) [m] stands inside the triangle of the three
        `feet` (contact points [m]) other than the newest one, `margin` in: only then can
        that foot swing again at once (the load's torso segment is on its way into the next
        step's triangle, and a swing with the centre of mass near an edge of its triangle
        tips the robot over it and unloads the opposite foot)."""
        leg = self.newest[0]
        triangle = support_polygon([feet[other] for other in FEET if other != leg])
        return margin_of(triangle, com) >= self.margin

    def due(self, feet: dict[str, np.ndarray], com: Callable[[], np.ndarray]) -> bool:
        """Whether the newest foot steps again now (in its load): it slid off, and it slides
        fast or the other three hold the torso. `com()` gives the centre of mass [m], asked
        only when the rule needs it."""
        return self.slid() and (self.sliding_off() or self.held_by_the_others(feet, com()))

    def step_again(self, t: float) -> Restep:
        """The newest foot steps again at t [s]: its `Restep`; the next touch-down is that
        of a foot placed again."""
        leg, _, step = self.newest
        self.newest = None
        slide = self.slide[:2]
        self.resteps.append((leg, t))
        self.again = True
        return Restep(leg, step, slide / max(float(np.linalg.norm(slide)), 1e-9))
