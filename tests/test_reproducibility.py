"""Runs are reproducible: the same config twice gives the same CSV and metrics apart from
timing, and a run folder's config.yaml reproduces it."""

from __future__ import annotations

import json
from pathlib import Path

from pidexp.analysis.metrics import TIMING_COLUMN_SUFFIX, TIMING_KEYS, without_timing
from _run_checks import invoke, csv_rows


# ----------------------------------------------------------------------------- reproducibility

REPRO = """\
duration: 0.4
stance: {swing_leg: RH}
disturbances: [{start: 0.05, duration: 0.2, force: [0, 40, 0]}]
variants:
  plain: {}
  printed: {controller: {contact_prediction: printed, use_fext_hat: false}}
"""


def _without_timing_columns(path: Path) -> list[list[str]]:
    rows = csv_rows(path)
    keep = [i for i, c in enumerate(rows[0]) if not c.endswith(TIMING_COLUMN_SUFFIX)]
    return [[r[i] for i in keep] for r in rows]


def test_same_config_twice_gives_identical_csv_and_metrics_apart_from_timing(
    tmp_path, no_figures
):
    (tmp_path / "repro.yaml").write_text(REPRO)
    for name in ("one", "two"):
        assert invoke("run", tmp_path / "repro.yaml", "--out", tmp_path / name).exit_code == 0
    for variant in ("plain", "printed"):
        a, b = tmp_path / "one" / variant, tmp_path / "two" / variant
        header = csv_rows(a / "timeseries.csv")[0]
        assert {c for c in header if c.endswith(TIMING_COLUMN_SUFFIX)} == {
            "qp_us", "tick_us", "dynamics_us", "tasks_us", "estimate_us", "qp_build_us",
            "qp_solve_us"}
        assert _without_timing_columns(a / "timeseries.csv") == \
            _without_timing_columns(b / "timeseries.csv")
        ma, mb = (json.loads((d / "metrics.json").read_text()) for d in (a, b))
        assert set(TIMING_KEYS) <= set(ma)
        assert ma["ticks"] == 160
        assert json.dumps(without_timing(ma)) == json.dumps(without_timing(mb))
        assert (a / "config.yaml").read_bytes() == (b / "config.yaml").read_bytes()


def test_a_run_folders_config_reproduces_it(tmp_path, no_figures):
    (tmp_path / "repro.yaml").write_text(REPRO)
    assert invoke("run", tmp_path / "repro.yaml", "--out", tmp_path / "first").exit_code == 0
    variant_config = tmp_path / "first" / "printed" / "config.yaml"
    again = invoke("run", variant_config, "--out", tmp_path / "again")
    assert again.exit_code == 0, again.output
    first = tmp_path / "first" / "printed" / "timeseries.csv"
    assert _without_timing_columns(tmp_path / "again" / "default" / "timeseries.csv") == \
        _without_timing_columns(first)
    whole = invoke("run", tmp_path / "first" / "config.yaml", "--out", tmp_path / "whole")
    assert whole.exit_code == 0, whole.output
    for variant in ("plain", "printed"):
        assert _without_timing_columns(tmp_path / "whole" / variant / "timeseries.csv") == \
            _without_timing_columns(tmp_path / "first" / variant / "timeseries.csv")
