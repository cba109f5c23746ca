"""The typed structures the compiled tick reads and updates: one-element numpy record
arrays, their fields read and written by name in the compiled code and in Python.

A record is one argument per call that numba hands over cheaply (~0.5 us); a numba
StructRef or jitclass instance costs more per call (each sends the whole call down
numba's slow argument path), a NamedTuple ~1 us per field, and a jitclass is not
cached with the compiled code.

- `settings_dtype`: the controller's settings and the robot's frame data, made once;
- `estimator_dtype`: Eq. (21)'s state of one task (the reference's `EstimatorState`).

Each dtype is made once per size and shared by every record of it (`functools.cache`):
numba finds a record argument's type in a dict keyed by its dtype, and a dtype that is
equal but not the same object is compared field by field there on every call (~3 us a
tick for the settings, ~0.5 us per estimator record, once a second controller exists).
"""

from __future__ import annotations

from functools import cache

import numpy as np

from pidexp.control.estimator import EstimatorState


@cache
def settings_dtype(nv: int, n_offsets: int) -> np.dtype:
    """The compiled tick's settings for a model of `nv` velocities."""
    return np.dtype([
        ("K_torso", np.float64, (6, 6)), ("D_torso", np.float64, (6, 6)),
        ("K_swing", np.float64, (3, 3)), ("D_swing", np.float64, (3, 3)),
        ("alpha", np.float64),  # the estimate's filter gain per tick
        ("dt", np.float64),  # [s] control period
        ("use_acceleration", np.bool_),  # Eq. (21) with its acceleration term
        ("consistent_nullspace", np.bool_), ("consistent_prediction", np.bool_),
        ("use_fext_hat", np.bool_), ("constrained_space", np.bool_),
        ("nullspace_basis", np.bool_),  # W by the null-space basis of J_c (else by M^-1)
        ("tangential_weight", np.float64),
        ("effort_limit", np.float64, (nv - 6,)),  # [Nm]
        ("local", np.float64, (5, 3)),  # the feet's and the base's frame origins in their joint
        ("offsets", np.int64, (n_offsets,)),  # where each KERNEL_SIGNALS signal starts in values
        ("status_off", np.float64), ("status_skipped", np.float64),  # qp_status values
        ("status_solved", np.float64),
        ("solve_in_tick", np.bool_),  # the contact QP built and solved by DAQP in the tick
        ("epsilon", np.float64),  # the QP's |F_c|^2 weight
        ("tol_primal", np.float64), ("tol_dual", np.float64), ("tol_gap", np.float64),
    ], align=True)


@cache
def estimator_dtype(dim: int) -> np.dtype:
    """Eq. (21)'s state of a task of dimension `dim`: the fields of `EstimatorState`."""
    return np.dtype([("has_prev", np.bool_), ("prev_vel", np.float64, (dim,)),
                     ("acc", np.float64, (dim,))], align=True)


def new_estimator_state(dim: int) -> np.ndarray:
    """A (1,) record of `estimator_dtype(dim)`, as after `EstimatorState.reset`."""
    return np.zeros(1, estimator_dtype(dim))


def reset_state(record: np.ndarray) -> None:
    """`EstimatorState.reset`: no previous velocity, zero acceleration."""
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
