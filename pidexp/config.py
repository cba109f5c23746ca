"""Typed, frozen experiment configs: YAML schema, loading, ``--set`` overrides, variants.

The schema is the one in ``docs/INTERFACES.md``. An experiment file states only
what differs from the defaults; every validation problem becomes a one-line
:class:`~pidexp.errors.ConfigError` ``<file>: <dotted.key>: <bad value>: <what is allowed>``.
"""

from __future__ import annotations

import copy
import difflib
import functools
import math
import re
import types
import typing
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal, Optional

import numpy as np
import yaml
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    Strict,
    StrictBool,
    StrictInt,
    StrictStr,
    TypeAdapter,
    ValidationError,
    field_validator,
    model_validator,
)

from pidexp.errors import ConfigError, ExperimentError

Real = Annotated[float, Strict()]
PosReal = Annotated[float, Strict(), Field(gt=0)]
NonNegReal = Annotated[float, Strict(), Field(ge=0)]
Fraction = Annotated[float, Strict(), Field(ge=0, le=1)]

MATRIX_TOL = 1e-9  # relative tolerance of the symmetry and PSD checks
DT_TOL = 1e-9  # relative tolerance of "control.dt is a whole multiple of sim.dt"
MAX_SUBSTEPS = 10_000  # physics steps per control tick: more is a typo, not an experiment
_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$")
_VARIANT_NAME = re.compile(r"^[A-Za-z0-9_-]+$")
_PLAIN_KEY = re.compile(r"^[A-Za-z0-9_-]+$")
_NOT_IN_VARIANTS = ("name", "variant", "variants", "expect", "sweep")


@functools.lru_cache(maxsize=1)
def _available_solvers() -> tuple[str, ...]:
    import qpsolvers

    return tuple(qpsolvers.available_solvers)


class _Problem(ValueError):
    """A validation problem at ``path`` (relative to the model that raised it)."""

    def __init__(self, path: str | tuple[str, ...], value: Any, allowed: str):
        super().__init__(allowed)
        self.path, self.value, self.allowed = path, value, allowed


def _length(n: int):
    def check(value: Any) -> Any:
        if not isinstance(value, (list, tuple)) or len(value) != n:
            raise ValueError(f"must be a list of {n} numbers")
        return value

    return BeforeValidator(check)


Vec2 = Annotated[tuple[Real, Real], _length(2)]
Vec3 = Annotated[tuple[Real, Real, Real], _length(3)]
Vec4 = Annotated[tuple[Real, Real, Real, Real], _length(4)]


class _Model(BaseModel):
    model_config = ConfigDict(
        extra="forbid", frozen=True, allow_inf_nan=False, validate_default=True
    )


class SimConfig(_Model):
    dt: PosReal = 0.0005  # [s] physics step
    friction: PosReal = 0.8  # simulated Coulomb friction
    noslip_iterations: Annotated[StrictInt, Field(ge=0)] = 20
    impratio: Annotated[float, Strict(), Field(ge=1)] = 10.0


class ControlConfig(_Model):
    dt: PosReal = 0.0025  # [s], a whole multiple of sim.dt


class BlocksConfig(_Model):
    count: Annotated[StrictInt, Field(ge=0)] = 20
    height: Vec2 = (0.02, 0.08)  # [m] min, max
    size: Vec2 = (0.15, 0.4)  # [m] min, max edge
    region: Vec4 = (0.5, 3.0, -0.6, 0.6)  # [m] x0, x1, y0, y1

    @model_validator(mode="after")
    def _ranges(self) -> BlocksConfig:
        lo, hi = self.height
        if not 0 <= lo <= hi:
            raise _Problem("height", list(self.height), "must be [min, max] with 0 <= min <= max")
        lo, hi = self.size
        if not 0 < lo <= hi:
            raise _Problem("size", list(self.size), "must be [min, max] with 0 < min <= max")
        x0, x1, y0, y1 = self.region
        if not (x0 < x1 and y0 < y1):
            allowed = "must be [x0, x1, y0, y1] with x0 < x1 and y0 < y1"
            raise _Problem("region", list(self.region), allowed)
        return self


