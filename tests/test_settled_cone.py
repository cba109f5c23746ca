"""The settled cone peak of a walk (pidexp.gait.metrics.settled_cone_max) on hand-made
timeseries with the log's column names: an LF touch-down detected a few ticks after its
impact, and the same touch-down cut off by the log's end before its detection (an impact
in progress all the same). The other three feet stand at usage 0.5; RH's cone spikes.
Then a real walk's log cut between a touch-down's impact and its detection."""

from __future__ import annotations

import numpy as np
import pandas as pd

from pidexp.config import load_config_dict
from pidexp.gait.metrics import (AFTER_TOUCHDOWN, contact_start, settled_cone_max,
                                 text_column, touchdown_windows)
from pidexp.model.robot import FEET
from pidexp.orchestration.runner import run_variant

DETECTION = 3  # ticks from LF's impact to its detection


def walk_rows(n: int, impact: int, detected: bool) -> pd.DataFrame:
    """n ticks: LF swings and meets the ground at tick `impact` (MuJoCo's contact from then
    on); detected DETECTION ticks later (if `detected` and within the n ticks), LF is a
    stance foot from that tick on and the swing ends."""
    rows: dict[str, list] = {"t": [0.0025 * k for k in range(n)]}
    found = impact + DETECTION if detected and impact + DETECTION < n else None
    for foot in FEET:
        rows[f"stance_{foot}"] = [1] * n
        rows[f"contact_{foot}"] = [1] * n
        rows[f"cone_{foot}"] = [0.5] * n
        rows[f"touchdown_{foot}"] = [""] * n
    rows["swing_leg"] = ["LF" if found is None or k < found else "" for k in range(n)]
    for k in range(n):
        swinging = found is None or k < found
        rows["stance_LF"][k] = 0 if swinging else 1
        rows["contact_LF"][k] = 1 if k >= impact else 0
        rows["cone_LF"][k] = np.nan if k < impact else 0.7  # blank without contact
    if found is not None:
        rows["touchdown_LF"][found] = "planned"
    return pd.DataFrame(rows)


def test_a_detected_touchdown_leaves_out_its_impacts_ticks():
    df = walk_rows(60, impact=30, detected=True)
    window = np.flatnonzero(touchdown_windows(df))
    assert list(window) == list(range(30, 30 + AFTER_TOUCHDOWN + 1))
    df.loc[30 + 2, "cone_RH"] = 0.98  # RH's spike at the impact: left out
    assert settled_cone_max(df) == 0.7  # LF's own settled stance counts
    df.loc[30 + AFTER_TOUCHDOWN + 1, "cone_RH"] = 0.9  # once the window has passed: counts
    assert settled_cone_max(df) == 0.9


def test_a_touchdown_cut_off_by_the_logs_end_is_an_impact_in_progress():
    df = walk_rows(32, impact=30, detected=True)  # detection due at 33, after the end
    assert (df["touchdown_LF"] == "").all() and df["swing_leg"].iloc[-1] == "LF"
    assert list(np.flatnonzero(touchdown_windows(df))) == [30, 31]
    df.loc[31, "cone_RH"] = 0.98  # RH's spike at the last tick: part of the impact
    assert settled_cone_max(df) == 0.5
    df.loc[29, "cone_RH"] = 0.9  # the tick before LF's contact: settled, counts
    assert settled_cone_max(df) == 0.9


def test_a_swing_without_contact_at_the_end_or_a_stance_foot_opens_no_window():
    free = walk_rows(32, impact=40, detected=True)  # LF still in the air at the end
    assert not touchdown_windows(free).any()
    free.loc[31, "cone_RH"] = 0.98
    assert settled_cone_max(free) == 0.98
    landed = walk_rows(60, impact=30, detected=True).iloc[:50]  # ends long after detection
    assert list(np.flatnonzero(touchdown_windows(landed))) == list(
        range(30, 30 + AFTER_TOUCHDOWN + 1))


def test_a_real_walk_cut_before_a_detection_leaves_out_what_the_whole_log_does(tmp_path):
    """The first steps of a flat-ground walk: its log cut at every tick from LH's first
    impact (MuJoCo's contact) to just before its detection leaves out the same ticks as the
    whole log does, up to the cut."""
    cfg = load_config_dict({"name": "walk_test", "scenario": "walk", "duration": 3.0},
                           "walk_test.yaml")
    assert run_variant(cfg, tmp_path).status == "complete"
    df = pd.read_csv(tmp_path / "timeseries.csv", low_memory=False)
    found = int(np.flatnonzero(text_column(df, "touchdown_LH") != "")[0])
    impact = contact_start(df["contact_LH"].to_numpy() > 0.5, found)
    assert 0 < impact < found  # the detection comes a few ticks after the impact
    whole = touchdown_windows(df)
    for end in range(impact, found):
        cut = df.iloc[:end + 1]
        assert text_column(cut, "swing_leg")[-1] == "LH"
        np.testing.assert_array_equal(touchdown_windows(cut), whole[:end + 1])
