"""The verdict's comparison at a threshold: a value within round-off of it is AT it.

`>` and `<` do not hold there, `>=`, `<=` and `==` do, for a fixed value and for another
variant's value, with and without a known failure; outside the band the plain comparison
decides. The band is `threshold.ROUND_OFF_REL` (relative), `ROUND_OFF_ABS` at 0.
"""

from __future__ import annotations

import json
from types import SimpleNamespace

import pytest

from pidexp.analysis.threshold import ROUND_OFF_ABS, ROUND_OFF_REL, at_threshold, compare
from pidexp.analysis.verdict import evaluate, write_verdict


def claim(op, value=None, variant="a", other=None, known_failure=None):
    return SimpleNamespace(metric="cone_max_measured", variant=variant, op=op, value=value,
                           other=other, known_failure=known_failure, description="")


def judged(measured, op, value=1.0, known_failure=None):
    cfg = SimpleNamespace(name="fig", expect=[claim(op, value, known_failure=known_failure)])
    return evaluate(cfg, {"a": {"status": "complete", "cone_max_measured": measured}})


ONE_ULP_UP, ONE_ULP_DOWN = 1.0000000000000002, 0.9999999999999999  # what MuJoCo gives
INSIDE_BAND = (ONE_ULP_UP, ONE_ULP_DOWN, 1.0, 1 + 0.5 * ROUND_OFF_REL, 1 - 0.5 * ROUND_OFF_REL)
OUTSIDE_BAND = {"above": 1 + 10 * ROUND_OFF_REL, "below": 1 - 10 * ROUND_OFF_REL}


def test_the_band_is_one_named_relative_constant():
    assert ROUND_OFF_REL == 1e-9 and ROUND_OFF_ABS == 1e-12
    assert at_threshold(ONE_ULP_UP, 1.0) and at_threshold(ONE_ULP_DOWN, 1.0)
    assert at_threshold(100.0 * (1 + 0.5e-9), 100.0)  # relative: scales with the threshold
    assert not at_threshold(100.0 * (1 + 2e-9), 100.0)
    assert at_threshold(0.5e-12, 0.0) and not at_threshold(2e-12, 0.0)
    assert not at_threshold(False, 0.0) and not at_threshold(True, 1.0)  # bools are exact


@pytest.mark.parametrize("measured", INSIDE_BAND)
@pytest.mark.parametrize("op,holds", [("<", False), (">", False), ("<=", True), (">=", True),
                                      ("==", True)])
def test_inside_the_band_a_value_is_at_the_threshold(measured, op, holds):
    assert compare(measured, op, 1.0) == (holds, True)
    item = judged(measured, op).items[0]
    assert item.outcome == ("holds" if holds else "fails")
    assert item.at_threshold is (op != "==")  # `==` is about equality: nothing to flag


@pytest.mark.parametrize("side", ["above", "below"])
@pytest.mark.parametrize("op", ["<", ">", "<=", ">=", "=="])
def test_outside_the_band_the_plain_comparison_decides(side, op):
    measured = OUTSIDE_BAND[side]
    expected = {"<": side == "below", "<=": side == "below", ">": side == "above",
                ">=": side == "above", "==": False}[op]
    assert compare(measured, op, 1.0) == (expected, False)
    item = judged(measured, op).items[0]
    assert item.outcome == ("holds" if expected else "fails") and not item.at_threshold


def test_another_variants_value_is_a_threshold_too():
    cfg = SimpleNamespace(name="fig", expect=[claim(">", other="b"), claim(">=", other="b")])
    metrics = {"a": {"status": "complete", "cone_max_measured": ONE_ULP_UP},
               "b": {"status": "complete", "cone_max_measured": ONE_ULP_DOWN}}
    verdict = evaluate(cfg, metrics)
    assert [i.outcome for i in verdict.items] == ["fails", "holds"]  # both at the edge


def test_a_known_failure_at_its_threshold_is_not_reproduced():
    """Fig. 11(b)'s every-tick cone claim: RH at its edge for a tick (1 - 1e-16)."""
    verdict = judged(ONE_ULP_DOWN, "<", known_failure="RH at its cone edge after an impact")
    assert verdict.items[0].outcome == "not_reproduced" and verdict.label == "not reproduced"
    assert judged(0.992, "<", known_failure="stale").items[0].outcome == "unexpected_pass"


def test_the_item_says_it_was_at_the_threshold(tmp_path):
    verdict = judged(ONE_ULP_UP, ">=")
    line = verdict.items[0].line()
    assert "at the threshold within round-off: 1.0000000000000002" in line, line
    written = json.loads(write_verdict(tmp_path / "verdict.json", verdict).read_text())
    assert written["items"][0]["at_threshold"] is True
    assert json.loads(write_verdict(tmp_path / "v.json", judged(0.9, "<")).read_text())[
        "items"][0]["at_threshold"] is False
