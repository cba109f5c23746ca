"""Config sections of the simulation: physics and control periods, terrain, pushes."""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import Field, Strict, StrictInt, StrictStr, model_validator

from pidexp.fields import (
    DT_TOL,
    MAX_ITEMS,
    Seed,
    Fraction,
    NonNegReal,
    PosReal,
    Vec2,
    Vec3,
    Vec4,
    _Model,
    _Problem,
)


class SimConfig(_Model):
    """The physics: its step (a whole number of steps per second: the run's time is its
    count of steps over that `rate`), friction and MuJoCo's solver settings."""

    dt: PosReal = 0.0005  # [s] physics step, 1 / an integer
    friction: PosReal = 0.8  # simulated Coulomb friction
    noslip_iterations: Annotated[StrictInt, Field(ge=0, le=1000)] = 20
    impratio: Annotated[float, Strict(), Field(ge=1)] = 10.0

    @model_validator(mode="after")
    def _whole_rate(self) -> SimConfig:
        per_second = 1.0 / self.dt
        if round(per_second) < 1 or abs(per_second - round(per_second)) > DT_TOL * per_second:
            raise _Problem("dt", self.dt, "must be 1 / a whole number of steps per second "
                                          "(e.g. 0.0005 = 1 / 2000)")
        return self

    @property
    def rate(self) -> int:
        """Physics steps per second [1/s] (1 / dt, an integer)."""
        return round(1.0 / self.dt)


class ControlConfig(_Model):
    dt: PosReal = 0.0025  # [s], a whole multiple of sim.dt


class BlocksConfig(_Model):
    count: Annotated[StrictInt, Field(ge=0, le=MAX_ITEMS)] = 20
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
    seed: Seed = 0
    blocks: BlocksConfig = BlocksConfig()



class Disturbance(_Model):
    """A push acting during [start, start + duration): a step (constant), or, with `rise` /
    `fall`, ramped linearly from zero over its first `rise` seconds and back to zero over
    its last `fall` seconds (a short step is an impulse)."""

    start: NonNegReal  # [s], < experiment duration
    duration: PosReal  # [s]
    force: Vec3 = (0.0, 0.0, 0.0)  # [N] world frame, at full size
    torque: Vec3 = (0.0, 0.0, 0.0)  # [Nm] world frame, at full size
    body: StrictStr = "base"
    offset: Vec3 = (0.0, 0.0, 0.0)  # [m] body frame
    rise: NonNegReal = 0.0  # [s] linear ramp from zero at the start
    fall: NonNegReal = 0.0  # [s] linear ramp to zero at the end

    @model_validator(mode="after")
    def _ramps(self) -> Disturbance:
        if self.rise + self.fall > self.duration * (1 + 1e-12):
            allowed = f"rise + fall must be <= duration ({self.duration})"
            raise _Problem("fall" if self.fall else "rise", self.fall or self.rise, allowed)
        return self


class PushTarget(_Model):
    """Where a random push acts: a robot body (or `swing`, the swing leg's foot) and a point
    on it (body frame); `scale` multiplies the magnitudes drawn for it."""

    body: StrictStr = "base"
    offset: Vec3 = (0.0, 0.0, 0.0)  # [m] body frame
    scale: NonNegReal = 1.0  # the drawn magnitude times this


class RandomPushesConfig(_Model):
    """Seeded random pushes, one per equal slot of `window`, cycling through `targets`
    (expanded by `pidexp.sim.pushes.expand_random_pushes`)."""

    seed: Seed = 0
    count: Annotated[StrictInt, Field(ge=0, le=MAX_ITEMS)] = 0
    window: tuple[NonNegReal, NonNegReal] = (1.0, 5.0)  # [s] first start, last end
    duration: tuple[PosReal, PosReal] = (0.3, 0.6)  # [s] min, max of each push
    force: tuple[NonNegReal, NonNegReal] = (20.0, 40.0)  # [N] min, max magnitude
    vertical: Fraction = 0.0  # largest |f_z| / |f|; the horizontal direction is uniform
    targets: Annotated[tuple[PushTarget, ...], Field(max_length=MAX_ITEMS)] = (PushTarget(),)

    @model_validator(mode="after")
    def _ranges(self) -> RandomPushesConfig:
        for key in ("window", "duration", "force"):
            lo, hi = getattr(self, key)
            if hi < lo:
                raise _Problem(key, [lo, hi], "must be [min, max] with min <= max")
        if self.window[1] == self.window[0] and self.count:
            raise _Problem("window", list(self.window), "must have end > start")
        slot = (self.window[1] - self.window[0]) / self.count if self.count else math.inf
        if self.duration[1] > slot:  # each push lies in its own slot: longer ones do not fit
            raise _Problem("duration", list(self.duration),
                           f"the longest must fit one slot of the window (window / count = "
                           f"{slot:g} s)")
        if not self.targets:
            raise _Problem("targets", [], "needs at least one target")
        return self


