"""Footholds in the leg's workspace on the stance plane.

The paper takes its footholds from its ref. [21] without details. We place each
foot where its hip will be in the middle of the stance that the step begins: the
foot's nominal offset from the body (the standing pose's, seen from above, turned
with the heading) around the nominal path's pose at mid-stance,

    foothold = xy(t_mid) + Rz(psi(t_mid)) r_leg,   t_mid = t_touchdown + (T - t_swing) / 2,

so that during its stance the foot goes from half a stride ahead of its hip to half
a stride behind it (the Raibert rule of a static gait; with a yaw rate the same rule
turns the feet around the body). Its height is the ground's as the four feet at
lift-off tell it (`pidexp.gait.posture.ground_height`: the lowest of the planes through
three of them) at that x, y: the controller has no terrain map. On the slope every such
plane is the slope; on blocks the lowest leaves out the feet standing on blocks, so the
plan errs low and a swing meets a block early (detected on the way down, at no cost in
time) rather than searching for the ground below a plan raised by a foot on a block.

The foothold must be reachable, with the knee bent at least `knee_margin`, from the
torso poses it must support (at touch-down and at its next lift-off, as the nominal
path predicts them); otherwise `pidexp.gait.workspace.pull_back` moves it towards the
foothold that would sit under its hip at touch-down.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from pidexp.gait.command import NominalPath
from pidexp.gait.posture import (
    StancePlane,
    fit_plane,
    ground_height,
    lowest_plane,
    torso_orientation,
    torso_position,
)
from pidexp.gait.timing import GaitTiming
from pidexp.gait.workspace import LegGeometry, pull_back


class Foothold(NamedTuple):
    point: np.ndarray  # (3,) [m] the planned contact point
    nominal: np.ndarray  # (3,) [m] the rule's point before the reach correction
    pulled: bool  # the reach correction moved it


def plane_height(points: list[np.ndarray], xy: np.ndarray) -> float:
    """Height [m] at xy of the plane through three points (least squares through more)."""
    return fit_plane(points).height(xy)


def on_plane(xy, plane: StancePlane) -> np.ndarray:
    return np.array([xy[0], xy[1], plane.height(xy)])


def nominal_foothold(path: NominalPath, t: float, offset: np.ndarray,
                     plane: StancePlane) -> np.ndarray:
    """(3,) [m] the point at the heading-frame offset (x, y) from the nominal pose at t,
    on the plane."""
    xy, yaw = path.pose(t)
    c, s = np.cos(yaw), np.sin(yaw)
    return on_plane(xy + np.array([c * offset[0] - s * offset[1], s * offset[0] + c * offset[1]]),
                    plane)


def predicted_pose(path: NominalPath, t: float, plane: StancePlane, height: float,
                   com_offset: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The base pose (p [m], R) the nominal path puts over the plane at t."""
    xy, yaw = path.pose(t)
    return torso_position(xy, plane, height, com_offset), torso_orientation(plane.normal, yaw)


def plan_foothold(geometry: LegGeometry, offset: np.ndarray, t_liftoff: float, swing: float,
                  timing: GaitTiming, path: NominalPath, support: list[np.ndarray],
                  height: float, com_offset: np.ndarray, radius: float,
                  knee_margin: float, target_xy: np.ndarray | None = None) -> Foothold:
    """The foothold of a swing lifting off at t_liftoff [s] and lasting `swing` [s] (module
    docstring): `support` are the feet's contact points (the three stance feet and the
    lift-off point) whose plane gives its height, `height` the torso's height above the
    plane [m], `offset` the leg's nominal heading-frame offset (x, y) [m]. `target_xy`: a
    foothold asked for instead of the rule's (a foot stepping again), corrected for reach
    in the same way."""
    plane = lowest_plane(support)  # the torso's plane (poses, normal)
    t_touchdown = t_liftoff + swing
    stance = timing.cycle - swing
    if target_xy is None:
        nominal = nominal_foothold(path, t_touchdown + stance / 2, offset, plane)
    else:
        nominal = on_plane(target_xy, plane)
    anchor = nominal_foothold(path, t_touchdown, offset, plane)
    poses = [predicted_pose(path, t, plane, height, com_offset)
             for t in (t_touchdown, t_touchdown + stance)]

    point, pulled = pull_back(geometry, nominal, anchor, poses, radius, plane.normal, knee_margin)
    point = np.array([point[0], point[1], ground_height(support, point)])
    nominal = np.array([nominal[0], nominal[1], ground_height(support, nominal)])
    return Foothold(point=point, nominal=nominal, pulled=pulled)
