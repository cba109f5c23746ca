"""The torso's reference between two planned poses: position and heading as quintics,
the tilt (the stance plane's slope) as a minimum-jerk rotation.

A segment starts from the reference's own position, velocity and acceleration at
the time it is planned (so the reference stays continuous to its acceleration when
a swing ends early and the next phase is planned at once) and ends at its target
with the target velocity (the commanded one) and no acceleration. Past its end
the reference coasts on: it keeps its end velocity, decaying with the time constant
COAST [s] (a late touch-down's search lasts a fraction of a second; the torso
neither stops short nor runs out of its support triangle).

Orientation R(t) = A(t) Rz(psi(t)): A(t) = exp(s(t) phi) A0 turns the tilt A0 into
A1 (phi = log(A1 A0^T), s minimum jerk), psi is the heading. The angular velocity
is omega = s' phi + psi' A z and its rate alpha = s'' phi + psi' (s' phi) x (A z)
+ psi'' A z, world frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from pidexp.control.tasks import TaskReference
from pidexp.gait.posture import yaw_rotation

COAST = 0.1  # [s] time constant of the velocity's decay past a segment's end
SEARCH_ONSET = 0.05  # [s] the torso's drop behind a searching foot builds up this fast
UP = np.array([0.0, 0.0, 1.0])
# as floats: an int array's ufunc casts it to floats each call (the same values, exact)
_POWERS = np.arange(6.0)  # t^i of a quintic's value
_RATE = np.arange(1.0, 6.0)  # i of its rate's terms
_ACC = np.arange(2.0, 6.0) * np.arange(1.0, 5.0)  # i (i - 1) of its acceleration's terms
for _row in (_POWERS, _RATE, _ACC):
    _row.setflags(write=False)


def quintic_coefficients(p0, v0, a0, p1, v1, T: float) -> np.ndarray:
    """(6, k) coefficients c of p(t) = sum c_i t^i from (p0, v0, a0) to (p1, v1, 0) in T."""
    p0, v0, a0, p1, v1 = (np.atleast_1d(np.asarray(x, dtype=float)) for x in (p0, v0, a0, p1, v1))
    d = p1 - p0
    c3 = (20 * d - (8 * v1 + 12 * v0) * T - 3 * a0 * T**2) / (2 * T**3)
    c4 = (-30 * d + (14 * v1 + 16 * v0) * T + 3 * a0 * T**2) / (2 * T**4)
    c5 = (12 * d - 6 * (v1 + v0) * T - a0 * T**2) / (2 * T**5)
    return np.stack([p0, v0, a0 / 2, c3, c4, c5])


def evaluate(c: np.ndarray, T: float, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Value, rate, acceleration at t [s] of the quintic c on [0, T]; past T it coasts."""
    return evaluate_all((c,), T, t)[0]


def evaluate_all(cs: tuple, T: float, t: float) -> list[tuple]:
    """`evaluate` of each quintic of `cs` on one [0, T] at one t [s]: t's powers (and the
    coast's decay) made once for all of them."""
    tau = min(max(t, 0.0), T)
    powers = tau ** _POWERS
    rate, acc = _RATE * powers[:5], _ACC * powers[:4]
    coast = t > T
    if coast:
        decay = np.exp(-(t - T) / COAST)
    out = []
    for c in cs:  # ndarray.dot: matmul's BLAS product (the same bits), with less overhead
        p, v, a = powers.dot(c), rate.dot(c[1:]), acc.dot(c[2:])
        if coast:
            p = p + v * COAST * (1 - decay)
            v, a = v * decay, -v * decay / COAST
        out.append((p, v, a))
    return out


def min_jerk(s: float) -> tuple[float, float, float]:
    """Minimum-jerk blend on s in [0, 1]: value, d/ds, d2/ds2."""
    s = min(max(s, 0.0), 1.0)
    return (10 * s**3 - 15 * s**4 + 6 * s**5, 30 * s**2 - 60 * s**3 + 30 * s**4,
            60 * s - 180 * s**2 + 120 * s**3)


