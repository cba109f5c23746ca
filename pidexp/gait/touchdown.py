"""Touch-down detection without force sensing (Section IV-E).

A swing foot whose actual velocity departs from the expected one by more than a
threshold has struck something: it becomes a stance foot at the next tick. A
touch-down is a strike from below: the foot is held up (its vertical velocity
exceeds the expected one by more than half the threshold, and by more than its
horizontal velocity departs from the expected one). A foot that merely lags its path
(a fast horizontal move late in the swing) or is pushed sideways is not taken for a
foot on the ground. The kind of a touch-down compares where it happened
with the plan:

- ``early``: more than the tolerance above the planned foothold height (the foot
  met an obstacle, e.g. a block, before the end of its trajectory);
- ``planned``: within the tolerance of the planned height;
- ``late``: more than the tolerance below it (the trajectory ended in the air and
  the foot found the ground while searching downwards);
- ``none``: the search reached its depth limit without a detection (the foot is
  made a stance foot anyway, the walk goes on).

Detection is armed once the swing's target comes down (in `pidexp.gait.swing.DOWN`, at
half the touch-down speed or more; the walk decides, `experiments.walking`): while the
foot rises from lift-off it leaves a contact rather than making one, and at the apex a
push on the foot is not a touch-down.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

KINDS = ("planned", "early", "late", "none")


class Touchdown(NamedTuple):
    leg: str
    t: float  # [s] tick at which it was detected
    kind: str  # one of KINDS
    height_error: float  # [m] foot height - planned foothold height at detection
    velocity_error: float  # [m/s] |v - v_des| at detection


def velocity_error(v_actual: np.ndarray, v_desired: np.ndarray) -> float:
    """|v - v_des| [m/s] of the swing foot's contact point."""
    return velocity_departure(v_actual, v_desired)[1]


def velocity_departure(v_actual: np.ndarray, v_desired: np.ndarray
                       ) -> tuple[np.ndarray, float]:
    """e = v - v_des (3,) [m/s] of the swing foot's contact point and its size |e| [m/s]."""
    e = np.asarray(v_actual, dtype=float) - np.asarray(v_desired, dtype=float)
    return e, math.sqrt(e.dot(e))  # numpy.linalg.norm's arithmetic, without its checks


def classify(height_error: float, tolerance: float) -> str:
    """early / planned / late from the foot height minus the planned height [m]."""
    if height_error > tolerance:
        return "early"
    if height_error < -tolerance:
        return "late"
    return "planned"


@dataclass(frozen=True)
class TouchdownDetector:
    threshold: float  # [m/s] velocity error that is an impact
    tolerance: float  # [m] planned-height band
    search_depth: float  # [m] below the planned height before giving up

    def check(
        self, leg: str, t: float, armed: bool, pos: np.ndarray, v_actual: np.ndarray,
        z_desired: float, v_desired: np.ndarray, planned_z: float, searching: bool = False,
    ) -> Touchdown | None:
        """A Touchdown when this tick's swing-foot state is one, else None.

        `pos`, `v_actual`: the foot's contact point [m] and velocity [m/s]; `z_desired`,
        `v_desired`: the trajectory's height [m] and velocity [m/s]; `planned_z`: planned
        foothold height [m]; `armed`: the swing is in its descending half; `searching`: past
        the end of its trajectory.
        """
        e, err = velocity_departure(v_actual, v_desired)
        return self.judge(leg, t, armed, pos, e, err, z_desired, planned_z, searching)

    def judge(self, leg: str, t: float, armed: bool, pos: np.ndarray, e: np.ndarray,
              err: float, z_desired: float, planned_z: float, searching: bool
              ) -> Touchdown | None:
        """`check` from the velocity's departure e (3,) [m/s] and its size err [m/s]
        (`velocity_departure`), when the caller has it already (the walk logs err)."""
        height_error = float(pos[2] - planned_z)
        held_up = e[2] > self.threshold / 2 and e[2] >= float(np.hypot(e[0], e[1]))
        if armed and err > self.threshold and held_up:
            return Touchdown(leg, t, classify(height_error, self.tolerance), height_error, err)
        if searching and planned_z - z_desired > self.search_depth:
            return Touchdown(leg, t, "none", height_error, err)
        return None
