"""The typed structures the compiled tick reads and updates (numba structrefs).

Each is a numba StructRef with a Python proxy class of the same fields: cached with the
compiled code (unlike a jitclass), and one argument per call (a NamedTuple or a numpy
record of the same fields costs ~1 us per field, or per call, to hand over).

- `TickSettings`: the controller's settings and the robot's frame data, made once;
- `EstimatorState`: Eq. (21)'s state of one task (the reference's `EstimatorState`);
- `StancePlan`: what the tick needs of one stance set and its normals, and where it
  writes the contact QP's data of the tick (views of that stance's `ContactQP` arrays).
"""

from __future__ import annotations

import numpy as np
from numba import njit, types
from numba.experimental import structref

from pidexp.control.estimator import EstimatorState as ReferenceState
from pidexp.control.fast.linalg import OPTS


class _Struct(types.StructRef):
    def preprocess_fields(self, fields):
        return tuple((name, types.unliteral(typ)) for name, typ in fields)


@structref.register
class TickSettingsType(_Struct):
    pass


@structref.register
class EstimatorStateType(_Struct):
    pass


@structref.register
class StancePlanType(_Struct):
    pass


SETTINGS_FIELDS = (
    "K_torso", "D_torso", "K_swing", "D_swing",  # (6, 6), (6, 6), (3, 3), (3, 3) gains
    "alpha",  # the estimate's filter gain per tick
    "dt",  # [s] control period
    "use_acceleration",  # Eq. (21) with its acceleration term
    "consistent_nullspace", "consistent_prediction", "use_fext_hat", "constrained_space",
    "tangential_weight",
    "nullspace_basis",  # W by the null-space basis of J_c (else by M^-1)
    "effort_limit",  # (n - 6,) [Nm]
    "local",  # (5, 3) the feet's and the base's frame origins in their joint
    "masks",  # (5, n) bool: the columns of each frame's supporting chain
    "offsets",  # (len(KERNEL_SIGNALS),) where each signal starts in the tick's values
)


class TickSettings(structref.StructRefProxy):
    """The compiled tick's settings (fields `SETTINGS_FIELDS`, by keyword)."""

    def __new__(cls, **fields):
        return structref.StructRefProxy.__new__(cls, *(fields[f] for f in SETTINGS_FIELDS))


structref.define_proxy(TickSettings, TickSettingsType, list(SETTINGS_FIELDS))


class EstimatorState(structref.StructRefProxy):
    """Eq. (21)'s state of one task: has_prev, prev_vel (d,), acc (d,), as the reference's
    `pidexp.control.estimator.EstimatorState` (read from Python through the properties;
    written by the compiled code, or `reset_state` / `store_state`)."""

    def __new__(cls, dim: int):
        return structref.StructRefProxy.__new__(cls, False, np.zeros(dim), np.zeros(dim))

    @property
    def has_prev(self) -> bool:
        return _has_prev(self)

    @property
    def prev_vel(self) -> np.ndarray:
        return _prev_vel(self)

    @property
    def acc(self) -> np.ndarray:
        return _acc(self)


structref.define_proxy(EstimatorState, EstimatorStateType, ["has_prev", "prev_vel", "acc"])


@njit(**OPTS)
def _has_prev(state):
    return state.has_prev


@njit(**OPTS)
def _prev_vel(state):
    return state.prev_vel


@njit(**OPTS)
def _acc(state):
    return state.acc


@njit(**OPTS)
def _set_state(state, has_prev, prev_vel, acc):
    state.has_prev = has_prev
    state.prev_vel[:] = prev_vel
    state.acc[:] = acc


def reset_state(state: EstimatorState) -> None:
    """`EstimatorState.reset`: no previous velocity, zero acceleration."""
    _set_state(state, False, 0.0, 0.0)


def load_state(state: EstimatorState, reference: ReferenceState) -> None:
    """The reference's state from the compiled one (for a tick done by the reference)."""
    reference.has_prev = bool(state.has_prev)
    reference.prev_vel = np.array(state.prev_vel)
    reference.acc = np.array(state.acc)


def store_state(reference: ReferenceState, state: EstimatorState) -> None:
    """The compiled state from the reference's."""
    _set_state(state, reference.has_prev, reference.prev_vel, reference.acc)


PLAN_FIELDS = (
    "rows",  # (m,) FEET index of each stance foot
    "contact_offsets",  # (4, 3) contact point minus foot centre, d = -r n, FEET order
    "cone_A", "cone_b",  # (5m, k), (5m,) the cone rows A lambda <= b (`ContactQP.A`, `.b`)
    "eta", "tau_c_map", "R",  # (k,), (n, k), (k, k) written by a tick that needs the QP
)


class StancePlan(structref.StructRefProxy):
    """One stance set's data for the compiled tick (fields `PLAN_FIELDS`, by keyword)."""

    def __new__(cls, **fields):
        return structref.StructRefProxy.__new__(cls, *(fields[f] for f in PLAN_FIELDS))


structref.define_proxy(StancePlan, StancePlanType, list(PLAN_FIELDS))
