"""`pidexp.control.estimator`, compiled: Eq. (21) and its filter, on the state of
a `pidexp.control.fast.structs.estimator_dtype` record (the reference's fields)."""

from __future__ import annotations

from numba import njit

from pidexp.control.fast.linalg import OPTS, mv


@njit(**OPTS)
def filter_task_acceleration(state, vel, alpha, dt):
    """The filtered task acceleration (d,) after this tick's task velocity `vel` (the
    filtered finite difference over `dt` [s]); `state` is not changed."""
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
