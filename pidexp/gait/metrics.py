"""Walking metrics from a walk's ``timeseries.csv`` (added to metrics.json by
`pidexp.analysis.metrics.compute_metrics` for every walk: `scenario: walk` declares them).

| metric | meaning |
|---|---|
| `walk_distance` | [m] torso displacement along the command (horizontal), `walk.start` to the end |
| `walk_speed_mean` | [m/s] walk_distance / the time it took |
| `walk_speed_cmd` | [m/s] the commanded speed |
| `walk_speed_planned`, `walk_yaw_rate_planned`, `walk_speed_share` | [m/s], [rad/s], [-] what the gait plans of the command: the crawl's stride is capped at `walk.stride`, so a faster command is scaled by the share (< 1); from the scenario (`WalkScenario.run_metrics`) |
| `falls` | 1 when the run ended in a fall, else 0 |
| `steps_completed` | touch-downs (each ends one step) |
| `touchdowns` | per kind: planned, early, late, none |
| `stance_phases` | continuous stance phases of all feet |
| `slip_stance_mean`, `slip_stance_max` | [m] sliding of a contact point within a stance phase |
| `slipping_stance_phases` | stance phases that slid more than SLIP_EVENT |
| `walk_scrape_ticks` | swing-foot contact, target > SCRAPE_CLEARANCE off lift-off and plan |
| `walk_yaw_rate_cmd` | [rad/s] the commanded yaw rate |
| `walk_yaw_deg`, `walk_feet_yaw_deg` | [deg] the torso's yaw turned, and the feet's footprint's |
| `cone_max_measured_settled` | measured cone usage's max outside every `touchdown_windows` |
| `knee_min`, `knee_min_foot` | [rad] least knee bend from straight (the singularity), all ticks |
| `reach_margin_min`, `..._foot` | [m] least reach margin (l1 + l2 - HFE-foot distance) |
| `footholds_pulled` | swings whose foothold the reach correction moved |
| `resteps` | new stance feet that slid off where they landed and swung again |
| `swing_push_ticks`, `fext_hat_{error_rms,rel_error}_swing_walk` | pushes on the swing foot: ticks; [N], [-] the swing estimate's rms error (relative: over the rms push) |
| `tau_max` | [Nm] largest joint torque commanded |
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from pidexp.gait.command import footprint
from pidexp.gait.touchdown import KINDS
from pidexp.analysis.metrics import (
    FEET,
    SCRAPE_CLEARANCE,
    column,
    finite_max,
    finite_min,
    finite_rms,
    flag,
    loaded_mask,
    phase_slips,
    runs,
    swing_mask,
    vector,
)

SLIP_EVENT = 0.01  # [m] a stance phase sliding more than this is a slip (a 3 cm foot's third)
AFTER_TOUCHDOWN = 10  # control ticks (25 ms) "right after a touch-down"


def text_column(df: pd.DataFrame, name: str) -> np.ndarray:
    """Column `name` as stripped text, blank for empty cells (all blank when absent)."""
    if name not in df:
        return np.full(len(df), "", dtype=object)
    cells = df[name].astype(object)
    return cells.where(cells.notna(), "").astype(str).str.strip().to_numpy()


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


def heading_metrics(df: pd.DataFrame, first: int, offsets: list | None = None
                    ) -> dict[str, Any]:
    """[deg] the torso's yaw turned from tick `first` to the end (unwrapped), and the turn of
    the feet's footprint (`pidexp.gait.command.footprint`: the heading that best fits the
    feet's nominal offsets to where they stand; the feet turn with the robot, not only the
    torso). `offsets`: the feet's nominal heading-frame offsets (FEET order; default: the
    feet's own at tick `first`)."""
    if not len(df) or first >= len(df):
        return {"walk_yaw_deg": None, "walk_feet_yaw_deg": None}
    yaw = np.unwrap(np.nan_to_num(column(df, "base_yaw")))
    feet = np.stack([vector(df, f"foot_{f}")[:, :2] for f in FEET], axis=1)  # (n, 4, 2)
    if offsets is None:
        offsets = list(feet[first] - feet[first].mean(axis=0))
    _, start = footprint(list(feet[first]), offsets)
    _, end = footprint(list(feet[-1]), offsets)
    turn = start + np.remainder(end - start + np.pi, 2 * np.pi) - np.pi  # the short way
    turns = round(float(yaw[-1] - yaw[first] - (turn - start)) / (2 * np.pi))
    return {"walk_yaw_deg": float(np.degrees(yaw[-1] - yaw[first])),
            "walk_feet_yaw_deg": float(np.degrees(turn - start + 2 * np.pi * turns))}


def leg_metrics(df: pd.DataFrame) -> dict[str, Any]:
    """[rad] the least knee bend (0 = straight, the singularity) and [m] the least reach
    margin of each leg and over all legs, over every tick (`knee_<F>`, `reach_<F>`)."""
    knee = {f: finite_min(column(df, f"knee_{f}")) for f in FEET}
    reach = {f: finite_min(column(df, f"reach_{f}")) for f in FEET}
    return {
        "knee_min": min((v for v in knee.values() if v is not None), default=None),
        "knee_min_foot": knee,
        "reach_margin_min": min((v for v in reach.values() if v is not None), default=None),
        "reach_margin_min_foot": reach,
        "footholds_pulled": int(sum(column(df, "foothold_pulled")[start] > 0.5
                                    for start, _ in runs(swing_mask(df)))),
        "resteps": int((text_column(df, "restep") != "").sum()),
    }


