"""A new user's mistakes: `check`, `plot`, `inspect` given something that is not what they
read (the file system's root, a sweep, a folder, an empty file), results written into a
folder of other results, config keys that are no parameters of a run. Each ends in one
line naming what it is, exit 2, at once, and writes nothing.

Every case goes through the command line (typer's runner, in this process); the only
runs are a few ticks long.
"""

from __future__ import annotations

import os
import shutil
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from pidexp.cli import app

QUICK = 5.0  # [s] of CPU time: a refusal takes less
CONFIGS = Path(__file__).resolve().parents[1] / "configs"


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
    config = CONFIGS / "fig04_push.yaml"
    result = invoke("run", config, "--set", override, "--out", tmp_path / "out")
    refused(result, f"error: {config}: {line}")
    assert not (tmp_path / "out").exists()


@pytest.fixture
def two_folders(tmp_path, monkeypatch, no_figures):
    """An experiment's folder (exp: `pidexp run`) and a sweep's (sw), of the study s."""
    monkeypatch.chdir(tmp_path)
    Path("s.yaml").write_text("name: s\nduration: 0.0025\n"
                              "variants: {a: {}, b: {controller: {use_fext_hat: false}}}\n")
    assert invoke("run", "s.yaml", "--out", "exp").exit_code == 0
    assert invoke("sweep", "s.yaml", "--grid", "controller.mu=0.4", "--out", "sw").exit_code == 0
    return tmp_path


def test_results_are_never_written_into_a_folder_of_other_results(two_folders):
    """A sweep used to write into an experiment's folder (its config.yaml over the
    experiment's, its points beside the variants), and a sweep of another study into a
    sweep's folder (the first study's points and plot left beside the second's)."""
    Path("t.yaml").write_text("name: t\nduration: 0.0025\n")
    before = sorted(p for p in two_folders.rglob("*") if p.suffix != ".yaml" or p.parent.name)
    refused(invoke("sweep", "s.yaml", "--grid", "controller.mu=0.5", "--out", "exp"),
            "error: exp: holds the results of the experiment 's' (verdict.json), not of the "
            "sweep 's'; give another --out folder or remove it")
    refused(invoke("sweep", "t.yaml", "--grid", "controller.mu=0.5", "--out", "sw"),
            "error: sw: holds the results of the sweep 's', not of 't'; give another --out "
            "folder or remove it")
    refused(invoke("run", "s.yaml", "--out", "sw"),
            "error: sw: holds the results of the sweep 's' (sweep.csv), not of the experiment "
            "'s'; give another --out folder or remove it")
    assert sorted(p for p in two_folders.rglob("*") if p.suffix != ".yaml" or p.parent.name
                  ) == before
    again = invoke("sweep", "s.yaml", "--grid", "controller.mu=0.4", "--out", "sw")
    assert again.exit_code == 0 and "2 runs (0 run now, 2 already done" in again.output


def test_a_run_folder_copied_into_an_experiments_folder_is_named(two_folders):
    """A run folder of another experiment copied in beside the variants (here `sw`'s
    point's `a`, as `c`) used to be ignored by `check` and `plot` (exit 0, a verdict from
    the other folders); a file given as the folder was 'no such run folder'."""
    shutil.copytree("sw/controller.mu-0.4/a", "exp/c")
    for command in ("check", "plot"):
        refused(invoke(command, "exp"), "error: exp: holds run folders of no variant of s: "
                "c (its runs: a, b); remove them or rerun it")
    assert invoke("run", "s.yaml", "--out", "exp").exit_code == 0  # the rerun removes it
    assert not Path("exp/c").exists() and invoke("check", "exp").exit_code == 0
    refused(invoke("check", "s.yaml"), "error: s.yaml: is a file, not a run folder")


@pytest.mark.parametrize("args, line", [
    (["--grid", "variant=a,b"], "--grid variant=\"a\": variant: set for each of the config's "
     "variants; run one of them with --variant NAME"),
    (["--grid", "variants={a: {}},{b: {}}"], "--grid variants: not a grid key: every grid "
     "point runs the study's variants (variants.NAME.KEY is a key)"),
    (["--grid", "sweep.grid={}"], "--grid sweep.grid: not a grid key: the grid is the sweep's"),
])
def test_keys_that_are_no_parameter_of_a_run_are_no_grid_keys(two_folders, args, line):
    """A grid over `variant` used to plan one point of two runs, both rows of sweep.csv
    named variant '"a"' (the grid's column over the row's); one over `variants` left out the
    runs its points share."""
    refused(invoke("sweep", "s.yaml", *args, "--out", "new"), f"error: {line}")
    assert not Path("new").exists()


def test_set_variant_is_refused(two_folders):
    refused(invoke("run", "s.yaml", "--set", "variant=a", "--out", "new"),
            "error: --set variant=a: variant: set for each of the config's variants; run one "
            "of them with --variant NAME")
    assert not Path("new").exists()


TWICE = [
    (["--set", "controller.mu=0.3", "--set", "controller.mu=0.4"],
     "--set controller.mu: given twice (controller.mu=0.3, controller.mu=0.4)"),
    (["--set", "variants.b.controller.mu=0.3", "--set", "variants.b={controller: {mu: 0.2}}"],
     "--set variants.b.controller.mu: inside --set variants.b, which is also given "
     "(variants.b.controller.mu=0.3, variants.b={controller: {mu: 0.2}}): give one of them"),
]
GRID = ["--grid", "duration=0.0025"]


