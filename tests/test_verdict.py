"""evaluate: every outcome, strict known failures, missing metrics, variant comparisons."""

import json
from types import SimpleNamespace

import pytest

from pidexp.analysis.metrics import write_metrics
from pidexp.analysis.verdict import evaluate, load_metrics, lookup, write_verdict


def expect(metric, op, value=None, variant="with_fx", other=None, known_failure=None,
           description=""):
    return SimpleNamespace(metric=metric, variant=variant, op=op, value=value, other=other,
                           known_failure=known_failure, description=description)


def config(*expectations, name="fig04_push"):
    return SimpleNamespace(name=name, expect=list(expectations))


METRICS = {
    "with_fx": {"status": "complete", "cone_max_measured": 0.63, "fall": False, "qp_failures": 0,
                "slip_foot": {"LF": 0.001, "RF": None}},
    "without_fx": {"status": "complete", "cone_max_measured": 1.12, "fall": False,
                   "qp_failures": 0, "slip_foot": {"LF": 0.04, "RF": 0.0}},
}


def outcome(*expectations, metrics=METRICS):
    verdict = evaluate(config(*expectations), metrics)
    return [item.outcome for item in verdict.items], verdict


def test_holds_and_fails():
    outcomes, verdict = outcome(expect("cone_max_measured", "<", 1.0),
                                expect("cone_max_measured", ">", 1.0))
    assert outcomes == ["holds", "fails"]
    assert not verdict.ok and verdict.exit_code == 1 and verdict.label == "failed"
    assert verdict.items[0].measured == 0.63 and verdict.items[0].target == 1.0


@pytest.mark.parametrize("op,value,holds", [
    ("<", 0.63, False), ("<=", 0.63, True), (">", 0.62, True), (">=", 0.64, False),
    ("==", 0.63, True), ("==", 0.6300001, False),
])
def test_operators(op, value, holds):
    outcomes, _ = outcome(expect("cone_max_measured", op, value))
    assert outcomes == ["holds" if holds else "fails"]


def test_all_hold_is_reproduced():
    outcomes, verdict = outcome(expect("cone_max_measured", "<", 1.0),
                                expect("fall", "==", False), expect("qp_failures", "==", 0))
    assert outcomes == ["holds"] * 3
    assert verdict.ok and verdict.exit_code == 0 and verdict.label == "reproduced"


def test_known_failure_that_fails_is_not_reproduced_and_ok():
    outcomes, verdict = outcome(
        expect("cone_max_measured", "<", 1.0),
        expect("cone_max_measured", ">", 1.0, variant="with_fx", known_failure="edge case"))
    assert outcomes == ["holds", "not_reproduced"]
    assert verdict.ok and verdict.exit_code == 0 and verdict.label == "not reproduced"
    assert verdict.variant_outcome("with_fx") == "not reproduced: edge case"


def test_known_failure_that_holds_is_a_strict_unexpected_pass():
    outcomes, verdict = outcome(expect("cone_max_measured", "<", 1.0, known_failure="slips"))
    assert outcomes == ["unexpected_pass"]
    assert not verdict.ok and verdict.exit_code == 1 and verdict.label == "failed"


def test_missing_metric_and_null_metric():
    outcomes, verdict = outcome(expect("no_such_metric", "<", 1.0),
                                expect("slip_foot.RF", "<", 0.01),
                                expect("slip_foot.LF", "<", 0.01))
    assert outcomes == ["missing", "missing", "holds"]
    assert "no value for no_such_metric" in verdict.items[0].reason
    assert not verdict.ok and verdict.label == "failed"


def test_missing_even_when_known_failure():
    outcomes, _ = outcome(expect("no_such_metric", "<", 1.0, known_failure="x"))
    assert outcomes == ["missing"]


def test_incomplete_or_absent_variant_is_missing():
    metrics = {**METRICS, "with_fx": {"status": "diverged", "reason": "NaN at t=2.1",
                                      "cone_max_measured": 0.5}}
    outcomes, verdict = outcome(expect("cone_max_measured", "<", 1.0),
                                expect("cone_max_measured", "<", 1.0, variant="nope"),
                                metrics=metrics)
    assert outcomes == ["missing", "missing"]
    assert verdict.items[0].reason == "variant with_fx diverged: NaN at t=2.1"
    assert "not run" in verdict.items[1].reason
    assert verdict.variant_outcome("with_fx") == "missing"


def test_comparison_between_variants():
    outcomes, verdict = outcome(
        expect("cone_max_measured", "<", other="without_fx"),
        expect("slip_foot.LF", ">", variant="without_fx", other="with_fx"),
        expect("cone_max_measured", ">", other="without_fx"))
    assert outcomes == ["holds", "holds", "fails"]
    assert verdict.items[0].target == 1.12


def test_comparison_with_a_failed_other_variant_is_missing():
    metrics = {**METRICS, "without_fx": {"status": "missing", "reason": "no metrics.json"}}
    outcomes, verdict = outcome(expect("cone_max_measured", "<", other="without_fx"),
                                metrics=metrics)
    assert outcomes == ["missing"]
    assert "without_fx missing" in verdict.items[0].reason


def test_default_variant_for_configs_without_variants():
    metrics = {"default": {"status": "complete", "fall": False}}
    outcomes, _ = outcome(expect("fall", "==", False, variant=None), metrics=metrics)
    assert outcomes == ["holds"]


def test_summary_lines():
    _, verdict = outcome(
        expect("cone_max_measured", "<", 1.0, description="stance feet inside their cones"),
        expect("cone_max_measured", "<", other="without_fx"),
        expect("nothing", "<", 1.0))
    lines = verdict.summary_lines()
    assert lines[0].split() == ("HOLDS with_fx: cone_max_measured = 0.63 < 1.0 "
                                "(stance feet inside their cones)").split()
    assert lines[1].split()[-4:] == ["0.63", "<", "without_fx", "1.12"]
    assert lines[2].startswith("MISSING")
    assert lines[-1] == "fig04_push: failed"


def test_no_expectations():
    verdict = evaluate(config(), METRICS)
    assert verdict.ok and verdict.items == () and verdict.label == "no expectations"


def test_lookup_dotted():
    assert lookup(METRICS["with_fx"], "slip_foot.LF") == 0.001
    assert lookup(METRICS["with_fx"], "slip_foot.XX") is None
    assert lookup(METRICS["with_fx"], "fall.deeper") is None


def test_write_verdict_and_load_metrics_roundtrip(tmp_path):
    for name, metrics in METRICS.items():
        write_metrics(tmp_path / name / "metrics.json", metrics)
    loaded = {name: load_metrics(tmp_path / name) for name in METRICS}
    loaded["absent"] = load_metrics(tmp_path / "absent")
    cfg = config(expect("cone_max_measured", "<", other="without_fx"),
                 expect("fall", "==", False, variant="absent"))
    verdict = evaluate(cfg, loaded)
    path = write_verdict(tmp_path / "verdict.json", verdict)
    data = json.loads(path.read_text())
    assert data["label"] == "failed" and data["exit_code"] == 1
    assert [i["outcome"] for i in data["items"]] == ["holds", "missing"]
    assert data["summary"] == verdict.summary_lines()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["verdict.json", "with_fx", "without_fx"]
