"""A study's hold rule (`sweep.holds`): sweep.csv's `holds` and the study's plot judge a
run by the study's own claims when it says so, not by the standing runs' slip < 3 mm.

Two short standing runs through `pidexp sweep` (0.05 s and 0.1 s); the study claims 30
ticks or more, which only the longer run has. Both stand without sliding, so by the
standing rule both hold."""

from __future__ import annotations

from pathlib import Path

import matplotlib
import pytest
from typer.testing import CliRunner

from pidexp.analysis.holds import run_holds
from pidexp.cli import app
from pidexp.config import load_config
from pidexp.figures.sweep import _lines
from pidexp.io import read_csv_rows

matplotlib.use("Agg")

STUDY = """\
name: hold_rule
description: "the study's claim decides"
duration: 0.1
sweep:
  grid:
    duration: [0.05, 0.1]
  plot: {{kind: lines, x: duration, metrics: [ticks, slip_max]}}
{holds}expect:
  - {{metric: ticks, op: ">=", value: 30, description: "30 ticks or more"}}
"""


def sweep_rows(tmp_path: Path, holds: str) -> list[dict]:
    study = tmp_path / f"study_{holds or 'default'}.yaml"
    study.write_text(STUDY.format(holds=f"  holds: {holds}\n" if holds else ""))
    out = tmp_path / (holds or "default")
    result = CliRunner().invoke(app, ["sweep", str(study), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert (out / "hold_rule.png").is_file()
    return read_csv_rows(out / "sweep.csv")


@pytest.fixture(scope="module")
def rows(tmp_path_factory) -> dict[str, list[dict]]:
    tmp = tmp_path_factory.mktemp("holds")
    return {rule: sweep_rows(tmp, rule) for rule in ("", "claims")}


def test_sweep_csv_holds_by_the_studys_rule(rows) -> None:
    for rule, expected in (("", ["1", "1"]), ("claims", ["0", "1"])):
        got = rows[rule]
        assert [r["status"] for r in got] == ["complete", "complete"]
        assert [r["ticks"] for r in got] == ["20", "40"]
        assert [float(r["slip_max"]) < 0.003 for r in got] == [True, True]
        assert [r["claims_failed"] for r in got] == ["1", ""]
        assert [r["holds"] for r in got] == expected, rule


def test_the_plot_marks_a_run_by_the_claim_it_fails(rows, tmp_path) -> None:
    study = tmp_path / "s.yaml"
    study.write_text(STUDY.format(holds="  holds: claims\n"))
    cfg = load_config(study)
    fig = _lines(rows["claims"], "duration", None, None, ["ticks", "slip_max"], "claims",
                 cfg.expect)
    ticks_ax, slip_ax = fig.axes

    def marks(ax):  # the red marks: (marker, x) of each
        return [(line.get_marker(), line.get_xdata()[0]) for line in ax.get_lines()
                if line.get_color() == "red"]

    assert marks(ticks_ax) == [("X", 0.05)]  # its claim fails here
    assert marks(slip_ax) == [("o", 0.05)]  # it slides < 3 mm: the other claim failed
    assert "fails this panel's claim" in fig._supxlabel.get_text()


def test_the_claims_rule_needs_a_judged_point_and_no_fall() -> None:
    done = {"status": "complete", "completed": True, "fall": False, "slip_max": 0.2}
    judged = {"claims": 2, "claims_failed": "", "claims_missing": ""}
    assert run_holds("claims", done, judged) is True
    assert run_holds("standing", done, judged) is False  # 0.2 m of slip
    assert run_holds("claims", done, {**judged, "claims_missing": "2"}) is False
    assert run_holds("claims", {**done, "fall": True}, judged) is False
    assert run_holds("claims", done, {"claims": None}) is None  # not judged yet
    assert run_holds("claims", {**done, "status": "failed"}, judged) is None
