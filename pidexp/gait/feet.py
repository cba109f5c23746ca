"""The feet as the walk sees them: contact points and their velocities, every tick.

`FeetKinematics(robot).contacts(q, v, normals)` gives each foot's contact point [m]
(the foot sphere's lowest point along its terrain normal) and its velocity [m/s],
from one `computeJointJacobians` and a compiled call
(`pidexp.control.fast.terms.TermsComputer.foot_centres`).
The velocity is that of the lowest point as a geometric point (the sphere centre's),
the derivative of the position the swing trajectory prescribes; the material point
at the bottom of a rotating foot moves by omega x d more (about 0.09 m/s in a swing),
which is not a departure from the trajectory.

`FeetKinematics(robot).slip_velocity(q, v, leg, normals)` is the other velocity: that of
the material point at the bottom of one foot (omega x d included), tangential to the
ground, the foot's sliding velocity: zero for a foot that rolls or stands, whatever its
lowest point does (the same TermsComputer's `contact_kinematics`: no pinocchio data of its
own, no second forward kinematics).

`FeetKinematics(robot).feet(q, v, normals)` gives both, the walk's per-tick call: the
contact points, their velocities, the material points' velocities and the sliding
velocities (FEET order, (4, 3) each), from one `computeJointJacobians`
(`TermsComputer.feet_kinematics`). The contact points and the material points'
velocities are the floats `TermsComputer.contact_kinematics` gives at that state: the
run's log copies them (`WalkScenario.tick_feet`) instead of computing them again.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from pidexp.control.fast.terms import TermsComputer
from pidexp.model.robot import FEET, PinocchioRobot


class FeetState(NamedTuple):
    """The feet at one state, FEET order."""

    pos: np.ndarray  # (4, 3) [m] contact points (`FeetKinematics.contacts`)
    vel: np.ndarray  # (4, 3) [m/s] their velocities as geometric points (the centres')
    slip: np.ndarray  # (4, 3) [m/s] sliding velocities (`FeetKinematics.slip_velocity`)
    material: np.ndarray  # (4, 3) [m/s] the material points' velocities, `slip` with its
    # normal part (`TermsComputer.contact_kinematics`' velocities: the log's feet.vel)


class FeetKinematics:
    def __init__(self, robot: PinocchioRobot):
        self.radius = robot.foot_radius
        self._terms = TermsComputer(robot)
        self._normals: dict | None = None  # the normals self._offsets were made for
        self._offsets = np.zeros((4, 3))
        self._normal_rows: list = []  # those normals, FEET order, as floats

    def contacts(self, q: np.ndarray, v: np.ndarray, normals: dict[str, np.ndarray]
                 ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        """({leg: contact point}, {leg: its velocity}) at (q, v) (pinocchio convention)."""
        state = self._terms.foot_centres(q, v)
        offsets = self._offsets_of(normals)
        return dict(zip(FEET, state[:4] + offsets)), dict(zip(FEET, state[4:]))

    def _offsets_of(self, normals: dict[str, np.ndarray]) -> np.ndarray:
        """(4, 3) d = -r n per foot (read-only), made once per normals."""
        if self._normals is not normals:
            rows = np.array([normals[leg] for leg in FEET], dtype=float)
            self._normal_rows = rows.tolist()
            self._offsets = -self.radius * rows
            self._offsets.setflags(write=False)
            self._normals = normals
        return self._offsets

    def feet(self, q: np.ndarray, v: np.ndarray, normals: dict[str, np.ndarray]) -> FeetState:
        """`contacts` and `slip_velocities` at (q, v), as arrays (FEET order), from one
        `computeJointJacobians`."""
        offsets = self._offsets_of(normals)
        state, points = self._terms.feet_kinematics(q, v, offsets)
        return FeetState(state[:4] + offsets, state[4:], tangential(points, self._normal_rows),
                         points)

    def slip_velocity(self, q: np.ndarray, v: np.ndarray, leg: str,
                      normals: dict[str, np.ndarray]) -> np.ndarray:
        """(3,) [m/s] the velocity of the material point of `leg`'s foot sphere at its lowest
        point along its normal in `normals`, less its normal part: how fast the foot slides on
        the ground (`TermsComputer.contact_kinematics`, omega x d included)."""
        return self.slip_velocities(q, v, normals)[leg]

    def slip_velocities(self, q: np.ndarray, v: np.ndarray, normals: dict[str, np.ndarray]
                        ) -> dict[str, np.ndarray]:
        """{leg: `slip_velocity`} of every foot, from one call."""
        _, velocities, _, _ = self._terms.contact_kinematics(q, v, normals)
        rows = [np.asarray(normals[leg], dtype=float).tolist() for leg in FEET]
        return dict(zip(FEET, tangential(np.asarray(velocities[:len(FEET)]), rows)))


def tangential(vectors: np.ndarray, normals: list) -> np.ndarray:
    """(k, 3) each vector (k, 3) less its part along its unit normal (k rows of 3 floats):
    u - (u . n) n. On floats: for four feet a tick, numpy's reduction and small-array
    operations cost ~20 µs more right after the physics steps (the same IEEE operations
    in the same order as numpy's row sums)."""
    out = []
    for (x, y, z), (a, b, c) in zip(vectors.tolist(), normals):
        d = x * a + y * b + z * c
        out.append((x - d * a, y - d * b, z - d * c))
    return np.array(out)
