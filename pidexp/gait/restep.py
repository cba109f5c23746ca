"""A new stance foot that slides off where it landed, and when it steps again.

The footholds are blind: a foot sphere that lands within a radius of a block's edge slides
off it (docs/WALKING.md, "What limits it"). While the new foot takes its load, the walk
watches how far its material point has slid since its touch-down (the controller's own
contact kinematics, `FeetKinematics.slip_velocity`: a foot that rolls as its leg turns
over it does not slide). Past RESTEP_SLIP the foot slid off; past SETTLED_SLIP too once
the strike's skid has settled (SKID_WINDOW after the touch-down) if it still slides faster
than STILL_SLIDING. Either way it swings again (`CrawlPlanner.restep`):

- at once if it slid RESTEP_SLIP and slides faster than the touch-down threshold (it holds
  nothing; left on the ground, the stance constraint on a foot that falls away makes the
  controller's forces diverge), wherever the centre of mass stands;
- else, and always for an early one (SETTLED_SLIP: it still holds some load), only while the centre of mass stands the support margin inside the triangle of
  the other three feet (a swing with it near an edge of its triangle tips the robot over
  that edge).

A foot sliding faster than the touch-down threshold when it lifts is dropping off the edge
and steps on from where it slid to in the direction it slid, to the ground below; a slower
one still stands on what it struck and steps back, against its slide.

A foot already placed again is not placed a third time: it stays where it lands (a third
step from a block's corner cascades onto the next edge).

- `RestepWatch.land(leg, point, step, t)`: a touch-down; `.track(dt, slip)`: a load tick.
- `.due(t, feet, com)`: whether the newest foot steps again now.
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
# A front foot that strikes fast skids up to about 1 cm in the 25-50 ms before its load
# settles, on the floor as on an edge (docs/WALKING.md); one still sliding after that slides
# off an edge, and is lifted before its slide reaches the claim's 1 cm
SKID_WINDOW = 0.0375  # [s] after its touch-down, a foot's skid has settled
SETTLED_SLIP = 0.007  # [m] a foot that has slid this far and still slides after the skid...
STILL_SLIDING = 0.04  # [m/s] ...faster than this slid off


class Restep(NamedTuple):
    """A foot stepping again: its leg, the gait step it belongs to and the unit horizontal
    direction (2,) of its new foothold from where it is (the way it slid, or back)."""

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
        self.landed_at = 0.0  # [s] its touch-down's time
        self.again = False  # the current swing places a foot again
        self.resteps: list[tuple[str, float]] = []  # (leg, t) of every foot stepping again

    def land(self, leg: str, point: np.ndarray, step: int, t: float) -> None:
        """`leg` touched down at `point` (3,) [m] in gait step `step` at t [s]: it is the
        newest stance foot, unless this swing placed it again (then it stays where it lands)."""
        self.newest = None if self.again else (leg, np.array(point, dtype=float), step)
        self.slide, self.speed, self.landed_at = np.zeros(3), 0.0, t
        self.again = False

    def track(self, dt: float, slip: np.ndarray) -> None:
        """Integrate the newest foot's sliding velocity `slip` (3,) [m/s] over dt [s] (its
        material point's, so a foot that rolls does not count)."""
        self.slide = self.slide + dt * slip
        self.speed = float(np.linalg.norm(slip))

    def slid(self, t: float) -> bool:
        """Whether the newest stance foot has slid off by t [s]: RESTEP_SLIP since its
        touch-down, or early (`slid_early`)."""
        if self.newest is None:
            return False
        return float(np.linalg.norm(self.slide)) > RESTEP_SLIP or self.slid_early(t)

    def slid_early(self, t: float) -> bool:
        """Whether the newest stance foot has slid SETTLED_SLIP but not RESTEP_SLIP and
        still slides faster than STILL_SLIDING once its skid has settled (SKID_WINDOW after
        the touch-down)."""
        if self.newest is None:
            return False
        slide = float(np.linalg.norm(self.slide))
        settled = t - self.landed_at >= SKID_WINDOW - 1e-9
        return (settled and SETTLED_SLIP < slide <= RESTEP_SLIP
                and self.speed > STILL_SLIDING)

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

    def due(self, t: float, feet: dict[str, np.ndarray], com: Callable[[], np.ndarray]
            ) -> bool:
        """Whether the newest foot steps again at t [s] (in its load): it slid off, and it
        slides fast or the other three hold the torso; an early one (`slid_early`) only once
        the other three hold the torso, however fast it slides (at 7 mm it still holds some
        load). `com()` gives the centre of mass [m], asked only when the rule needs it."""
        if not self.slid(t):
            return False
        fast = self.sliding_off() and not self.slid_early(t)
        return fast or self.held_by_the_others(feet, com())

    def step_again(self, t: float) -> Restep:
        """The newest foot steps again at t [s]: its `Restep`; the next touch-down is that
        of a foot placed again."""
        leg, _, step = self.newest
        self.newest = None
        slide = self.slide[:2]
        direction = slide / max(float(np.linalg.norm(slide)), 1e-9)
        if not self.sliding_off():  # slow: it still stands on what it struck: back
            direction = -direction
        self.resteps.append((leg, t))
        self.again = True
        return Restep(leg, step, direction)
