"""Issue 14: a result never says it is something it is not.

Stale variants after a killed or interrupted rerun (real SIGKILL / SIGINT of a real run),
run identities checked by check / plot / sweep resume, MuJoCo's automatic reset as a
failed run, an error inside a run as a failed run, a stop signal after the last run.
Runs are short (0.05-0.3 s simulated); figures are placeholders where a test is about
results (plots have their own tests).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from pidexp import figures
from pidexp.cli import app
from pidexp.orchestration import runner
from pidexp.orchestration.identity import code_digest

RUNNER = CliRunner()

TWO = """\
duration: 0.2
variants: {a: {}, b: {controller: {mu: 0.5}}}
expect: [{metric: duration_planned, variant: b, op: "<", value: 1.0}]
"""


def invoke(*args):
    return RUNNER.invoke(app, [str(a) for a in args])




def one_error_line(result, code=2):
    assert result.exit_code == code, (result.exit_code, result.output)
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert "Traceback" not in result.output and "internal error" not in result.output
    return lines[0]


def metrics(run_dir: Path) -> dict:
    return json.loads((run_dir / "metrics.json").read_text())


def _run_once(tmp_path: Path) -> tuple[Path, Path]:
    """s.yaml run once into OUT: a and b complete with the first config (0.2 s, mu 0.5)."""
    (tmp_path / "s.yaml").write_text(TWO)
    out = tmp_path / "OUT"
    result = RUNNER.invoke(app, ["run", str(tmp_path / "s.yaml"), "--out", str(out)])
    assert result.exit_code == 0, result.output
    return tmp_path / "s.yaml", out


@pytest.fixture
def first_run(tmp_path, no_figures):
    return _run_once(tmp_path)


# ----------------------------------------------------------------------------- stale variants


def _rerun(config: Path, out: Path, *sets: str) -> subprocess.Popen:
    args = [sys.executable, "-m", "pidexp.cli", "run", str(config), "--out", str(out)]
    for item in sets:
        args += ["--set", item]
    return subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.fixture(scope="module")
def processes(tmp_path_factory):
    """The real processes of this module, started at once (their start-up overlaps):
    the issue's rerun (to be killed) and a rerun to be interrupted."""
    monkey = pytest.MonkeyPatch()
    monkey.setattr(figures, "plot_experiment", lambda exp_dir, cfg, dirs, verdict=None:
                   Path(exp_dir) / "none.png")
    kill_config, kill_out = _run_once(tmp_path_factory.mktemp("kill"))
    int_config, int_out = _run_once(tmp_path_factory.mktemp("int"))
    monkey.undo()
    old_a = metrics(kill_out / "a")["identity"]["config_sha256"]
    procs = {
        # the rerun; b made long so that the kill surely lands while b runs
        "kill": (_rerun(kill_config, kill_out, "duration=0.3", "variants.b.controller.mu=0.05",
                        "variants.b.duration=60"), kill_out, old_a),
        "int": (_rerun(int_config, int_out, "variants.a.duration=60",
                       "variants.b.controller.mu=0.05"), int_out, None),
        "first": (_rerun(int_config, int_out.parent / "FIRST", "variants.a.duration=60"),
                  int_out.parent / "FIRST", None),
    }
    yield procs
    for proc, _, _ in procs.values():
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def _wait_for(proc: subprocess.Popen, ready, what: str) -> None:
    deadline = time.monotonic() + 120
    while not ready():
        assert proc.poll() is None, (what, proc.communicate())
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.02)


def test_killed_rerun_leaves_no_result_of_the_first_config(processes):
    proc, out, old_a = processes["kill"]

    def a_done():
        path = out / "a" / "metrics.json"
        return path.is_file() and metrics(out / "a")["identity"]["config_sha256"] != old_a

    _wait_for(proc, a_done, "a/metrics.json of the rerun")
    proc.kill()
    proc.wait()
    assert not (out / "b" / "metrics.json").exists()  # removed before the first run started
    assert not (out / "verdict.json").exists() and not (out / "s.png").exists()
    # killed between a's end and b's start (b's folder still the first config's) or while
    # b ran (its config.yaml already the rerun's): the 20-ms poll cannot tell which
    assert yaml.safe_load((out / "b" / "config.yaml").read_text())["controller"]["mu"] in (0.5,
                                                                                          0.05)
    line = one_error_line(invoke("check", out))
    assert "b/metrics.json" in line and "did not finish" in line
    assert metrics(out / "a")["duration_planned"] == 0.3


