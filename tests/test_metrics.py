"""compute_metrics on timeseries with known answers; write_metrics / load_metrics."""

import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from pidexp.analysis.metrics import FEET, compute_metrics, compute_slip, load_metrics, write_metrics

DT = 0.0025
FOOT_XY = {"LF": (0.3, 0.2), "RF": (0.3, -0.2), "LH": (-0.3, 0.2), "RH": (-0.3, -0.2)}


def standing(n: int = 400) -> pd.DataFrame:
    """A robot standing still on four feet at 0.45 m, on flat ground at z = 0."""
    t = np.arange(n) * DT
    cols: dict[str, object] = {"t": t}
    for a, v in zip(["x", "y", "z", "roll", "pitch", "yaw"], [0, 0, 0.45, 0, 0, 0]):
        cols[f"base_{a}"] = np.full(n, float(v))
    for a, v in zip("xyz", [0, 0, 0.45]):
        cols[f"torso_des_{a}"] = np.full(n, float(v))
    cols["swing_leg"] = [""] * n
    for a in "xyz":
        cols[f"swing_{a}"] = np.full(n, np.nan)
        cols[f"swing_des_{a}"] = np.full(n, np.nan)
    for f, (x, y) in FOOT_XY.items():
        cols[f"stance_{f}"] = np.ones(n, int)
        cols[f"contact_{f}"] = np.ones(n, int)
        for a, v in zip("xyz", [x, y, 0.0]):
            cols[f"foot_{f}_{a}"] = np.full(n, v)
        for a, v in zip("xyz", [0.0, 0.0, 85.0]):
            cols[f"grf_{f}_{a}"] = np.full(n, v)
            cols[f"grf_pred_{f}_{a}"] = np.full(n, v)
        cols[f"cone_{f}"] = np.full(n, 0.1)
        cols[f"cone_pred_{f}"] = np.full(n, 0.1)
    for a in "xyz":
        cols[f"fext_{a}"] = np.zeros(n)
        cols[f"fext_hat_{a}"] = np.zeros(n)
    cols["tau_base_norm"] = np.full(n, 1e-9)
    cols["qp_status"] = ["solved"] * n
    cols["tick_us"] = np.full(n, 300.0)
    return pd.DataFrame(cols)


def roundtrip(df: pd.DataFrame, tmp_path) -> pd.DataFrame:
    """Through a CSV, as the metrics will see it (blanks become NaN)."""
    df.to_csv(tmp_path / "timeseries.csv", index=False)
    return pd.read_csv(tmp_path / "timeseries.csv")


def test_standing_still(tmp_path):
    m = compute_metrics(roundtrip(standing(), tmp_path))
    assert m["ticks"] == 400
    assert m["duration"] == pytest.approx(399 * DT)
    assert m["cone_max_measured"] == pytest.approx(0.1)
    assert m["cone_p99_pred"] == pytest.approx(0.1)
    assert m["cone_over_fraction"] == 0.0
    assert m["slip_max"] == 0.0
    assert m["fall"] is False and m["fall_time"] is None
    assert m["torso_dev_max"] == 0.0
    assert m["swing_dev_max"] is None and m["swing_min_height"] is None
    assert m["fext_hat_error_rms"] is None
    assert m["qp_failures"] == 0
    assert m["grf_pred_error_max"] == 0.0
    assert m["tick_us_median"] == 300.0
    json.dumps(m, allow_nan=False)


def test_foot_sliding_5mm_gives_slip_0005(tmp_path):
    df = standing()
    df["foot_LF_x"] = 0.3 + np.linspace(0.0, 0.003, len(df))
    df["foot_LF_y"] = 0.2 + np.linspace(0.0, 0.004, len(df))
    m = compute_metrics(roundtrip(df, tmp_path))
    assert m["slip_foot"]["LF"] == pytest.approx(0.005)
    assert m["slip_max"] == pytest.approx(0.005)
    assert m["slip_foot"]["RF"] == 0.0


def test_slip_restarts_at_each_stance_phase():
    df = standing(300)
    stance = np.ones(300, int)
    stance[100:200] = 0  # LF swings and lands 0.1 m further forward
    df["stance_LF"] = stance
    df.loc[100:, "foot_LF_x"] = 0.4
    df.loc[250:, "foot_LF_x"] = 0.402  # slides 2 mm after touch-down
    assert compute_slip(df, "LF") == pytest.approx(0.002)


