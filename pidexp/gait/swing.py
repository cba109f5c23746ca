"""Swing-foot trajectories: lift-off -> apex height -> foothold (Section IV-E).

The paper interpolates linearly from the lift-off position to the desired foot
height and on to the foothold. Linear interpolation in time would give velocity
jumps at the three points, which the impedance task cannot track and which the
velocity-error touch-down detector would take for impacts; so the path passes
through the same points with smooth timing:

- horizontally, a minimum-jerk blend from the lift-off point to the foothold
  over the swing time T;
- vertically, a quintic rise from the lift-off height to the apex height
  (max(z_0, z_f) + apex) over the first half, then a quintic descent to the
  foothold height that arrives with the touch-down speed v_td downwards (zero
  acceleration at both ends of each half).

After T the target keeps moving straight down at v_td (the search for ground
of a late touch-down), so position, velocity and acceleration are continuous
at T as well.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pidexp.control.tasks import TaskReference


def quintic(
    p0: float, v0: float, p1: float, v1: float, T: float, t: float
) -> tuple[float, float, float]:
    """Quintic on [0, T] from (p0, v0, acc 0) to (p1, v1, acc 0): value, rate, acceleration at t."""
    t = min(max(t, 0.0), T)
    # p(t) = c0 + c1 t + c3 t^3 + c4 t^4 + c5 t^5 (c2 = 0: zero initial acceleration)
    d = p1 - p0 - v0 * T
    dv = v1 - v0
    c3 = (10 * d - 4 * dv * T) / T**3
    c4 = (-15 * d + 7 * dv * T) / T**4
    c5 = (6 * d - 3 * dv * T) / T**5
    p = p0 + v0 * t + c3 * t**3 + c4 * t**4 + c5 * t**5
    v = v0 + 3 * c3 * t**2 + 4 * c4 * t**3 + 5 * c5 * t**4
    a = 6 * c3 * t + 12 * c4 * t**2 + 20 * c5 * t**3
    return p, v, a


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

    def reference(self, tau: float) -> TaskReference:
        """Position [m], velocity [m/s], acceleration [m/s^2] at tau [s] after lift-off."""
        T = self.duration
        pos, vel, acc = np.empty(3), np.zeros(3), np.zeros(3)
        if tau >= T:
            pos[:2] = self.foothold[:2]
            pos[2] = self.foothold[2] - self.touchdown_speed * (tau - T)
            vel[2] = -self.touchdown_speed
            return TaskReference(pos=pos, vel=vel, acc=acc)
        s = max(tau, 0.0) / T
        blend = 10 * s**3 - 15 * s**4 + 6 * s**5
        dblend = (30 * s**2 - 60 * s**3 + 30 * s**4) / T
        ddblend = (60 * s - 180 * s**2 + 120 * s**3) / T**2
        step = self.foothold[:2] - self.start[:2]
        pos[:2] = self.start[:2] + blend * step
        vel[:2] = dblend * step
        acc[:2] = ddblend * step
        half = T / 2
        if tau < half:
            pos[2], vel[2], acc[2] = quintic(self.start[2], 0.0, self.apex_z, 0.0, half, tau)
        else:
            pos[2], vel[2], acc[2] = quintic(
                self.apex_z, 0.0, self.foothold[2], -self.touchdown_speed, half, tau - half
            )
        return TaskReference(pos=pos, vel=vel, acc=acc)

    def depth_below_plan(self, z: float) -> float:
        """[m] how far below the planned foothold height z is (negative: above)."""
        return float(self.foothold[2] - z)