class TerrainConfig(_Model):
    kind: Literal["flat", "slope", "blocks"] = "flat"
    slope_deg: Annotated[float, Strict(), Field(ge=0, lt=90)] = 0.0  # [deg]
    seed: StrictInt = 0
    blocks: BlocksConfig = BlocksConfig()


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


class ControllerConfig(_Model):
    mu: PosReal = 0.6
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
    solver: StrictStr = "piqp"
    # fast: pidexp.control.fast (Cholesky solves, kept piqp problem; the same results to 1e-9,
    # tests/test_fast_path.py); false runs the reference implementation of pidexp.control
    fast: StrictBool = True
    torso: TorsoImpedance = TorsoImpedance()
    swing: SwingImpedance = SwingImpedance()
    gravity_comp: GravityCompConfig = GravityCompConfig()
    model: ModelErrorConfig = ModelErrorConfig()
    estimator: EstimatorConfig = EstimatorConfig()

    @field_validator("solver")
    @classmethod
    def _solver(cls, value: str) -> str:
        available = _available_solvers()
        if value not in available:
            raise ValueError(f"must be a QP solver installed for qpsolvers: {', '.join(available)}")
        return value


class StanceConfig(_Model):
    swing_leg: Optional[Literal["LF", "RF", "LH", "RH"]] = None
    swing_lift: Vec3 = (0.0, 0.0, 0.10)  # [m] relative to the stance position
    swing_start: NonNegReal = 1.0  # [s]
    swing_time: PosReal = 1.0  # [s]
    torso_offset: Vec3 = (0.0, 0.0, 0.0)  # [m]
    torso_shift: Fraction = 1.0  # share of the way to the support triangle's centroid


Leg = Literal["LF", "RF", "LH", "RH"]


class WalkConfig(_Model):
    """The static walk of `scenario: walk` (pidexp.gait; values explained in docs/INTERFACES.md
    and docs/WALKING.md)."""

    velocity: Vec2 = (0.05, 0.0)  # [m/s] commanded body velocity, heading frame (x forward)
    yaw_rate: Real = 0.0  # [rad/s] commanded yaw rate
    sequence: tuple[Leg, Leg, Leg, Leg] = ("LH", "LF", "RH", "RF")
    start: NonNegReal = 0.5  # [s] standing before the first shift
    stride: PosReal = 0.4  # [m] longest stride of a foot per cycle (the timing law's cap)
    swing_acceleration: PosReal = 6.0  # [m/s^2] peak swing-foot acceleration (timing law)
    sway_acceleration: PosReal = 1.5  # [m/s^2] peak torso acceleration crossing over
    load_time: NonNegReal = 0.1  # [s] four feet down after a touch-down
    support_margin: NonNegReal = 0.05  # [m] centre of mass inside the support triangle
    knee_margin: Annotated[float, Strict(), Field(ge=0, lt=3.14)] = 0.5  # [rad] least bend
    height: Optional[PosReal] = None  # [m] torso above the stance plane (null: standing pose's)
    leash: PosReal = 0.1  # [m] largest lag of the torso behind the nominal path
    apex_height: PosReal = 0.08  # [m] above the higher of lift-off and foothold
    touchdown_speed: PosReal = 0.15  # [m/s] downward at the end of the swing and while searching
    touchdown_threshold: PosReal = 0.1  # [m/s] |v - v_des| of the swing foot that is a touch-down
    touchdown_tolerance: PosReal = 0.01  # [m] planned if within this of the planned height
    search_depth: PosReal = 0.1  # [m] searched below the planned foothold before giving up

    @field_validator("sequence")
    @classmethod
    def _every_leg_once(cls, value: tuple[str, ...]) -> tuple[str, ...]:
        if sorted(value) != sorted(("LF", "RF", "LH", "RH")):
            raise ValueError("must name each of LF, RF, LH, RH once")
        return value



class Disturbance(_Model):
    """A constant push applied during [start, start + duration)."""

    start: NonNegReal  # [s], < experiment duration
    duration: PosReal  # [s]
    force: Vec3 = (0.0, 0.0, 0.0)  # [N] world frame
    torque: Vec3 = (0.0, 0.0, 0.0)  # [Nm] world frame
    body: StrictStr = "base"
    offset: Vec3 = (0.0, 0.0, 0.0)  # [m] body frame


