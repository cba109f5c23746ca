"""The torso's posture on terrain, from the feet alone (no terrain map).

- **Stance plane**: the plane z = a x + b y + c through the stance feet's contact
  points (exact through three, least squares through four): its normal is the
  ground the robot stands on as the feet measure it. The torso's height is counted
  from that plane moved down to the lowest foot (`lowest_plane`): with a foot on a
  block the torso does not rise with it, and the legs on the ground keep their reach
  when the next foot steps down.
- **Orientation**: the torso's z axis along the plane's normal, its x axis the
  heading direction (yaw psi) on the plane: R = T(n) Rz(psi), T(n) the smallest
  rotation taking world z to n. On flat ground R = Rz(psi); on the 15° slope the
  torso lies parallel to it.
- **Height**: the torso stands `height` [m] above the plane, measured vertically (its
  legs stand along gravity, under the hips, so the vertical height is what they must
  span; on the 15° slope that is 3.5 % more than the same height along the normal), and
  vertically above the support point it is given: its base frame at p + height z_world
  over the point p of the plane, less the whole-body centre of mass's horizontal offset
  from the base, so that the centre of mass (not the base frame) is above the support
  point.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pinocchio as pin

UP = np.array([0.0, 0.0, 1.0])
GROUND_PLANE_TOL = 0.01  # [m] feet this close to one plane stand on a plane (flat, slope)


class StancePlane(NamedTuple):
    """z = slope[0] x + slope[1] y + offset."""

    slope: np.ndarray  # (2,) dz/dx, dz/dy
    offset: float  # [m]

    @property
    def normal(self) -> np.ndarray:
        n = np.array([-self.slope[0], -self.slope[1], 1.0])
        return n / np.linalg.norm(n)

    def height(self, xy) -> float:
        """[m] the plane's z at x, y."""
        return float(self.slope @ np.asarray(xy, dtype=float)[:2] + self.offset)


def fit_plane(points) -> StancePlane:
    """The plane through three contact points, least squares through more (m >= 3)."""
    P = np.asarray([np.asarray(p, dtype=float) for p in points])
    A = np.column_stack([P[:, 0], P[:, 1], np.ones(len(P))])
    (a, b, c), *_ = np.linalg.lstsq(A, P[:, 2], rcond=None)
    return StancePlane(np.array([a, b]), float(c))


def lowest_plane(points) -> StancePlane:
    """The least-squares plane of the points, moved down (parallel) to the lowest of them."""
    plane = fit_plane(points)
    lowest = min(float(p[2]) - plane.height(p) for p in points)
    return plane._replace(offset=plane.offset + min(lowest, 0.0))


def ground_height(points, xy) -> float:
    """[m] the ground's height at xy as the feet tell it without a map: the lowest of the
    planes through three of the points (all of them through three). On a plane (flat
    ground, the slope) every such plane is that plane. When the points do not lie on one
    plane (within GROUND_PLANE_TOL: feet on blocks) the ground is not a plane, and a plane
    through feet at different heights, carried on to xy, rises (or falls) with the blocks
    it happened to stand on: the height is then also no higher than the lowest point, so
    that it errs low (a swing meets a block early) rather than high (a swing searching for
    a floor below its plan)."""
    P = [np.asarray(p, dtype=float) for p in points]
    triples = [P] if len(P) <= 3 else [[p for j, p in enumerate(P) if j != i]
                                      for i in range(len(P))]
    height = min(fit_plane(t).height(xy) for t in triples)
    if len(P) > 3 and not coplanar(P):
        height = min(height, min(float(p[2]) for p in P))
    return height


def coplanar(points, tol: float | None = None) -> bool:
    """Whether the points lie within `tol` [m] (GROUND_PLANE_TOL) of their least-squares
    plane, vertically."""
    tol = GROUND_PLANE_TOL if tol is None else tol
    plane = fit_plane(points)
    return max(abs(float(p[2]) - plane.height(p)) for p in points) <= tol


def tilt(normal: np.ndarray) -> np.ndarray:
    """(3, 3) the smallest rotation taking world z to `normal`."""
    n = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    axis = np.cross(UP, n)
    s = np.linalg.norm(axis)
    if s < 1e-12:
        return np.eye(3)
    return pin.exp3(axis / s * np.arctan2(s, n[2]))


def yaw_rotation(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)  # libm's, as numpy's float64 cos and sin
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def torso_orientation(normal: np.ndarray, yaw: float) -> np.ndarray:
    """(3, 3) R = T(n) Rz(yaw): z along the plane normal, x the heading on the plane."""
    return tilt(normal) @ yaw_rotation(yaw)


def yaw_of(R: np.ndarray) -> float:
    """[rad] heading of a torso orientation R = T(n) Rz(yaw) (its x axis untilted)."""
    x = tilt(R[:, 2]).T @ R[:, 0]
    return float(np.arctan2(x[1], x[0]))


def torso_position(support_xy, plane: StancePlane, height: float,
                   com_offset: np.ndarray) -> np.ndarray:
    """(3,) base position [m] whose centre of mass lies vertically above support_xy, with
    the base `height` [m] above the plane, vertically. `com_offset`: the whole-body centre
    of mass minus the base position [m], world."""
    xy = np.asarray(support_xy, dtype=float)[:2] - np.asarray(com_offset, dtype=float)[:2]
    return np.array([xy[0], xy[1], plane.height(xy) + height])
