"""External-force estimate from the impedance error, Eq. (21).

F-hat_x = Lambda-hat_c xdd~ + D xd~ + K x~ : no force sensor. The task
acceleration is not measured; it is the finite difference of the task velocity
J q-dot between control ticks, low-pass filtered (first order).
"""

from __future__ import annotations

import math

import numpy as np

from pidexp.control.tasks import ImpedanceTask, TaskState


class ExternalForceEstimator:
    """Eq. (21) for one task; keeps the previous task velocity for xdd."""

    def __init__(self, task: ImpedanceTask, dt: float, cutoff_hz: float, use_acceleration: bool):
        self.task = task
        self.dt = dt
        self.use_acceleration = use_acceleration
        self.alpha = 1.0 - math.exp(-2.0 * math.pi * cutoff_hz * dt) if cutoff_hz > 0 else 1.0
        self._prev_vel: np.ndarray | None = None
        self._acc = np.zeros(task.dim)

    def reset(self) -> None:
        self._prev_vel = None
        self._acc = np.zeros(self.task.dim)

    def update(
        self, state: TaskState, vel: np.ndarray, acc_des: np.ndarray, Lambda: np.ndarray
    ) -> np.ndarray:
        """F-hat for this tick [N, Nm]; `vel` is the measured task velocity J q-dot."""
        if self._prev_vel is not None:
            raw = (vel - self._prev_vel) / self.dt
            self._acc = self._acc + self.alpha * (raw - self._acc)
        self._prev_vel = vel.copy()
        force = self.task.D @ state.error_dot + self.task.K @ state.error
        if self.use_acceleration:
            force = force + Lambda @ (self._acc - acc_des)
        return force