class PushTarget(_Model):
    """Where a random push acts: a robot body and a point on it (body frame)."""

    body: StrictStr = "base"
    offset: Vec3 = (0.0, 0.0, 0.0)  # [m] body frame


class RandomPushesConfig(_Model):
    """Seeded random pushes, one per equal slot of `window`, cycling through `targets`
    (expanded by `experiments.random_pushes.expand_random_pushes`)."""

    seed: Annotated[StrictInt, Field(ge=0)] = 0
    count: Annotated[StrictInt, Field(ge=0)] = 0
    window: tuple[NonNegReal, NonNegReal] = (1.0, 5.0)  # [s] first start, last end
    duration: tuple[PosReal, PosReal] = (0.3, 0.6)  # [s] min, max of each push
    force: tuple[NonNegReal, NonNegReal] = (20.0, 40.0)  # [N] min, max magnitude
    vertical: Fraction = 0.0  # largest |f_z| / |f|; the horizontal direction is uniform
    targets: tuple[PushTarget, ...] = (PushTarget(),)

    @model_validator(mode="after")
    def _ranges(self) -> RandomPushesConfig:
        for key in ("window", "duration", "force"):
            lo, hi = getattr(self, key)
            if hi < lo:
                raise _Problem(key, [lo, hi], "must be [min, max] with min <= max")
        if self.window[1] == self.window[0] and self.count:
            raise _Problem("window", list(self.window), "must have end > start")
        if not self.targets:
            raise _Problem("targets", [], "needs at least one target")
        return self


class Expectation(_Model):
    """``metric op value`` or ``metric op <other variant's metric>``."""

    metric: Annotated[StrictStr, Field(min_length=1)]
    variant: Optional[StrictStr] = None
    op: Literal["<", "<=", ">", ">=", "=="]
    value: Optional[Real] = None
    other: Optional[StrictStr] = None
    known_failure: Optional[StrictStr] = None
    description: StrictStr = ""

    @model_validator(mode="after")
    def _one_reference(self) -> Expectation:
        if (self.value is None) == (self.other is None):
            raise _Problem(
                "value", self.value, f"give exactly one of value or other (other={self.other!r})"
            )
        return self


class CameraConfig(_Model):
    """Render camera: MuJoCo's free camera, looking at the torso plus `lookat`."""

    distance: PosReal = 1.9  # [m] from the look-at point
    azimuth: Real = 135.0  # [deg] about world z, 0 looks along +x
    elevation: Annotated[float, Strict(), Field(ge=-90, le=90)] = -18.0  # [deg], < 0 from above
    lookat: Vec3 = (0.0, 0.0, -0.22)  # [m] offset from the torso position (world frame)


class RenderConfig(_Model):
    """Offscreen rendering (pidexp.render): snapshots and an optional video of the run."""

    enabled: StrictBool = False  # `pidexp run --render` sets it
    times: tuple[NonNegReal, ...] = ()  # [s] snapshot_<t>.png at these simulated times
    width: Annotated[StrictInt, Field(ge=16, le=4096)] = 640  # [px]
    height: Annotated[StrictInt, Field(ge=16, le=4096)] = 480  # [px]
    camera: CameraConfig = CameraConfig()
    video: Literal["none", "gif", "mp4"] = "none"
    fps: Annotated[float, Strict(), Field(gt=0, le=200)] = 20.0  # video frames per simulated s


class CIConfig(_Model):
    duration: PosReal = 2.0  # [s] horizon used by --quick


class SweepPlotConfig(_Model):
    """How `pidexp sweep` draws a study (pidexp.sweep_plots); keys are grid keys."""

    kind: Literal["polar", "lines", "region"] = "lines"
    x: Optional[StrictStr] = None  # lines / region: x axis; polar: a force-vector key
    y: Optional[StrictStr] = None  # lines: one line per value; region: y axis
    facet: Optional[StrictStr] = None  # one panel (row) per value
    metrics: tuple[StrictStr, ...] = ("cone_max_measured",)  # sweep.csv columns drawn


