"""Walking metrics from a walk's ``timeseries.csv`` (added to metrics.json by
`pidexp.analysis.metrics.compute_metrics` for every walk: `scenario: walk` declares them).

| metric | meaning |
|---|---|
| `walk_distance` | [m] torso displacement along the command (horizontal), `walk.start` to the end |
| `walk_speed_mean` | [m/s] walk_distance / the time it took |
| `walk_speed_cmd` | [m/s] the commanded speed |
| `falls` | 1 when the run ended in a fall, else 0 |
| `steps_completed` | touch-downs (each ends one step) |
| `touchdowns` | per kind: planned, early, late, none |
| `stance_phases` | continuous stance phases of all feet |
| `slip_stance_mean`, `slip_stance_max` | [m] sliding of a contact point within a stance phase |
| `slipping_stance_phases` | stance phases that slid more than SLIP_EVENT |
| `walk_scrape_ticks` | swing-foot contact, target > SCRAPE_CLEARANCE off lift-off and plan |
| `tau_max` | [Nm] largest joint torque commanded |
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from pidexp.gait.touchdown import KINDS
from pidexp.analysis.metrics import (
    FEET,
    SCRAPE_CLEARANCE,
    column,
    flag,
    phase_slips,
    runs,
    swing_mask,
    vector,
)

SLIP_EVENT = 0.01  # [m] a stance phase sliding more than this is a slip (a 3 cm foot's third)


def stance_slips(df: pd.DataFrame) -> list[float]:
    """Sliding distance [m] of every continuous stance phase of every foot (integral of the
    contact point's tangential velocity, `slidevel_<F>_*`)."""
    return [slip for foot in FEET for slip in phase_slips(df, foot)]


def touchdown_counts(df: pd.DataFrame) -> dict[str, int]:
    counts = dict.fromkeys(KINDS, 0)
    for foot in FEET:
        name = f"touchdown_{foot}"
        if name not in df:
            continue
        kinds = df[name].dropna().astype(str).str.strip()
        for kind, n in kinds[kinds != ""].value_counts().items():
            counts[kind] = counts.get(kind, 0) + int(n)
    return counts


def walk_scrape_ticks(df: pd.DataFrame) -> int:
    swinging = swing_mask(df)
    des = vector(df, "swing_des")
    planned_z = column(df, "foothold_z")
    legs = df["swing_leg"].astype(str).to_numpy() if "swing_leg" in df else []
    count = 0
    for start, stop in runs(swinging):
        leg = legs[start]
        away = np.linalg.norm(des[start:stop] - des[start], axis=1) > SCRAPE_CLEARANCE
        above = np.nan_to_num(des[start:stop, 2] - planned_z[start:stop]) > SCRAPE_CLEARANCE
        count += int((flag(df, f"contact_{leg}")[start:stop] & away & above).sum())
    return count


def walking_metrics(df: pd.DataFrame, cfg: Any = None, fell: bool = False) -> dict[str, Any]:
    """The walking metrics of the module docstring."""
    walk = getattr(cfg, "walk", None)
    v_cmd = np.asarray(walk.velocity if walk is not None else (0.0, 0.0), dtype=float)
    speed_cmd = float(np.linalg.norm(v_cmd))
    direction = v_cmd / speed_cmd if speed_cmd > 0 else np.array([1.0, 0.0])
    base = vector(df, "base")[:, :2]
    t = column(df, "t")
    start = walk.start if walk is not None else (t[0] if len(t) else 0.0)
    first = int(np.searchsorted(t, start - 1e-9)) if len(t) else 0
    walking = len(df) and first < len(df)
    distance = float((base[-1] - base[first]) @ direction) if walking else None
    walked = float(t[-1] - t[first]) if walking else 0.0
    slips = stance_slips(df)
    counts = touchdown_counts(df)
    tau_cols = [c for c in df.columns if c.startswith("tau_") and c != "tau_base_norm"
                and not c.endswith("_us")]
    return {
        "walk_distance": distance,
        "walk_speed_mean": distance / walked if distance is not None and walked > 0 else None,
        "walk_speed_cmd": speed_cmd,
        "falls": int(bool(fell)),
        "steps_completed": int(sum(counts.values())),
        "touchdowns": counts,
        "stance_phases": len(slips),
        "slip_stance_mean": float(np.mean(slips)) if slips else None,
        "slip_stance_max": float(np.max(slips)) if slips else None,
        "slipping_stance_phases": int(sum(s > SLIP_EVENT for s in slips)),
        "walk_scrape_ticks": walk_scrape_ticks(df),
        "tau_max": float(np.nanmax(np.abs(df[tau_cols].to_numpy(dtype=float))))
        if tau_cols else None,
    }
