"""SIGINT / SIGTERM finish a run's logs and mark it interrupted, SIGKILL leaves no
metrics.json, and a second run into a locked folder is refused (real processes)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pidexp.orchestration.lock import LOCK_NAME, lock_output
from _run_checks import invoke, assert_clean_refusal, all_paths, assert_logs_agree


# ----------------------------------------------------------------------------- signals

LONG = """\
duration: 120.0
expect:
  - {metric: fall, op: "==", value: 0.0}
"""


def _start(tmp: Path, name: str) -> tuple[subprocess.Popen, Path]:
    out = tmp / name
    proc = subprocess.Popen(
        [sys.executable, "-m", "pidexp.cli", "run", str(tmp / "long.yaml"), "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    return proc, out


@pytest.fixture(scope="module")
def long_runs(tmp_path_factory):
    """Three long runs started at once (each waits for its rows, then gets its signal)."""
    tmp = tmp_path_factory.mktemp("signals")
    (tmp / "long.yaml").write_text(LONG)
    procs = {name: _start(tmp, name) for name in ("sigint", "sigterm", "sigkill")}
    yield procs
    for proc, _ in procs.values():
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def _signal_when_logging(proc: subprocess.Popen, out: Path, signum: int) -> tuple[str, str]:
    csv_path = out / "default" / "timeseries.csv"
    deadline = time.monotonic() + 90
    while not (csv_path.is_file() and csv_path.stat().st_size > 0):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "no rows written"
        time.sleep(0.1)
    proc.send_signal(signum)
    return proc.communicate(timeout=60)


@pytest.mark.parametrize("name, signum, code", [("sigint", signal.SIGINT, 130),
                                                ("sigterm", signal.SIGTERM, 143)])
def test_sigint_sigterm_finish_logs_and_mark_interrupted(long_runs, name, signum, code):
    proc, out = long_runs[name]
    _, stderr = _signal_when_logging(proc, out, signum)
    assert proc.returncode == code, stderr
    assert "Traceback" not in stderr
    assert stderr.strip().splitlines()[-1].startswith("error: ")
    assert f"interrupted by {signal.Signals(signum).name}" in stderr
    run_dir = out / "default"
    metrics = json.loads((run_dir / "metrics.json").read_text())
    assert metrics["status"] == "interrupted"
    assert metrics["reason"].startswith(f"{signal.Signals(signum).name} at t = ")
    assert metrics["completed"] is False
    assert_logs_agree(run_dir, metrics["ticks"])
    assert not (out / LOCK_NAME).exists()
    verdict = json.loads((out / "verdict.json").read_text())
    assert [i["outcome"] for i in verdict["items"]] == ["missing"]
    label = f"interrupted (default: {metrics['reason']})"
    assert verdict["label"] == label and verdict["exit_code"] == 1
    check = invoke("check", out)
    assert check.exit_code == 1
    assert "default: interrupted" in check.stdout and "holds" not in check.stdout
    assert f": {label}" in check.stdout and "failed" not in check.stdout
    report = invoke("report", out.parent)
    assert report.exit_code == 0, report.output
    text = (out.parent / "REPORT.md").read_text()
    assert label in text and "— failed" not in text
    assert f"Interrupted — default: {metrics['reason']}" in text


def test_sigkill_leaves_no_metrics_check_says_incomplete_and_lock_is_taken_over(
    long_runs, no_figures
):
    proc, out = long_runs["sigkill"]
    _signal_when_logging(proc, out, signal.SIGKILL)
    assert proc.returncode == -signal.SIGKILL
    run_dir = out / "default"
    assert (run_dir / "timeseries.csv").stat().st_size > 0
    assert not (run_dir / "metrics.json").exists()
    assert not list(run_dir.glob("*.tmp")) and not list(run_dir.glob(".metrics*"))
    assert_clean_refusal(invoke("check", out), "metrics.json", "did not finish")
    assert (out / LOCK_NAME).exists()  # left behind by the killed run: stale
    rerun = invoke("run", out.parent / "long.yaml", "--out", out, "--duration", "0.05")
    assert rerun.exit_code == 0, rerun.output
    assert json.loads((run_dir / "metrics.json").read_text())["status"] == "complete"
    assert not (out / LOCK_NAME).exists()


# ----------------------------------------------------------------------------- concurrency


def test_second_run_into_a_locked_folder_is_refused_and_writes_nothing(tmp_path, no_figures):
    (tmp_path / "a.yaml").write_text("duration: 0.05\n")
    out = tmp_path / "out"
    out.mkdir()
    with lock_output(out):
        (out / "marker").write_text("the first run's")
        before = all_paths(tmp_path)
        result = invoke("run", tmp_path / "a.yaml", "--out", out)
        assert_clean_refusal(result, str(out), f"pid {os.getpid()}", "another pidexp run")
        assert all_paths(tmp_path) == before
    assert invoke("run", tmp_path / "a.yaml", "--out", out).exit_code == 0
