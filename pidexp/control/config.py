"""Config section of the controller: impedances, estimator, gravity compensation,
model errors, the contact QP and its solver."""

from __future__ import annotations

import functools
import importlib.util
import math
from typing import Annotated, Any, ClassVar, Literal, Optional

import numpy as np
from pydantic import (
    Field,
    Strict,
    StrictBool,
    StrictInt,
    StrictStr,
    field_validator,
    model_serializer,
    model_validator,
)

from pidexp.fields import MATRIX_TOL, Fraction, NonNegReal, PosReal, Vec3, _Model, _Problem


# The solvers pidexp drives directly (pidexp.control.qp_solvers.BACKENDS) and their modules:
# such a name is checked by finding its module, without importing qpsolvers, which imports
# every solver it knows (0.6 s of `pidexp check`'s 2.0 s here; the default is checked at
# import).
DIRECT_SOLVERS = {"daqp": "daqp", "piqp": "piqp", "proxqp": "proxsuite", "quadprog": "quadprog"}


@functools.lru_cache(maxsize=1)
def _available_solvers() -> tuple[str, ...]:
    import qpsolvers  # lazy: only for a name pidexp does not drive directly

    return tuple(qpsolvers.available_solvers)


@functools.lru_cache(maxsize=None)
def _installed(name: str) -> bool:
    module = DIRECT_SOLVERS.get(name)
    if module is not None and importlib.util.find_spec(module) is not None:
        return True
    return name in _available_solvers()



def _check_gain(value: Any, d: int, psd_name: str) -> Any:
    """A diagonal list of length d (entries >= 0) or a symmetric PSD d x d matrix."""
    allowed = f"must be a list of {d} non-negative numbers or a symmetric {psd_name} {d}x{d} matrix"

    def numbers(row: Any) -> bool:
        return isinstance(row, (list, tuple)) and all(
            isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
            for x in row
        )

    if numbers(value) and len(value) == d:
        if min(value) < 0:
            raise ValueError(allowed)
        return tuple(float(x) for x in value)
    if (
        isinstance(value, (list, tuple))
        and len(value) == d
        and all(numbers(row) and len(row) == d for row in value)
    ):
        a = np.array(value, dtype=float)  # (d, d)
        scale = max(1.0, float(np.abs(a).max()))
        if np.abs(a - a.T).max() > MATRIX_TOL * scale:
            raise ValueError(allowed + " (it is not symmetric)")
        if np.linalg.eigvalsh(a).min() < -MATRIX_TOL * scale:
            raise ValueError(allowed + " (it has a negative eigenvalue)")
        return tuple(tuple(float(x) for x in row) for row in value)
    raise ValueError(allowed)


Gain = tuple[float, ...] | tuple[tuple[float, ...], ...]


class ImpedanceConfig(_Model):
    """Stiffness and damping of a task: diagonal lists or full d x d matrices."""

    dim: ClassVar[int]
    stiffness: Gain
    damping: Gain

    @field_validator("stiffness", "damping", mode="before")
    @classmethod
    def _gain(cls, value: Any) -> Any:
        return _check_gain(value, cls.dim, "positive semi-definite")

    @staticmethod
    def _matrix(gain: Gain) -> np.ndarray:
        a = np.array(gain, dtype=float)
        return np.diag(a) if a.ndim == 1 else a

    def K(self) -> np.ndarray:
        """Stiffness matrix, shape (d, d)."""
        return self._matrix(self.stiffness)

    def D(self) -> np.ndarray:
        """Damping matrix, shape (d, d)."""
        return self._matrix(self.damping)


class TorsoImpedance(ImpedanceConfig):
    """6-D torso task [x, y, z, roll, pitch, yaw]."""

    dim: ClassVar[int] = 6
    stiffness: Gain = (1500.0, 1500.0, 2000.0, 400.0, 400.0, 300.0)
    damping: Gain = (150.0, 150.0, 180.0, 40.0, 40.0, 30.0)


class SwingImpedance(ImpedanceConfig):
    """3-D swing-foot position task."""

    dim: ClassVar[int] = 3
    stiffness: Gain = (800.0, 800.0, 800.0)
    damping: Gain = (40.0, 40.0, 40.0)


class GravityCompConfig(_Model):
    """Linear ramp of the model's gravity compensation scale."""

    start: Fraction = 1.0
    end: Fraction = 1.0
    t_start: NonNegReal = 0.0  # [s]
    t_end: NonNegReal = 0.0  # [s]

    @model_validator(mode="after")
    def _order(self) -> GravityCompConfig:
        if self.t_end < self.t_start:
            raise _Problem("t_end", self.t_end, f"must be >= t_start ({self.t_start})")
        return self

    def scale(self, t: float) -> float:
        """Gravity compensation scale at time t [s]: start before t_start, end after t_end."""
        if t < self.t_start:
            return self.start
        if t >= self.t_end:
            return self.end
        s = (t - self.t_start) / (self.t_end - self.t_start)
        return self.start + s * (self.end - self.start)


class ModelErrorConfig(_Model):
    """Controller-model error knobs; the simulated robot is unchanged."""

    mass_scale: PosReal = 1.0
    com_offset: Vec3 = (0.0, 0.0, 0.0)  # [m] base body frame


