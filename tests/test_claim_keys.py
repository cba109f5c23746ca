"""The keys claim maps need: the QP's mu tied to the floor's friction, push time profiles
(step, ramp, impulse), and `pidexp sweep --set / --duration`."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from pidexp.cli import app
from pidexp.config import apply_overrides, dump_config, load_config_dict, variant_configs
from pidexp.config.parsing import parse_yaml
from pidexp.errors import ConfigError
from pidexp.io import read_csv_rows
from pidexp.orchestration.runner import Simulation, run_variant
from pidexp.orchestration.sweep import plan_sweep, run_sweep


def tied(**extra) -> dict:
    return {"sim": {"friction": 0.5}, "controller": {"mu_fraction": 0.9}, **extra}


def test_mu_fraction_sets_the_qp_mu_from_the_floor_friction() -> None:
    cfg = load_config_dict(tied(), "tied")
    assert cfg.controller.mu == 0.45 and cfg.controller.mu_fraction == 0.9
    assert load_config_dict({"controller": {"mu_fraction": 0.5}}, "default_floor").controller.mu \
        == 0.4  # the default floor friction 0.8


def test_mu_fraction_follows_overrides_and_variants_of_the_friction() -> None:
    cfg = load_config_dict(tied(variants={"icy": {"sim": {"friction": 0.3}}, "base": {}}), "v")
    assert {n: c.controller.mu for n, c in variant_configs(cfg).items()} == {
        "icy": 0.27, "base": 0.45}
    data = cfg.model_dump(mode="json")
    assert "mu" not in data["controller"]  # derived, so a dump re-derives it
    moved = load_config_dict(apply_overrides(data, ["sim.friction=0.4"]), "moved")
    assert moved.controller.mu == 0.36
    again = load_config_dict(parse_yaml(dump_config(moved), "dump"), "dump")
    assert again == moved


def test_mu_and_mu_fraction_together_are_refused() -> None:
    with pytest.raises(ConfigError, match=r"controller\.mu: 0\.3: is derived from "
                                          r"controller\.mu_fraction"):
        load_config_dict(tied(), "both", ["controller.mu=0.3"])
    assert load_config_dict(tied(), "one", ["controller.mu_fraction=null",
                                            "controller.mu=0.3"]).controller.mu == 0.3
    with pytest.raises(ConfigError, match=r"controller\.mu_fraction: -1: must be > 0"):
        load_config_dict({"controller": {"mu_fraction": -1}}, "negative")


def test_ramps_must_fit_in_the_push() -> None:
    push = {"start": 1.0, "duration": 1.0, "force": [10.0, 0.0, 0.0]}
    cfg = load_config_dict({"disturbances": [{**push, "rise": 0.4, "fall": 0.6}]}, "ok")
    assert (cfg.disturbances[0].rise, cfg.disturbances[0].fall) == (0.4, 0.6)
    with pytest.raises(ConfigError, match=r"disturbances\.0\.fall: 0\.7: rise \+ fall must be "
                                          r"<= duration \(1\.0\)"):
        load_config_dict({"disturbances": [{**push, "rise": 0.4, "fall": 0.7}]}, "too_long")


def test_push_profiles_reach_mujoco_and_the_log(tmp_path: Path) -> None:
    """A trapezoid push: MuJoCo's applied force and the logged fext follow the profile."""
    push = {"start": 0.05, "duration": 0.2, "rise": 0.08, "fall": 0.04,
            "force": [40.0, -20.0, 0.0]}
    cfg = load_config_dict({"duration": 0.3, "disturbances": [push]}, "ramp")
    sim = Simulation(cfg)
    (p,) = sim.pushes
    base = sim.world._body_id("base")
    seen = []
    for _ in range(round(cfg.duration / cfg.sim.dt)):
        t = sim.world.time
        sim.world.step(np.zeros(12), 1, sim.pushes)  # one physics step: xfrc of time t
        seen.append((t, sim.world.data.xfrc_applied[base, :3].copy()))
    for t, applied in seen:
        expected = 0.0
        if 0.05 <= t < 0.25:
            expected = min(1.0, (t - 0.05) / 0.08, (0.25 - t) / 0.04)
        assert p.scale(t) == pytest.approx(expected, abs=1e-12)
        np.testing.assert_allclose(applied, expected * np.array(push["force"]), atol=1e-9)
    assert max(p.scale(t) for t, _ in seen) == 1.0

    run_variant(cfg, tmp_path / "run")
    rows = read_csv_rows(tmp_path / "run" / "timeseries.csv")
    for row in rows:
        t = float(row["t"])
        assert float(row["fext_x"]) == pytest.approx(40.0 * p.scale(t), abs=1e-9)


STUDY = """\
name: opts
duration: 0.2
sim: {friction: 0.5}
controller: {mu_fraction: 0.9}
sweep:
  grid:
    sim.friction: [0.4, 0.6]
"""


def test_sweep_takes_set_and_duration(tmp_path: Path) -> None:
    study = tmp_path / "opts.yaml"
    study.write_text(STUDY)
    plan = plan_sweep(study, (), tmp_path / "out", overrides=["controller.use_fext_hat=false"],
                      duration=0.1)
    assert [r.cfg.duration for r in plan.runs] == [0.1, 0.1]
    assert [r.cfg.controller.use_fext_hat for r in plan.runs] == [False, False]
    assert [r.cfg.controller.mu for r in plan.runs] == [0.36, 0.54]  # tied to the grid's friction

    out = tmp_path / "ran"
    result = CliRunner().invoke(app, ["sweep", str(study), "--duration", "0.05", "--set",
                                      "controller.use_fext_hat=false", "--out", str(out)])
    assert result.exit_code == 0, result.output
    rows = read_csv_rows(out / "sweep.csv")
    assert [r["status"] for r in rows] == ["complete", "complete"]
    run = load_config_dict(parse_yaml((out / rows[0]["point"] / "default" / "config.yaml")
                                      .read_text(), "run"), "run")
    assert run.duration == 0.05 and run.controller.use_fext_hat is False

    both = CliRunner().invoke(app, ["sweep", str(study), "--duration", "0.05", "--quick",
                                    "--out", str(tmp_path / "no")])
    assert both.exit_code == 2 and "--quick and --duration exclude each other" in both.output
    bad = CliRunner().invoke(app, ["sweep", str(study), "--set", "controller.mux=1",
                                   "--out", str(tmp_path / "no")])
    assert bad.exit_code == 2 and "controller.mux: unknown key" in bad.output
    assert not (tmp_path / "no").exists()


def test_a_changed_claim_rejudges_a_sweep_without_running_it(tmp_path: Path) -> None:
    study = tmp_path / "opts.yaml"
    study.write_text(STUDY + "expect:\n  - {metric: fall, op: '==', value: 0}\n")
    out = tmp_path / "out"
    first = run_sweep(plan_sweep(study, (), out, duration=0.05))
    assert first.ran == 2 and [r["claims_failed"] for r in first.rows] == ["", ""]
    study.write_text(STUDY.replace('name: opts', 'name: opts\ndescription: "judged again"')
                     + "expect:\n  - {metric: fall, op: '==', value: 1}\n")
    again = run_sweep(plan_sweep(study, (), out, duration=0.05))
    assert (again.ran, again.skipped) == (0, 2)
    assert [r["claims_failed"] for r in again.rows] == ["1", "1"]
    moved = run_sweep(plan_sweep(study, (), out, duration=0.06))  # a change that makes runs
    assert moved.ran == 2
