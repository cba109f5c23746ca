"""Config section of the run's logs: the rates of the MCAP's 3D channels, and where the
files are written (a writer process of the run, or the run's own thread)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, Strict

from pidexp.fields import _Model

Rate = Annotated[float, Strict(), Field(gt=0, le=10_000)]  # [Hz]


class LogConfig(_Model):
    tf_rate: Rate = 100.0  # [Hz] /tf and /joint_states (at most one per control tick)
    forces_rate: Rate = 25.0  # [Hz] /scene/forces
    robot_rate: Rate = 1.0  # [Hz] /scene/robot (static geometry, repeated for seeking)
    # process: a writer process of the run writes timeseries.csv and run.mcap from the
    # finished blocks (pidexp.log.writer); inline: the run's own thread does
    writer: Literal["process", "inline"] = "process"