@pytest.mark.parametrize("command, args, line", [
    *(("run", args, line) for args, line in TWICE),
    *(("sweep", [*args, *GRID], line) for args, line in TWICE),
    ("run", ["--render", "--set", "render.enabled=false"],
     "--render and --set render.enabled=false: give one of them"),
])
def test_a_key_set_twice_is_refused(two_folders, command, args, line):
    """The last --set of a key used to count, silently (as --grid given twice is refused)."""
    refused(invoke(command, "s.yaml", *args, "--out", "new"), f"error: {line}")
    assert not Path("new").exists()
    distinct = invoke(command, "s.yaml", "--set", "controller.mu=0.3", "--set",
                      "variants.b.controller.mu=0.4", *GRID * (command == "sweep"),
                      "--out", "new")
    assert distinct.exit_code == 0, distinct.output  # a variant's key is another key


@pytest.mark.parametrize("command, option", [("run", "--set"), ("sweep", "--set"),
                                             ("sweep", "--grid")])
def test_a_variant_the_config_has_not_is_refused(two_folders, command, option):
    """`--set variants.<typo>.controller.mu=0.4` used to run the typo as a third variant
    (and leave the variant meant as it was); `--grid` so, in some points only."""
    grid = ["--grid", "duration=0.0025"] * (command == "sweep" and option == "--set")
    refused(invoke(command, "s.yaml", option, "variants.bb.controller.mu=0.4", *grid,
                   "--out", "new"),
            f"error: {option} variants.bb.controller.mu=0.4: variants.bb: not a variant of the "
            "config (its variants: a, b; did you mean 'b'?); a new variant is given in the "
            "YAML or by --set variants={...}")
    assert not Path("new").exists()
    whole = invoke(command, "s.yaml", "--set", "variants={a: {}, c: {controller: {mu: 0.4}}}",
                   *(["--grid", "duration=0.0025"] * (command == "sweep")), "--out", "new")
    assert whole.exit_code == 0, whole.output
    assert {p.parent.name for p in Path("new").rglob("metrics.json")} == {"a", "c"}


@pytest.mark.parametrize("text, what", [
    (None, "missing; create it with `pidexp verdicts --write`"),
    ("{trunc", "unreadable: Expecting property name enclosed in double quotes: line 1 column 2 "
     "(char 1)"),
    ("[1]", "not a verdicts reference (a JSON object whose 'figures' maps each figure to its "
     "verdict)"),
    ('{"figures": {"fig04_push": {"label": "x", "items": [{"metric": "m"}]}}}',
     "figures.fig04_push: not a figure's verdict (a label and items of metric, op, outcome, "
     "variant)"),
])
def test_verdicts_check_refuses_a_bad_reference_before_it_runs_the_figures(tmp_path, text,
                                                                           what):
    """A missing reference was found after every figure had run; a list or an entry
    without a label or items was an internal error (TypeError, KeyError) after the run."""
    reference = tmp_path / "verdicts.json"
    if text is not None:
        reference.write_text(text)
    c0 = time.thread_time()
    refused(invoke("verdicts", "--check", "--configs", CONFIGS / "fig04_push.yaml",
                   "--reference", reference, "--out", tmp_path / "out"),
            f"error: {reference}: {what}")
    assert time.thread_time() - c0 < QUICK and not (tmp_path / "out").exists()


def test_verdicts_write_refuses_a_reference_it_cannot_write_before_it_runs(tmp_path):
    (tmp_path / "file").write_text("")
    refused(invoke("verdicts", "--write", "--configs", CONFIGS / "fig04_push.yaml",
                   "--reference", tmp_path / "file" / "verdicts.json", "--out", tmp_path / "out"),
            f"error: {tmp_path / 'file'}: exists and is not a folder")
    assert not (tmp_path / "out").exists()


def test_list_names_a_file_given_as_its_folder():
    refused(invoke("list", "--configs", CONFIGS / "fig04_push.yaml"),
            f"error: {CONFIGS / 'fig04_push.yaml'}: not a folder")


def test_a_folder_where_a_result_file_goes_is_named_not_the_temporary(two_folders):
    """`check` writes verdict.json through a temporary beside it: the line named that
    ('exp/.verdict.json.1dab87e5726c.tmp: Is a directory'); it is gone either way."""
    (two_folders / "exp" / "verdict.json").unlink()
    (two_folders / "exp" / "verdict.json").mkdir()
    refused(invoke("check", "exp"), "error: exp/verdict.json: Is a directory")
    assert not list((two_folders / "exp").glob(".*.tmp"))


@pytest.mark.parametrize("command, config", [("run", "fig05_gravity_ramp.yaml"),
                                             ("sweep", "ablations/slope_friction.yaml")])
@pytest.mark.parametrize("value", ["-1", "0", "nan", "inf"])
def test_a_duration_that_is_no_horizon_names_the_option(tmp_path, command, config, value):
    """It said `duration: -1.0: ...`, the config key's name, for the option's value."""
    out = tmp_path / "out"
    result = invoke(command, CONFIGS / config, "--duration", value, "--out", out)
    refused(result, f"error: --duration {float(value):g}: must be a finite number of "
                    "seconds > 0")
    assert not out.exists()
