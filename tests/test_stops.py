"""A stop (Ctrl-C: SIGINT to the process group; SIGTERM) at any moment of a command ends
it with ONE line naming what was interrupted and what is on disk, exit 128 + signal, no
traceback (`pidexp.cli_errors`). Real commands in their own process groups, real signals.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import pytest
from typer.testing import CliRunner

from _processes import alive, children
from pidexp.cli import app
from pidexp.orchestration.interrupt import STOP_SIGNALS, stopped_while_starting

ROOT = Path(__file__).resolve().parents[1]
FIG04 = ROOT / "configs" / "fig04_push.yaml"
FIG07 = ROOT / "configs" / "fig07_hierarchical_push.yaml"


def _stop(cwd: Path, args: list, ready, signals=(signal.SIGINT,), gap: float = 0.1,
          program: Sequence = ("-m", "pidexp.cli")) -> tuple[int, str, str]:
    """`pidexp ARGS` in `cwd` (this checkout's pidexp), in its own process group; once
    `ready(pid)`, each of `signals` to the group, `gap` [s] apart; (code, stdout, stderr)."""
    proc = subprocess.Popen(
        [sys.executable, *map(str, program), *map(str, args)], cwd=cwd,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    try:
        deadline = time.monotonic() + 120
        while not ready(proc.pid):
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "never ready"
            time.sleep(0.02)
        for i, signum in enumerate(signals):
            time.sleep(gap if i else 0.0)
            os.killpg(proc.pid, signum)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    return proc.returncode, stdout, stderr


def _last_line(code: int, stderr: str, signum: int = signal.SIGINT) -> str:
    """The one line a stop ends with (checked: exit code, no traceback)."""
    assert code == 128 + signum, stderr
    assert "Traceback" not in stderr, stderr
    line = stderr.strip().splitlines()[-1]
    assert line.startswith("error: ") and f"interrupted by {signal.Signals(signum).name}" in line
    return line


def _mapped(name: str):
    """Ready once the process has loaded a library whose path holds `name` (MuJoCo: the
    command is past its imports, loading its configs)."""
    return lambda pid: name in Path(f"/proc/{pid}/maps").read_text()


def _rows(folder: Path, count: int = 1, size: int = 50_000):
    """Ready once `count` timeseries.csv below `folder` hold `size` bytes (runs logging)."""
    return lambda pid: len([p for p in folder.glob("**/timeseries.csv")
                            if p.stat().st_size > size]) >= count


# the program (pidexp.entry.main, as the `pidexp` script runs it), its import of typer
# made 3 s longer so that the stop lands inside the imports of the command line
SLOW_START = """
import pathlib, sys, time
marker = pathlib.Path(sys.argv.pop(1))
class SlowTyper:
    def find_spec(self, name, path=None, target=None):
        if name == "typer":
            marker.write_text("importing typer")
            time.sleep(3)
        return None
sys.meta_path.insert(0, SlowTyper())
sys.argv[0] = "pidexp"
%s
"""
ENTRY = "from pidexp.entry import main\nmain()"
MODULE = "import runpy\nrunpy.run_module('pidexp.cli', run_name='__main__', alter_sys=True)"


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
@pytest.mark.parametrize("start", [ENTRY, MODULE], ids=["pidexp", "python -m pidexp.cli"])
def test_a_stop_while_the_program_imports_its_command_line_is_one_line(tmp_path, signum,
                                                                       start):
    """It used to be Python's traceback (KeyboardInterrupt) or a silent death (SIGTERM);
    `python -m pidexp.cli` starts as `pidexp` does."""
    marker = tmp_path / "importing"
    code, stdout, stderr = _stop(tmp_path, ["list"], lambda pid: marker.exists(), (signum,),
                                 program=["-c", SLOW_START % start, marker])
    assert code == 128 + signum, stderr
    assert stderr == (f"error: pidexp: interrupted by {signal.Signals(signum).name} while "
                      "starting; nothing written\n")
    assert stdout == ""


def test_once_the_command_has_ended_a_stop_is_ignored(tmp_path, monkeypatch):
    """The program's handler (a stop while starting) is not put back after the command:
    a stop then would replace its exit code and say that nothing was written."""
    monkeypatch.chdir(tmp_path)
    before = {s: signal.signal(s, stopped_while_starting) for s in STOP_SIGNALS}
    try:
        result = CliRunner().invoke(app, ["list", "--configs", str(ROOT / "configs")])
        after = {s: signal.getsignal(s) for s in STOP_SIGNALS}
    finally:
        for s, handler in before.items():
            signal.signal(s, handler)
    assert result.exit_code == 0 and "fig04_push" in result.output, result.output
    assert after == dict.fromkeys(STOP_SIGNALS, signal.SIG_IGN)


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_stop_while_the_configs_load_writes_nothing_and_says_so(tmp_path, signum):
    """Every figure config is loaded and checked (seconds) before the first run: a stop
    then used to exit 130 without a word (typer), or die of SIGTERM silently."""
    configs = sorted((ROOT / "configs").glob("*.yaml"))
    code, _, stderr = _stop(tmp_path, ["run", *configs], _mapped("mujoco"), (signum,))
    line = _last_line(code, stderr, signum)
    # (a stop inside an import can fail it: "(then ImportError: ...)" follows)
    assert line.startswith("error: pidexp run: ") and "; nothing written" in line
    assert not (tmp_path / "results").exists()


def test_a_second_ctrl_c_names_the_runs_left_without_metrics(tmp_path):
    """A second Ctrl-C (2 ms after the first) ends the run at once, without metrics.json,
    or, if the first had already ended it, is ignored; either way the one line says what
    is on disk, and the experiment never started. (10 s: the run is stopped long before;
    at 3 s the CSV, written by the writer process a block behind the loop, could pass
    `_rows`' size only as the run ended.)"""
    out = tmp_path / "results" / "fig04_push"
    code, _, stderr = _stop(tmp_path, ["run", FIG04, FIG07, "--duration", "10"], _rows(out),
                            (signal.SIGINT, signal.SIGINT), gap=0.002)
    line = _last_line(code, stderr)
    assert line.endswith("; not started: fig07_hierarchical_push"), line
    assert len(stderr.strip().splitlines()) <= 2, stderr  # with the progress bar's
    if "no metrics.json" in line:  # ended at once
        assert line.startswith("error: pidexp run: interrupted by SIGINT; results/fig04_push: ")
        assert "no metrics.json (not a result): without_fx" in line
        assert not list(out.glob("*/metrics.json"))
    else:
        assert "runs marked interrupted: without_fx" in line
    assert not (tmp_path / "results" / "fig07_hierarchical_push").exists()


def test_ctrl_c_in_the_first_of_two_experiments_names_the_second(tmp_path):
    """The run's files are closed by its writer process (which ignores the group's
    SIGINT: the run decides) and the writer is gone with the command."""
    writers: list[int] = []
    rows = _rows(tmp_path / "results" / "fig04_push")

    def ready(pid: int) -> bool:
        writers[:] = [c for c in children(pid) if "pidexp" in _cmdline(c)]
        return rows(pid) and bool(writers)

    code, _, stderr = _stop(tmp_path, ["run", FIG04, FIG07, "--duration", "10"], ready)
    line = _last_line(code, stderr)
    assert writers and not any(alive(pid) for pid in writers)
    mcap = tmp_path / "results" / "fig04_push" / "without_fx" / "run.mcap"
    assert mcap.read_bytes().endswith(b"\x89MCAP0\r\n")  # finished: summary and footer
    assert line.startswith("error: results/fig04_push: interrupted by SIGINT; runs marked "
                           "interrupted: without_fx")
    assert line.endswith("; not started: fig07_hierarchical_push")
    assert not (tmp_path / "results" / "fig07_hierarchical_push").exists()


def test_a_second_ctrl_c_ends_a_run_whose_writer_reads_nothing(tmp_path):
    """The writer stopped (SIGSTOP) mid-run, the loop waiting on the full pipe: Ctrl-C
    twice ends the command in one line within seconds (the writer killed after
    `STOP_ANSWER_S`), nothing left. It used to wait for ever, the second Ctrl-C caught
    in the hand-off and the write tried again."""
    (tmp_path / "r.yaml").write_text("duration: 20\n")
    writers: list[int] = []
    rows = _rows(tmp_path / "out")

    def ready(pid: int) -> bool:
        if not writers:
            writers[:] = [c for c in children(pid) if "pidexp" in _cmdline(c)]
        if not (writers and rows(pid)):
            return False
        os.kill(writers[0], signal.SIGSTOP)
        time.sleep(3)  # the pipe (1 MiB) fills within two blocks (1.3 s simulated)
        return True

    start = time.monotonic()
    code, _, stderr = _stop(tmp_path, ["run", "r.yaml", "--out", "out"], ready,
                            (signal.SIGINT, signal.SIGINT), gap=0.2)
    assert time.monotonic() - start < 90
    line = _last_line(code, stderr)
    assert line.endswith("no metrics.json (not a result): default"), line
    assert writers and not any(alive(pid) for pid in writers)


SHORT_STOP = """\
name: short_stop
duration: 120.0
variants:
  a: {controller: {mu: 0.4}}
  b: {controller: {mu: 0.45}}
expect:
  - {metric: fall, variant: a, op: "==", value: 0.0, after: 100.0}
  - {metric: cone_max_measured, variant: b, op: "<", other: a, after: 100.0}
"""


def test_a_stop_of_a_shortened_run_is_interrupted_not_too_short(tmp_path):
    """Every claim lies beyond `--duration`; Ctrl-C in the first run: its claims are
    missing (one run interrupted, the other not run) and the verdict is not ok. It used to
    be `run too short: 2 of 2 claims not judged`, ok, exit_code 0."""
    (tmp_path / "s.yaml").write_text(SHORT_STOP)
    out = tmp_path / "out"
    code, _, stderr = _stop(tmp_path, ["run", "s.yaml", "--duration", "60", "--out", out],
                            _rows(out))
    line = _last_line(code, stderr)
    verdict = json.loads((out / "verdict.json").read_text())
    assert verdict["label"].startswith("interrupted ("), (line, verdict["label"])
    assert (verdict["ok"], verdict["exit_code"]) == (False, 1)
    reasons = [i["reason"] for i in verdict["items"] if i["outcome"] == "missing"]
    assert len(reasons) == 2 and not any("horizon" in r for r in reasons), verdict["items"]
    check = CliRunner().invoke(app, ["check", str(out)])  # b has no folder: refused
    assert check.exit_code == 2 and "the run was interrupted" in check.output, check.output


def test_sweep_after_a_stop_records_the_runs_in_progress_and_starts_none(tmp_path):
    """Two workers, four runs: the two running end interrupted and sweep.csv says so (it
    used to stop reading after the first); the two queued never start, and sweep.csv says
    `not started` as the last line does (it said `pending`)."""
    study = tmp_path / "tiny.yaml"
    study.write_text("name: tiny\nduration: 4.0\nsweep:\n  grid:\n"
                     "    controller.mu: [0.4, 0.6]\n    controller.use_fext_hat: [true, false]\n")
    out = tmp_path / "sweep"
    code, _, stderr = _stop(tmp_path, ["sweep", study, "--workers", "2", "--out", out],
                            _rows(out, 2))
    line = _last_line(code, stderr)
    with open(out / "sweep.csv", newline="") as f:
        status = sorted(row["status"] for row in csv.DictReader(f))
    assert status == ["interrupted", "interrupted", "not started", "not started"], line
    bar = [text for text in stderr.splitlines() if " runs, " in text]  # the bar's last state
    assert bar and "2 not complete" in bar[-1] and "failed" not in bar[-1], stderr
    assert "after 0 of 4 runs; runs marked interrupted: " in line and "; not started: " in line
    assert len(list(out.glob("*/default/metrics.json"))) == 2


def test_report_stopped_at_once_leaves_the_old_report(tmp_path):
    results = tmp_path / "results"
    shutil.copytree(ROOT / "results", results)
    (results / "REPORT.md").write_text("old\n")
    code, _, stderr = _stop(tmp_path, ["report", results], _mapped("_multiarray_umath"))
    line = _last_line(code, stderr)
    assert line.startswith("error: pidexp report: interrupted by SIGINT; nothing written")
    assert (results / "REPORT.md").read_text() == "old\n"


def test_bench_stops_at_once_and_prints_no_timings(tmp_path):
    """A Ctrl-C while the bench times a logged run: the run stops with the bench (not only
    the run, the bench timing on), and no timings of an interrupted run are printed."""
    code, stdout, stderr = _stop(
        tmp_path, ["bench", "--ticks", "20", "--no-scaling", "--no-qp", "--loop-duration", "30"],
        _writing_csv)
    line = _last_line(code, stderr)
    assert line == ("error: pidexp bench: interrupted by SIGINT; nothing written "
                    "(no timings printed)")
    assert stdout == ""


def _writing_csv(pid: int) -> bool:
    """The process, or its writer process (`pidexp.log.writer`), has a run's
    timeseries.csv open (it times a logged run)."""
    for each in (pid, *children(pid)):
        try:
            fds = list(Path(f"/proc/{each}/fd").iterdir())
        except OSError:  # ended meanwhile
            continue
        for fd in fds:
            try:
                if os.readlink(fd).endswith("timeseries.csv"):
                    return True
            except OSError:  # closed meanwhile
                continue
    return False


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_text()
    except OSError:
        return ""




def test_ctrl_c_of_a_dask_sweep_ends_in_one_line_without_a_hang(tmp_path):
    """The local Dask cluster's processes are in the process group: Ctrl-C killed them and
    the sweep then waited for their runs forever. They now ignore it; after the stop no run
    starts (not one a worker had taken), those running end interrupted, and the line says
    which were interrupted and which never started."""
    pytest.importorskip("distributed")
    study = tmp_path / "tiny.yaml"
    study.write_text("name: tiny\nduration: 4.0\nsweep:\n  grid:\n"
                     "    controller.mu: [0.4, 0.6]\n    controller.use_fext_hat: [true, false]\n")
    out = tmp_path / "sweep"
    code, _, stderr = _stop(tmp_path, ["sweep", study, "--workers", "2", "--backend", "dask",
                                       "--out", out], _rows(out, 1, 20_000))
    line = _last_line(code, stderr)
    assert line.endswith("start the sweep again to resume")
    assert len(stderr.strip().splitlines()) <= 2, stderr  # with the progress bar's
    interrupted = line.split("runs marked interrupted: ")[1].split(";")[0].split(", ")
    never = line.split("not started: ")[1].split(";")[0].split(", ")
    assert len(interrupted) == 2 and len(never) == 2, line  # 2 workers, 4 runs of 4 s
    for name in interrupted:
        metrics = json.loads((out / name / "metrics.json").read_text())
        assert metrics["status"] == "interrupted" and metrics["reason"].startswith("SIGINT at")
    for name in never:  # not even its config.yaml
        assert not (out / name).exists() or not any((out / name).iterdir()), name
    rows = {r["point"] + "/" + r["variant"]: r["status"] for r in csv.DictReader(
        (out / "sweep.csv").open())}
    assert sorted(rows.values()) == ["interrupted"] * 2 + ["not started"] * 2, rows
