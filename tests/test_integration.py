"""The product end to end: every shipped config, the CLI, the files a run writes.

Every YAML under configs/ loads and runs its `--quick` horizon without NaN;
`pidexp run configs/fig04_push.yaml --quick --out DIR` (through typer's
CliRunner) writes each variant's config, MCAP, CSV and metrics, the figure
and the verdict; the MCAP reads back with mcap's reader, one message per tick
per channel; `pidexp plot` and `pidexp check` work on the folder. The full
Fig. 4 run is marked slow.
"""

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

from pidexp.log.mcapread import mcap_summary, read_mcap
from pidexp.cli import app
from pidexp.config import dump_config, load_config, load_config_dict, quick, variant_configs
from pidexp.model.robot import FEET, JOINTS
from pidexp.orchestration.runner import run_variant

ROOT = Path(__file__).resolve().parents[1]
CONFIG_DIR = ROOT / "configs"
CONFIGS = sorted(p for p in CONFIG_DIR.rglob("*") if p.suffix in (".yaml", ".yml") and p.is_file())
FIG04 = CONFIG_DIR / "fig04_push.yaml"
TOPICS = {"/tick"}  # pidexp's own channel, every tick
SCENE_TOPICS = {"/tf", "/joint_states", "/scene/robot", "/scene/forces"}
CONE_ROUNDOFF = 1e-9  # a cone usage of exactly 1 computed with round-off
QP_FINE = {"solved", "skipped"}  # skipped: the unconstrained optimum already fits the cones
BASE_ROW_TOL = 1e-8  # [N, Nm]
BASE_ROW_TOL_FALLING = 1e-2  # [N, Nm] while the robot falls (see its use)
XYZ = ("x", "y", "z")
COLUMNS = (
    ["t", "base_x", "base_y", "base_z"]
    + [f"stance_{f}" for f in FEET]
    + [f"foot_{f}_{a}" for f in FEET for a in XYZ]
    + [f"grf_{f}_{a}" for f in FEET for a in XYZ]
    + [f"grf_pred_{f}_{a}" for f in FEET for a in XYZ]
    + [f"cone_{f}" for f in FEET]
    + [f"cone_pred_{f}" for f in FEET]
    + [f"fext_{a}" for a in XYZ]
    + [f"fext_hat_{a}" for a in XYZ]
    + [f"tau_{j}" for j in JOINTS]
    + ["tau_base_norm", "gravity_comp", "f_motion_norm", "fext_hat_norm", "qp_status", "qp_us",
       "tick_us"]
)
# columns that must be finite on every tick of any run (state, commands, bookkeeping)
ALWAYS_FINITE = (
    ["t", "base_x", "base_y", "base_z"]
    + [f"foot_{f}_{a}" for f in FEET for a in XYZ]
    + [f"grf_{f}_{a}" for f in FEET for a in XYZ]
    + [f"fext_hat_{a}" for a in XYZ]
    + [f"tau_{j}" for j in JOINTS]
    + ["tau_base_norm", "f_motion_norm", "fext_hat_norm"]
)


def ids(paths):
    return [str(p.relative_to(CONFIG_DIR)) for p in paths]


def test_configs_are_shipped():
    assert FIG04 in CONFIGS
    names = [load_config(p).name for p in CONFIGS]
    assert len(names) == len(set(names))  # each writes its own results/<name>


@pytest.mark.parametrize("path", CONFIGS, ids=ids(CONFIGS))
def test_config_loads_and_round_trips(path):
    cfg = load_config(path)
    variants = variant_configs(cfg)
    assert variants
    for name, resolved in variants.items():
        assert resolved.variants == {}
        again = load_config_dict(yaml.safe_load(dump_config(resolved)), "round-trip")
        assert again == resolved, name
    short = quick(cfg)
    assert short.duration == cfg.ci.duration
    assert all(d.start < short.duration for d in short.disturbances)


@pytest.mark.parametrize("path", CONFIGS, ids=ids(CONFIGS))
def test_config_runs_its_quick_horizon(path, tmp_path):
    cfg = quick(load_config(path))
    for name, resolved in variant_configs(cfg).items():
        result = run_variant(resolved, tmp_path / name)
        assert result.status == "complete", (name, result.metrics)
        df = pd.read_csv(tmp_path / name / "timeseries.csv")
        metrics = json.loads((tmp_path / name / "metrics.json").read_text())
        ticks = round(resolved.duration / resolved.control.dt)
        if metrics.get("fall"):  # a claimed fall (Fig. 10 without tau_c): the run stops there
            assert len(df) <= ticks and abs(df["t"].iloc[-1] - metrics["fall_time"]) < 0.01, name
        else:
            assert len(df) == ticks, name
        for column in ALWAYS_FINITE:
            values = pd.to_numeric(df[column], errors="coerce").to_numpy(dtype=float)
            assert np.isfinite(values).all(), (name, column)
        # the admissible torques' base rows vanish to round-off; in a claimed fall (Fig. 10
        # without tau_c: feet sliding from the first tick, the robot tipping) the stance
        # Jacobian nears singular and single ticks reach ~1e-3 Nm (of ~100 Nm torques)
        tol = BASE_ROW_TOL_FALLING if metrics.get("fall") else BASE_ROW_TOL
        assert df["tau_base_norm"].max() < tol, name
        if resolved.controller.constrained_space:
            assert set(df["qp_status"]) <= QP_FINE, name
        assert metrics["status"] == "complete", name
        assert metrics["completed"] is (not metrics.get("fall")), name


