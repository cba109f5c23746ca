"""Config sections of the gait: the three-legged stance and the static walk."""

from __future__ import annotations

from typing import Annotated, Literal, Optional

from pydantic import Field, Strict, field_validator

from pidexp.fields import Fraction, NonNegReal, PosReal, Real, Vec2, Vec3, _Model


class StanceConfig(_Model):
    swing_leg: Optional[Literal["LF", "RF", "LH", "RH"]] = None
    swing_lift: Vec3 = (0.0, 0.0, 0.10)  # [m] relative to the stance position
    swing_start: NonNegReal = 1.0  # [s]
    swing_time: PosReal = 1.0  # [s]
    torso_offset: Vec3 = (0.0, 0.0, 0.0)  # [m]
    torso_shift: Fraction = 1.0  # share of the way to the support triangle's centroid


Leg = Literal["LF", "RF", "LH", "RH"]
SHORTEST_PHASE = 0.05  # [s] the walk's timing law never plans a shift or swing shorter


class WalkConfig(_Model):
    """The static walk of `scenario: walk` (pidexp.gait; values explained in docs/INTERFACES.md
    and docs/WALKING.md)."""

    velocity: Vec2 = (0.1, 0.0)  # [m/s] commanded body velocity, heading frame (x forward)
    yaw_rate: Real = 0.0  # [rad/s] commanded yaw rate
    sequence: tuple[Leg, Leg, Leg, Leg] = ("LH", "LF", "RH", "RF")
    start: NonNegReal = 0.5  # [s] standing before the first shift
    stride: PosReal = 0.45  # [m] longest stride of a foot per cycle (the timing law's cap)
    swing_acceleration: PosReal = 12.0  # [m/s^2] peak swing-foot acceleration (timing law)
    sway_acceleration: PosReal = 1.5  # [m/s^2] peak torso acceleration crossing over
    load_time: NonNegReal = 0.1  # [s] four feet down after a touch-down
    support_margin: NonNegReal = 0.05  # [m] centre of mass inside the support triangle
    knee_margin: Annotated[float, Strict(), Field(ge=0, lt=3.14)] = 0.6  # [rad] least bend
    height: Optional[PosReal] = None  # [m] torso above the stance plane (null: standing pose's)
    leash: PosReal = 0.1  # [m] largest lag of the feet behind the nominal path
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



