"""The commanded body velocity and the nominal path it draws.

The command is a body twist held constant: a horizontal velocity (vx, vy) [m/s] in
the heading frame (x forward along the torso's heading, y to its left) and a yaw
rate [rad/s]. Integrated exactly from a start pose it is a circular arc (a straight
line without yaw rate, a turn on the spot without velocity). The nominal path is
where the robot's centre of mass should be (x, y, seen from above) and where its
heading should point at any time: the footholds are placed around it and the torso
follows it inside each support triangle.

The path starts from rest: over its first `ramp` seconds the command grows linearly
from zero (the path runs on the time sigma(t) = t^2 / (2 ramp), then t - ramp / 2), so
that the first steps, which start from the standing pose, are not longer than the
later ones.

`NominalPath.leash`: when the feet fall behind the nominal path by more than this (the
footholds were pulled back into reach, a touch-down came late, the feet slid), the
path is moved back to that distance from the footprint's centre (`footprint`: the
pose that best fits the feet's nominal offsets to where they are); the command then
sets the pace again from where the robot stands.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pidexp.gait.posture import yaw_rotation

FOOT_RADIUS = 0.4  # [m] about how far ANYmal's feet stand from its centre (turning leash)


@dataclass(frozen=True)
class BodyCommand:
    velocity: np.ndarray  # (2,) [m/s] heading frame
    yaw_rate: float  # [rad/s]

    def displacement(self, yaw0: float, tau: float) -> tuple[np.ndarray, float]:
        """(dx, dy) [m] world and d yaw [rad] after tau [s] from heading yaw0."""
        w = self.yaw_rate
        if abs(w * tau) < 1e-9:
            local = self.velocity * tau
        else:
            s, c = math.sin(w * tau), math.cos(w * tau)
            vx, vy = self.velocity
            local = np.array([s * vx - (1 - c) * vy, (1 - c) * vx + s * vy]) / w
        return yaw_rotation(yaw0)[:2, :2] @ local, w * tau

    def world_velocity(self, yaw: float) -> np.ndarray:
        """(2,) [m/s] the commanded velocity at heading yaw, world."""
        return yaw_rotation(yaw)[:2, :2] @ self.velocity

    def foot_speed(self, offsets: list[np.ndarray]) -> float:
        """[m/s] the largest speed over the ground the command asks of a point at these
        heading-frame offsets (x, y) [m] from the body (the nominal feet): |v + w x r|."""
        w = self.yaw_rate
        return max(math.hypot(self.velocity[0] - w * r[1], self.velocity[1] + w * r[0])
                   for r in offsets)


def footprint(feet: list[np.ndarray], offsets: list[np.ndarray]) -> tuple[np.ndarray, float]:
    """(x, y) [m] and heading [rad] of the pose that puts the nominal offsets (heading
    frame, x, y) nearest to the feet (least squares, the 2-D Procrustes fit)."""
    f = np.asarray([np.asarray(p, dtype=float)[:2] for p in feet])
    r = np.asarray(offsets, dtype=float)
    fc, rc = f - f.mean(axis=0), r - r.mean(axis=0)
    yaw = math.atan2(float(np.sum(rc[:, 0] * fc[:, 1] - rc[:, 1] * fc[:, 0])),
                     float(np.sum(rc * fc)))
    return f.mean(axis=0) - yaw_rotation(yaw)[:2, :2] @ r.mean(axis=0), yaw


class NominalPath:
    """The command integrated from an anchor (t0 [s], xy0 [m], yaw0 [rad]), ramped up over
    `ramp` [s] from the first anchor's time."""

    def __init__(self, command: BodyCommand, t0: float, xy0, yaw0: float, leash: float,
                 ramp: float = 0.0):
        self.command = command
        self.leash = leash
        self.ramp_end = t0 + ramp
        self.ramp = ramp
        self.t0, self.xy0, self.yaw0 = t0, np.asarray(xy0, dtype=float)[:2].copy(), yaw0

    def _sigma(self, t: float) -> float:
        """[s] the path's own time at t: its integral of the ramped command's share."""
        start = self.ramp_end - self.ramp
        if t <= start:
            return 0.0
        if t < self.ramp_end:
            return (t - start) ** 2 / (2 * self.ramp)
        return t - start - self.ramp / 2

    def share(self, t: float) -> float:
        """The ramp's share of the command at t (0 before the walk, 1 after the ramp)."""
        start = self.ramp_end - self.ramp
        if t <= start:
            return 0.0
        return 1.0 if t >= self.ramp_end else (t - start) / self.ramp

    def pose(self, t: float) -> tuple[np.ndarray, float]:
        """(x, y) [m] and heading [rad] at t [s] (the anchor before t0)."""
        tau = max(self._sigma(t) - self._sigma(self.t0), 0.0)
        d, dyaw = self.command.displacement(self.yaw0, tau)
        return self.xy0 + d, self.yaw0 + dyaw

    def velocity(self, t: float) -> tuple[np.ndarray, float]:
        """(vx, vy) [m/s] world and yaw rate [rad/s] at t (zero before t0)."""
        if t < self.t0:
            return np.zeros(2), 0.0
        k = self.share(t)
        return k * self.command.world_velocity(self.pose(t)[1]), k * self.command.yaw_rate

    def follow(self, t: float, xy, yaw: float) -> bool:
        """Re-anchor at t on (xy, yaw) moved towards the nominal pose by at most the leash,
        if the nominal pose is further than the leash from it; True if it moved."""
        p, psi = self.pose(t)
        gap = p - np.asarray(xy, dtype=float)[:2]
        dist = float(np.linalg.norm(gap))
        turn = math.remainder(psi - yaw, math.tau)
        turn_leash = self.leash / FOOT_RADIUS  # [rad] the leash at the feet
        if dist <= self.leash and abs(turn) <= turn_leash:
            return False
        if dist > self.leash:
            p = np.asarray(xy, dtype=float)[:2] + gap * (self.leash / dist)
        if abs(turn) > turn_leash:
            psi = yaw + math.copysign(turn_leash, turn)
        self.t0, self.xy0, self.yaw0 = t, p, psi
        return True