# ----------------------------------------------------------------------------- the CLI


@pytest.fixture(scope="module")
def fig04_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("fig04") / "exp"
    result = CliRunner().invoke(app, ["run", str(FIG04), "--quick", "--out", str(out)])
    return out, result


@pytest.fixture(scope="module")
def fig04_cfg():
    return quick(load_config(FIG04))


def _variant_dirs(out, cfg):
    return {name: out / name for name in variant_configs(cfg)}


def test_cli_run_exits_by_the_verdict(fig04_run):
    out, result = fig04_run
    assert result.exception is None or isinstance(result.exception, SystemExit), result.output
    verdict = json.loads((out / "verdict.json").read_text())
    assert result.exit_code == verdict["exit_code"] == (0 if verdict["ok"] else 1)
    assert "verdict" in result.output and "fig04_push" in result.output
    assert len(verdict["items"]) == len(load_config(FIG04).expect)


def test_cli_run_writes_every_file(fig04_run, fig04_cfg):
    out, _ = fig04_run
    assert (out / "config.yaml").is_file()
    assert load_config(out / "config.yaml") == fig04_cfg
    dirs = _variant_dirs(out, fig04_cfg)
    assert sorted(dirs) == ["with_fx", "without_fx"]
    for name, d in dirs.items():
        for file in ("config.yaml", "run.mcap", "timeseries.csv", "metrics.json"):
            assert (d / file).is_file() and (d / file).stat().st_size > 0, (name, file)
        assert load_config(d / "config.yaml") == variant_configs(fig04_cfg)[name]
        metrics = json.loads((d / "metrics.json").read_text())
        ticks = round(fig04_cfg.duration / fig04_cfg.control.dt)
        assert metrics["status"] == "complete" and metrics["ticks"] == ticks
    png = out / "fig04_push.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert png.stat().st_size > 10_000


def _read_csv(out, name):
    return pd.read_csv(out / name / "timeseries.csv", keep_default_na=False, na_values=[""])


def test_csv_columns_and_ticks(fig04_run, fig04_cfg):
    out, _ = fig04_run
    dt = fig04_cfg.control.dt
    for name in variant_configs(fig04_cfg):
        df = _read_csv(out, name)
        missing = [c for c in COLUMNS if c not in df.columns]
        assert not missing, (name, missing)
        assert len(df) == round(fig04_cfg.duration / dt)
        assert np.allclose(np.diff(df["t"]), dt, rtol=0, atol=1e-12)
        assert df["t"].iloc[0] == 0.0
        assert set(df["qp_status"]) <= QP_FINE
        assert df["tau_base_norm"].max() < BASE_ROW_TOL
        assert (df[[f"stance_{f}" for f in FEET]] == 1).all().all()
        assert (df["gravity_comp"] == 1.0).all()
        assert (df["qp_us"] >= 0).all() and (df["tick_us"] > 0).all()
        # the push of the config (45, 45, 0) N from t = 1 s, as applied and as estimated
        pushed = df["t"] >= 1.0
        assert (df.loc[pushed, "fext_x"] == 45.0).all() and (df.loc[~pushed, "fext_x"] == 0).all()
        late = df["t"] >= 1.5
        assert np.allclose(df.loc[late, "fext_hat_x"], 45.0, rtol=0.1)
        assert np.allclose(df.loc[late, "fext_hat_y"], 45.0, rtol=0.1)
        cones = df[[f"cone_{f}" for f in FEET] + [f"cone_pred_{f}" for f in FEET]].to_numpy()
        # inside the closed cone: the QP's answer (an active-set solver's: exact) can put a
        # predicted force on a corner of the inscribed pyramid, where it touches the cone
        assert (cones >= 0).all() and (cones <= 1.0 + CONE_ROUNDOFF).all()