def test_interrupted_rerun_reports_the_variants_it_did_not_run(processes):
    proc, out, _ = processes["int"]
    csv_path = out / "a" / "timeseries.csv"
    _wait_for(proc, lambda: csv_path.is_file() and csv_path.stat().st_size > 0
              and not (out / "a" / "metrics.json").exists(), "a's rows")
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    last = stderr.strip().splitlines()[-1]
    assert "runs marked interrupted: a" in last and "not run: b" in last
    assert metrics(out / "a")["status"] == "interrupted"
    assert not (out / "b" / "metrics.json").exists()
    verdict = json.loads((out / "verdict.json").read_text())
    assert [i["outcome"] for i in verdict["items"]] == ["missing"]
    assert "not run" in verdict["items"][0]["reason"]
    check = invoke("check", out)
    assert "HOLDS" not in check.output
    assert one_error_line(check) == (  # b's folder: the first run's config.yaml only
        f"error: {out}: the run was interrupted (its verdict.json says so); there: a "
        f"(interrupted: {metrics(out / 'a')['reason']}); not run: b; rerun it")
    assert one_error_line(invoke("plot", out)) == one_error_line(check)


def test_check_and_plot_of_a_first_run_interrupted_say_so_and_what_is_there(processes):
    """It used to be 'variant folders missing: b' (the run stopped while a ran)."""
    proc, out, _ = processes["first"]
    _wait_for(proc, lambda: (out / "a" / "timeseries.csv").is_file(), "a's rows")
    proc.send_signal(signal.SIGINT)
    assert proc.communicate(timeout=60) and proc.returncode == 130
    assert not (out / "b").exists()
    before = sorted(out.rglob("*"))
    reason = metrics(out / "a")["reason"]
    assert reason.startswith("SIGINT at t = ")
    for command in ("check", "plot"):
        assert one_error_line(invoke(command, out)) == (
            f"error: {out}: the run was interrupted (its verdict.json says so); there: a "
            f"(interrupted: {reason}); not run: b; rerun it")
    assert sorted(out.rglob("*")) == before
    (out / "verdict.json").unlink()  # as a SIGKILL leaves it
    assert one_error_line(invoke("check", out)) == (
        f"error: {out}: the run did not finish (no verdict.json: killed, or still running); "
        f"there: a (interrupted: {reason}); not run: b; rerun it")


def test_variant_rerun_keeps_the_others_only_while_they_match(first_run):
    config, out = first_run
    a_written = (out / "a" / "metrics.json").stat().st_mtime_ns
    kept = invoke("run", config, "--out", out, "--variant", "b",
                  "--set", "variants.b.controller.mu=0.3")
    assert kept.exit_code == 0, kept.output
    assert (out / "a" / "metrics.json").stat().st_mtime_ns == a_written  # a: same config
    assert set(yaml.safe_load((out / "config.yaml").read_text())["variants"]) == {"a", "b"}
    assert metrics(out / "b")["status"] == "complete"
    assert invoke("check", out).exit_code == 0

    dropped = invoke("run", config, "--out", out, "--variant", "b", "--duration", "0.1")
    assert dropped.exit_code == 0, dropped.output
    assert not (out / "a").exists()  # a ran 0.2 s: not of this experiment, none of its files
    assert "note: s: runs 0.1 s of its 0.2 s" in dropped.stdout
    assert json.loads((out / "verdict.json").read_text())["horizon_s"] == 0.1
    assert set(yaml.safe_load((out / "config.yaml").read_text())["variants"]) == {"b"}
    checked = invoke("check", out)
    assert checked.exit_code == 0 and "HOLDS" in checked.stdout, checked.output


def test_check_and_plot_refuse_a_variant_folder_of_another_config(first_run):
    config, out = first_run
    other = out.parent / "other"
    assert invoke("run", config, "--out", other, "--set", "variants.b.controller.mu=0.05",
                  "--variant", "b").exit_code == 0
    for name in ("config.yaml", "metrics.json", "timeseries.csv"):  # b/ of another run
        (out / "b" / name).write_bytes((other / "b" / name).read_bytes())
    check = invoke("check", out)
    assert check.exit_code == 1, check.output
    assert "b: stale: " in check.stdout and "controller.mu: 0.05 there, 0.5 now" in check.stdout
    assert "HOLDS" not in check.stdout
    verdict = json.loads((out / "verdict.json").read_text())
    assert verdict["items"][0]["outcome"] == "missing"
    line = one_error_line(invoke("plot", out))
    assert "stale" in line and str(out / "b") in line
    (other / "verdict.json").unlink()  # as a killed run leaves it
    report = invoke("report", out.parent)
    assert report.exit_code == 0, report.output
    text = (out.parent / "REPORT.md").read_text()
    assert "## s — stale" in text and "Stale — " in text and "controller.mu: 0.05" in text
    assert "## other — incomplete" in text

    # the config put back but metrics.json still the other run's: its hash says so
    (out / "b" / "config.yaml").write_bytes((out / "a" / "config.yaml").read_bytes()
                                            .replace(b"mu: 0.6", b"mu: 0.5")
                                            .replace(b"variant: a", b"variant: b"))
    check = invoke("check", out)
    assert check.exit_code == 1
    assert "not written by the run of its config.yaml" in check.stdout


