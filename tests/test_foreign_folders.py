"""A new user's mistakes with folders and files: `check`, `plot`, `inspect` given something
that is not what they read (the file system's root, a sweep, a folder, an empty file) end
in one line naming what it is, exit 2, at once, and write nothing.

Every case goes through the command line (typer's runner, in this process); the only
runs are a few ticks long.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from pidexp.cli import app

QUICK = 5.0  # [s] of CPU time: a refusal takes less


def invoke(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def refused(result, line: str) -> None:
    """Exit 2 and exactly this one line on stderr, nothing else."""
    assert result.exit_code == 2, (result.exit_code, result.output)
    assert result.stderr == line + "\n", result.stderr
    assert "Traceback" not in result.output


@pytest.mark.parametrize("command", ["check", "plot"])
def test_the_file_systems_root_is_refused_without_walking_it(command):
    """The stop handler's list of what the command wrote used to walk the whole tree below
    the folder before the folder was read: `pidexp check /` ended in '/proc/1/cwd:
    Permission denied', `pidexp plot /usr` took 17 s (137k files) to refuse /usr."""
    c0 = time.thread_time()
    refused(invoke(command, "/"), "error: /: no variant folders (subfolders with config.yaml)")
    assert time.thread_time() - c0 < QUICK


def test_a_sweep_folder_is_named_as_one_and_its_points_checked(tmp_path, monkeypatch,
                                                               no_figures):
    """It used to be 'variant folders missing: with_fx, without_fx' (the study's variants)."""
    monkeypatch.chdir(tmp_path)
    Path("s.yaml").write_text("duration: 0.0025\nvariants: {a: {}, b: {}}\n")
    assert invoke("sweep", "s.yaml", "--grid", "controller.mu=0.4", "--out", "sw").exit_code == 0
    before = sorted(Path("sw").rglob("*"))
    for command in ("check", "plot"):
        refused(invoke(command, "sw"), "error: sw: not an experiment folder (a sweep: "
                "sweep.csv; its points are, e.g. sw/controller.mu-0.4: give one of them)")
    assert sorted(Path("sw").rglob("*")) == before
    point = invoke("check", "sw/controller.mu-0.4")
    assert point.exit_code == 0 and "verdict sw/controller.mu-0.4/verdict.json" in point.output


def test_inspect_names_what_it_was_given_instead_of_an_mcap(tmp_path):
    os.mkfifo(tmp_path / "fifo")
    (tmp_path / "empty.mcap").write_bytes(b"")
    for path, what in [(tmp_path, "is a folder, not an MCAP file (a run folder holds run.mcap)"),
                       (tmp_path / "fifo", "not a regular file"),
                       (Path("/dev/null"), "not a regular file"),
                       (tmp_path / "empty.mcap", "empty, not an MCAP file"),
                       (tmp_path / "nope.mcap", "no such file")]:
        refused(invoke("inspect", path), f"error: {path}: {what}")


@pytest.mark.parametrize("override, line", [
    ("variants={}", "expect.0.variant: 'with_fx': names a variant, but there are none"),
    ("variants={a: {}}", "expect.0.variant: 'with_fx': must be one of ['a']"),
])
def test_claims_about_variants_the_config_no_longer_has_are_refused(tmp_path, override, line):
    """`--set variants={}` used to run the one default run and fail its verdict: every claim
    about a variant 'missing: variant with_fx has no metrics (not run)', exit 1."""
    config = Path(__file__).resolve().parents[1] / "configs" / "fig04_push.yaml"
    result = invoke("run", config, "--set", override, "--out", tmp_path / "out")
    refused(result, f"error: {config}: {line}")
    assert not (tmp_path / "out").exists()
