"""Issue 7: bad input is refused cleanly, faults never lose a log or fake a result,
runs are reproducible.

Every run here is short (0.05-0.5 s simulated). Figures are stubbed out where a test
is about the run's logs (plots have their own tests): drawing costs seconds per run.
"""

from __future__ import annotations

import copy
import csv
import dataclasses
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from typer.testing import CliRunner


from pidexp.orchestration import runner
from pidexp.cli import app
from pidexp.config import load_config_dict
from pidexp.orchestration.lock import LOCK_NAME, lock_output
from pidexp.analysis.metrics import TIMING_COLUMN_SUFFIX, TIMING_KEYS, without_timing
from pidexp.control.qp_solvers import QPTolerance
from _trees import key_paths

RUNNER = CliRunner()


def invoke(*args):
    return RUNNER.invoke(app, [str(a) for a in args])




def assert_clean_refusal(result, *fragments):
    """Exit 2, one line ``error: ...`` on stderr containing every fragment, no traceback."""
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    assert result.exit_code == 2, (result.exit_code, result.output)
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert "Traceback" not in result.output
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])


def all_paths(root: Path) -> set[Path]:
    return set(root.rglob("*"))


def csv_rows(path: Path) -> list[list[str]]:
    with open(path, newline="") as f:
        return list(csv.reader(f))


def state_messages(mcap_path: Path) -> list[dict]:
    """The /tick messages' time and state, read with mcap's own reader (which needs the
    summary)."""
    with open(mcap_path, "rb") as f:
        reader = make_reader(f)
        assert reader.get_summary() is not None, "MCAP not finalised"
        ticks = [json.loads(m.data) for _, ch, m in reader.iter_messages() if ch.topic == "/tick"]
    return [{"t": tick["t"], "q": tick["q"], "v": tick["v"]} for tick in ticks]


def assert_logs_agree(run_dir: Path, ticks: int) -> None:
    """CSV rows = MCAP /tick messages = metrics ticks, every logged state finite (a
    non-finite value would be left out of the message)."""
    rows = csv_rows(run_dir / "timeseries.csv")
    states = state_messages(run_dir / "run.mcap")
    assert len(rows) - 1 == len(states) == ticks > 0
    t_col = rows[0].index("t")
    assert [float(r[t_col]) for r in rows[1:]] == [s["t"] for s in states]
    for s in states:
        assert len(s["q"]) == 19 and len(s["v"]) == 18


# ----------------------------------------------------------------------------- bad input

GOOD_VARIANTS = "duration: 0.5\nvariants: {a: {}, b: {controller: {mu: 0.5}}}\n"

BAD_INPUT = [
    # (file text or None for no file, extra args, fragments of the one error line)
    ("controler: {mu: 1}\n", [], ["controler", "unknown key", "did you mean 'controller'?"]),
    ("duration: fast\n", [], ["duration", "'fast'", "must be a number"]),
    ("controller: {use_fext_hat: 1}\n", [], ["controller.use_fext_hat", "true or false"]),
    ("disturbances: [{duration: 1.0}]\n", [], ["disturbances.0.start", "missing: required key"]),
    ("sim: {dt: 0}\n", [], ["sim.dt", "0", "must be > 0"]),
    ("control: {dt: -0.0025}\n", [], ["control.dt", "-0.0025", "must be > 0"]),
    ("control: {dt: 0.0012}\n", [], ["control.dt", "0.0012", "whole multiple of sim.dt"]),
    ("sim: {dt: 1.0e-12}\n", [], ["sim.dt", "1e-12", "must be >= control.dt / 10000"]),
    ("duration: 0.001\n", [], ["duration", "0.001", "at least one control period"]),
    ("sim: {friction: 0}\n", [], ["sim.friction", "0", "must be > 0"]),
    ("sim: {friction: -0.5}\n", [], ["sim.friction", "-0.5", "must be > 0"]),
    ("controller: {swing: {stiffness: [[1, 2, 0], [2, 1, 0], [0, 0, 1]]}}\n", [],
     ["controller.swing.stiffness", "negative eigenvalue"]),
    ("controller: {swing: {damping: [[1, 0, 0], [0.5, 1, 0], [0, 0, 1]]}}\n", [],
     ["controller.swing.damping", "not symmetric"]),
    ("controller: {torso: {damping: [1, 1, -1, 1, 1, 1]}}\n", [],
     ["controller.torso.damping", "non-negative"]),
    ("duration: 1.0\ndisturbances: [{start: 1.5, duration: 0.1}]\n", [],
     ["disturbances.0.start", "1.5", "must be < duration (1.0)"]),
    ("terrain: {kind: slope, slope_deg: 90}\n", [], ["terrain.slope_deg", "90", "must be < 90"]),
    ("controller: {gravity_comp: {start: 1.2}}\n", [],
     ["controller.gravity_comp.start", "1.2", "must be <= 1"]),
    ("controller: {gravity_comp: {end: -0.1}}\n", [],
     ["controller.gravity_comp.end", "-0.1", "must be >= 0"]),
    (None, [], ["bad.yaml", "no such file"]),
    ("", [], ["empty"]),
    ("sim: {dt: [\n", [], ["not valid YAML"]),
    ("- 1\n- 2\n", [], ["top level is list"]),
    ("just text\n", [], ["top level is str"]),
    ("sim: {dt: .nan}\n", [], ["sim.dt", "nan", "finite"]),
    ("controller: {mu: .inf}\n", [], ["controller.mu", "inf", "finite"]),
    ("scenario: fly\n", [], ["scenario", "'fly'", "must be one of ['stand', 'walk']"]),
    ("disturbances: [{start: 0.1, duration: 0.1, body: head}]\n", [],
     ["disturbances.0.body", "'head'", "must be a robot body", "LF_SHANK"]),
    ("controller: {solver: no_such_solver}\n", [], ["controller.solver", "'no_such_solver'", "daqp"]),
    (GOOD_VARIANTS, ["--variant", "c"], ["no variant 'c'", "available: a, b"]),
    (GOOD_VARIANTS, ["--set", "controller.muu=1"], ["controller.muu", "did you mean 'mu'?"]),
    (GOOD_VARIANTS, ["--set", "contrller.mu=1"], ["contrller", "did you mean 'controller'?"]),
    (GOOD_VARIANTS, ["--set", "controller.mu=[1,"], ["--set controller.mu", "not valid YAML"]),
    (GOOD_VARIANTS, ["--set", "controller.mu=fast"], ["controller.mu", "'fast'", "a number"]),
    (GOOD_VARIANTS, ["--set", "variants.b.sim.dt=-1"], ["variants.b.sim.dt", "must be > 0"]),
]