def swing_push(df: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """(n, 3) the force [N] applied on the swing leg's shank at each tick, and the swing-foot
    estimate (n, 3)."""
    legs = text_column(df, "swing_leg")
    applied = np.zeros((len(df), 3))
    for foot in FEET:
        if f"fext_body_{foot}_SHANK_x" in df:
            on = np.asarray(legs == foot)
            applied[on] = np.nan_to_num(vector(df, f"fext_body_{foot}_SHANK"))[on]
    return applied, vector(df, "fext_hat_swing")


def swing_push_metrics(df: pd.DataFrame) -> dict[str, Any]:
    """Pushes on the swing foot of a walk (`body: swing`): the ticks they act, and the
    swing-foot estimate against them (rms |F-hat_swing - applied| [N], and that over the
    rms applied), over the ticks a push acts on the leg that swings (None without)."""
    applied, estimate = swing_push(df)
    acting = np.linalg.norm(applied, axis=1) > 0
    if not acting.any():
        return {"swing_push_ticks": 0, "fext_hat_error_rms_swing_walk": None,
                "fext_hat_rel_error_swing_walk": None}
    err = np.linalg.norm(estimate - applied, axis=1)[acting]
    rms = finite_rms(err)
    size = finite_rms(np.linalg.norm(applied, axis=1)[acting])
    return {"swing_push_ticks": int(acting.sum()), "fext_hat_error_rms_swing_walk": rms,
            "fext_hat_rel_error_swing_walk": rms / size if rms is not None and size else None}


def touchdown_windows(df: pd.DataFrame) -> np.ndarray:
    """Ticks right after a touch-down (of any foot), as a mask: from the foot's impact (the
    first tick of MuJoCo's contact that the detection ends) to AFTER_TOUCHDOWN ticks after
    it (or after the detection, if later). A swing foot's contact still running at the
    log's last tick with no detection yet (the detection takes a few ticks; the horizon or
    a fall cut it short) is an impact in progress: its window runs from the contact's
    first tick to the end, as a detected one's would."""
    after = np.zeros(len(df), dtype=bool)
    if not len(df):
        return after
    legs = text_column(df, "swing_leg")
    for foot in FEET:
        if f"touchdown_{foot}" not in df:
            continue
        kinds = text_column(df, f"touchdown_{foot}")
        contact = flag(df, f"contact_{foot}")
        ticks = list(np.flatnonzero(kinds != ""))
        last = len(df) - 1
        if (legs[last] == foot and contact[last]
                and not (kinds[contact_start(contact, last):] != "").any()):
            ticks.append(last)  # an impact in progress: as if detected at the last tick
        for tick in ticks:
            impact = contact_start(contact, tick)
            after[impact:max(tick, impact + AFTER_TOUCHDOWN) + 1] = True
    return after


def contact_start(contact: np.ndarray, tick: int) -> int:
    """The first tick of the contact running at `tick` (`tick` itself without one)."""
    start = tick
    while start > 0 and contact[start - 1]:
        start -= 1
    return start


def settled_cone_max(df: pd.DataFrame) -> float | None:
    """The measured cone usage's maximum over stance-and-contact ticks outside the ticks
    right after each touch-down (`touchdown_windows`, an impact cut off by the log's end
    included). What the contact forces do once an impact has passed."""
    after = touchdown_windows(df)
    values = [column(df, f"cone_{f}")[loaded_mask(df, f) & ~after] for f in FEET]
    return finite_max(np.concatenate(values)) if values else None


def walking_metrics(df: pd.DataFrame, cfg: Any = None, fell: bool = False) -> dict[str, Any]:
    """The walking metrics of the module docstring."""
    walk = getattr(cfg, "walk", None)
    v_cmd = np.asarray(walk.velocity if walk is not None else (0.0, 0.0), dtype=float)
    speed_cmd = float(np.linalg.norm(v_cmd))
    base = vector(df, "base")[:, :2]
    t = column(df, "t")
    start = walk.start if walk is not None else (t[0] if len(t) else 0.0)
    first = int(np.searchsorted(t, start - 1e-9)) if len(t) else 0
    walking = len(df) and first < len(df)
    yaw0 = float(np.nan_to_num(column(df, "base_yaw")[first])) if walking else 0.0
    c, s = np.cos(yaw0), np.sin(yaw0)  # the command's heading frame at the walk's start
    direction = np.array([[c, -s], [s, c]]) @ (v_cmd / speed_cmd if speed_cmd > 0
                                               else np.array([1.0, 0.0]))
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
        "walk_yaw_rate_cmd": float(walk.yaw_rate) if walk is not None else 0.0,
        **heading_metrics(df, first),
        "falls": int(bool(fell)),
        "steps_completed": int(sum(counts.values())),
        "touchdowns": counts,
        "stance_phases": len(slips),
        "slip_stance_mean": float(np.mean(slips)) if slips else None,
        "slip_stance_max": float(np.max(slips)) if slips else None,
        "slipping_stance_phases": int(sum(s > SLIP_EVENT for s in slips)),
        "walk_scrape_ticks": walk_scrape_ticks(df),
        "cone_max_measured_settled": settled_cone_max(df),
        **leg_metrics(df),
        **swing_push_metrics(df),
        "tau_max": float(np.nanmax(np.abs(df[tau_cols].to_numpy(dtype=float))))
        if tau_cols else None,
    }