class PolarGrid(_Model):
    """Grid values of a 3-vector key in polar form: every magnitude x every direction."""

    magnitude: Annotated[list[NonNegReal], Field(min_length=1)]  # [N] (or the key's unit)
    direction_deg: Annotated[list[Real], Field(min_length=1)]  # [deg] from +x towards +y
    z: Real = 0.0

    def values(self) -> list[list[float]]:
        """[m cos(a), m sin(a), z] for every (magnitude, direction), rounded to 1e-9."""
        out = []
        for m in self.magnitude:
            for a in self.direction_deg:
                r = math.radians(a)
                out.append([round(m * math.cos(r), 9) + 0.0, round(m * math.sin(r), 9) + 0.0,
                            self.z])
        return out


class SweepConfig(_Model):
    """A study: the Cartesian product of `grid` (dotted key -> values), run by `pidexp sweep`."""

    grid: dict[StrictStr, Annotated[list[Any], Field(min_length=1)] | PolarGrid] = Field(
        default_factory=dict
    )
    plot: Optional[SweepPlotConfig] = None

    @model_validator(mode="after")
    def _plot_keys(self) -> SweepConfig:
        if self.plot is not None:
            for field in ("x", "y", "facet"):
                key = getattr(self.plot, field)
                if key is not None and key not in self.grid:
                    allowed = f"must be a key of sweep.grid: {', '.join(self.grid) or '(none)'}"
                    raise _Problem(("plot", field), key, allowed)
        return self


class ExperimentConfig(_Model):
    name: StrictStr
    description: StrictStr = ""
    scenario: StrictStr = "stand"
    figure: Optional[StrictStr] = None
    duration: PosReal = 6.0  # [s]
    variant: Optional[StrictStr] = None
    sim: SimConfig = SimConfig()
    control: ControlConfig = ControlConfig()
    terrain: TerrainConfig = TerrainConfig()
    controller: ControllerConfig = ControllerConfig()
    stance: StanceConfig = StanceConfig()
    walk: WalkConfig = WalkConfig()
    disturbances: tuple[Disturbance, ...] = ()
    random_pushes: RandomPushesConfig = RandomPushesConfig()
    expect: tuple[Expectation, ...] = ()
    variants: dict[StrictStr, dict[StrictStr, Any]] = Field(default_factory=dict)
    ci: CIConfig = CIConfig()
    render: RenderConfig = RenderConfig()
    sweep: SweepConfig = SweepConfig()

    @field_validator("name")
    @classmethod
    def _name(cls, value: str) -> str:
        if not _NAME.match(value) or value in (".", ".."):
            raise ValueError("must be a folder name: letters, digits, '_', '-', '.'")
        return value

    @field_validator("variants")
    @classmethod
    def _variants(cls, value: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
        for name, overrides in value.items():
            if not _VARIANT_NAME.match(name):
                raise _Problem((name,), name, "variant names use letters, digits, '_' and '-'")
            for key in _NOT_IN_VARIANTS:
                if key in overrides:
                    raise _Problem((name, key), overrides[key], "cannot be set by a variant")
        return value

    @model_validator(mode="after")
    def _cross_checks(self) -> ExperimentConfig:
        if self.duration < self.control.dt:
            allowed = f"must be at least one control period (control.dt = {self.control.dt})"
            raise _Problem("duration", self.duration, allowed)
        ratio = self.control.dt / self.sim.dt
        if ratio < 1 - DT_TOL or abs(ratio - round(ratio)) > DT_TOL * ratio:
            raise _Problem(
                "control.dt", self.control.dt, f"must be a whole multiple of sim.dt ({self.sim.dt})"
            )
        if ratio > MAX_SUBSTEPS * (1 + DT_TOL):
            allowed = f"must be >= control.dt / {MAX_SUBSTEPS} ({self.control.dt / MAX_SUBSTEPS:g})"
            raise _Problem("sim.dt", self.sim.dt, allowed)
        for i, push in enumerate(self.disturbances):
            if push.start >= self.duration:
                raise _Problem(
                    f"disturbances.{i}.start", push.start, f"must be < duration ({self.duration})"
                )
        if self.variants:
            names = sorted(self.variants)
            for i, e in enumerate(self.expect):
                if e.variant not in self.variants:
                    raise _Problem(f"expect.{i}.variant", e.variant, f"must be one of {names}")
                if e.other is not None and e.other not in self.variants:
                    raise _Problem(f"expect.{i}.other", e.other, f"must be one of {names}")
        return self


# ----------------------------------------------------------------------------- YAML


class _Loader(yaml.SafeLoader):
    """Safe YAML with YAML 1.2 floats (``1e-10`` is a number) and no duplicate keys."""

    def construct_mapping(self, node, deep=False):
        keys = [self.construct_object(k, deep=True) for k, _ in node.value]
        for key in keys:
            if keys.count(key) > 1:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r}", node.start_mark
                )
        return super().construct_mapping(node, deep=deep)


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+$"),
    list("-+0123456789."),
)


