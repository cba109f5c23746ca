"""The leg's workspace: knee bend, reach, and footholds pulled back into reach.

ANYmal's leg is a hip abduction joint (HAA, about the base's x axis) followed by a
planar two-link leg (HFE and KFE, both about the abducted y axis): the thigh
(HFE -> KFE, length l1) and the shank (KFE -> foot-sphere centre, length l2). The
knee is singular where thigh and shank are aligned (the leg straight); the
shank's foot sits off the shank's joint axis, so that happens at a KFE angle
`knee_straight` that is not zero (+-0.32 rad on ANYmal B).

- The **knee bend** is the angle between thigh and shank, |q_KFE - knee_straight|
  [rad]: 0 is the singularity, 1.32 rad the standing pose.
- The **reach** d is the distance from HFE to the foot-sphere centre in the leg's
  plane; d^2 = l1^2 + l2^2 + 2 l1 l2 cos(bend), so a knee bend margin is a reach
  limit d_max. The **reach margin** is l1 + l2 - d [m].
- From a foot position in the base frame (relative to the HAA joint, (dx, dy, dz)),
  d^2 = (dx - h_x)^2 + dy^2 + dz^2 - w^2: h_x is HFE's offset along the HAA axis,
  w the leg's constant offset along the HFE axis (HFE, knee and foot offsets).

`pull_back` moves a foothold that would straighten a knee past the margin towards a
point inside the workspace until every pose it must be reached from is inside.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable

import numpy as np
import pinocchio as pin

from pidexp.model.robot import FEET, PinocchioRobot

KNEE_MARGIN = 0.6  # [rad] smallest knee bend a plan may ask for (0 = straight, singular)


@dataclass(frozen=True)
class LegGeometry:
    """One leg's kinematic constants, from the pinocchio model at q = 0."""

    haa: np.ndarray  # (3,) HAA joint origin in the base frame [m]
    hfe_x: float  # [m] HFE's offset along the HAA axis
    lateral: float  # [m] w, offset of the foot-sphere centre along the HFE axis
    thigh: float  # [m] l1
    shank: float  # [m] l2
    knee_straight: float  # [rad] KFE angle of the straight leg
    knee_index: int  # index of KFE in q

    def bend(self, q_knee: float) -> float:
        """Knee bend [rad] at the KFE angle q_knee (0 = straight)."""
        return abs(q_knee - self.knee_straight)

    def reach(self, bend: float) -> float:
        """[m] HFE -> foot distance in the leg's plane at a knee bend [rad]."""
        l1, l2 = self.thigh, self.shank
        return math.sqrt(l1 * l1 + l2 * l2 + 2 * l1 * l2 * math.cos(bend))

    @property
    def length(self) -> float:
        """[m] l1 + l2, the reach of the straight leg."""
        return self.thigh + self.shank

    def distance(self, foot_base: np.ndarray) -> float:
        """[m] HFE -> foot distance in the leg's plane for a foot-sphere centre given in the
        base frame (0 when the foot is inside the leg's lateral offset)."""
        dx, dy, dz = np.asarray(foot_base, dtype=float) - self.haa
        sq = (dx - self.hfe_x) ** 2 + dy * dy + dz * dz - self.lateral**2
        return math.sqrt(max(sq, 0.0))


def _joint(model: pin.Model, name: str):
    jid = model.getJointId(name)
    return jid, model.jointPlacements[jid].translation.copy()


