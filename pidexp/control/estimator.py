"""External-force estimate from the impedance error, Eq. (21).

F-hat_x = Lambda-hat_c xdd~ + D xd~ + K x~ : no force sensor. The task
acceleration is not measured; it is the finite difference of the task velocity
J q-dot between control ticks, low-pass filtered (first order).
"""

from __future__ import annotations

import math

import numpy as np

from pidexp.control.tasks import ImpedanceTask, TaskState


class EstimatorState:
    """What Eq. (21)'s estimate keeps between ticks (the fast path's jitclass of the same
    name has the same fields)."""

    def __init__(self, dim: int):
        self.has_prev = False  # a previous task velocity exists (not the first tick)
        self.prev_vel = np.zeros(dim)  # (d,) task velocity J q-dot of the previous tick
        self.acc = np.zeros(dim)  # (d,) filtered task acceleration

    def reset(self) -> None:
        self.has_prev = False
        self.prev_vel[:] = 0.0
        self.acc[:] = 0.0


def filter_alpha(cutoff_hz: float, dt: float) -> float:
    """The first-order filter's gain per tick, 1 - exp(-2 pi f_c dt); 1 (no filter) for
    f_c <= 0."""
    return 1.0 - math.exp(-2.0 * math.pi * cutoff_hz * dt) if cutoff_hz > 0 else 1.0


def filter_task_acceleration(state: EstimatorState, vel: np.ndarray, alpha: float, dt: float
                             ) -> np.ndarray:
    """The filtered task acceleration xdd (d,) after this tick's task velocity `vel` (d,)
    [m/s, rad/s]: a first-order low-pass of the finite difference over `dt` [s] (none on
    the first tick); `state` is not changed (`store_filter` keeps the tick)."""
    if not state.has_prev:
        return state.acc.copy()
    raw = (vel - state.prev_vel) / dt
    return state.acc + alpha * (raw - state.acc)


def store_filter(state: EstimatorState, vel: np.ndarray, acc: np.ndarray) -> None:
    """Keep this tick's task velocity and filtered acceleration in `state`."""
    state.has_prev = True
    state.prev_vel = vel.copy()
    state.acc = acc.copy()


def estimate_fext(
    K: np.ndarray, D: np.ndarray, Lambda: np.ndarray, error: np.ndarray, error_dot: np.ndarray,
    acc: np.ndarray, acc_des: np.ndarray, use_acceleration: bool,
) -> np.ndarray:
    """F-hat_x = Lambda_c (xdd - xdd_d) + D xd~ + K x~ (d,) [N, Nm], Eq. (21); without the
    acceleration term when `use_acceleration` is off."""
    force = D @ error_dot + K @ error
    if use_acceleration:
        force = force + Lambda @ (acc - acc_des)
    return force


class ExternalForceEstimator:
    """Eq. (21) for one task, with its state between ticks."""

    def __init__(self, task: ImpedanceTask, dt: float, cutoff_hz: float, use_acceleration: bool):
        self.task = task
        self.dt = dt
        self.use_acceleration = use_acceleration
        self.alpha = filter_alpha(cutoff_hz, dt)
        self.state = EstimatorState(task.dim)

    def reset(self) -> None:
        self.state.reset()

    def update(
        self, state: TaskState, vel: np.ndarray, acc_des: np.ndarray, Lambda: np.ndarray
    ) -> np.ndarray:
        """F-hat for this tick [N, Nm]; `vel` is the measured task velocity J q-dot."""
        acc = filter_task_acceleration(self.state, vel, self.alpha, self.dt)
        store_filter(self.state, vel, acc)
        return estimate_fext(self.task.K, self.task.D, Lambda, state.error, state.error_dot,
                             acc, acc_des, self.use_acceleration)