def _yaml_load(text: str, source: str) -> Any:
    try:
        return yaml.load(text, Loader=_Loader)  # noqa: S506 (a SafeLoader subclass)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1})" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise ConfigError(f"{source}: not valid YAML{where}: {_one_line(problem)}") from None


def _one_line(text: Any, limit: int = 200) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


# ----------------------------------------------------------------------------- errors


def _unwrap(tp: Any) -> Any:
    """The model / container type behind Annotated and Optional annotations."""
    while True:
        origin = typing.get_origin(tp)
        if origin is Annotated:
            tp = typing.get_args(tp)[0]
        elif origin in (typing.Union, types.UnionType):
            args = [a for a in typing.get_args(tp) if a is not type(None)]
            tp = args[0]
        else:
            return tp


def _is_model(tp: Any) -> bool:
    return isinstance(tp, type) and issubclass(tp, BaseModel)


def _schema_at(path: Iterable[Any]) -> Any:
    """Schema type at a data path; ``variants.<name>`` continues at the root."""
    tp: Any = ExperimentConfig
    parts = list(path)
    if len(parts) >= 2 and parts[0] == "variants":
        parts = parts[2:]
    for part in parts:
        tp = _unwrap(tp)
        if _is_model(tp):
            tp = tp.model_fields[part].annotation
        elif typing.get_origin(tp) in (list, tuple):
            tp = typing.get_args(tp)[0]
        elif typing.get_origin(tp) is dict:
            tp = typing.get_args(tp)[1]
        else:
            return None
    return _unwrap(tp)


def _dotted(parts: Iterable[Any]) -> str:
    """A key path for messages; odd keys (spaces, line breaks, ...) are quoted."""
    return ".".join(str(p) if _PLAIN_KEY.match(str(p)) else repr(str(p)) for p in parts)


def _unknown_key(key: Any, model: Any) -> str:
    fields = sorted(model.model_fields) if _is_model(model) else []
    close = difflib.get_close_matches(str(key), fields, n=1)
    hint = f"did you mean '{close[0]}'?" if close else "allowed: " + ", ".join(fields)
    return f"unknown key {str(key)!r} ({hint})"


_ALLOWED = {
    "greater_than": "must be > {gt}",
    "greater_than_equal": "must be >= {ge}",
    "less_than": "must be < {lt}",
    "less_than_equal": "must be <= {le}",
    "literal_error": "must be one of {expected}",
    "finite_number": "must be a finite number",
    "float_type": "must be a number",
    "int_type": "must be an integer",
    "bool_type": "must be true or false",
    "string_type": "must be a string",
    "string_too_short": "must not be empty",
    "list_type": "must be a list",
    "tuple_type": "must be a list",
    "dict_type": "must be a mapping",
    "model_type": "must be a mapping",
    "model_attributes_type": "must be a mapping",
    "too_short": "must have at least {min_length} items",
    "too_long": "must have at most {max_length} items",
}


def _show(value: Any) -> str:
    return _one_line(repr(value), 60)