def test_torso_drop_is_a_fall_at_the_right_time(tmp_path):
    df = standing()
    df["base_z"] = np.linspace(0.45, 0.05, len(df))
    m = compute_metrics(roundtrip(df, tmp_path))
    assert m["fall"] is True
    first = df["t"][df["base_z"] < 0.25].iloc[0]
    assert m["fall_time"] == pytest.approx(first)
    assert m["torso_dev_max"] == pytest.approx(0.40)


def test_fall_is_measured_from_the_initial_ground():
    df = standing()
    for f in FEET:
        df[f"foot_{f}_z"] = 1.0  # standing on a 1 m platform
    df["base_z"] = 1.45
    assert compute_metrics(df)["fall"] is False
    df.loc[200:, "base_z"] = 1.2
    m = compute_metrics(df)
    assert m["fall"] is True and m["fall_time"] == pytest.approx(200 * DT)


def test_tilt_beyond_limit_is_a_fall():
    df = standing()
    df.loc[300:, "base_roll"] = math.radians(60)
    m = compute_metrics(df)
    assert m["fall"] is True and m["fall_time"] == pytest.approx(300 * DT)
    assert compute_metrics(df, fall_tilt_deg=70)["fall"] is False


def test_blank_cones_are_ignored(tmp_path):
    df = standing()
    df["cone_LF"] = df["cone_LF"].astype(object)
    df.loc[::2, "cone_LF"] = ""  # blank when not in contact
    df.loc[::2, "contact_LF"] = 0
    df.loc[1, "cone_LF"] = 0.7
    df.loc[10, "cone_RF"] = np.nan
    df.loc[20, "cone_pred_RH"] = np.nan
    df.loc[21, "cone_pred_RH"] = 1.3
    m = compute_metrics(roundtrip(df, tmp_path))
    assert m["cone_max_measured_foot"]["LF"] == pytest.approx(0.7)
    assert m["cone_max_measured"] == pytest.approx(0.7)
    assert m["cone_max_pred"] == pytest.approx(1.3)
    assert m["cone_max_pred_foot"]["RH"] == pytest.approx(1.3)
    assert m["cone_over_fraction"] == 0.0


def test_cone_over_fraction_counts_stance_contact_ticks_only():
    df = standing(100)
    df.loc[:9, "cone_LF"] = 1.5  # 10 of LF's ticks outside the cone ...
    df.loc[:4, "contact_LF"] = 0  # ... 5 of them without contact (not counted)
    m = compute_metrics(df)
    assert m["cone_over_fraction"] == pytest.approx(5 / (400 - 5))
    assert m["cone_edge_fraction"] == pytest.approx(5 / (400 - 5))
    assert m["cone_max_measured"] == 1.5


def test_a_sliding_contact_at_its_edge_to_round_off_is_at_the_edge_not_over_it():
    df = standing(100)
    df.loc[:9, "cone_LF"] = 1.0 + 7e-16  # MuJoCo's sliding contact, by the last bits
    df.loc[10:14, "cone_LF"] = 1.0 - 2e-16
    m = compute_metrics(df)
    assert m["cone_over_fraction"] == 0.0
    assert m["cone_edge_fraction"] == pytest.approx(15 / 400)


def test_push_errors_and_cone_during_push():
    df = standing(200)
    df.loc[100:149, "fext_y"] = 80.0
    df.loc[100:149, "fext_hat_y"] = 77.0
    df.loc[120, "cone_RF"] = 0.9
    df.loc[10, "cone_LF"] = 0.95  # before the push
    m = compute_metrics(df)
    assert m["fext_hat_error_rms"] == pytest.approx(3.0)
    assert m["push_ticks"] == 50
    assert m["cone_max_measured_push"] == pytest.approx(0.9)
    assert m["cone_max_measured"] == pytest.approx(0.95)


def test_swing_tracking_and_grf_error():
    df = standing(100)
    df["swing_leg"] = ["LF" if i >= 50 else "" for i in range(100)]
    df["stance_LF"] = (np.arange(100) < 50).astype(int)
    df.loc[50:, "swing_x"] = 0.3
    df.loc[50:, "swing_y"] = 0.2
    df.loc[50:, "swing_z"] = np.linspace(0.0, 0.1, 50)
    df.loc[50:, ["swing_des_x", "swing_des_y"]] = [0.3, 0.2]
    df.loc[50:, "swing_des_z"] = np.linspace(0.0, 0.1, 50) + 0.01
    df.loc[30, "grf_pred_RF_x"] = 4.0  # 3-4-5: |error| = 5 N on one tick
    df.loc[30, "grf_RF_y"] = -3.0
    m = compute_metrics(df)
    assert m["swing_dev_max"] == pytest.approx(0.01)
    assert m["swing_min_height"] == pytest.approx(0.0)
    assert m["grf_pred_error_max"] == pytest.approx(5.0)
    assert m["grf_pred_error_rms"] == pytest.approx(5.0 / math.sqrt(50 + 3 * 100))


