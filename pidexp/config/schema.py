"""The experiment config tree: `ExperimentConfig` and its experiment-level sections
(expectations, CI horizon, rendering, sweeps), composed from the subsystems' sections.

The schema is the one in ``docs/INTERFACES.md``. An experiment file states only
what differs from the defaults.
"""

from __future__ import annotations

import math
import re
from typing import Annotated, Any, Literal, Optional, Union

from pydantic import (
    BaseModel,
    Discriminator,
    Field,
    Strict,
    StrictBool,
    StrictInt,
    StrictStr,
    Tag,
    field_validator,
    model_validator,
)

from pidexp.config.limits import check_limits
from pidexp.control.config import ControllerConfig
from pidexp.fields import (
    DT_TOL,
    MAX_DURATION,
    MAX_ITEMS,
    MAX_NAME,
    MAX_SUBSTEPS,
    MAX_TICKS,
    NonNegReal,
    PosReal,
    Real,
    Vec3,
    _Model,
    _Problem,
)
from pidexp.gait.config import SHORTEST_PHASE, StanceConfig, WalkConfig
from pidexp.log.config import LogConfig
from pidexp.sim.config import (
    ControlConfig,
    Disturbance,
    RandomPushesConfig,
    SimConfig,
    TerrainConfig,
)

# \Z, not $: "$" also matches before a trailing line break ("a\n" is no folder name)
_NAME = re.compile(rf"[A-Za-z0-9_][A-Za-z0-9_.-]{{0,{MAX_NAME - 1}}}\Z")
_VARIANT_NAME = re.compile(rf"[A-Za-z0-9_-]{{1,{MAX_NAME}}}\Z")
MAX_VARIANTS = 100  # variants per experiment (each is a run)
MAX_GRID_VALUES = 1000  # values of one sweep grid key (the plan's size is capped apart)
Items = Field(max_length=MAX_ITEMS)
_NOT_IN_VARIANTS = ("name", "variant", "variants", "expect", "sweep")


class Expectation(_Model):
    """``metric op value`` or ``metric op <other variant's metric>``."""

    metric: Annotated[StrictStr, Field(min_length=1)]
    variant: Optional[StrictStr] = None
    op: Literal["<", "<=", ">", ">=", "=="]
    value: Optional[Real] = None
    other: Optional[StrictStr] = None
    known_failure: Optional[StrictStr] = None
    description: StrictStr = ""
    # [s] when the event the claim is about happens (a push's start, a ramp's end); a run
    # whose horizon ends before it does not judge the claim (`--duration`, `--quick`:
    # `pidexp.config.variants.with_duration` sets it from the pushes it drops)
    after: Optional[NonNegReal] = None
    # the claim is about the whole run (a distance walked, a yaw turned, no fall on the
    # field): a shorter run (`--duration`, `--quick`) does not judge it
    whole_run: StrictBool = False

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
    """Offscreen rendering (pidexp.tools.render): snapshots and an optional video of the run."""

    enabled: StrictBool = False  # `pidexp run --render` sets it
    times: Annotated[tuple[NonNegReal, ...], Items] = ()  # [s] snapshot_<t>.png at these times
    width: Annotated[StrictInt, Field(ge=16, le=4096)] = 640  # [px]
    height: Annotated[StrictInt, Field(ge=16, le=4096)] = 480  # [px]
    camera: CameraConfig = CameraConfig()
    video: Literal["none", "gif", "mp4"] = "none"
    fps: Annotated[float, Strict(), Field(gt=0, le=200)] = 20.0  # video frames per simulated s


class CIConfig(_Model):
    duration: PosReal = 2.0  # [s] horizon used by --quick


