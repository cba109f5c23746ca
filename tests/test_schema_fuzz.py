"""Issue 14: configs generated from the schema, valid and almost valid (tests/_schema_strategies.py).

Each is refused in one line, or it runs: every run ends complete, failed or interrupted,
with a reason when it is not complete; never a traceback, never past a time bound.
"""

from __future__ import annotations

import contextlib
import json
import signal
import tempfile
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, event, given, settings
from typer.testing import CliRunner

from pidexp.cli import app
from pidexp.config import load_config, load_config_dict, shared_runs, variant_configs
from pidexp.errors import ConfigError, ExperimentError
from pidexp.orchestration import runner
from _schema_strategies import config_data

RUN_BOUND = 120  # [s] wall time of one generated run of 0.05 s simulated (a hang past it fails)


class Hang(BaseException):
    """Raised by the alarm: a BaseException, so that no run mistakes it for its own failure."""


@contextlib.contextmanager
def time_limit(seconds: int):
    def alarm(signum, frame):
        raise Hang(f"no result after {seconds} s")

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


@settings(max_examples=100, deadline=None, database=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(config_data())
def test_generated_configs_validate_and_build_or_are_refused_in_one_line(data):
    try:
        cfg = load_config_dict(data, "generated.yaml")
    except ConfigError as exc:
        event("refused by the schema")
        assert len(str(exc).splitlines()) == 1 and str(exc).startswith("generated.yaml: ")
        return
    event("valid")
    for variant_cfg in variant_configs(cfg).values():
        try:
            runner.check_runnable(variant_cfg)
        except ExperimentError as exc:
            # what only the simulation knows, refused by name; never an unexpected error
            assert "cannot build the simulation" not in str(exc), (data, str(exc))
            assert len(str(exc).splitlines()) == 1




@settings(max_examples=12, deadline=None, database=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(config_data())
def test_generated_configs_run_to_a_status_with_a_reason_or_are_refused(no_figures, data):
    with tempfile.TemporaryDirectory() as tmp:
        path, out = Path(tmp) / "generated.yaml", Path(tmp) / "out"
        path.write_text(yaml.safe_dump(data))
        with time_limit(RUN_BOUND):
            result = CliRunner().invoke(app, ["run", str(path), "--out", str(out),
                                              "--duration", "0.05"])
        assert result.exception is None or isinstance(result.exception, SystemExit), (
            data, repr(result.exception))
        assert "internal error" not in result.output and "Traceback" not in result.output
        event(f"exit {result.exit_code}")
        if result.exit_code == 2:
            lines = result.stderr.splitlines()
            assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
            assert not out.exists()
            return
        assert result.exit_code in (0, 1), result.output
        saved = yaml.safe_load((out / "config.yaml").read_text())
        names = list(saved["variants"]) or ["default"]
        # a variant that is another's run (the same run identity) has no folder of its own
        shared = shared_runs(variant_configs(load_config(out / "config.yaml")))
        for name in names:
            m = json.loads((out / shared[name] / "metrics.json").read_text())
            event(f"run {m['status']}")
            assert m["status"] in ("complete", "failed", "interrupted"), m["status"]
            assert m["status"] == "complete" or m["reason"], m
            assert m["identity"]["config_sha256"]