@pytest.mark.parametrize("text, args, fragments", BAD_INPUT,
                         ids=[f"{i}-{c[2][0][:30]}" for i, c in enumerate(BAD_INPUT)])
def test_bad_input_is_one_line_exit_2_and_writes_nothing(tmp_path, monkeypatch, text, args,
                                                         fragments):
    monkeypatch.chdir(tmp_path)
    if text is not None:
        (tmp_path / "bad.yaml").write_text(text)
    before = all_paths(tmp_path)
    result = invoke("run", "bad.yaml", "--out", tmp_path / "out", *args)
    file_named = [] if args else ["bad.yaml"]  # --set / --variant errors name the option
    assert_clean_refusal(result, *file_named, *fragments)
    assert all_paths(tmp_path) == before  # no result folder, not even an empty one


# Mutations keep numbers small so that a config that is valid also runs quickly.
small_junk = st.one_of(
    st.none(), st.booleans(), st.integers(-3, 30), st.floats(-1e3, 1e3),
    st.sampled_from([0.0, -1.0, 1e-9, 1e9, float("nan"), float("inf"), 90.0, 0.0005]),
    st.text(max_size=6), st.lists(st.floats(-100, 100), max_size=7),
    st.lists(st.lists(st.integers(-3, 3), min_size=3, max_size=3), min_size=3, max_size=3),
    st.dictionaries(st.text(max_size=4), st.integers(0, 3), max_size=2),
)

MUTATED_BASE = {
    "description": "mutated",
    "duration": 0.05,
    "terrain": {"kind": "blocks", "seed": 1,
                "blocks": {"count": 2, "height": [0.01, 0.02], "size": [0.1, 0.2],
                           "region": [1.0, 2.0, -0.5, 0.5]}},
    "controller": {"mu": 0.6, "friction_margin": 0.1, "pyramid": "outer",
                   "torso": {"stiffness": [1500, 1500, 2000, 400, 400, 300],
                             "damping": [150, 150, 180, 40, 40, 30]},
                   "gravity_comp": {"start": 0.5, "end": 1.0, "t_start": 0.0, "t_end": 0.04},
                   "model": {"mass_scale": 1.1, "com_offset": [0.01, 0, 0]}},
    "stance": {"swing_leg": "LF", "swing_start": 1.0, "swing_time": 0.5},
    "disturbances": [{"start": 0.0, "duration": 0.03, "force": [0, 30, 0], "body": "base"}],
    "expect": [{"metric": "fall", "variant": "a", "op": "==", "value": 0.0}],
    "variants": {"a": {}, "b": {"controller": {"use_fext_hat": False}}},
}


@settings(max_examples=40, deadline=None, database=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(st.data())
def test_mutated_configs_run_or_are_refused_never_a_traceback(no_figures, data):
    config = copy.deepcopy(MUTATED_BASE)
    for _ in range(data.draw(st.integers(1, 3))):
        parent, key = data.draw(st.sampled_from(list(key_paths(config))))
        container = config
        for part in parent:
            container = container[part]
        action = data.draw(st.sampled_from(["drop", "unknown", "junk"]))
        if action == "drop":
            del container[key]
        elif action == "unknown" and isinstance(container, dict):
            container[data.draw(st.text(min_size=1, max_size=6))] = data.draw(small_junk)
        else:
            container[key] = data.draw(small_junk)
    with tempfile.TemporaryDirectory() as tmp:
        path, out = Path(tmp) / "mutated.yaml", Path(tmp) / "out"
        path.write_text(yaml.safe_dump(config))
        result = invoke("run", path, "--out", out, "--duration", "0.05")
        assert result.exception is None or isinstance(result.exception, SystemExit), (
            f"traceback for {config}: {result.exception!r}"
        )
        event(f"exit {result.exit_code}")
        if result.exit_code == 2:
            assert_clean_refusal(result)
            assert not out.exists()
            return
        assert result.exit_code in (0, 1), result.output
        variant_dirs = [d for d in out.iterdir() if d.is_dir()]
        assert variant_dirs
        for d in variant_dirs:
            metrics = json.loads((d / "metrics.json").read_text())
            assert metrics["status"] in ("complete", "failed"), metrics["status"]
            assert_logs_agree(d, metrics["ticks"])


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
