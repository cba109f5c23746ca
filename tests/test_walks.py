"""The shipped walks: each config's short horizon (`ci.duration`) in the default run; the
full walks (slow), each compared with its committed results/<name>/verdict.json.

Figs. 9 and 11(b) are also in test_full_runs.py (every configs/fig*.yaml); the walks
without a paper figure (turn, lateral, up the slope under pushes) are only here.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from pidexp.cli import app
from pidexp.config import load_config, load_config_dict, quick, variant_configs
from pidexp.figures.walk_panels import FALL_VIEW, view_end
from pidexp.gait.metrics import text_column
from pidexp.model.robot import FEET
from pidexp.orchestration.experiment import plan_experiments
from pidexp.orchestration.runner import run_variant

ROOT = Path(__file__).resolve().parents[1]
WALKS = ["fig09_rough_terrain", "fig11_slope_walk", "walk_turn", "walk_lateral",
         "walk_slope_pushes"]


def short_run(name: str, tmp_path: Path, variant: str | None = None):
    cfg = quick(load_config(ROOT / "configs" / f"{name}.yaml"))
    variants = variant_configs(cfg)
    cfg = variants[variant or next(iter(variants))]
    result = run_variant(cfg, tmp_path)
    metrics = {"status": result.status, **result.metrics}
    return cfg, metrics, pd.read_csv(tmp_path / "timeseries.csv", low_memory=False)


@pytest.mark.parametrize("name", WALKS)
def test_every_walk_starts_walking(name: str, tmp_path: Path) -> None:
    """The short horizon: the run completes without a fall, the first steps touch down, no
    stance phase slides, no knee comes near straight, and the walk's columns are there."""
    cfg, m, df = short_run(name, tmp_path)
    assert m["status"] == "complete" and m["completed"] and m["falls"] == 0, m.get("reason")
    assert m["steps_completed"] >= 1 and m["touchdowns"]["none"] == 0
    assert m["slipping_stance_phases"] == 0
    assert m["knee_min"] >= 0.5 and m["reach_margin_min"] > 0
    assert m["tau_max"] < 80.0
    assert {*(f"knee_{f}" for f in FEET), *(f"reach_{f}" for f in FEET), "torso_des_yaw",
            "foothold_pulled"} <= set(df.columns)
    yaw = m["walk_yaw_deg"]
    if cfg.walk.yaw_rate:
        assert yaw > 1.0  # turning the commanded way
    else:  # the feet on their way along the command (the torso may still sway the other way)
        feet = np.mean([df[[f"foot_{f}_x", f"foot_{f}_y"]].to_numpy(dtype=float) for f in FEET],
                       axis=0)
        v = np.asarray(cfg.walk.velocity) / np.linalg.norm(cfg.walk.velocity)
        assert abs(yaw) < 5.0 and (feet[-1] - feet[0]) @ v > 0.01


def test_pushes_on_swing_act_on_the_swinging_foot_only(tmp_path: Path) -> None:
    """A push on `body: swing` hits the shank of the leg that swings at the tick (at its
    foot) and nothing while four feet stand: one long push across the first steps of a walk
    on flat ground, another on the torso."""
    data = {"name": "swing_push", "scenario": "walk", "duration": 3.0,
            "disturbances": [{"start": 0.5, "duration": 2.5, "force": [0.0, 8.0, 0.0],
                              "body": "swing"},
                             {"start": 1.0, "duration": 0.5, "force": [15.0, 0.0, 0.0]}]}
    result = run_variant(load_config_dict(data, "swing_push.yaml"), tmp_path)
    assert result.status == "complete" and not result.metrics["fall"]
    df = pd.read_csv(tmp_path / "timeseries.csv", low_memory=False)
    legs = text_column(df, "swing_leg")
    acting = 0
    for foot in FEET:
        name = f"fext_body_{foot}_SHANK"
        force = np.nan_to_num(df[[f"{name}_{a}" for a in "xyz"]].to_numpy(dtype=float))
        on = np.linalg.norm(force, axis=1) > 0
        assert not (on & (legs != foot)).any()  # never on a leg that is not swinging
        acting += int(on.sum())
    assert acting > 0, "the push never met a swinging leg"
    swinging = (legs != "").sum()
    assert acting == swinging - int(((legs != "") & (df["t"].to_numpy() < 0.5)).sum())
    torso = np.linalg.norm(np.nan_to_num(
        df[[f"fext_body_base_{a}" for a in "xyz"]].to_numpy(dtype=float)), axis=1)
    assert torso.max() == pytest.approx(15.0)
    assert result.metrics["swing_push_ticks"] == acting