def test_a_folder_of_another_experiment_is_refused_before_anything_runs(first_run):
    config, out = first_run
    other = out.parent / "t.yaml"
    other.write_text("duration: 0.05\n")
    before = sorted(p.relative_to(out) for p in out.rglob("*"))
    line = one_error_line(invoke("run", other, "--out", out))
    assert str(out) in line and "experiment 's', not of 't'" in line
    assert sorted(p.relative_to(out) for p in out.rglob("*")) == before


def test_a_variant_written_inline_is_the_same_run(first_run):
    """``log.writer`` says which process writes the files, not what they hold: a folder
    written inline is a result of the experiment that writes in a writer process."""
    config, out = first_run
    other = out.parent / "inline"
    assert invoke("run", config, "--out", other, "--set", "log.writer=inline",
                  "--variant", "b").exit_code == 0
    assert "writer: inline" in (other / "b" / "config.yaml").read_text()
    for name in ("config.yaml", "metrics.json", "timeseries.csv", "run.mcap"):
        (out / "b" / name).write_bytes((other / "b" / name).read_bytes())
    check = invoke("check", out)
    assert check.exit_code == 0 and "HOLDS" in check.stdout, check.output
    assert "stale" not in check.stdout


def test_check_notes_variants_made_by_different_code(first_run):
    _, out = first_run
    m = metrics(out / "a")
    m["identity"]["git_commit"] = "0123456789abcdef"
    (out / "a" / "metrics.json").write_text(json.dumps(m))
    check = invoke("check", out)
    assert check.exit_code == 0, check.output
    assert "note: variants made by different code: a: pidexp" in check.stdout
    assert "0123456789" in check.stdout


# ----------------------------------------------------------------------------- MuJoCo


def test_mujoco_reset_is_a_failed_run_and_writes_nothing_outside(tmp_path, monkeypatch,
                                                                no_figures):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "p.yaml").write_text('duration: 0.4\nexpect: [{metric: fall, op: "==", '
                                     'value: 0.0}]\n')
    result = invoke("run", "p.yaml", "--out", "OUT", "--set",
                    "disturbances.0={start: 0.05, duration: 0.2, force: [1e12, 0, 0]}")
    assert result.exit_code == 1, result.output
    m = metrics(tmp_path / "OUT" / "default")
    assert m["status"] == "failed"
    assert m["reason"] == ("simulation diverged at t = 0.0500 s: MuJoCo found a non-finite or "
                           "huge acceleration (dof 0) and reset the simulation")
    assert m["fail_time"] == 0.05  # the physics step starting at 0.05 s: step 100 / 2000
    assert m["mujoco_warnings"]["badqacc"]["count"] >= 1
    assert m["mujoco_warnings"]["badqacc"]["first_time"] == 0.05
    assert any("QACC" in text for text in m["mujoco_messages"])
    t = [float(line.split(",")[0]) for line in
         (tmp_path / "OUT" / "default" / "timeseries.csv").read_text().splitlines()[1:]]
    assert t == sorted(t) and t[-1] < 0.05  # no row of the reset state
    assert sorted(p.name for p in tmp_path.iterdir()) == ["OUT", "p.yaml"]  # no MUJOCO_LOG.TXT
    verdict = json.loads((tmp_path / "OUT" / "verdict.json").read_text())
    assert verdict["items"][0]["outcome"] == "missing"


def test_a_quiet_run_records_no_mujoco_warning(first_run):
    _, out = first_run
    m = metrics(out / "a")
    assert m["mujoco_warnings"] == {} and m["mujoco_messages"] == []
    assert set(m["identity"]) == {"config_sha256", "code_sha256", "pidexp_version",
                                  "git_commit", "git_dirty"}
    assert m["identity"]["code_sha256"] == code_digest()


