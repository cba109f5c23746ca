"""`pidexp run CONFIG... --workers 2`: the same runs, verdicts and figures as one worker.

Real runs through the CLI in a process pool (forked workers); the metrics agree
exactly apart from TIMING_KEYS, since every run is deterministic.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from typer.testing import CliRunner

from pidexp.cli import app
from pidexp.analysis.metrics import without_timing

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = [ROOT / "configs" / "fig04_push.yaml", ROOT / "configs" / "fig07_hierarchical_push.yaml"]


def _run(cwd: Path, *extra: str) -> str:
    old = os.getcwd()
    os.chdir(cwd)
    try:
        result = CliRunner().invoke(
            app, ["run", *map(str, CONFIGS), "--duration", "0.4", *extra]
        )
    finally:
        os.chdir(old)
    assert result.exit_code in (0, 1), result.output  # 1: an expectation fails at 0.4 s
    return result.output


def _metrics(folder: Path) -> dict:
    return {
        str(p.relative_to(folder / "results")): without_timing(json.loads(p.read_text()))
        for p in sorted(folder.glob("results/*/*/metrics.json"))
    }


def test_two_workers_match_one(tmp_path):
    one, two = tmp_path / "one", tmp_path / "two"
    one.mkdir()
    two.mkdir()
    _run(one)
    out = _run(two, "--workers", "2")
    m1, m2 = _metrics(one), _metrics(two)
    assert sorted(m1) == ["fig04_push/with_fx/metrics.json", "fig04_push/without_fx/metrics.json",
                          "fig07_hierarchical_push/default/metrics.json"]
    assert m1 == m2
    for name in ("fig04_push", "fig07_hierarchical_push"):
        v1 = json.loads((one / "results" / name / "verdict.json").read_text())
        v2 = json.loads((two / "results" / name / "verdict.json").read_text())
        assert v1 == v2
        assert (two / "results" / name / f"{name}.png").stat().st_size > 10_000
    assert "fig04_push/with_fx: complete" in out
    assert "fig07_hierarchical_push: figure" in out


def _ctrl_c_when(tmp_path: Path, ready, what: str, poll: float) -> tuple[int, str, str]:
    """`pidexp run CONFIGS --workers 2` in its own process group, SIGINT to the group (what
    Ctrl-C sends) once `ready()`; (exit code, stdout, stderr)."""
    proc = subprocess.Popen(  # this checkout's pidexp, not the installed one, from tmp_path
        [sys.executable, "-m", "pidexp.cli", "run", *map(str, CONFIGS), "--workers", "2"],
        cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        start_new_session=True, env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    try:
        deadline = time.monotonic() + 120
        while not ready():
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, f"no {what}"
            time.sleep(poll)
        os.killpg(proc.pid, signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    return proc.returncode, stdout, stderr


def _statuses(tmp_path: Path) -> list[str]:
    return [json.loads(p.read_text())["status"]
            for p in tmp_path.glob("results/*/*/metrics.json")]


def test_ctrl_c_stops_every_worker_and_starts_no_run_after_it(tmp_path):
    """SIGINT to the process group (what Ctrl-C sends) while fig04's two runs are in the
    two workers: they end as interrupted, with their metrics.json; fig07's run, which the
    pool had already handed to a worker (it cannot be cancelled), is refused there: not
    started, no folder (not its experiment's either: its verdict.json said `failed`);
    exit code 130, no traceback."""
    rc, stdout, stderr = _ctrl_c_when(tmp_path, lambda: len([
        p for p in tmp_path.glob("results/*/*/timeseries.csv") if p.stat().st_size > 100_000
    ]) >= 2, "rows written", 0.2)
    assert rc == 130, stderr
    assert "Traceback" not in stderr and "interrupted by SIGINT" in stderr
    assert sorted(_statuses(tmp_path)) == ["interrupted", "interrupted"], stdout
    assert "fig07_hierarchical_push/default: not started (SIGINT before it started)" in stdout
    assert "fig07_hierarchical_push: not run: default" in stderr
    assert not (tmp_path / "results" / "fig07_hierarchical_push").exists()
    verdict = json.loads((tmp_path / "results" / "fig04_push" / "verdict.json").read_text())
    assert verdict["label"].startswith("interrupted (") and verdict["exit_code"] == 1


def test_ctrl_c_while_the_pool_starts_runs_nothing(tmp_path):
    """SIGINT to the process group as soon as the output folders are locked, while the
    pool starts (the parent loads numba's code before it forks its workers): no run may
    then start and complete; exit code 130, no traceback."""
    rc, stdout, stderr = _ctrl_c_when(
        tmp_path, lambda: len(list(tmp_path.glob("results/*/.lock"))) >= len(CONFIGS),
        "output folder locked", 0.02)
    assert rc == 130, stderr
    assert "Traceback" not in stderr and "interrupted by SIGINT" in stderr
    assert "complete" not in _statuses(tmp_path), (_statuses(tmp_path), stdout)
