"""Swing-foot trajectories: lift-off -> apex height -> foothold (Section IV-E).

The paper interpolates linearly from the lift-off position to the desired foot
height and on to the foothold. We keep its points and make the path one a foot
can follow over obstacles it does not know of: up from the lift-off point to the
apex height (max(z_0, z_f) + apex), across at that height to above the foothold,
and straight down onto it. Each leg of the path is a smooth blend in its own
window of the swing time T (`WINDOWS`, shares of T); the windows overlap, which
rounds the corners:

- up (z): a quintic from rest to rest over [0, 0.35] T;
- across (x, y): a minimum-jerk blend over [0.2, 0.8] T: the foot is at 60 % of its
  lift when it starts, and done when it has come down 40 % of the way;
- down (z): a quintic over [0.6, 1] T from rest to the touch-down speed v_td
  downwards (zero acceleration at both ends).

So the foot comes down on whatever lies below its foothold with hardly any
horizontal speed (an early strike on a block does not drag it along the block's top),
and it rises before it moves across (it does not catch the side of a block in
front of it). After T the target keeps moving straight down at v_td (the search for
ground of a late touch-down), so position, velocity and acceleration are continuous
at T as well.

Each blend of a distance d over a window of w T peaks at an acceleration of
5.77 d / (w T)^2: `duration_for` is the shortest T that keeps every blend within a
given acceleration (the timing law's swing time).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from pidexp.control.tasks import TaskReference

UP, ACROSS, DOWN = (0.0, 0.35), (0.1, 0.7), (0.6, 1.0)  # windows, shares of T
WINDOWS = {"up": UP, "across": ACROSS, "down": DOWN}
PEAK = 5.77  # peak acceleration of a minimum-jerk blend, in d / t^2


def quintic(
    p0: float, v0: float, p1: float, v1: float, T: float, t: float
) -> tuple[float, float, float]:
    """Quintic on [0, T] from (p0, v0, acc 0) to (p1, v1, acc 0): value, rate, acceleration at t."""
    return quintic_at(quintic_rest_coefficients(p0, v0, p1, v1, T), T, t)


def quintic_rest_coefficients(p0: float, v0: float, p1: float, v1: float, T: float
                              ) -> tuple[float, float, float, float, float]:
    """(c0, c1, c3, c4, c5) of `quintic`: p(t) = c0 + c1 t + c3 t^3 + c4 t^4 + c5 t^5 (c2 = 0:
    zero initial acceleration)."""
    d = p1 - p0 - v0 * T
    dv = v1 - v0
    c3 = (10 * d - 4 * dv * T) / T**3
    c4 = (-15 * d + 7 * dv * T) / T**4
    c5 = (6 * d - 3 * dv * T) / T**5
    return p0, v0, c3, c4, c5


def quintic_at(c: tuple, T: float, t: float) -> tuple[float, float, float]:
    """Value, rate, acceleration at t of the quintic c (`quintic_rest_coefficients`) on [0, T]."""
    p0, v0, c3, c4, c5 = c
    t = min(max(t, 0.0), T)
    p = p0 + v0 * t + c3 * t**3 + c4 * t**4 + c5 * t**5
    v = v0 + 3 * c3 * t**2 + 4 * c4 * t**3 + 5 * c5 * t**4
    a = 6 * c3 * t + 12 * c4 * t**2 + 20 * c5 * t**3
    return p, v, a


def duration_for(step: float, up: float, down: float, acceleration: float) -> float:
    """[s] the shortest swing whose blends (a horizontal step [m], a rise `up` [m] and a
    descent `down` [m]) peak at no more than `acceleration` [m/s^2] (the descent's
    touch-down speed aside)."""
    def need(distance: float, window: tuple[float, float]) -> float:
        return math.sqrt(PEAK * distance / acceleration) / (window[1] - window[0])

    return max(need(step, ACROSS), need(up, UP), need(down, DOWN))


@dataclass(frozen=True)
class SwingTrajectory:
    """Desired contact-point path of one swing [m], world frame."""

    start: np.ndarray  # (3,) lift-off point
    foothold: np.ndarray  # (3,) planned touch-down point
    apex_height: float  # [m] above max(start z, foothold z)
    duration: float  # [s] T
    touchdown_speed: float  # [m/s] v_td, downwards at T and after

    @property
    def apex_z(self) -> float:
        return max(self.start[2], self.foothold[2]) + self.apex_height

    @staticmethod
    def duration_between(start, foothold, apex_height: float, acceleration: float) -> float:
        """[s] `duration_for` the step, rise and descent of a swing from start to foothold."""
        start, foothold = np.asarray(start, dtype=float), np.asarray(foothold, dtype=float)
        apex = max(start[2], foothold[2]) + apex_height
        return duration_for(float(np.linalg.norm(foothold[:2] - start[:2])), apex - start[2],
                            apex - foothold[2], acceleration)

    @cached_property
    def _plan(self) -> tuple:
        """What `reference` needs of this swing, made once: its points as floats, the windows'
        bounds [s] and the two vertical quintics' coefficients."""
        T = self.duration
        x0, y0, z0 = np.asarray(self.start, dtype=float).tolist()
        x1, y1, z1 = np.asarray(self.foothold, dtype=float).tolist()
        apex = self.apex_z
        a, b = ACROSS[0] * T, ACROSS[1] * T
        T_up, T_down = (UP[1] - UP[0]) * T, (DOWN[1] - DOWN[0]) * T
        up = quintic_rest_coefficients(0.0, 0.0, apex - z0, 0.0, T_up)
        down = quintic_rest_coefficients(0.0, 0.0, z1 - apex, -self.touchdown_speed, T_down)
        return (T, x0, y0, z0, x1, y1, z1, a, b, x1 - x0, y1 - y0, up, T_up, UP[0] * T, down,
                T_down, DOWN[0] * T)

    def reference(self, tau: float) -> TaskReference:
        """Position [m], velocity [m/s], acceleration [m/s^2] at tau [s] after lift-off."""
        (T, x0, y0, z0, x1, y1, z1, a, b, dx, dy, up, T_up, t_up, down, T_down,
         t_down) = self._plan
        if tau >= T:
            v_td = self.touchdown_speed
            return TaskReference(pos=np.array([x1, y1, z1 - v_td * (tau - T)]),
                                 vel=np.array([0.0, 0.0, -v_td]), acc=np.zeros(3))
        tau = max(tau, 0.0)
        s = min(max((tau - a) / (b - a), 0.0), 1.0)
        blend = 10 * s**3 - 15 * s**4 + 6 * s**5
        dblend = (30 * s**2 - 60 * s**3 + 30 * s**4) / (b - a)
        ddblend = (60 * s - 180 * s**2 + 120 * s**3) / (b - a) ** 2
        z_up, v_up, a_up = quintic_at(up, T_up, tau - t_up)
        z_dn, v_dn, a_dn = quintic_at(down, T_down, tau - t_down)
        return TaskReference(pos=np.array([x0 + blend * dx, y0 + blend * dy, z0 + z_up + z_dn]),
                             vel=np.array([dblend * dx, dblend * dy, v_up + v_dn]),
                             acc=np.array([ddblend * dx, ddblend * dy, a_up + a_dn]))

    def depth_below_plan(self, z: float) -> float:
        """[m] how far below the planned foothold height z is (negative: above)."""
        return float(self.foothold[2] - z)
