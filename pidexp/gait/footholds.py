"""Footholds from the commanded velocity and the current stance (a Raibert-style rule).

The paper takes its footholds from its ref. [21] without details. We use the
rule of Raibert's walking machines in its static form: each foot is placed at
its nominal offset from the centre of the stance, ahead by the distance the
commanded velocity covers until the middle of the foot's next stance.

The centre c is the mean over the four feet of (foot position - its nominal
offset), so it follows where the feet actually are (an early touch-down on a
block moves it, and the next footholds recentre). In a crawl with step period
t_s and cycle T = 4 t_s, the leg that lifts off is the one placed longest ago;
in the steady state its foothold lies 5/8 v T ahead of c (the four feet are
1/4 v T apart, the mean is 1.5 of those behind the newest foot, and the new
foot goes one more ahead): the same rule from standing still gives steps that
grow from 5/8 v T to v T in a cycle.

Heights: the controller knows no map; a foothold's height is that of the plane
through the three stance feet at the foothold (exact on flat ground and on the
slope; the swing's touch-down detection handles the blocks).
"""

from __future__ import annotations

import numpy as np

LEAD = 5.0 / 8.0  # steady-state lead of a crawl's new foothold over the stance centre [cycles]


def stance_centre(feet: dict[str, np.ndarray], offsets: dict[str, np.ndarray]) -> np.ndarray:
    """Mean of (foot - nominal offset) over the feet, (3,) [m]."""
    return np.mean([feet[leg] - offsets[leg] for leg in offsets], axis=0)


def plane_height(points: list[np.ndarray], xy: np.ndarray) -> float:
    """Height [m] at xy of the plane through three points (their mean height if degenerate)."""
    p0, p1, p2 = (np.asarray(p, dtype=float) for p in points[:3])
    n = np.cross(p1 - p0, p2 - p0)
    if abs(n[2]) < 1e-9:
        return float(np.mean([p[2] for p in (p0, p1, p2)]))
    return float(p0[2] - (n[0] * (xy[0] - p0[0]) + n[1] * (xy[1] - p0[1])) / n[2])


def compute_foothold(
    leg: str, feet: dict[str, np.ndarray], offsets: dict[str, np.ndarray],
    velocity: np.ndarray, cycle_time: float,
) -> np.ndarray:
    """Foothold [m] of `leg`: stance centre + nominal offset + LEAD * v T (x, y), on the plane
    of the other three feet (z). `feet`: current contact points; `offsets`: nominal offsets
    of the feet from their mean in the standing pose; `velocity`: (2,) [m/s]; T [s]."""
    centre = stance_centre(feet, offsets)
    xy = centre[:2] + offsets[leg][:2] + LEAD * cycle_time * np.asarray(velocity, dtype=float)
    support = [feet[other] for other in offsets if other != leg]
    return np.array([xy[0], xy[1], plane_height(support, xy)])
