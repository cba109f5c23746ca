"""A claim about an event after a shortened horizon is not judged (through the CLI).

`--duration` drops the pushes that start after the horizon; a claim about a variant that
lost pushes gets the first dropped push's start as its ``after`` and is not judged, as is
a claim whose own ``after`` lies beyond the horizon; the label says the run was too
short, never ``failed`` or ``reproduced``. At full length every claim is judged.
Real runs (0.2-0.4 s simulated), figures as placeholders.
"""

from __future__ import annotations

import json

import yaml

from typer.testing import CliRunner

from pidexp.cli import app

CONFIG = """\
name: horizon
duration: 0.4
disturbances: [{start: 0.3, duration: 0.05, force: [10.0, 0.0, 0.0], body: base}]
variants: {pushed: {}, still: {disturbances: []}}
expect:
  - {metric: fall, variant: pushed, op: "==", value: 0, description: "the push does not tip it"}
  - {metric: fall, variant: still, op: "==", value: 0}
  - {metric: cone_max_measured, variant: still, op: "<", value: 1.0, after: 0.25}
  - {metric: cone_max_measured, variant: still, op: "<", other: pushed}
"""


def invoke(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def test_claims_beyond_a_short_horizon_are_not_judged(tmp_path, no_figures):
    (tmp_path / "h.yaml").write_text(CONFIG)
    out = tmp_path / "short"
    short = invoke("run", tmp_path / "h.yaml", "--out", out, "--duration", "0.2")
    assert short.exit_code == 0, short.output  # nothing judged failed
    verdict = json.loads((out / "verdict.json").read_text())
    assert [i["outcome"] for i in verdict["items"]] == [
        "not_judged", "holds", "not_judged", "not_judged"]
    assert verdict["label"] == "run too short: 3 of 4 claims not judged"
    reasons = [i["reason"] for i in verdict["items"]]
    assert reasons[0] == reasons[3] == "beyond the horizon (0.2 s < 0.3 s)"  # the push's start
    assert reasons[2] == "beyond the horizon (0.2 s < 0.25 s)"  # the claim's own `after`
    assert "NOT JUDGED      pushed: fall == 0.0 — not judged: beyond the horizon (0.2 s < 0.3 s)" \
        in short.stdout
    assert "horizon: run too short: 3 of 4 claims not judged" in short.stdout
    assert ("runs 0.2 s of its 0.4 s; its claims are judged on this horizon, 3 about events "
            "after it are not judged; 1 push starting at or after 0.2 s dropped") in short.stdout
    # the config as run says when each claim's event is
    assert [e["after"] for e in yaml.safe_load(
        (out / "config.yaml").read_text())["expect"]] == [0.3, None, 0.25, 0.3]
    checked = invoke("check", out)  # re-judged from the folder: the same
    assert "run too short: 3 of 4 claims not judged" in checked.stdout, checked.output

    full = invoke("run", tmp_path / "h.yaml", "--out", tmp_path / "full")
    assert full.exit_code == 0, full.output
    verdict = json.loads((tmp_path / "full" / "verdict.json").read_text())
    assert [i["outcome"] for i in verdict["items"]] == ["holds"] * 4
    assert verdict["label"] == "reproduced"


def test_an_after_of_a_claim_is_validated(tmp_path):
    (tmp_path / "h.yaml").write_text(CONFIG.replace("after: 0.25", "after: -1.0"))
    result = invoke("run", tmp_path / "h.yaml", "--out", tmp_path / "out")
    assert result.exit_code == 2, result.output
    assert "expect.2.after" in result.output and "Traceback" not in result.output
