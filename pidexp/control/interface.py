"""What any controller takes per tick, what it returns, and which signals it logs.

The runner depends on this module only (and on `pidexp.control.registry` to build a
controller from its config). A controller is any object with

- ``layout``: the `SignalLayout` of the signals it logs, fixed for its life, so that a
  logger can preallocate one column block per run before the first tick;
- ``step(q, v, ref, t) -> ControlOutput``: one control tick. ``q`` (nq,) and ``v`` (nv,)
  are the state in pinocchio's convention (base position, quaternion x y z w, joint
  angles; base twist in the base frame, joint rates), ``ref`` the scenario's
  `References` of this tick, ``t`` the simulated time [s];
- ``run_metrics() -> dict``: numbers about the whole run for metrics.json (may be empty).

A `ControlOutput` is the joint torques the world applies and one flat float64 vector
``values`` holding every declared signal, in declaration order (a tick's row of the
log). A signal that does not exist in a tick (the swing force on four feet, the
force of a foot in the air) is NaN; a categorical signal (the QP's status) holds the
index of its label.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple, Protocol

import numpy as np

from pidexp.control.tasks import TaskReference


class References(NamedTuple):
    """What the scenario asks of the controller this tick."""

    stance: tuple[str, ...]  # stance legs, in pidexp.robot.FEET order
    torso: TaskReference
    swing_leg: str | None
    swing: TaskReference | None
    normals: dict[str, np.ndarray]  # terrain normal under each foot (unit, world)
    gravity_scale: float = 1.0  # the share of gravity the controller's model compensates


class Signal(NamedTuple):
    """One logged signal: a float64 array of a fixed shape per tick."""

    name: str  # column prefix in the log (e.g. ``fext_hat`` -> fext_hat_0 ... or as the logger names it)
    shape: tuple[int, ...]  # () for a scalar
    unit: str  # SI unit in brackets' words: "N", "N, Nm", "us", "" (dimensionless)
    meaning: str  # one line: what it is, with the paper's equation where there is one
    labels: tuple[str, ...] = ()  # categorical: the value is an index into these

    @property
    def size(self) -> int:
        return math.prod(self.shape)


class SignalLayout:
    """Declared signals laid out one after the other in one flat float64 vector."""

    def __init__(self, signals: Sequence[Signal]):
        self.signals = tuple(signals)
        self.slices: dict[str, slice] = {}
        start = 0
        for s in self.signals:
            if s.name in self.slices:
                raise ValueError(f"signal {s.name!r} declared twice")
            self.slices[s.name] = slice(start, start + s.size)
            start += s.size
        self.width = start
        self.by_name = {s.name: s for s in self.signals}

    def __contains__(self, name: str) -> bool:
        return name in self.slices

    def new_values(self) -> np.ndarray:
        """A (width,) vector with every signal absent (NaN)."""
        return np.full(self.width, np.nan)

    def view(self, values: np.ndarray, name: str) -> np.ndarray:
        """The signal `name` of `values` as a view of its declared shape (() for a scalar:
        a 0-d view)."""
        return values[self.slices[name]].reshape(self.by_name[name].shape)

    def label(self, values: np.ndarray, name: str) -> str:
        """The label of a categorical signal's value."""
        return self.by_name[name].labels[int(values[self.slices[name].start])]

    def code(self, name: str, label: str) -> int:
        """The value that stands for `label` in the categorical signal `name`."""
        return self.by_name[name].labels.index(label)


class ControlOutput(NamedTuple):
    """One tick's product: the torques to apply and the values of the declared signals."""

    tau_joints: np.ndarray  # (n_joints,) [Nm] pinocchio joint order, within the effort limits
    values: np.ndarray  # (layout.width,) every declared signal, flat
    layout: SignalLayout

    def signal(self, name: str) -> np.ndarray:
        """The declared signal `name`, shaped (a view of `values`)."""
        return self.layout.view(self.values, name)

    def label(self, name: str) -> str:
        """The label of the categorical signal `name` (e.g. ``qp_status``)."""
        return self.layout.label(self.values, name)


class Controller(Protocol):
    """What the runner needs of a controller (see the module docstring)."""

    layout: SignalLayout

    def step(self, q: np.ndarray, v: np.ndarray, ref: References, t: float) -> ControlOutput: ...

    def run_metrics(self) -> dict[str, float]: ...