class SweepPlotConfig(_Model):
    """How `pidexp sweep` draws a study (pidexp.figures.sweep; the controller comparisons'
    kinds in pidexp.figures.comparison); keys are grid keys."""

    kind: Literal["polar", "lines", "region", "held_polar", "pairs", "bars"] = "lines"
    x: Optional[StrictStr] = None  # lines / region: x axis; polar: a force-vector key
    y: Optional[StrictStr] = None  # lines: one line per value; region: y axis
    facet: Optional[StrictStr] = None  # one panel (row) per value
    metrics: tuple[StrictStr, ...] = ("cone_max_measured",)  # metrics drawn (sweep.csv columns)


GridList = Annotated[list[Any], Field(min_length=1, max_length=MAX_GRID_VALUES)]


class RangeGrid(_Model):
    """Uniform grid values ``start, start + step, ...`` up to ``stop`` (included when it lies
    on the grid), rounded to 1e-9."""

    start: Real
    stop: Real
    step: PosReal

    @model_validator(mode="after")
    def _order(self) -> RangeGrid:
        if self.stop < self.start:
            raise _Problem("stop", self.stop, f"must be >= start ({self.start})")
        if (self.stop - self.start) / self.step >= MAX_GRID_VALUES:
            raise _Problem("step", self.step, f"gives more than {MAX_GRID_VALUES} values")
        return self

    def values(self) -> list[float]:
        n = math.floor((self.stop - self.start) / self.step + 1e-9) + 1
        return [round(self.start + i * self.step, 9) + 0.0 for i in range(n)]


def _grid_kind(value: Any) -> str:
    """Which form a grid value takes, so that an error names that form's problem."""
    if isinstance(value, dict):
        return "<cases>" if "cases" in value else "<polar>" if "magnitude" in value else "<range>"
    if isinstance(value, BaseModel):
        return {RangeGrid: "<range>", PolarGrid: "<polar>", CaseGrid: "<cases>"}.get(
            type(value), "<other>")
    return "<list>"


def _one_of(*forms: tuple[Any, str]) -> Any:
    """A union of grid-value forms picked by `_grid_kind` (tagged: one form's error only;
    error paths drop the ``<tag>``)."""
    return Annotated[Union[tuple(Annotated[t, Tag(tag)] for t, tag in forms)],
                     Discriminator(_grid_kind)]


AxisValues = _one_of((Annotated[list[Real], Field(min_length=1, max_length=MAX_GRID_VALUES)],
                      "<list>"), (RangeGrid, "<range>"))


def axis_values(values: Any) -> list:
    """The values of a list or a RangeGrid."""
    return values.values() if isinstance(values, RangeGrid) else list(values)


class PolarGrid(_Model):
    """Grid values of a 3-vector key in polar form: every magnitude x every direction."""

    magnitude: _one_of((Annotated[list[NonNegReal], Field(min_length=1,
                                                          max_length=MAX_GRID_VALUES)], "<list>"),
                       (RangeGrid, "<range>"))  # [N] (the key's unit)
    direction_deg: AxisValues  # [deg] from +x towards +y
    z: Real = 0.0

    def values(self) -> list[list[float]]:
        """[m cos(a), m sin(a), z] for every (magnitude, direction), rounded to 1e-9."""
        return [polar_vector(m, a, self.z) for m in axis_values(self.magnitude)
                for a in axis_values(self.direction_deg)]


def polar_vector(magnitude: float, direction_deg: float, z: float = 0.0) -> list[float]:
    """[m cos(a), m sin(a), z], rounded to 1e-9 (so that 90 deg gives an exact 0 in x)."""
    r = math.radians(direction_deg)
    return [round(magnitude * math.cos(r), 9) + 0.0, round(magnitude * math.sin(r), 9) + 0.0, z]


class CaseGrid(_Model):
    """A categorical axis: each case, by its label, sets one or more dotted keys."""

    cases: Annotated[dict[StrictStr, dict[StrictStr, Any]],
                     Field(min_length=1, max_length=MAX_GRID_VALUES)]


GridValues = _one_of((GridList, "<list>"), (RangeGrid, "<range>"), (PolarGrid, "<polar>"),
                     (CaseGrid, "<cases>"))


