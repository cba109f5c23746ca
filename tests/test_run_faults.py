"""Faults never lose a log or fake a result: a diverged run fails with its reason and time,
a fall is a result, QP failures fall back and are counted (short runs)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from hypothesis import settings

from pidexp.orchestration import runner
from pidexp.config import load_config_dict
from pidexp.control.qp_solvers import QPTolerance
from _run_checks import invoke, csv_rows, assert_logs_agree


# ----------------------------------------------------------------------------- faults


def test_divergence_is_a_failed_run_with_reason_time_and_readable_logs(tmp_path, no_figures):
    (tmp_path / "blowup.yaml").write_text(
        "duration: 0.5\ndisturbances: [{start: 0.05, duration: 0.2, force: [10000000, 0, 0]}]\n"
        'expect: [{metric: fall, op: "==", value: 0.0}]\n'
    )
    result = invoke("run", tmp_path / "blowup.yaml", "--out", tmp_path / "out")
    assert result.exit_code == 1, result.output
    assert "default: failed: simulation diverged" in result.stdout
    run_dir = tmp_path / "out" / "default"
    metrics = json.loads((run_dir / "metrics.json").read_text())
    assert metrics["status"] == "failed"
    assert metrics["reason"].startswith("simulation diverged at t = ")
    assert 0.05 < metrics["fail_time"] < 0.25
    assert metrics["ticks"] < 0.5 / 0.0025
    assert_logs_agree(run_dir, metrics["ticks"])
    t_last = float(csv_rows(run_dir / "timeseries.csv")[-1][0])
    assert t_last < metrics["fail_time"]
    verdict = json.loads((tmp_path / "out" / "verdict.json").read_text())
    assert [i["outcome"] for i in verdict["items"]] == ["missing"]  # not "holds"


def test_a_fall_is_a_result_and_ends_the_run_cleanly(tmp_path):
    cfg = load_config_dict(
        {"duration": 1.0,
         "disturbances": [{"start": 0.05, "duration": 0.5, "force": [0, 0, -600]}]},
        "fall.yaml",
    )
    result = runner.run_variant(cfg, tmp_path / "fall")
    metrics = json.loads((tmp_path / "fall" / "metrics.json").read_text())
    assert result.status == metrics["status"] == "complete"
    assert metrics["fall"] is True and 0.1 < metrics["fall_time"] < 0.55
    assert metrics["t_end"] - metrics["fall_time"] < 1.5 * cfg.control.dt  # stopped at the fall
    assert metrics["completed"] is False
    assert_logs_agree(tmp_path / "fall", metrics["ticks"])


def test_qp_failures_fall_back_are_counted_and_logged(tmp_path):
    # slack_weight 1e300 scales the QP beyond what the solver can take; mu 0.25 makes the
    # zero contact force infeasible, so the solver is asked every tick.
    cfg = load_config_dict(
        {"duration": 0.05, "controller": {"mu": 0.25, "slack_weight": 1.0e300}}, "qp.yaml"
    )
    result = runner.run_variant(cfg, tmp_path / "qp")
    metrics = json.loads((tmp_path / "qp" / "metrics.json").read_text())
    rows = csv_rows(tmp_path / "qp" / "timeseries.csv")
    status_col = rows[0].index("qp_status")
    assert {r[status_col] for r in rows[1:]} == {"fallback"}
    assert result.status == metrics["status"] == "complete"
    assert metrics["qp_failures"] == metrics["qp_failures_controller"] == metrics["ticks"] == 20
    assert metrics["qp_status_counts"] == {"fallback": 20}


@pytest.mark.parametrize("fast", [True, False], ids=["fast", "reference"])
def test_qp_fallback_reuses_the_previous_contact_force_and_keeps_going(fast):
    """A tick whose QP answer is not accepted (here: a tolerance no answer meets) keeps
    the previous tick's F_c, counts one failure, and the run goes on."""
    cfg = load_config_dict({"duration": 0.1, "controller": {"mu": 0.25, "fast": fast}},
                           "qp.yaml")
    sim = runner.Simulation(cfg)
    for _ in range(5):
        out = sim.tick()[2]
    assert out.label("qp_status") == "solved"
    previous = out.signal("F_c").copy()
    settings = sim.controller.settings
    sim.controller.settings = dataclasses.replace(settings, qp_tolerance=QPTolerance(-1.0))
    out = sim.tick()[2]
    assert out.label("qp_status") == "fallback" and sim.controller.qp_failures == 1
    np.testing.assert_array_equal(out.signal("F_c"), previous)
    sim.controller.settings = settings
    for _ in range(3):
        out = sim.tick()[2]
        assert np.all(np.isfinite(out.tau_joints)) and out.label("qp_status") == "solved"
