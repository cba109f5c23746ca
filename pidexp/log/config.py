"""Config section of the run's logs: the rates of the MCAP's 3D channels."""

from __future__ import annotations

from typing import Annotated

from pydantic import Field, Strict

from pidexp.fields import _Model

Rate = Annotated[float, Strict(), Field(gt=0, le=10_000)]  # [Hz]


class LogConfig(_Model):
    tf_rate: Rate = 100.0  # [Hz] /tf and /joint_states (at most one per control tick)
    forces_rate: Rate = 25.0  # [Hz] /scene/forces
    robot_rate: Rate = 1.0  # [Hz] /scene/robot (static geometry, repeated for seeking)
