"""The shared pydantic base of every config section, its field types and tolerances.

Each subsystem declares its own section next to its code (`pidexp.sim.config`,
`pidexp.control.config`, `pidexp.gait.config`); `pidexp.config.schema` composes them
into `ExperimentConfig`. This module lives outside `pidexp.config` so that a section
does not import the package that imports it.
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, Strict

Real = Annotated[float, Strict()]
PosReal = Annotated[float, Strict(), Field(gt=0)]
NonNegReal = Annotated[float, Strict(), Field(ge=0)]
Fraction = Annotated[float, Strict(), Field(ge=0, le=1)]

MATRIX_TOL = 1e-9  # relative tolerance of the symmetry and PSD checks
DT_TOL = 1e-9  # relative tolerance of "control.dt is a whole multiple of sim.dt"
MAX_SUBSTEPS = 10_000  # physics steps per control tick: more is a typo, not an experiment
MAX_DURATION = 3600.0  # [s] simulated per run (the shipped figures need at most 15 s)
MAX_TICKS = 2_000_000  # control ticks per run (an hour at control.dt = 2.5 ms is 1.44 M)
MAX_ITEMS = 1000  # pushes, random pushes, blocks, expectations, snapshot times per config
MAX_NAME = 100  # characters of an experiment or variant name (a folder name)
Seed = Annotated[int, Strict(), Field(ge=0, lt=2**64)]  # numpy's default_rng takes >= 0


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