def test_a_fallen_walk_is_shown_to_its_tumble_not_to_an_earlier_whip() -> None:
    """The walk figure's top view of a fallen run ends where the tumble starts (a foot
    faster than LOST_FOOT_SPEED within TUMBLE of the fall), not at a swing foot a push
    whipped long before it; without a fast foot it ends FALL_VIEW before the fall."""
    t = np.arange(0.0, 10.0, 0.0025)
    df = pd.DataFrame({"t": t})
    for i, foot in enumerate(FEET):
        x = np.full(len(t), 0.3 * i)
        if foot == "LF":
            x = x + np.where((t > 2.0) & (t < 2.05), 2.0 * (t - 2.0), 0.0)  # a 2 m/s whip
            x = x + np.where(t > 9.5, 3.0 * (t - 9.5), 0.0)  # the tumble
        df[f"foot_{foot}_x"], df[f"foot_{foot}_y"], df[f"foot_{foot}_z"] = x, 0.0 * t, 0.0 * t
    end, why = view_end(df, 9.9)
    assert end == pytest.approx(9.5, abs=0.01) and "m/s" in why
    still = df.assign(foot_LF_x=0.0 * t)
    assert view_end(still, 9.9) == (pytest.approx(9.9 - FALL_VIEW), f"{FALL_VIEW:g} s before")


@pytest.mark.slow
@pytest.mark.parametrize("name", [w for w in WALKS if not w.startswith("fig")])
def test_full_walk_reproduces_committed_verdict(name: str, tmp_path: Path) -> None:
    committed = json.loads((ROOT / "results" / name / "verdict.json").read_text())
    result = CliRunner().invoke(app, ["run", str(ROOT / "configs" / f"{name}.yaml"),
                                      "--out", str(tmp_path)])
    assert result.exit_code == committed["exit_code"], result.output
    fresh = json.loads((tmp_path / "verdict.json").read_text())
    assert fresh["label"] == committed["label"]
    outcomes = [(i["variant"], i["metric"], i["outcome"]) for i in fresh["items"]]
    assert outcomes == [(i["variant"], i["metric"], i["outcome"]) for i in committed["items"]]


def test_a_command_faster_than_the_gait_is_said_before_the_run(tmp_path, monkeypatch) -> None:
    """The stride cap scales a fast command down (metrics.json's walk_speed_share): `pidexp
    run` says so in a note before the run's time is spent, with the share the run records;
    the shipped walks plan their whole command (no such note)."""
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(app, ["run", str(ROOT / "configs" / "walk_turn.yaml"), "--set",
                                      "walk.velocity=[0.6, 0.0]", "--duration", "0.2",
                                      "--out", "fast"])
    assert result.exit_code == 0, result.output
    lines = result.output.splitlines()
    said = [line for line in lines if "the gait plans" in line]
    assert len(said) == 1, result.output
    assert lines.index(said[0]) < lines.index(next(x for x in lines if "figure" in x))
    m = json.loads((tmp_path / "fast" / "default" / "metrics.json").read_text())
    share = m["walk_speed_share"]
    assert 0 < share < 0.2  # 0.6 m/s asked, at most a 0.45 m stride per ~6 s cycle
    assert said[0].startswith(
        f"note: walk_turn: the gait plans {share:.0%} of the command (walk_speed_share "
        f"{share:.3g}): {m['walk_speed_planned']:.3g} m/s of walk.velocity = [0.6, 0.0] m/s, "
        f"{m['walk_yaw_rate_planned']:.3g} rad/s of walk.yaw_rate = 0.1 rad/s; a foot steps "
        "at most walk.stride = 0.45 m per "), said[0]
    plans = plan_experiments([ROOT / "configs" / f"{name}.yaml" for name in WALKS], short=True)
    assert [plan.cfg.name for plan in plans] == WALKS
    assert not [note for plan in plans for note in plan.notes if "the gait plans" in note]
