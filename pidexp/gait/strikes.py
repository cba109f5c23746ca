"""Strikes on blocks, as MuJoCo saw them, against the touch-downs the walk detected.

The walk detects a touch-down from the swing foot's velocity alone (no force
sensing, `pidexp.gait.touchdown`). MuJoCo knows better: its contact of the swing
foot with a block. A **block strike** is the first tick of a swing at which MuJoCo
reports the swing foot in contact while it is above the floor (its contact point
more than ABOVE_FLOOR over the terrain's floor, z = 0: on or against a block) and
its target has left the lift-off point (SCRAPE_CLEARANCE: a foot lifting off a
block touches it at first). The strike is **detected** when the swing ends in a
touch-down detection (planned, early or late; not a search given up) within
DETECT_TICKS control ticks of it. A strike in the run's last DETECT_TICKS ticks, its swing
still going at the end, is not judged (its detection would come after the run) and not
counted.

| metric | meaning |
|---|---|
| `block_strikes` | swings whose foot met a block (MuJoCo) before their touch-down |
| `block_strikes_detected` | of them, those whose touch-down was detected within DETECT_TICKS |
| `block_strikes_missed` | the others (a foot caught on a block's side, or landing unnoticed) |
| `block_strike_delay_max` | [ticks] the longest time from a strike to its detection |

On terrain without blocks these are None.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from pidexp.analysis.metrics import SCRAPE_CLEARANCE, column, flag, runs, swing_mask, vector

ABOVE_FLOOR = 0.005  # [m] a contact point this high over the floor touches a block
DETECT_TICKS = 10  # control ticks (25 ms) from a strike to its detection
DETECTED = ("planned", "early", "late")


def block_strikes(df: pd.DataFrame) -> list[tuple[str, int, int | None]]:
    """(leg, strike tick, detecting tick or None) of every swing that struck a block."""
    legs = df["swing_leg"].astype(str).to_numpy() if "swing_leg" in df else []
    des = vector(df, "swing_des")
    strikes = []
    for start, stop in runs(swing_mask(df)):
        leg = legs[start]
        away = np.linalg.norm(des[start:stop] - des[start], axis=1) > SCRAPE_CLEARANCE
        high = np.nan_to_num(column(df, f"foot_{leg}_z")[start:stop]) > ABOVE_FLOOR
        hits = np.flatnonzero(flag(df, f"contact_{leg}")[start:stop] & away & high)
        if not hits.size:
            continue
        if stop == len(df) and start + int(hits[0]) + DETECT_TICKS >= len(df):
            continue  # struck too late in the run for its detection to be in it
        kind = ""
        if stop < len(df) and f"touchdown_{leg}" in df:
            cell = df[f"touchdown_{leg}"].iloc[stop]
            kind = str(cell).strip() if pd.notna(cell) else ""
        strikes.append((leg, start + int(hits[0]), stop if kind in DETECTED else None))
    return strikes


def block_strike_metrics(df: pd.DataFrame, cfg: Any = None, fell: bool = False
                         ) -> dict[str, Any]:
    """The metrics of the module docstring (None unless the terrain has blocks)."""
    terrain = getattr(cfg, "terrain", None)
    if terrain is None or terrain.kind != "blocks":
        return dict.fromkeys(("block_strikes", "block_strikes_detected", "block_strikes_missed",
                              "block_strike_delay_max"))
    strikes = block_strikes(df)
    delays = [found - tick for _, tick, found in strikes if found is not None]
    detected = sum(d <= DETECT_TICKS for d in delays)
    return {
        "block_strikes": len(strikes),
        "block_strikes_detected": detected,
        "block_strikes_missed": len(strikes) - detected,
        "block_strike_delay_max": max(delays) if delays else None,
    }
