"""No silent clamps (docs/INTERFACES.md): a config value the run could not honour is
refused in one line naming the key and what is allowed, or applied and said."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from pidexp.cli import app
from pidexp.config import load_config, with_duration
from pidexp.orchestration.experiment import horizon_notes

ROOT = Path(__file__).resolve().parents[1]
FIG04 = ROOT / "configs" / "fig04_push.yaml"


@pytest.mark.parametrize("sets, expected", [
    # the MCAP's channels are written at most once per control tick (400 Hz here)
    (["log.tf_rate=1000"], "log.tf_rate: 1000.0: must be <= the control rate 1 / control.dt "
                           "= 400 Hz (one message per control tick)"),
    (["control.dt=0.01", "log.forces_rate=150"], "log.forces_rate: 150.0: must be <= the "
                                                 "control rate 1 / control.dt = 100 Hz"),
    # a video of more frames per second than ticks would play faster than the run
    (["render.enabled=true", "render.video=gif", "control.dt=0.01", "render.fps=150"],
     "render.fps: 150.0: must be <= the control rate 1 / control.dt = 100 Hz"),
    (["render.enabled=true", "render.times=[1.0, 7.0]"],
     "render.times.1: 7.0: must be <= duration (6 s)"),
    # each random push lies in its own slot of the window: 4 s / 8 = 0.5 s
    (["random_pushes.count=8", "random_pushes.window=[1.0, 5.0]"],
     "random_pushes.duration: [0.3, 0.6]: the longest must fit one slot of the window "
     "(window / count = 0.5 s)"),
])
def test_a_value_the_run_cannot_honour_is_refused_in_one_line(tmp_path, sets, expected):
    out = tmp_path / "out"
    args = ["run", str(FIG04), "--out", str(out)] + [a for s in sets for a in ("--set", s)]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2, result.output
    assert len(result.stderr.splitlines()) == 1 and expected in result.stderr, result.stderr
    assert not out.exists()


def test_the_highest_rates_the_run_can_honour_are_accepted():
    cfg = load_config(FIG04, ["log.tf_rate=100", "render.enabled=true", "render.video=mp4",
                              "control.dt=0.01", "render.fps=100", "render.times=[6.0]"])
    assert (cfg.log.tf_rate, cfg.render.fps, cfg.render.times) == (100.0, 100.0, (6.0,))
    # without rendering its times and rate mean nothing: a shorter --set duration is fine
    assert load_config(FIG04, ["duration=1.2"]).render.times == (3.5,)


def test_a_shorter_horizon_drops_the_snapshots_after_it_and_says_so():
    full = load_config(FIG04, ["render.enabled=true", "render.times=[0.5, 3.5]"])
    short = with_duration(full, 1.0)
    assert short.render.times == (0.5,)  # the run's config.yaml records what it takes
    (note,) = horizon_notes(full, short)
    assert "; 1 snapshot (render.times) after 1 s not taken;" in note


def test_a_duration_between_ticks_runs_the_nearest_tick_and_says_so(tmp_path, no_figures):
    out = tmp_path / "out"
    result = CliRunner().invoke(app, ["run", str(FIG04), "--out", str(out), "--variant",
                                      "with_fx", "--duration", "0.0513"])
    assert result.exit_code in (0, 1), result.output
    assert ("note: fig04_push: duration 0.0513 s is 20.52 control periods (control.dt = "
            "0.0025 s): it runs 21 ticks (0.0525 s)") in result.stdout
    metrics = json.loads((out / "with_fx" / "metrics.json").read_text())
    assert metrics["ticks"] == 21 and metrics["duration_planned"] == 0.0513
    assert yaml.safe_load((out / "with_fx" / "config.yaml").read_text())["duration"] == 0.0513