def test_mcap_reads_back_one_message_per_tick_per_channel(fig04_run, fig04_cfg):
    out, _ = fig04_run
    for name in variant_configs(fig04_cfg):
        df = _read_csv(out, name)
        summary = mcap_summary(out / name / "run.mcap")
        assert set(summary.channels) == TOPICS | SCENE_TOPICS | {"/robot_description"}
        for topic in TOPICS:
            assert summary.channels[topic].message_count == len(df), (name, topic)
        messages = read_mcap(out / name / "run.mcap")
        times = [round(t * 1e9) for t in df["t"]]
        for topic in TOPICS:
            assert [log_time for log_time, _ in messages[topic]] == times, (name, topic)


def _f32(values) -> list[float]:
    """The values at the MCAP's precision (float32), as its numbers decode."""
    return np.asarray(values, dtype=np.float32).tolist()


def test_mcap_messages_agree_with_the_csv(fig04_run, fig04_cfg):
    out, _ = fig04_run
    df = _read_csv(out, "with_fx")
    messages = read_mcap(out / "with_fx" / "run.mcap")
    for i in (0, 1, 400, len(df) - 1):
        row = df.iloc[i]
        tick = messages["/tick"][i][1]
        joints = [c for c in df.columns if c[len("tau_"):] in JOINTS]  # pinocchio's order
        assert sorted(c[len("tau_"):] for c in joints) == sorted(JOINTS)
        assert _f32(tick["tau_joints"]) == _f32([row[c] for c in joints])
        assert tick["qp_status"] == row["qp_status"]
        assert _f32(tick["fext_hat"][:3]) == _f32([row[f"fext_hat_{a}"] for a in XYZ])
        assert tick["t"] == row["t"]  # exact
        for leg in FEET:
            assert _f32(tick[f"grf_{leg}"]) == _f32([row[f"grf_{leg}_{a}"] for a in XYZ])
            assert _f32(tick[f"foot_{leg}"]) == _f32([row[f"foot_{leg}_{a}"] for a in XYZ])
            assert _f32(tick[f"contact_force_{leg}"]) == _f32(
                [row[f"grf_pred_{leg}_{a}"] for a in XYZ])
            assert _f32([tick[f"cone_{leg}"]]) == _f32([row[f"cone_{leg}"]])
            assert tick[f"stance_{leg}"] is True
        assert _f32(tick["wrench"][:3]) == _f32([row[f"fext_{a}"] for a in XYZ])
        assert len(tick["q"]) == 19 and len(tick["v"]) == 18


def test_mcap_state_is_the_state_at_its_time_stamp(fig04_run):
    out, _ = fig04_run
    df = _read_csv(out, "with_fx")
    messages = read_mcap(out / "with_fx" / "run.mcap")
    for i in (0, 1, 400):
        q = messages["/tick"][i][1]["q"]
        assert _f32(q[:3]) == _f32([df.iloc[i][f"base_{a}"] for a in XYZ]), i


def test_cli_plot_redraws_the_figure(fig04_run):
    out, _ = fig04_run
    png = out / "fig04_push.png"
    png.unlink()
    result = CliRunner().invoke(app, ["plot", str(out)])
    assert result.exit_code == 0, result.output
    assert png.is_file() and png.read_bytes()[:4] == b"\x89PNG"
    assert str(png) in result.output


def test_cli_check_reevaluates_the_verdict(fig04_run):
    out, run_result = fig04_run
    before = json.loads((out / "verdict.json").read_text())
    (out / "verdict.json").unlink()
    result = CliRunner().invoke(app, ["check", str(out)])
    assert result.exit_code == run_result.exit_code, result.output
    after = json.loads((out / "verdict.json").read_text())
    assert [i["outcome"] for i in after["items"]] == [i["outcome"] for i in before["items"]]
    assert after["label"] in result.output


@pytest.mark.slow
def test_full_fig04_run_reproduces_its_verdict(tmp_path):
    """The full 6 s Fig. 4 experiment: every expectation holds or is a known failure."""
    result = CliRunner().invoke(app, ["run", str(FIG04), "--out", str(tmp_path)])
    verdict = json.loads((tmp_path / "verdict.json").read_text())
    assert result.exit_code == 0, result.output
    assert verdict["ok"] and verdict["label"] in ("reproduced", "not reproduced")
    for name in ("with_fx", "without_fx"):
        metrics = json.loads((tmp_path / name / "metrics.json").read_text())
        assert metrics["status"] == "complete" and metrics["fall"] is False
        full = load_config(FIG04)
        assert metrics["ticks"] == round(full.duration / full.control.dt)
        assert metrics["tau_base_norm_max"] < BASE_ROW_TOL
    with_fx = json.loads((tmp_path / "with_fx" / "metrics.json").read_text())
    assert with_fx["slip_max"] < 0.003
    assert math.isfinite(with_fx["cone_max_measured"]) and with_fx["cone_max_measured"] < 1.0
