"""The run's writer process (``log.writer: process``, `pidexp.log.writer`) when it fails:
a full disk under its CSV, a writer that stops answering at the close or mid-run (the
pipe full). Each run fails with one line, nothing hangs, no writer is left. Real runs
through the CLI (0.05-3 s simulated), figures as placeholders."""

from __future__ import annotations

import fcntl
import json
import os
import signal
import threading
import time
import types
from pathlib import Path

import pytest
from typer.testing import CliRunner

from _processes import children
from pidexp.cli import app

RUNNER = CliRunner()


def invoke(*args):
    return RUNNER.invoke(app, [str(a) for a in args])


def metrics(run_dir: Path) -> dict:
    return json.loads((run_dir / "metrics.json").read_text())


@pytest.mark.parametrize("writer", ["process", "inline"])
def test_a_full_disk_under_the_csv_fails_the_run_with_one_line_naming_it(
    tmp_path, no_figures, writer
):
    """The CSV's write fails (its first block, mid-run: two blocks): the run fails with
    the file's name in its reason, from the writer process as inline, and no writer is
    left."""
    (tmp_path / "r.yaml").write_text(f"duration: 0.8\nlog: {{writer: {writer}}}\n")
    run_dir = tmp_path / "out" / "default"
    run_dir.mkdir(parents=True)
    (run_dir / "timeseries.csv").symlink_to("/dev/full")
    before = set(children(os.getpid()))
    result = invoke("run", tmp_path / "r.yaml", "--out", tmp_path / "out")
    assert result.exit_code == 1, result.output
    assert "Traceback" not in result.output
    m = metrics(run_dir)
    assert m["status"] == "failed"
    assert m["reason"].startswith("OSError: writing timeseries.csv failed: [Errno 28]"), m
    assert "default: failed: OSError: writing timeseries.csv failed" in result.stdout
    # what it simulated before the failure, in both modes (inline used to say 0 ticks)
    assert m["ticks"] >= 256 and m["duration"] >= 256 * 0.0025 - 1e-9, m
    assert set(children(os.getpid())) <= before  # the writer reaped


def test_a_writer_that_stops_answering_fails_the_run_without_a_hang(tmp_path, monkeypatch,
                                                                    no_figures):
    """The writer process stopped (SIGSTOP) before it closes the files: the run waits
    `ANSWER_S`, kills it, and fails with one line; nothing hangs, nothing is left."""
    from pidexp.log import writer

    monkeypatch.setattr(writer, "ANSWER_S", 1.0)
    finish = writer.WriterProcess.finish

    def stop_then_finish(self):
        os.kill(self.pid, signal.SIGSTOP)
        finish(self)

    monkeypatch.setattr(writer.WriterProcess, "finish", stop_then_finish)
    (tmp_path / "r.yaml").write_text("duration: 0.05\n")
    before = set(children(os.getpid()))
    result = invoke("run", tmp_path / "r.yaml", "--out", tmp_path / "out")
    assert result.exit_code == 1, result.output
    m = metrics(tmp_path / "out" / "default")
    assert m["status"] == "failed" and "did not answer in 1 s and was killed" in m["reason"]
    assert m["reason"].startswith("OSError: writing timeseries.csv and run.mcap failed: "
                                  "the writer process (pid "), m["reason"]
    assert set(children(os.getpid())) <= before



def test_a_writer_stopped_mid_run_fails_the_run_without_a_hang(tmp_path, monkeypatch,
                                                               no_figures):
    """The writer stopped (SIGSTOP) at its first block: the pipe fills (1 MiB, a block
    ~0.6-0.9 MB) and the loop's hand-off waits for it to read, `ANSWER_S` at most; then the
    writer is killed and the run fails with one line. (The hand-off used to wait in a
    blocking write for ever, a second Ctrl-C caught there and the write tried again.)"""
    from pidexp.log import writer

    monkeypatch.setattr(writer, "ANSWER_S", 1.0)
    write_block = writer.WriterProcess.write_block

    def stop_at_the_first(self, *block):
        if not getattr(self, "stopped", False):
            self.stopped = True
            os.kill(self.pid, signal.SIGSTOP)
        write_block(self, *block)

    monkeypatch.setattr(writer.WriterProcess, "write_block", stop_at_the_first)
    (tmp_path / "r.yaml").write_text("duration: 3.0\n")  # 4-5 blocks: the pipe fills
    before = set(children(os.getpid()))
    start = time.monotonic()
    result = invoke("run", tmp_path / "r.yaml", "--out", tmp_path / "out")
    assert result.exit_code == 1, result.output
    m = metrics(tmp_path / "out" / "default")
    assert m["status"] == "failed", m
    assert m["reason"].startswith("OSError: writing timeseries.csv and run.mcap failed: "
                                  "the writer process (pid "), m["reason"]
    assert "did not answer in 1 s and was killed (at t = " in m["reason"]
    assert 0.0 < m["fail_time"] < 3.0  # mid-run, at a hand-off
    assert "default: failed: OSError: writing timeseries.csv and run.mcap" in result.stdout
    assert time.monotonic() - start < 60
    assert set(children(os.getpid())) <= before


