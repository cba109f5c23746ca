"""Full-length runs of every paper figure (slow): the verdicts match the committed ones.

`results/<name>/verdict.json` holds the verdict of the committed full run; a
claim that stops reproducing, or a known failure that starts passing, fails here.
Run with `python -m pytest -m slow`.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from pidexp.cli import app

ROOT = Path(__file__).resolve().parents[1]
FIGURE_CONFIGS = sorted((ROOT / "configs").glob("fig*.yaml"))


@pytest.mark.slow
@pytest.mark.parametrize("config", FIGURE_CONFIGS, ids=lambda p: p.stem)
def test_full_run_reproduces_committed_verdict(config: Path, tmp_path: Path) -> None:
    committed = json.loads((ROOT / "results" / config.stem / "verdict.json").read_text())
    result = CliRunner().invoke(app, ["run", str(config), "--out", str(tmp_path)])
    assert result.exit_code == committed["exit_code"], result.output
    fresh = json.loads((tmp_path / "verdict.json").read_text())
    assert fresh["label"] == committed["label"]
    outcomes = [(i["variant"], i["metric"], i["outcome"]) for i in fresh["items"]]
    assert outcomes == [(i["variant"], i["metric"], i["outcome"]) for i in committed["items"]]
    assert (tmp_path / f"{config.stem}.png").stat().st_size > 10_000
