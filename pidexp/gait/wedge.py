"""A stance foot wedged against a block's face, and the torso held back over it.

A foot sphere that lands on the floor just short of a block rolls towards it as its leg
turns over it, meets the block's face and then turns in place, its centre held: its
lowest material point slides back along the floor by the foot's radius times the
shank's turn (docs/WALKING.md, "What limits it"). The shank turns because the hip moves
on over the foot; short of lifting the foot (which the crawl allows only at its own step)
the remedy is to move the torso less over it.

- `WedgeWatch`: the slide of each stance foot's material point (the controller's own
  contact kinematics, no MuJoCo contact frame) while it turns in place (its lowest point,
  the sphere's centre seen from above, moves less than IN_PLACE times as fast as the
  material point slides: a rolling foot slides not at all, a sliding one moves its
  centre with its slide), from the end of its load until it lifts. A foot that has so
  slid more than WEDGE_SLIDE against the walk's motion is wedged, until its stance has
  slid more than the slip claim's SLIP_EVENT (pidexp.gait.metrics) in all: nothing is then
  left to save, and holding the torso back only costs distance.
- `held_point`: the nominal path's point less its lead over where the centre of mass
  stands, along the direction that turns the wedged foot (at most `limit` behind the
  path); the planner then moves it into the support region as any target.
"""

from __future__ import annotations

import math

import numpy as np

from pidexp.gait.metrics import SLIP_EVENT
from pidexp.model.robot import FEET

WEDGE_SLIDE = 0.003  # [m] a stance foot that has turned in place this far is wedged
IN_PLACE = 0.5  # a foot turns in place when its centre moves < this share of its slide


class WedgeWatch:
    """Each stance foot's slide [m] while turning in place since its load (`slide`), and its
    whole slide since its touch-down (`stance`): [x, y] per foot, FEET order (`update`;
    floats: four feet a tick cost less so than as numpy's small arrays)."""

    def __init__(self) -> None:
        self.slide = [[0.0, 0.0] for _ in FEET]
        self.stance = [[0.0, 0.0] for _ in FEET]

    def update(self, dt: float, slips: np.ndarray, centres: np.ndarray,
               swinging: str | None, loading: str | None) -> None:
        """Over dt [s]: `slips` (4, 3) each foot's sliding velocity [m/s], `centres` (4, 3)
        its lowest point's velocity [m/s] (a geometric point's), FEET order; the swing
        leg's slide is reset and the loading foot's (its landing's own settling) not
        counted."""
        for k, (leg, (sx, sy, _), (cx, cy, _)) in enumerate(
                zip(FEET, slips.tolist(), centres.tolist())):
            if leg == swinging:
                self.slide[k], self.stance[k] = [0.0, 0.0], [0.0, 0.0]
                continue
            x, y = self.stance[k]
            self.stance[k] = [x + dt * sx, y + dt * sy]
            centre = math.sqrt(cx * cx + cy * cy)  # |centre velocity| horizontally
            if leg != loading and centre < IN_PLACE * math.sqrt(sx * sx + sy * sy):
                x, y = self.slide[k]
                self.slide[k] = [x + dt * sx, y + dt * sy]

    def wedged(self, motion: np.ndarray, legs: tuple[str, ...] | list[str] = FEET
               ) -> np.ndarray | None:
        """(2,) the unit direction in which the torso's motion turns the most wedged foot
        of `legs` (against its slide), or None if none has turned in place more than
        WEDGE_SLIDE against `motion` (2,) [m/s], the walk's horizontal velocity."""
        worst, direction = WEDGE_SLIDE, None
        for leg in legs:
            k = FEET.index(leg)
            slide = np.array(self.slide[k])
            size = float(np.linalg.norm(slide))
            if float(np.linalg.norm(self.stance[k])) > SLIP_EVENT:
                continue
            if size > worst and float(slide @ motion) < 0.0:
                worst, direction = size, -slide / size
        return direction


def held_point(xy: np.ndarray, anchor: np.ndarray, held: np.ndarray, limit: float
               ) -> np.ndarray:
    """(2,) [m] the path's point `xy` less its lead over `anchor` (where the centre of
    mass stands) along the unit direction `held`, by at most `limit` [m]."""
    xy = np.asarray(xy, dtype=float)
    lead = float((xy - np.asarray(anchor, dtype=float)) @ held)
    return xy - min(max(lead, 0.0), limit) * held
