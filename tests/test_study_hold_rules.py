"""Every shipped study's `holds` says what its claims say (`sweep.holds`), read from the
committed results (real sweep.csv rows of real runs): a walk over blocks judged by
`claims` holds where its claims hold although its stance feet slide more than 3 mm, and
the comparison's reading names the rule its study declares."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from pidexp.analysis import comparison as C
from pidexp.analysis.holds import HOLD_SLIP, run_holds
from pidexp.config import load_config
from pidexp.io import read_csv_rows
from pidexp.tools.comparison_report import comparison_studies

ROOT = Path(__file__).resolve().parents[1]
STUDIES = sorted((ROOT / "configs" / "ablations").glob("*.yaml"))
# the studies whose claims are not the standing rule (docs/SWEEPS.md, "hold rules")
CLAIMS = {"compare_walk", "compare_hierarchy", "push_sweep", "model_error", "rough_terrain_seeds",
          "fig04_map", "fig10_map", "fig11a_map", "fig11b_map"}


def _parsed(row: dict[str, str]) -> dict:
    """A sweep.csv row's cells as values (JSON where they parse)."""
    out = {}
    for key, text in row.items():
        try:
            out[key] = json.loads(text) if text not in (None, "") else None
        except ValueError:
            out[key] = text
    return out


@pytest.mark.parametrize("study", STUDIES, ids=lambda p: p.stem)
def test_a_studys_holds_column_is_its_declared_rule(study: Path) -> None:
    cfg = load_config(study)
    assert cfg.sweep.holds == ("claims" if study.stem in CLAIMS else "standing")
    rows = read_csv_rows(ROOT / "results" / "ablations" / study.stem / "sweep.csv")
    assert rows
    for row in rows:
        cells = _parsed(row)
        claims = {k: row.get(k) for k in ("claims_failed", "claims_missing")}
        claims["claims"] = cells.get("claims")
        want = run_holds(cfg.sweep.holds, cells, claims)
        assert row["holds"] == ("" if want is None else str(int(want))), (study.stem, row["point"])


def test_a_walk_judged_by_its_claims_holds_where_they_hold() -> None:
    rows = read_csv_rows(ROOT / "results" / "ablations" / "compare_walk" / "sweep.csv")
    expect = load_config(ROOT / "configs" / "ablations" / "compare_walk.yaml").expect
    assert [e.metric for e in expect] == ["falls", "walk_distance", "slipping_stance_phases"]
    for row in rows:  # the claims, read from the run's own metrics
        claimed = (row["status"] == "complete" and float(row["falls"]) == 0
                   and float(row["walk_distance"]) >= 2.0
                   and float(row["slipping_stance_phases"]) == 0)
        assert row["holds"] == str(int(claimed)), row["point"]
    held = [r for r in rows if r["holds"] == "1"]
    assert [r["point"] for r in held] == ["terrain.seed-5__controller.kind-hierarchical"]
    # it holds with its stance feet sliding more than the standing rule's 3 mm
    assert float(held[0]["slip_max"]) > HOLD_SLIP and held[0]["verdict"] == "reproduced"
    seed1 = next(r for r in rows if r["point"] == "terrain.seed-1__controller.kind-hierarchical")
    assert seed1["holds"] == "0" and float(seed1["fall"]) == 0
    assert C.why_not(seed1, "claims") == "claim 3 fails"  # 3 stance phases slide > 1 cm


def test_the_comparison_reads_each_studys_own_rule() -> None:
    results = ROOT / "results"
    walk, push = comparison_studies(results, [results / "ablations" / "compare_walk",
                                              results / "ablations" / "compare_push"])
    assert walk.reading.startswith(
        "A run holds here when it completes: no fall and every claim of the study holds.")
    assert push.reading.startswith("A run holds here when it completes: no fall, slip < 3 mm.")
