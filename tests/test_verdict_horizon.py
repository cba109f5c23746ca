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
    at_push = "beyond the horizon (its event at 0.3 s, the run ends at 0.2 s)"
    assert reasons[0] == reasons[3] == at_push  # the push's start
    assert reasons[2] == "beyond the horizon (its event at 0.25 s, the run ends at 0.2 s)"
    assert f"NOT JUDGED      pushed: fall == 0.0 — not judged: {at_push}" in short.stdout
    assert "horizon: run too short: 3 of 4 claims not judged" in short.stdout
    assert ("runs 0.2 s of its 0.4 s; its claims are judged on this horizon, 3 of 4 about events "
            "beyond it are not judged; 1 push starting at or after 0.2 s dropped") in short.stdout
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


def test_a_push_starting_exactly_at_the_horizon_is_beyond_it(tmp_path, no_figures):
    """One rule (`beyond_horizon`: at or after the end): the push at 0.3 s is dropped from a
    0.3-s run AND the claims about it are not judged (they were judged on a run without it)."""
    (tmp_path / "h.yaml").write_text(CONFIG)
    out = tmp_path / "at"
    result = invoke("run", tmp_path / "h.yaml", "--out", out, "--duration", "0.3")
    assert result.exit_code == 0, result.output
    verdict = json.loads((out / "verdict.json").read_text())
    assert [i["outcome"] for i in verdict["items"]] == [
        "not_judged", "holds", "holds", "not_judged"]
    assert verdict["items"][0]["reason"] == (
        "beyond the horizon (its event at 0.3 s, the run ends at 0.3 s)")
    assert "1 push starting at or after 0.3 s dropped" in result.stdout
    assert "2 of 4 about events beyond it are not judged" in result.stdout
    assert yaml.safe_load((out / "config.yaml").read_text())["disturbances"] == []


def test_the_horizon_note_counts_the_claims_of_the_variant_run(tmp_path, no_figures):
    """--variant: the note counts the claims the verdict judges (those of that variant)
    and the pushes that variant loses (none for `still`)."""
    late = CONFIG.split("expect:")[0] + """expect:
  - {metric: fall, variant: pushed, op: "==", value: 0, after: 0.38}
  - {metric: fall, variant: still, op: "==", value: 0}
  - {metric: cone_max_measured, variant: still, op: "<", value: 1.0, after: 0.38}
"""
    (tmp_path / "h.yaml").write_text(late)
    out = tmp_path / "one"
    result = invoke("run", tmp_path / "h.yaml", "--out", out, "--duration", "0.35",
                    "--variant", "still")
    assert result.exit_code == 0, result.output
    verdict = json.loads((out / "verdict.json").read_text())
    assert verdict["label"] == "run too short: 1 of 2 claims not judged"
    assert "1 of 2 about events beyond it are not judged" in result.stdout
    assert "dropped" not in result.stdout


WHOLE = """\
name: whole
duration: 0.4
random_pushes: {seed: 3, count: 2, window: [0.1, 0.35], duration: [0.05, 0.1], force: [5.0, 5.0]}
expect:
  - {metric: fall, op: "==", value: 0, whole_run: true, description: "never falls in the whole run"}
  - {metric: slip_max, op: "<", value: 0.003}
  - {metric: cone_max_measured, op: "<", value: 1.0, after: 0.05}
"""


def test_whole_run_claims_and_random_pushes_beyond_a_short_horizon(tmp_path, no_figures):
    """A ``whole_run`` claim is judged at full length only; a claim about a variant whose
    seeded random pushes start beyond the horizon is not judged; the note counts them."""
    from pidexp.config import load_config_dict
    from pidexp.sim.pushes import expand_random_pushes

    (tmp_path / "w.yaml").write_text(WHOLE)
    cfg = load_config_dict(yaml.safe_load(WHOLE), "w")
    starts = [p.start for p in expand_random_pushes(cfg.random_pushes)]
    horizon = round((starts[0] + starts[1]) / 2, 3)  # between the two pushes' starts
    assert starts[0] < horizon < starts[1]
    out = tmp_path / "short"
    result = invoke("run", tmp_path / "w.yaml", "--out", out, "--duration", horizon)
    assert result.exit_code == 0, result.output
    items = json.loads((out / "verdict.json").read_text())["items"]
    assert [i["outcome"] for i in items] == ["not_judged", "not_judged", "holds"]
    assert items[0]["reason"] == f"judged at full length only (0.4 s; the run ends at {horizon:g} s)"
    assert items[1]["reason"] == (
        f"beyond the horizon (its event at {starts[1]:g} s, the run ends at {horizon:g} s)")
    assert "run too short: 2 of 3 claims not judged" in result.stdout
    assert f"1 push starting at or after {horizon:g} s dropped" in result.stdout
    full = invoke("run", tmp_path / "w.yaml", "--out", tmp_path / "full")
    assert full.exit_code == 0, full.output
    items = json.loads((tmp_path / "full" / "verdict.json").read_text())["items"]
    assert [i["outcome"] for i in items] == ["holds"] * 3