def test_a_first_stop_with_a_stuck_writer_ends_the_run_promptly_interrupted(
    tmp_path, monkeypatch, no_figures
):
    """A first Ctrl-C while the writer is stuck (stopped after its second block): the run
    waits `STOPPED_S` (it used to wait `ANSWER_S`, 300 s), kills the writer and ends
    interrupted, not failed; the CSV and the MCAP read back to their last written block."""
    from pidexp.log import writer

    monkeypatch.setattr(writer, "STOPPED_S", 2.0)
    write_block = writer.WriterProcess.write_block
    handed = []

    def stuck_then_stop(self, *block):
        write_block(self, *block)
        handed.append(len(block[0]))
        if len(handed) == 2:
            time.sleep(1.0)  # both blocks on disk
            os.kill(self.pid, signal.SIGSTOP)
            os.kill(os.getpid(), signal.SIGINT)  # the first Ctrl-C

    monkeypatch.setattr(writer.WriterProcess, "write_block", stuck_then_stop)
    (tmp_path / "r.yaml").write_text("duration: 3.0\n")
    before = set(children(os.getpid()))
    start = time.monotonic()
    result = invoke("run", tmp_path / "r.yaml", "--out", tmp_path / "out")
    elapsed = time.monotonic() - start
    assert result.exit_code == 130, result.output
    run_dir = tmp_path / "out" / "default"
    m = metrics(run_dir)
    assert m["status"] == "interrupted", m
    assert m["reason"].startswith("SIGINT at t = ") and (
        "had not finished timeseries.csv and run.mcap 2 s after the stop and was killed: "
        "they end at their last written block") in m["reason"], m["reason"]
    assert m["reason"].count(" at t = ") == 1, m["reason"]
    assert elapsed < 60, elapsed  # (ANSWER_S is 300 s)
    rows = (run_dir / "timeseries.csv").read_text().count("\n") - 1
    assert rows >= 2 * 256 and rows % 256 == 0, rows  # whole blocks, at least the two
    inspected = invoke("inspect", run_dir / "run.mcap", "--json")
    assert inspected.exit_code == 0, inspected.output
    report = json.loads(inspected.output)  # no summary (killed), its two blocks read
    assert report["unfinished"] and report["end_ns"] >= (2 * 256 - 1) * 2_500_000, report
    assert set(children(os.getpid())) <= before


def test_two_writers_forked_from_two_threads_hold_none_of_each_others_data_pipes(tmp_path):
    """Two runs in two threads of one process (a Dask worker with threads): a writer
    forked while the other had made its pipes but not forked used to inherit the other's
    data pipe (then that writer reads no EOF while it lives: the run's process killed,
    both can wait for each other for ever). The first writer's pipes are held open 0.5 s
    before its fork here; the second must wait for it."""
    from pidexp.config import load_config_dict
    from pidexp.log import writer
    from pidexp.orchestration.runner import Simulation

    sim = Simulation(load_config_dict({"duration": 0.05}, "t"))
    made = threading.Event()

    def slow_first(fd, *args):  # the first writer's pipes made, its fork 0.5 s away
        if not made.is_set():
            made.set()
            time.sleep(0.5)
        return fcntl.fcntl(fd, *args)

    writers = {}
    opening = types.SimpleNamespace(fcntl=slow_first, F_SETPIPE_SZ=fcntl.F_SETPIPE_SZ)
    real = writer.fcntl
    writer.fcntl = opening
    try:
        first = threading.Thread(target=lambda: writers.update(
            a=writer.WriterProcess(sim, tmp_path / "a")))
        first.start()
        assert made.wait(10)
        writers["b"] = writer.WriterProcess(sim, tmp_path / "b")  # inside a's window
        first.join()
    finally:
        writer.fcntl = real
    try:
        for name, other in (("a", "b"), ("b", "a")):
            own = _pipe_ends(writers[name].pid)
            data = os.readlink(f"/proc/self/fd/{writers[other]._data}")
            assert (data, "w") not in own, f"writer {name} holds {other}'s data pipe"
            assert (os.readlink(f"/proc/self/fd/{writers[name]._data}"), "r") in own
    finally:
        for w in writers.values():
            w.close()
    assert all(w.cpu_s is not None for w in writers.values())  # both reaped


def _pipe_ends(pid: int) -> set[tuple[str, str]]:
    """The pipes a process holds: (``pipe:[inode]``, ``r`` or ``w``)."""
    ends = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        target = os.readlink(fd)
        if target.startswith("pipe:"):
            flags = (Path(f"/proc/{pid}/fdinfo/{fd.name}").read_text()
                     .split("flags:")[1].split()[0])
            ends.add((target, "w" if int(flags, 8) & os.O_WRONLY else "r"))
    return ends


def test_a_process_with_many_files_open_runs_with_a_writer(tmp_path, no_figures):
    """The writer's pipes numbered past 1024 (a process with many files or sockets open;
    the soft limit here allows it): `select` refused them (``ValueError: filedescriptor
    out of range in select()``) and every run failed at its start; `poll` takes them."""
    import resource

    if resource.getrlimit(resource.RLIMIT_NOFILE)[0] < 1200:
        pytest.skip("the soft limit of open files is below 1200")
    held = [os.open(os.devnull, os.O_RDONLY) for _ in range(1100)]
    try:
        assert max(held) >= 1024
        (tmp_path / "r.yaml").write_text("duration: 0.05\n")
        result = invoke("run", tmp_path / "r.yaml", "--out", tmp_path / "out")
    finally:
        for fd in held:
            os.close(fd)
    assert result.exit_code == 0, result.output
    assert metrics(tmp_path / "out" / "default")["status"] == "complete"