class AxisLabel(_Model):
    """How a map's plots and region lines name an axis (``floor friction``, ``slope`` in °)."""

    label: StrictStr
    unit: StrictStr = ""


class SliceConfig(_Model):
    """One 2-D slice of a claim map (`pidexp.analysis.regions`): a grid over its axes (a key,
    or a polar key's ``<key>@magnitude`` and ``<key>@direction``), the other parameters
    fixed by `set` (dotted key -> value, applied before the grid)."""

    title: StrictStr = ""  # the slice's panel title (its name when empty)
    grid: Annotated[dict[StrictStr, GridValues], Field(min_length=1)]
    set: dict[StrictStr, Any] = Field(default_factory=dict)
    x: StrictStr  # the axis whose intervals the region states; `refine` adds points along it
    y: Optional[StrictStr] = None  # the other axis (a region line per value)

    @model_validator(mode="after")
    def _axes(self) -> SliceConfig:
        names = slice_axis_names(self.grid)
        for field in ("x", "y"):
            key = getattr(self, field)
            if key is not None and key not in names:
                raise _Problem(field, key, f"must be an axis of the slice's grid: {', '.join(names)}")
        if self.y == self.x:
            raise _Problem("y", self.y, "must differ from x")
        return self


def slice_axis_names(grid: dict[str, Any]) -> list[str]:
    """The axes of a slice's grid: each key, a polar key as two (``@magnitude``, ``@direction``)."""
    names = []
    for key, values in grid.items():
        names += [f"{key}@magnitude", f"{key}@direction"] if isinstance(values, PolarGrid) else [key]
    return names


class SweepConfig(_Model):
    """A study run by `pidexp sweep`: the Cartesian product of `grid` (dotted key -> values),
    or a claim map: `slices`, each its own grid, and the region where every expectation holds.
    """

    grid: dict[StrictStr, _one_of((GridList, "<list>"), (RangeGrid, "<range>"),
                                  (PolarGrid, "<polar>"))] = Field(default_factory=dict)
    plot: Optional[SweepPlotConfig] = None
    # when a run holds (sweep.csv's `holds`, the plot): pidexp.analysis.holds.RULES
    holds: Literal["standing", "claims"] = "standing"
    slices: Annotated[dict[StrictStr, SliceConfig], Field(max_length=MAX_VARIANTS)] = Field(
        default_factory=dict)
    # a second pass at the midpoints between x-neighbours whose claims differ
    refine: StrictBool = False
    figure: Optional[StrictStr] = None  # the experiment whose claims the map locates
    axes: dict[StrictStr, AxisLabel] = Field(default_factory=dict)  # axis -> its label

    @model_validator(mode="after")
    def _plot_keys(self) -> SweepConfig:
        if self.slices:
            for field in ("grid", "plot"):
                if getattr(self, field):
                    allowed = "a claim map (sweep.slices) has no grid or plot of its own"
                    raise _Problem(field, "...", allowed)
            for name in self.slices:
                if not _VARIANT_NAME.match(name):
                    raise _Problem(("slices", name), name, "slice names use letters, digits, '_', '-'")
        if self.plot is not None:
            for field in ("x", "y", "facet"):
                key = getattr(self.plot, field)
                if key is not None and key not in self.grid:
                    allowed = f"must be a key of sweep.grid: {', '.join(self.grid) or '(none)'}"
                    raise _Problem(("plot", field), key, allowed)
        return self


