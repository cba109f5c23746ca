"""Block strikes against detected touch-downs (pidexp.gait.strikes), on hand-made
timeseries: a swing that strikes a block and is detected in time, one detected late, and
one struck in the run's last ticks (not judged)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from pidexp.gait.strikes import DETECT_TICKS, block_strikes


def swing_rows(n: int, strike: int | None, z_block: float = 0.05) -> dict[str, list]:
    """n ticks of an LF swing whose target rises 1 mm a tick; from tick `strike` on MuJoCo
    reports the foot in contact at z_block (on a block)."""
    rows = {"swing_leg": ["LF"] * n, "swing_des_x": [0.0] * n, "swing_des_y": [0.0] * n,
            "swing_des_z": [0.001 * k for k in range(n)], "foot_LF_z": [0.02] * n,
            "contact_LF": [0] * n, "touchdown_LF": [""] * n}
    if strike is not None:
        for k in range(strike, n):
            rows["contact_LF"][k], rows["foot_LF_z"][k] = 1, z_block
    return rows


def frame(*parts: dict[str, list]) -> pd.DataFrame:
    return pd.concat([pd.DataFrame(p) for p in parts], ignore_index=True)


def stance_rows(n: int, touchdown: str) -> dict[str, list]:
    return {"swing_leg": [""] * n, "swing_des_x": [np.nan] * n, "swing_des_y": [np.nan] * n,
            "swing_des_z": [np.nan] * n, "foot_LF_z": [0.05] * n, "contact_LF": [1] * n,
            "touchdown_LF": [touchdown] + [""] * (n - 1)}


def test_a_strike_detected_in_time_late_or_at_the_runs_end():
    in_time = frame(swing_rows(40, strike=30), stance_rows(20, "early"))
    assert block_strikes(in_time) == [("LF", 30, 40)]
    late = frame(swing_rows(60, strike=30), stance_rows(20, "early"))
    ((_, tick, found),) = block_strikes(late)
    assert found - tick > DETECT_TICKS  # detected, but not within DETECT_TICKS: missed
    cut = frame(stance_rows(20, ""), swing_rows(40, strike=40 - DETECT_TICKS + 1))
    assert block_strikes(cut) == []  # struck in the last ticks of the run: not judged
    cut_early = frame(stance_rows(20, ""), swing_rows(40, strike=40 - 2 * DETECT_TICKS))
    assert block_strikes(cut_early) == [("LF", 20 + 40 - 2 * DETECT_TICKS, None)]  # missed
