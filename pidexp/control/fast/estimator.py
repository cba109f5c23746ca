"""`pidexp.control.estimator`, compiled: Eq. (21) and its state in a typed record.

The state of one estimator is a one-element numpy record array of
`estimator_dtype(d)`: the fields of the reference's `EstimatorState` (has_prev,
prev_vel, acc), read and written by name here and in Python.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pidexp.control.estimator import EstimatorState
from pidexp.control.fast.linalg import OPTS, mv


def estimator_dtype(dim: int) -> np.dtype:
    """The record of `EstimatorState` for a task of dimension `dim`."""
    return np.dtype([("has_prev", np.bool_), ("prev_vel", np.float64, (dim,)),
                     ("acc", np.float64, (dim,))], align=True)


def new_estimator_state(dim: int) -> np.ndarray:
    """A (1,) record of `estimator_dtype(dim)`, as after `EstimatorState.reset`."""
    return np.zeros(1, estimator_dtype(dim))


def reset_state(record: np.ndarray) -> None:
    """`EstimatorState.reset` of a record: no previous velocity, zero acceleration."""
    record[0] = np.zeros((), record.dtype)


def load_state(record: np.ndarray, state: EstimatorState) -> None:
    """The reference's `state` from the compiled record (for a tick done by the reference)."""
    state.has_prev = bool(record["has_prev"][0])
    state.prev_vel = record["prev_vel"][0].copy()
    state.acc = record["acc"][0].copy()


def store_state(state: EstimatorState, record: np.ndarray) -> None:
    """The compiled record from the reference's `state`."""
    record["has_prev"][0] = state.has_prev
    record["prev_vel"][0] = state.prev_vel
    record["acc"][0] = state.acc


@njit(**OPTS)
def filter_task_acceleration(state, vel, alpha, dt):
    """The filtered task acceleration (d,) after this tick's task velocity `vel` (the
    filtered finite difference over `dt` [s]); `state` (a record) is not changed."""
    acc = state.acc.copy()
    if state.has_prev:
        for i in range(acc.shape[0]):
            acc[i] += alpha * ((vel[i] - state.prev_vel[i]) / dt - acc[i])
    return acc


@njit(**OPTS)
def store_filter(state, vel, acc):
    """Keep this tick's task velocity and filtered acceleration in `state`."""
    state.has_prev = True
    for i in range(vel.shape[0]):
        state.prev_vel[i] = vel[i]
        state.acc[i] = acc[i]


@njit(**OPTS)
def estimate_fext(K, D, Lambda, error, error_dot, acc, acc_des, use_acceleration):
    """F-hat_x = Lambda_c (xdd - xdd_d) + D xd~ + K x~ (d,) [N, Nm], Eq. (21)."""
    force = mv(D, error_dot) + mv(K, error)
    if use_acceleration:
        force = force + mv(Lambda, acc - acc_des)
    return force