# ----------------------------------------------------------------------------- faults in a run


def test_a_full_disk_fails_the_run_with_its_reason_and_marks_nothing_complete(
    tmp_path, no_figures
):
    (tmp_path / "r.yaml").write_text('duration: 0.05\nexpect: [{metric: fall, op: "==", '
                                     'value: 0.0}]\n')
    run_dir = tmp_path / "out" / "default"
    run_dir.mkdir(parents=True)
    (run_dir / "run.mcap").symlink_to("/dev/full")  # every write to it: ENOSPC
    result = invoke("run", tmp_path / "r.yaml", "--out", tmp_path / "out")
    assert result.exit_code == 1, result.output
    assert "Traceback" not in result.output and "internal error" not in result.output
    m = metrics(run_dir)
    assert m["status"] == "failed"
    # foxglove-sdk reports the failed write without its errno: the reason names the file
    assert m["reason"].startswith("OSError: writing run.mcap failed:"), m["reason"]
    assert "default: failed: OSError" in result.stdout
    verdict = json.loads((tmp_path / "out" / "verdict.json").read_text())
    assert [i["outcome"] for i in verdict["items"]] == ["missing"]


def test_a_stop_signal_after_the_last_run_does_not_claim_interrupted_runs(
    tmp_path, monkeypatch, no_figures
):
    real = runner.run_variant

    def run_then_stop(cfg, out_dir, progress=None):
        result = real(cfg, out_dir, progress)
        if cfg.variant == "b":  # the last run has ended: now the signal
            os.kill(os.getpid(), signal.SIGTERM)
        return result

    monkeypatch.setattr(runner, "run_variant", run_then_stop)
    (tmp_path / "s.yaml").write_text(TWO.replace("0.2", "0.05"))
    result = invoke("run", tmp_path / "s.yaml", "--out", tmp_path / "out")
    assert result.exit_code == 143, result.output
    line = result.stderr.strip().splitlines()[-1]  # after the runs' progress bars
    assert line.startswith("error: ") and "Traceback" not in result.output
    assert "every run had finished" in line and "marked interrupted" not in line
    assert {metrics(tmp_path / "out" / v)["status"] for v in "ab"} == {"complete"}


def test_a_one_tick_run_is_completed(tmp_path, no_figures):
    (tmp_path / "t.yaml").write_text(
        'duration: 0.0025\nexpect: [{metric: completed, op: "==", value: 1}]\n')
    result = invoke("run", tmp_path / "t.yaml", "--out", tmp_path / "out")
    assert result.exit_code == 0, result.output
    m = metrics(tmp_path / "out" / "default")
    assert (m["ticks"], m["completed"], m["status"]) == (1, True, "complete")


def test_results_are_written_with_the_umask_like_every_other_file(first_run):
    _, out = first_run
    old = os.umask(0o022)
    os.umask(old)
    want = 0o666 & ~old
    for path in (out / "verdict.json", out / "a" / "metrics.json", out / "config.yaml",
                 out / "a" / "config.yaml"):
        assert path.stat().st_mode & 0o777 == want, path


THREE = """\
duration: 0.05
variants: {a: {}, b: {controller: {mu: 0.5}}, c: {controller: {mu: 0.4}}}
expect:
  - {metric: fall, variant: a, op: "==", value: 0}
  - {metric: fall, variant: c, op: "==", value: 0}
"""


def test_variant_rerun_keeps_a_variant_whose_run_is_the_same_with_fewer_expectations(
    tmp_path, no_figures
):
    (tmp_path / "t.yaml").write_text(THREE)
    out = tmp_path / "out"
    assert invoke("run", tmp_path / "t.yaml", "--out", out).exit_code == 0
    a_written = (out / "a" / "metrics.json").stat().st_mtime_ns
    result = invoke("run", tmp_path / "t.yaml", "--out", out, "--variant", "b",
                    "--set", "variants.c.controller.mu=0.2")
    assert result.exit_code == 0, result.output
    assert (out / "a" / "metrics.json").stat().st_mtime_ns == a_written
    assert not (out / "c" / "metrics.json").exists()  # c's config changed: not kept
    saved = yaml.safe_load((out / "config.yaml").read_text())
    assert set(saved["variants"]) == {"a", "b"} and len(saved["expect"]) == 1
    checked = invoke("check", out)
    assert checked.exit_code == 0 and "HOLDS" in checked.stdout and "stale" not in checked.stdout
