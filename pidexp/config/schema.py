"""The experiment config tree: `ExperimentConfig` and its experiment-level sections
(expectations, CI horizon, rendering, sweeps), composed from the subsystems' sections.

The schema is the one in ``docs/INTERFACES.md``. An experiment file states only
what differs from the defaults.
"""

from __future__ import annotations

import math
import re
from typing import Annotated, Any, Literal, Optional

from pydantic import (
    Field,
    Strict,
    StrictBool,
    StrictInt,
    StrictStr,
    field_validator,
    model_validator,
)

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
    """How `pidexp sweep` draws a study (pidexp.figures.sweep); keys are grid keys."""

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

    grid: dict[
        StrictStr, Annotated[list[Any], Field(min_length=1, max_length=MAX_GRID_VALUES)] | PolarGrid
    ] = Field(default_factory=dict)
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