def test_qp_failures_count_other_statuses():
    df = standing(10)
    df["qp_status"] = ["solved", "fallback", "skipped", "off", "failed"] * 2
    m = compute_metrics(df)
    assert m["qp_failures"] == 4
    assert m["qp_status_counts"]["fallback"] == 2


def test_completed_against_config_duration():
    df = standing(400)
    assert compute_metrics(df, SimpleNamespace(duration=1.0))["completed"] is True
    assert compute_metrics(df, SimpleNamespace(duration=2.0))["completed"] is False


def test_write_metrics_is_atomic_and_loads_back(tmp_path):
    m = compute_metrics(standing(50))
    path = write_metrics(tmp_path / "metrics.json", m)
    assert [p.name for p in tmp_path.iterdir()] == ["metrics.json"]
    loaded = load_metrics(tmp_path)
    assert loaded["status"] == "complete" and loaded["reason"] is None
    assert loaded["cone_max_measured_foot"] == m["cone_max_measured_foot"]
    write_metrics(path, {**m, "odd": float("nan")}, status="diverged", reason="NaN at t=0.1")
    loaded = load_metrics(tmp_path)
    assert loaded["status"] == "diverged" and loaded["odd"] is None
    assert [p.name for p in tmp_path.iterdir()] == ["metrics.json"]


def test_load_metrics_of_a_run_that_wrote_none(tmp_path):
    assert load_metrics(tmp_path)["status"] == "missing"
    (tmp_path / "metrics.json").write_text("{not json")
    assert load_metrics(tmp_path)["status"] == "unreadable"


def test_fall_on_a_slope_is_measured_from_the_ground_under_the_base():
    """As the run loop decides (runner.Simulation.fallen): height above the terrain under
    the base, tilt from the first tick's. A robot standing pitched on a 15° slope and
    sliding 1 m down it at its standing height has not fallen (measured from the plane it
    started on it would have: 0.27 m lower at the end); sinking to 0.2 m above the slope
    has."""
    from pidexp.config import load_config_dict

    cfg = load_config_dict({"terrain": {"kind": "slope", "slope_deg": 15.0}}, "slope")
    slope = math.tan(math.radians(15.0))
    df = standing()
    df["base_x"] = np.linspace(0.0, -1.0, len(df))
    df["base_z"] = 0.45 + df["base_x"] * slope
    df["base_pitch"] = -math.radians(15.0)
    for f in FEET:
        df[f"foot_{f}_z"] = 0.0
    m = compute_metrics(df, cfg)
    assert m["fall"] is False and m["tilt_max_deg"] == pytest.approx(0.0)
    assert m["base_height_min"] == pytest.approx(0.45)
    assert compute_metrics(df)["fall"] is True  # no terrain: the plane of the first tick
    df.loc[300:, "base_z"] = 0.2 + df["base_x"][300:] * slope
    m = compute_metrics(df, cfg)
    assert m["fall"] is True and m["fall_time"] == pytest.approx(300 * DT)


def test_a_run_the_loop_ends_by_a_fall_reports_that_fall(tmp_path):
    """On the 15° slope the 50 N downhill push (Fig. 11(a)) slides the robot down the slope
    and tips it over: the run loop stops at its fall criterion and the metrics, from the
    logged rows, report that very fall (before they measured height from the start's
    ground, and a slide down the slope could end a run that counted as no fall). How far
    it slides once the feet let go is chaotic (0.86 m with daqp's answers, 1.2 m with
    piqp's): here only that it slid far, not a standing foot's millimetres."""
    from pidexp.config import load_config
    from pidexp.config import variant_configs
    from pidexp.orchestration.runner import run_variant

    cfg = load_config(Path(__file__).resolve().parents[1] / "configs" / "fig11_slope_interaction.yaml")
    run = variant_configs(cfg, "fig11")["push_50N"]
    m = run_variant(run, tmp_path).metrics
    assert m["fall"] is True and m["completed"] is False
    assert m["fall_time"] == pytest.approx(m["t_end"])
    assert m["slip_max"] > 0.5