def _format(source: str, err: Mapping[str, Any], prefix: tuple = ()) -> str:
    loc = tuple(p for p in err["loc"] if p != "[key]")
    kind, ctx = err["type"], err.get("ctx") or {}
    exc = ctx.get("error")
    if isinstance(exc, _Problem):
        parts = exc.path if isinstance(exc.path, tuple) else tuple(exc.path.split("."))
        path = _dotted(prefix + loc + parts)
        return f"{source}: {path}: {_show(exc.value)}: {exc.allowed}"
    path = _dotted(prefix + loc) or "<top level>"
    if kind == "extra_forbidden":
        return f"{source}: {path}: {_unknown_key(loc[-1], _schema_at(loc[:-1]))}"
    if kind == "missing":
        return f"{source}: {path}: missing: required key"
    if kind == "value_error":
        allowed = str(exc) if exc is not None else err["msg"]
    elif kind in _ALLOWED:
        try:
            allowed = _ALLOWED[kind].format(**ctx)
        except (KeyError, IndexError):
            allowed = err["msg"]
    else:
        allowed = err["msg"][:1].lower() + err["msg"][1:]
    return f"{source}: {path}: {_show(err.get('input'))}: {allowed}"


def _validate(data: Any, source: str, prefix: tuple = ()) -> ExperimentConfig:
    try:
        return ExperimentConfig.model_validate(data)
    except ValidationError as exc:
        errors = exc.errors()
        more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
        raise ConfigError(_format(source, errors[0], prefix) + more) from None


# ----------------------------------------------------------------------------- overrides


def _parse_override(item: str) -> tuple[list[str], Any]:
    key, sep, text = item.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ConfigError(f"--set {item!r}: expected dotted.key=value")
    parts = key.split(".")
    if any(p == "" for p in parts):
        raise ConfigError(f"--set {item!r}: empty part in key {key!r}")
    return parts, _yaml_load(text, f"--set {key}")


def apply_overrides(data: dict, overrides: Iterable[str]) -> dict:
    """Apply ``dotted.key=value`` overrides (values parsed as YAML) to a copy of data.

    Integer parts index lists (``disturbances.0.force=[0,80,0]``; the index one past
    the end appends an item); ``variants.<name>.<key>`` sets a key of a variant.
    A key that is not in the schema is a :class:`ConfigError`.
    """
    data = copy.deepcopy(data)
    for item in overrides:
        parts, value = _parse_override(item)
        node: Any = data
        for i, part in enumerate(parts):
            here = ".".join(parts[:i]) or "<top level>"
            last = i == len(parts) - 1
            if isinstance(node, list):
                if not part.isdigit() or int(part) > len(node):
                    raise ConfigError(
                        f"--set {item}: {here} is a list of {len(node)}: "
                        f"'{part}' must be an index 0..{len(node)}"
                    )
                index = int(part)
                if index == len(node):
                    node.append({})
                if last:
                    node[index] = value
                else:
                    node = node[index]
                continue
            if not isinstance(node, dict):
                raise ConfigError(f"--set {item}: {here} is {_show(node)}, not a mapping")
            schema = _schema_at(parts[:i])
            in_variant_names = i == 1 and parts[0] == "variants"
            if _is_model(schema) and part not in schema.model_fields:
                key = _dotted(parts[: i + 1])
                raise ConfigError(f"--set {item}: {key}: {_unknown_key(part, schema)}")
            if not _is_model(schema) and not in_variant_names:
                raise ConfigError(f"--set {item}: {here} has no key '{part}'")
            if last:
                node[part] = value
                continue
            if node.get(part) is None:
                node[part] = _missing_container(data, parts[: i + 1])
            node = node[part]
    return data


def _missing_container(data: dict, path: list[str]) -> Any:
    """What an override writes into a missing key: lists start from their default.

    Inside ``variants.<name>`` the base config's list is the default.
    """
    schema = _schema_at(path)
    if typing.get_origin(schema) not in (list, tuple):
        return {}
    if path[0] == "variants" and len(path) > 2:
        try:
            return copy.deepcopy(_get(data, path[2:]))
        except (KeyError, IndexError, TypeError, ValueError):
            path = path[2:]
    parent = _schema_at(path[:-1])
    if _is_model(parent):
        field = parent.model_fields[path[-1]]
        if not field.is_required():
            default = field.get_default(call_default_factory=True)
            return TypeAdapter(field.annotation).dump_python(default, mode="json")
    return []


def _get(node: Any, path: list[str]) -> Any:
    for part in path:
        node = node[int(part)] if isinstance(node, list) else node[part]
    return node