def search_drop(tau: float, speed: float, limit: float) -> tuple[float, float, float]:
    """How far [m], how fast [m/s] and with what acceleration [m/s^2] the torso goes down
    behind a swing foot that has searched for the ground for tau [s] at `speed` [m/s]: as
    fast as the foot after a SEARCH_ONSET time constant (smooth from rest), `limit` [m] at
    most. The legs then keep their reach when the ground is lower than the feet said."""
    decay = math.exp(-tau / SEARCH_ONSET)
    drop = speed * (tau - SEARCH_ONSET * (1 - decay))
    if drop >= limit:
        return limit, 0.0, 0.0
    return drop, speed * (1 - decay), speed * decay / SEARCH_ONSET


class TorsoState(NamedTuple):
    """The torso reference at one instant."""

    pos: np.ndarray  # (3,) [m]
    vel: np.ndarray  # (3,) [m/s]
    acc: np.ndarray  # (3,) [m/s^2]
    yaw: float  # [rad]
    yaw_rate: float  # [rad/s]
    yaw_acc: float  # [rad/s^2]
    tilt: np.ndarray  # (3, 3) A


@dataclass(frozen=True)
class TorsoSegment:
    t0: float  # [s] planned at
    T: float  # [s] duration
    c_pos: np.ndarray  # (6, 3)
    c_yaw: np.ndarray  # (6, 1)
    A0: np.ndarray  # (3, 3) tilt at the start
    phi: np.ndarray  # (3,) log(A1 A0^T)

    @classmethod
    def plan(cls, t0: float, T: float, start: TorsoState, pos1: np.ndarray, vel1: np.ndarray,
             yaw1: float, yaw_rate1: float, tilt1: np.ndarray) -> TorsoSegment:
        """From `start` at t0 to (pos1, vel1, yaw1, yaw_rate1, tilt1) at t0 + T."""
        T = max(T, 1e-6)
        return cls(
            t0=t0, T=T,
            c_pos=quintic_coefficients(start.pos, start.vel, start.acc, pos1, vel1, T),
            c_yaw=quintic_coefficients(start.yaw, start.yaw_rate, start.yaw_acc, yaw1,
                                       yaw_rate1, T),
            A0=start.tilt.copy(), phi=pin.log3(tilt1 @ start.tilt.T),
        )

    @classmethod
    def hold(cls, t0: float, state: TorsoState) -> TorsoSegment:
        """Stay at `state`'s pose (its rates are ignored)."""
        still = state._replace(vel=np.zeros(3), acc=np.zeros(3), yaw_rate=0.0, yaw_acc=0.0)
        return cls.plan(t0, 1.0, still, state.pos, np.zeros(3), state.yaw, 0.0, state.tilt)

    @property
    def t_end(self) -> float:
        return self.t0 + self.T

    def state(self, t: float) -> TorsoState:
        return self._state(t)[0]

    def _state(self, t: float) -> tuple[TorsoState, tuple[float, float, float]]:
        """The state at t and the tilt's blend (s, ds, dds) at t."""
        tau = t - self.t0
        (p, v, a), (y, dy, ddy) = evaluate_all((self.c_pos, self.c_yaw), self.T, tau)
        blend = min_jerk(tau / self.T)
        A = pin.exp3(blend[0] * self.phi).dot(self.A0)
        return TorsoState(p, v, a, float(y[0]), float(dy[0]), float(ddy[0]), A), blend

    def reference(self, t: float) -> TaskReference:
        """Pose (p, R), [v; omega], [a; alpha] at t [s], world frame."""
        return self.sample(t)[1]

    def sample(self, t: float) -> tuple[TorsoState, TaskReference]:
        """The state and the reference (`reference`) at t [s], from one evaluation."""
        st, (s, ds, dds) = self._state(t)
        w_tilt = ds / self.T * self.phi
        z = st.tilt.dot(UP)
        omega = w_tilt + st.yaw_rate * z
        alpha = dds / self.T**2 * self.phi + st.yaw_rate * cross3(w_tilt, z) + st.yaw_acc * z
        R = st.tilt.dot(yaw_rotation(st.yaw))
        return st, TaskReference(pos=(st.pos, R), vel=np.concatenate([st.vel, omega]),
                                 acc=np.concatenate([st.acc, alpha]))


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b of two (3,) vectors: numpy.cross's arithmetic, without its generality's cost
    (on floats: numpy's scalars cost more than the arithmetic)."""
    (a0, a1, a2), (b0, b1, b2) = a.tolist(), b.tolist()
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])