class EstimatorConfig(_Model):
    """External-force estimate, Eq. (21): the task acceleration is filtered finite differences."""

    cutoff_hz: PosReal = 30.0  # [Hz] first-order low-pass on the task acceleration
    use_acceleration: StrictBool = True  # include Lambda xdd~ in the estimate


class WBQPConfig(_Model):
    """Cost weights of the whole-body QP baseline (`kind: wbqp`): the tasks' weights and
    the regularisation; docs/BASELINES.md gives the reasons."""

    swing_weight: PosReal = 1.0e3  # swing-foot acceleration task: far above the torso
    torso_weight: PosReal = 1.0  # torso acceleration task (TSID's w_com, placo's soft weight)
    acceleration_weight: PosReal = 1.0e-6  # |qdd|^2
    force_weight: NonNegReal = 1.0e-5  # |F - F_ref|^2, F_ref the weight shared by the feet
    torque_weight: PosReal = 1.0e-6  # |tau|^2


class JointPDConfig(_Model):
    """The joint-space PD baseline's inverse kinematics (`kind: joint_pd`)."""

    ik_iterations: Annotated[StrictInt, Field(ge=1, le=100)] = 20  # Newton steps per tick
    ik_tolerance: PosReal = 1.0e-6  # [m] foot position error at which a leg's IK stops


KINDS = ("hierarchical", "wbqp", "joint_pd")


class ControllerConfig(_Model):
    # which controller runs (pidexp.control.registry.CONTROLLERS): the paper's hierarchical
    # one, or a baseline (docs/BASELINES.md); `meaningful_keys` says which keys each reads
    kind: Literal["hierarchical", "wbqp", "joint_pd"] = "hierarchical"
    mu: PosReal = 0.6  # the QP's friction coefficient (derived when mu_fraction is given)
    # the QP's mu as a fraction of the floor's (sim.friction): mu = mu_fraction * sim.friction,
    # set by ExperimentConfig; a config then gives no mu (and its dump holds none)
    mu_fraction: Optional[PosReal] = None
    friction_margin: Annotated[float, Strict(), Field(ge=0, lt=1)] = 0.0
    pyramid: Literal["inscribed", "outer"] = "inscribed"
    epsilon: NonNegReal = 1.0e-10
    tangential_weight: NonNegReal = 0.0
    slack_weight: NonNegReal = 1.0e6
    min_normal_force: NonNegReal = 0.0  # [N]
    use_fext_hat: StrictBool = True
    constrained_space: StrictBool = True
    nullspace: Literal["consistent", "printed"] = "consistent"
    contact_prediction: Literal["consistent", "printed"] = "consistent"
    # the contact QP's solver (pidexp.control.qp_solvers): daqp is the fastest that meets
    # the QP tolerance on the controller's own QPs (pidexp bench); piqp, proxqp, any qpsolvers name
    solver: StrictStr = "daqp"
    # fast: pidexp.control.fast (the compiled stages; the same results to 1e-9,
    # tests/test_fast_path.py); false runs the reference implementation of pidexp.control
    fast: StrictBool = True
    torso: TorsoImpedance = TorsoImpedance()
    swing: SwingImpedance = SwingImpedance()
    gravity_comp: GravityCompConfig = GravityCompConfig()
    model: ModelErrorConfig = ModelErrorConfig()
    estimator: EstimatorConfig = EstimatorConfig()
    wbqp: WBQPConfig = WBQPConfig()
    joint_pd: JointPDConfig = JointPDConfig()

    @model_serializer(mode="wrap")
    def _dump(self, handler: Any) -> dict[str, Any]:
        """The keys of its kind only (`meaningful_keys`: a dumped config is refused nothing
        when it is run again), and the derived mu left out, so that a dumped config
        re-derives it from its (possibly overridden) floor friction."""
        keep = meaningful_keys(self.kind)
        data = {k: v for k, v in handler(self).items() if k in keep}
        if self.mu_fraction is not None:
            data.pop("mu", None)
        return data

    @field_validator("solver")
    @classmethod
    def _solver(cls, value: str) -> str:
        if not _installed(value):
            available = _available_solvers()
            raise ValueError(f"must be a QP solver installed for qpsolvers: {', '.join(available)}")
        return value


_EVERY_KIND = frozenset({"kind", "torso", "swing", "gravity_comp", "model"})
_MEANINGFUL = {
    "hierarchical": frozenset(ControllerConfig.model_fields) - {"wbqp", "joint_pd"},
    "wbqp": _EVERY_KIND | {"mu", "mu_fraction", "friction_margin", "pyramid", "min_normal_force",
                           "use_fext_hat", "solver", "estimator", "wbqp"},
    "joint_pd": _EVERY_KIND | {"joint_pd"},
}


def meaningful_keys(kind: str) -> frozenset[str]:
    """The keys of `controller:` that configure the controller `kind` (the others have no
    effect on it: a config that names the kind may not set them, and variants that differ
    only in them run once, `pidexp.config.kinds`)."""
    return _MEANINGFUL[kind]