def _real(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


class ExperimentConfig(_Model):
    name: StrictStr
    description: StrictStr = ""
    scenario: StrictStr = "stand"
    figure: Optional[StrictStr] = None
    duration: Annotated[PosReal, Field(le=MAX_DURATION)] = 6.0  # [s]
    variant: Optional[StrictStr] = None
    sim: SimConfig = SimConfig()
    control: ControlConfig = ControlConfig()
    terrain: TerrainConfig = TerrainConfig()
    controller: ControllerConfig = ControllerConfig()
    stance: StanceConfig = StanceConfig()
    walk: WalkConfig = WalkConfig()
    disturbances: Annotated[tuple[Disturbance, ...], Items] = ()
    random_pushes: RandomPushesConfig = RandomPushesConfig()
    expect: Annotated[tuple[Expectation, ...], Items] = ()
    variants: Annotated[dict[StrictStr, dict[StrictStr, Any]], Field(max_length=MAX_VARIANTS)] = (
        Field(default_factory=dict)
    )
    ci: CIConfig = CIConfig()
    render: RenderConfig = RenderConfig()
    log: LogConfig = LogConfig()
    sweep: SweepConfig = SweepConfig()

    @model_validator(mode="before")
    @classmethod
    def _tied_mu(cls, data: Any) -> Any:
        """``controller.mu = controller.mu_fraction * sim.friction`` when the fraction is given
        (the QP's friction then follows the floor's: a sweep over sim.friction moves both)."""
        if not isinstance(data, dict) or not isinstance(data.get("controller"), dict):
            return data
        controller = data["controller"]
        fraction = controller.get("mu_fraction")
        if fraction is None:
            return data
        if controller.get("mu") is not None:
            allowed = "is derived from controller.mu_fraction: give one of them (mu_fraction: null)"
            raise _Problem(("controller", "mu"), controller["mu"], allowed)
        sim = data.get("sim")
        friction = sim.get("friction") if isinstance(sim, dict) else None
        friction = SimConfig.model_fields["friction"].default if friction is None else friction
        if not all(_real(v) and v > 0 for v in (fraction, friction)):
            return data  # the fields' own checks name the bad value
        mu = round(float(fraction * friction), 12)  # 0.9 x 0.4 is 0.36, not 0.36000000000000004
        return {**data, "controller": {**controller, "mu": mu}}

    @field_validator("name")
    @classmethod
    def _name(cls, value: str) -> str:
        if not _NAME.match(value) or value in (".", ".."):
            raise ValueError(
                f"must be a folder name: up to {MAX_NAME} letters, digits, '_', '-', '.'"
            )
        return value

    @field_validator("variants")
    @classmethod
    def _variants(cls, value: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
        for name, overrides in value.items():
            if not _VARIANT_NAME.match(name):
                allowed = f"variant names use up to {MAX_NAME} letters, digits, '_' and '-'"
                raise _Problem((name,), name, allowed)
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
        if self.duration / self.control.dt > MAX_TICKS:
            allowed = f"must be <= {MAX_TICKS} control periods ({MAX_TICKS * self.control.dt:g} s)"
            raise _Problem("duration", self.duration, allowed)
        if self.scenario == "walk" and self.control.dt > SHORTEST_PHASE:
            # the walk's phase times come from its timing law (pidexp.gait.timing): no shift
            # or swing is shorter than SHORTEST_PHASE, whatever the command
            allowed = f"must be <= {SHORTEST_PHASE} s for a walk (its shortest phase)"
            raise _Problem("control.dt", self.control.dt, allowed)
        periods = []
        if self.stance.swing_leg is not None:
            periods.append("stance.swing_time")
        for key in periods:
            section, field = key.split(".")
            value = getattr(getattr(self, section), field)
            if value < self.control.dt:  # the gait divides by them: shorter is no motion
                allowed = f"must be at least one control period (control.dt = {self.control.dt})"
                raise _Problem(key, value, allowed)
        check_limits(self)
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
        elif self.variant is None:  # not one variant of a config: a claim about one is unjudged
            for i, key, name in ((i, k, getattr(e, k)) for i, e in enumerate(self.expect)
                                 for k in ("variant", "other") if getattr(e, k) is not None):
                raise _Problem(f"expect.{i}.{key}", name, "names a variant, but there are none")
        return self

