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
"""

from __future__ import annotations

import numpy as np

from pidexp.control.fast.terms import TermsComputer
from pidexp.model.robot import FEET, PinocchioRobot


class FeetKinematics:
    def __init__(self, robot: PinocchioRobot):
        self.radius = robot.foot_radius
        self._terms = TermsComputer(robot)
        self._normals: dict | None = None  # the normals self._offsets were made for
        self._offsets = np.zeros((4, 3))

    def contacts(self, q: np.ndarray, v: np.ndarray, normals: dict[str, np.ndarray]
                 ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        """({leg: contact point}, {leg: its velocity}) at (q, v) (pinocchio convention)."""
        state = self._terms.foot_centres(q, v)
        if self._normals is not normals:  # d = -r n per foot, made once per normals
            self._offsets = -self.radius * np.array([normals[leg] for leg in FEET])
            self._normals = normals
        return dict(zip(FEET, state[:4] + self._offsets)), dict(zip(FEET, state[4:]))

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
        out = {}
        for k, leg in enumerate(FEET):
            point, normal = velocities[k], normals[leg]
            out[leg] = point - (point @ normal) * normal
        return out