def leg_geometries(robot: PinocchioRobot) -> dict[str, LegGeometry]:
    """Each leg's LegGeometry (axes checked: HAA about x, HFE and KFE about y)."""
    model = robot.model
    legs = {}
    for leg in FEET:
        _, haa = _joint(model, f"{leg}_HAA")
        _, hfe = _joint(model, f"{leg}_HFE")
        kfe_id, kfe = _joint(model, f"{leg}_KFE")
        for suffix, axis in (("HAA", "RX"), ("HFE", "RY"), ("KFE", "RY")):
            kind = model.joints[model.getJointId(f"{leg}_{suffix}")].shortname()
            if not kind.endswith(axis):
                raise ValueError(f"{leg}_{suffix}: joint {kind}, expected a rotation {axis}")
        foot = model.frames[robot.foot_frames[leg]]
        if foot.parentJoint != kfe_id:
            raise ValueError(f"{leg}: the foot frame does not hang from {leg}_KFE")
        shank = foot.placement.translation  # KFE -> foot-sphere centre, KFE frame
        legs[leg] = LegGeometry(
            haa=haa,
            hfe_x=float(hfe[0]),
            lateral=float(hfe[1] + kfe[1] + shank[1]),
            thigh=float(math.hypot(kfe[0], kfe[2])),
            shank=float(math.hypot(shank[0], shank[2])),
            # a rotation about y adds theta to atan2(x, z): the shank along the thigh
            knee_straight=float(math.atan2(-kfe[0], -kfe[2]) - math.atan2(-shank[0], -shank[2])),
            knee_index=int(model.joints[kfe_id].idx_q),
        )
    return legs


class LegState:
    """Knee bends [rad] and reach margins [m] of the four legs at a configuration."""

    def __init__(self, legs: dict[str, LegGeometry]):
        self.legs = legs

    def bends(self, q: np.ndarray) -> dict[str, float]:
        return {leg: g.bend(float(q[g.knee_index])) for leg, g in self.legs.items()}

    def reach_margins(self, bends: dict[str, float]) -> dict[str, float]:
        return {leg: self.legs[leg].length - self.legs[leg].reach(b) for leg, b in bends.items()}

    def bends_and_margins(self, q: np.ndarray) -> np.ndarray:
        """`bends` and `reach_margins` of n configurations q (n, nq) at once: (n, 8), each
        leg's bend [rad] then margin [m], FEET order (the floats of the per-state calls:
        the same operations in the same order, the cosine by `math.cos`)."""
        out = np.empty((len(q), 2 * len(FEET)))
        for k, leg in enumerate(FEET):
            g = self.legs[leg]
            bend = np.abs(q[:, g.knee_index] - g.knee_straight)
            cos = np.array([math.cos(b) for b in bend.tolist()])
            l1, l2 = g.thigh, g.shank
            out[:, 2 * k] = bend
            out[:, 2 * k + 1] = g.length - np.sqrt(l1 * l1 + l2 * l2 + 2 * l1 * l2 * cos)
        return out


def foot_in_base(base_pos: np.ndarray, base_rot: np.ndarray, contact: np.ndarray,
                 radius: float, normal: np.ndarray) -> np.ndarray:
    """The foot-sphere centre of a contact point [m] (world), in a base frame at
    (base_pos, base_rot)."""
    return base_rot.T @ (np.asarray(contact) + radius * np.asarray(normal) - base_pos)


def reachable(geometry: LegGeometry, contact: np.ndarray,
              poses: Iterable[tuple[np.ndarray, np.ndarray]], radius: float,
              normal: np.ndarray, margin: float = KNEE_MARGIN) -> bool:
    """Whether the contact point is inside the leg's reach (knee bent >= margin) from every
    base pose (p, R)."""
    d_max = geometry.reach(margin)
    return all(geometry.distance(foot_in_base(p, R, contact, radius, normal)) <= d_max
               for p, R in poses)


def pull_back(geometry: LegGeometry, foothold: np.ndarray, anchor: np.ndarray,
              poses: list[tuple[np.ndarray, np.ndarray]], radius: float, normal: np.ndarray,
              margin: float = KNEE_MARGIN, iterations: int = 30) -> tuple[np.ndarray, bool]:
    """The foothold moved along the line to `anchor` (a point inside the reach) until it is
    reachable from every pose: (foothold [m], whether it was moved). The point is found by
    bisection on the share of the way; if the anchor itself is out of reach it is returned."""
    foothold, anchor = np.asarray(foothold, dtype=float), np.asarray(anchor, dtype=float)
    if reachable(geometry, foothold, poses, radius, normal, margin):
        return foothold, False
    lo, hi = 0.0, 1.0  # share of the way from the anchor to the foothold: lo is reachable
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        if reachable(geometry, anchor + mid * (foothold - anchor), poses, radius, normal, margin):
            lo = mid
        else:
            hi = mid
    return anchor + lo * (foothold - anchor), True
