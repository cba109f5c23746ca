"""`controller.kind` in the product: keys that mean nothing for a kind, variants that share
a run, baseline-labelled verdicts, every figure config and every comparison study run
under the baselines (short horizons; the full studies are slow).
"""

import json
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from pidexp.analysis import comparison as C
from pidexp.analysis.verdict import evaluate
from pidexp.cli import app
from pidexp.config import load_config, shared_runs, variant_configs
from pidexp.control.config import meaningful_keys
from pidexp.errors import ConfigError
from pidexp.orchestration.experiment import plan_experiments, run_experiment
from pidexp.orchestration.sweep import plan_sweep, run_sweep

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"
FIGURES = sorted(CONFIGS.glob("fig*.yaml"))
STUDIES = sorted((CONFIGS / "ablations").glob("compare_*.yaml"))
BASELINES = ("wbqp", "joint_pd")
HORIZON = 0.25  # [s] a figure config under a baseline, in the default run


def write(tmp_path, text: str) -> Path:
    path = tmp_path / "cfg.yaml"
    path.write_text(text)
    return path


def test_meaningful_keys():
    assert "constrained_space" not in meaningful_keys("wbqp")
    assert {"mu", "use_fext_hat", "solver", "estimator", "wbqp"} <= meaningful_keys("wbqp")
    assert meaningful_keys("joint_pd") >= {"torso", "swing", "gravity_comp", "model", "joint_pd"}
    assert not {"mu", "use_fext_hat", "solver", "wbqp"} & meaningful_keys("joint_pd")
    assert not {"wbqp", "joint_pd"} & meaningful_keys("hierarchical")


@pytest.mark.parametrize("text, overrides, where", [
    ("controller: {kind: wbqp, constrained_space: false}\n", [], "controller.constrained_space"),
    ("variants:\n  a: {controller: {kind: joint_pd, mu: 0.5}}\n", [],
     "variants.a.controller.mu"),
    ("controller: {kind: joint_pd}\n", ["controller.use_fext_hat=false"],
     "--set controller.use_fext_hat"),
    ("name: x\n", ["controller.kind=wbqp", "controller.nullspace=printed"],
     "--set controller.nullspace"),
    ("controller: {kind: hierarchical, wbqp: {torso_weight: 2.0}}\n", [], "controller.wbqp"),
    ("variants:\n  a: {controller: {kind: joint_pd}}\n",
     ["controller.kind=wbqp", "variants.a.controller.mu=0.5"], "--set variants.a.controller.mu"),
])
def test_a_key_that_means_nothing_for_the_named_kind_is_refused(tmp_path, text, overrides,
                                                                   where):
    with pytest.raises(ConfigError) as exc:
        load_config(write(tmp_path, text), overrides, check_kinds=True)
    message = str(exc.value)
    assert where in message and "means nothing for controller.kind" in message
    assert "\n" not in message


def test_a_figure_config_keeps_its_keys_under_another_kind():
    """fig04 sets mu and its variants use_fext_hat for the paper's controller: run with
    --set controller.kind=joint_pd they are kept, without effect."""
    cfg = load_config(CONFIGS / "fig04_push.yaml", ["controller.kind=joint_pd"], check_kinds=True)
    assert cfg.controller.kind == "joint_pd" and cfg.controller.mu == 0.45
    assert shared_runs(variant_configs(cfg)) == {"without_fx": "without_fx",
                                                 "with_fx": "without_fx"}
    cfg = load_config(CONFIGS / "fig04_push.yaml", ["controller.kind=wbqp"], check_kinds=True)
    assert shared_runs(variant_configs(cfg)) == {"without_fx": "without_fx", "with_fx": "with_fx"}
    cfg = load_config(CONFIGS / "fig10_slope_stand.yaml", ["controller.kind=wbqp"])
    assert set(shared_runs(variant_configs(cfg)).values()) == {"without_constrained"}
    cfg = load_config(CONFIGS / "fig10_slope_stand.yaml")  # the paper's: two runs
    assert len(set(shared_runs(variant_configs(cfg)).values())) == 2


def test_cli_refuses_in_one_line_and_writes_nothing(tmp_path):
    out = tmp_path / "out"
    result = CliRunner().invoke(app, ["run", str(CONFIGS / "fig04_push.yaml"), "--out", str(out),
                                      "--set", "controller.kind=wbqp",
                                      "--set", "controller.epsilon=1e-8"])
    assert result.exit_code == 2
    assert "controller.epsilon" in result.output and "wbqp" in result.output
    assert not out.exists()