# ----------------------------------------------------------------------------- loading


def load_config_dict(data: Any, source: str, overrides: Iterable[str] = ()) -> ExperimentConfig:
    """Validate a config mapping (as read from YAML) after applying overrides.

    ``name`` defaults to the stem of source. Every variant is resolved once so that
    its errors are reported now, named ``variants.<name>.<key>``.
    """
    if data is None:
        raise ConfigError(f"{source}: empty config: expected a mapping of config keys")
    if not isinstance(data, dict):
        kind = type(data).__name__
        raise ConfigError(f"{source}: top level is {kind}: expected a mapping of config keys")
    data = apply_overrides(data, overrides)
    if "name" not in data and _NAME.match(Path(source).stem):
        data["name"] = Path(source).stem
    cfg = _validate(data, source)
    _resolve_variants(cfg, source)
    return cfg


def load_config(path: str | Path, overrides: Iterable[str] = ()) -> ExperimentConfig:
    """Read, override and validate one experiment YAML file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise ConfigError(f"{path}: is a folder, not a config file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read: {_one_line(exc)}") from None
    return load_config_dict(_yaml_load(text, str(path)), str(path), overrides)


def dump_config(cfg: ExperimentConfig) -> str:
    """Fully resolved YAML that :func:`load_config` reads back to an equal config."""
    return yaml.safe_dump(cfg.model_dump(mode="json"), sort_keys=False, allow_unicode=True)


# ----------------------------------------------------------------------------- variants


def _deep_merge(base: dict, overrides: Mapping) -> dict:
    merged = dict(base)
    for key, value in overrides.items():
        if isinstance(value, Mapping) and isinstance(merged.get(key), dict):
            merged[key] = _deep_merge(merged[key], value)
        else:
            merged[key] = copy.deepcopy(value)
    return merged


def _resolve_variants(cfg: ExperimentConfig, source: str) -> dict[str, ExperimentConfig]:
    if not cfg.variants:
        return {"default": cfg}
    base = cfg.model_dump(mode="json")
    base["variants"] = {}
    resolved = {}
    for name, overrides in cfg.variants.items():
        data = _deep_merge(base, overrides)
        data["variant"] = name
        resolved[name] = _validate(data, source, prefix=("variants", name))
    return resolved


def variant_configs(cfg: ExperimentConfig, source: str = "<config>") -> dict[str, ExperimentConfig]:
    """One resolved config per variant (``variants == {}``, ``variant`` set to its name).

    A config without variants yields ``{"default": cfg}``.
    """
    return _resolve_variants(cfg, source)


def select_variant(cfg: ExperimentConfig, name: str) -> ExperimentConfig:
    """The resolved config of one variant; ExperimentError lists the available ones."""
    configs = variant_configs(cfg)
    if name not in configs:
        raise ExperimentError(
            f"{cfg.name}: no variant '{name}' (available: {', '.join(configs)})"
        )
    return configs[name]


def with_duration(cfg: ExperimentConfig, duration: float) -> ExperimentConfig:
    """The config with a new duration [s]; pushes starting at or after it are dropped.

    Variants' own ``duration`` overrides are removed and their ``disturbances``
    overrides filtered the same way, so every variant runs the new horizon.
    """
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0):
        raise ConfigError(f"duration: {_show(duration)}: must be a finite number > 0")

    def keep(pushes: Any) -> Any:
        if not isinstance(pushes, list):
            return pushes
        return [p for p in pushes if not (isinstance(p, dict) and p.get("start", 0) >= duration)]

    data = cfg.model_dump(mode="json")
    data["duration"] = duration
    data["disturbances"] = keep(data["disturbances"])
    for overrides in data["variants"].values():
        overrides.pop("duration", None)
        if "disturbances" in overrides:
            overrides["disturbances"] = keep(overrides["disturbances"])
    return load_config_dict(data, f"{cfg.name} (duration {duration})")


def quick(cfg: ExperimentConfig) -> ExperimentConfig:
    """The config at the short CI horizon ``ci.duration`` (see :func:`with_duration`)."""
    return with_duration(cfg, cfg.ci.duration)
