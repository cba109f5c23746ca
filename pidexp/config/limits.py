"""Values that are valid alone but not with the rest of the config, refused by name
rather than silently changed where they are used (docs/INTERFACES.md, "No silent clamps").

- ``log.tf_rate``, ``log.forces_rate``, ``log.robot_rate`` [Hz]: the MCAP's channels are
  written at most once per control tick, so a rate above the control rate (1 / control.dt)
  would be written at the control rate;
- ``render.fps`` (with a video; these two only when ``render.enabled``): a frame is drawn at most once per control tick, and the
  video plays at `fps` frames per second, so more frames per second than ticks would make
  it play faster than the run;
- ``render.times`` [s]: a snapshot after the run's end (``duration``) is never taken
  (`with_duration` drops those beyond a shorter horizon, and the run's note says so).
"""

from __future__ import annotations

from typing import Any

from pidexp.fields import DT_TOL, _Problem

LOG_RATES = ("tf_rate", "forces_rate", "robot_rate")


def check_limits(cfg: Any) -> None:
    """Raise `_Problem` (key, value, what is allowed) for the first value above."""
    control_rate = 1.0 / cfg.control.dt
    at_most = f"must be <= the control rate 1 / control.dt = {control_rate:g} Hz"
    for key in LOG_RATES:
        rate = getattr(cfg.log, key)
        if rate > control_rate * (1 + DT_TOL):
            raise _Problem(("log", key), rate, f"{at_most} (one message per control tick)")
    if not cfg.render.enabled:  # nothing is rendered: its times and rate mean nothing
        return
    if cfg.render.video != "none" and cfg.render.fps > control_rate * (1 + DT_TOL):
        raise _Problem(("render", "fps"), cfg.render.fps,
                       f"{at_most} (one video frame per control tick at most)")
    for i, t in enumerate(cfg.render.times):
        if t > cfg.duration * (1 + DT_TOL):
            raise _Problem(("render", "times", str(i)), t,
                           f"must be <= duration ({cfg.duration:g} s): the run ends before it")