def test_baseline_verdicts_are_labelled_with_the_controller():
    cfg = load_config(CONFIGS / "fig04_push.yaml", ["controller.kind=wbqp"])
    good = {"status": "complete", "cone_max_measured": 0.5, "slip_max": 0.0, "fall": False}
    worse = {**good, "cone_max_measured": 0.995}
    verdict = evaluate(cfg, {"with_fx": good, "without_fx": worse})
    assert verdict.label == "wbqp: holds"
    assert {i.outcome for i in verdict.items} == {"holds"}  # known failures are the paper's
    assert all(i.known_failure is None for i in verdict.items)
    verdict = evaluate(cfg, {"with_fx": worse, "without_fx": good})
    assert verdict.label == "wbqp: fails" and not verdict.ok
    assert verdict.to_dict()["controller"] == "wbqp"
    paper = evaluate(load_config(CONFIGS / "fig04_push.yaml"), {"with_fx": good,
                                                                "without_fx": worse})
    assert paper.label in ("reproduced", "not reproduced", "failed")


@pytest.mark.parametrize("kind", BASELINES)
@pytest.mark.parametrize("path", FIGURES, ids=[p.stem for p in FIGURES])
def test_every_figure_config_runs_under_each_baseline(path, kind, tmp_path):
    [plan] = plan_experiments([path], overrides=[f"controller.kind={kind}"], duration=HORIZON)
    cfg, default_dir = plan.cfg, plan.exp_dir
    assert default_dir == Path("results") / "baselines" / kind / cfg.name
    verdict, paths = run_experiment(cfg, tmp_path / "exp")
    assert verdict.label.startswith(f"{kind}: ")
    assert paths.figure.is_file()
    for name, d in paths.variant_dirs.items():
        metrics = json.loads((d / "metrics.json").read_text())
        assert metrics["status"] == "complete", (name, metrics.get("reason"))
        assert yaml.safe_load((d / "config.yaml").read_text())["controller"]["kind"] == kind
    written = json.loads(paths.verdict.read_text())
    assert written["controller"] == kind and "reproduced" not in written["label"]


def _small_grid(path: Path) -> list[str]:
    """Two values per key: one grid point's worth of each axis, both ends of the kinds."""
    cfg = load_config(path)
    items = []
    for key, values in cfg.sweep.grid.items():
        if key == "controller.kind":
            continue
        values = values.values() if hasattr(values, "values") and callable(values.values) else values
        items.append(f"{key}={json.dumps(list(values)[-1])}")
    return items


# the hierarchy's timeline compressed to one second (its short horizon reaches the push at 2.5 s)
COMPRESSED = {"compare_hierarchy": ["duration=1.0", "stance.swing_start=0.3",
                                    "stance.swing_time=0.3", "disturbances.0.start=0.7"]}


@pytest.mark.parametrize("path", STUDIES, ids=[p.stem for p in STUDIES])
def test_every_comparison_study_runs_its_short_horizon(path, tmp_path):
    grid = _small_grid(path) + COMPRESSED.get(path.stem, [])
    plan = plan_sweep(path, grid, out=tmp_path / "study", short=True)
    kinds = {r.cfg.controller.kind for r in plan.runs}
    assert kinds == {"hierarchical", *BASELINES}
    result = run_sweep(plan, workers=1)
    assert all(row["status"] == "complete" for row in result.rows), result.rows
    assert result.plot is not None and result.plot.is_file()
    labels = {C.controller_label(row) for row in result.rows}
    assert any(label.startswith("joint_pd") for label in labels)
    assert all(row["verdict"].split(": ")[0] in BASELINES or row["verdict"] in
               ("reproduced", "not reproduced", "failed") for row in result.rows)
    if plan.cfg.variants:  # joint_pd's variants differ only in use_fext_hat: one run
        joint = [r for r in plan.runs if r.cfg.controller.kind == "joint_pd"]
        assert len(joint) == len(plan.cfg.variants) and joint[1].same_as is not None


def test_a_shared_run_is_a_result_of_both_variants(tmp_path):
    """Fig. 10 under wbqp: one run, in without_constrained/; `pidexp check` takes it for
    both variants (not stale), and a rerun keeps it as their one run."""
    from pidexp.orchestration.rundir import check_run_dir

    [plan] = plan_experiments([CONFIGS / "fig10_slope_stand.yaml"],
                              overrides=["controller.kind=wbqp"], duration=HORIZON)
    out = tmp_path / "exp"
    _, paths = run_experiment(plan.cfg, out)
    assert sorted(d.name for d in out.iterdir() if d.is_dir()) == ["without_constrained"]
    assert {d.name for d in paths.variant_dirs.values()} == {"without_constrained"}
    checked = check_run_dir(out)
    assert {m["status"] for m in checked.metrics.values()} == {"complete"}
    assert checked.verdict.label.startswith("wbqp: ")
    _, again = run_experiment(plan.cfg, out, only=["with_constrained"])  # the shared run
    assert json.loads((again.variant_dirs["with_constrained"] / "metrics.json")
                      .read_text())["status"] == "complete"
