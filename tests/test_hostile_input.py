"""Issue 14: small hostile inputs end in one line and a non-zero exit, within seconds, and
write nothing: YAML bombs and deep nesting, huge files, operating-system faults, values
that used to crash a run, malformed result files, plans too large to start.

Every case goes through the command line (typer's runner, in this process); the only
runs are a few ticks long.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from pidexp.cli import app
from pidexp.config import load_config

RUNNER = CliRunner()
QUICK = 5.0  # [s] of CPU time: a refusal takes less (the bound)
HANG = 6 * QUICK  # [s] of wall time: past it, a refusal waited on something (a shared,
# loaded machine stretches wall time several-fold; CPU time measures the work itself)


def invoke(*args):
    return RUNNER.invoke(app, [str(a) for a in args])


def refused(result, *fragments, code=2):
    """Exit `code`, one line ``error: ...`` on stderr holding every fragment."""
    assert result.exit_code == code, (result.exit_code, result.output)
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert "Traceback" not in result.output and "internal error" not in result.output
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])
    return lines[0]


def everything(root: Path) -> set[Path]:
    return set(root.rglob("*"))


@pytest.fixture
def here(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path




def laughs(anchor: str = "a") -> str:
    """A 9^8-fold alias expansion in under 500 bytes ("billion laughs")."""
    lines = [f"{anchor}0: &{anchor}0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]"]
    for i in range(1, 9):
        ref = f"*{anchor}{i - 1}"
        lines.append(f"{anchor}{i}: &{anchor}{i} [{', '.join([ref] * 9)}]")
    return "\n".join(lines)


def nested(depth: int) -> str:
    return "[" * depth + "]" * depth


# ----------------------------------------------------------------------------- YAML limits

BOMB_IN_DESCRIPTION = "description:\n" + "\n".join("  " + line for line in laughs().split("\n"))
BOMB_IN_VARIANTS = ("variants:\n  a:\n    junk:\n"
                    + "\n".join("      " + line for line in laughs().split("\n")))
DUPLICATES = "\n".join(f"k{i}: {i}" for i in range(20_000)) + "\nk7: 1\n"  # 218 kB
HUGE_KEYS = "\n".join(f"k{i}: {i}" for i in range(40_000)) + "\n"  # 489 kB


@pytest.mark.parametrize("text, args, fragments", [
    (BOMB_IN_DESCRIPTION, [], ["more than 100000 values once its aliases"]),
    (BOMB_IN_VARIANTS, [], ["more than 100000 values once its aliases"]),
    ("description: " + nested(5000) + "\n", [], ["nested deeper than 32"]),
    ("duration: 0.05\n", ["--set", "controller.mu=" + nested(5000)],
     ["--set controller.mu", "nested deeper than 32"]),
    ("a: &a [*a]\n", [], ["an alias (*name) refers to a value that contains it"]),
    (DUPLICATES, [], ["line 20001", "duplicate key 'k7'"]),
    (HUGE_KEYS, [], ["larger than a config may be (262144 bytes)"]),
    ("duration: " + "1" * 5000 + "\n", [], ["not valid YAML", "digits"]),
    ("terrain: {kind: blocks, seed: -1}\n", [], ["terrain.seed", "-1", "must be >= 0"]),
    ("stance: {swing_leg: LF, swing_time: 1.0e-300}\n", [],
     ["stance.swing_time", "1e-300", "at least one control period"]),
    ("terrain: {blocks: {count: 1000000}}\n", [], ["terrain.blocks.count", "<= 1000"]),
    ("random_pushes: {count: 10000000}\n", [], ["random_pushes.count", "<= 1000"]),
    ("name: \"a\\n\"\n", [], ["name", "must be a folder name"]),
    ("name: " + "n" * 300 + "\n", [], ["name", "up to 100"]),
    ("variants: {" + "v" * 300 + ": {}}\n", [], ["variant names use up to 100"]),
    ("duration: 100000.0\n", [], ["duration", "must be <= 3600"]),
], ids=["bomb-description", "bomb-variants", "nested-file", "nested-set", "recursive-alias",
        "duplicate-keys-20k", "keys-40k", "integer-5000-digits", "seed", "swing-time", "blocks-count",
        "pushes-count", "name-newline", "name-long", "variant-long", "duration"])
def test_hostile_config_is_refused_quickly_in_one_line(here, text, args, fragments):
    (here / "h.yaml").write_text(text)
    before = everything(here)
    t0, c0 = time.monotonic(), time.process_time()
    result = invoke("run", "h.yaml", "--out", "out", *args)
    elapsed, cpu = time.monotonic() - t0, time.process_time() - c0
    refused(result, *fragments)
    assert cpu < QUICK and elapsed < HANG, (cpu, elapsed)
    assert everything(here) == before


def test_bomb_and_nesting_in_grid_and_list_are_refused(here):
    (here / "s.yaml").write_text("duration: 0.05\n")
    t0, c0 = time.monotonic(), time.process_time()
    refused(invoke("sweep", "s.yaml", "--grid", "controller.mu=" + laughs().split(": ", 1)[1]),
            "--grid controller.mu", "not valid YAML")
    levels = ["&a0 [1, 1, 1, 1, 1, 1, 1, 1, 1]"]
    levels += [f"&a{i} [{', '.join([f'*a{i - 1}'] * 9)}]" for i in range(1, 9)]
    refused(invoke("sweep", "s.yaml", "--grid", "controller.mu=" + ", ".join(levels)),
            "--grid controller.mu", "more than 100000 values once its aliases")
    refused(invoke("sweep", "s.yaml", "--grid", "controller.mu=" + nested(5000)),
            "nested deeper than 32")
    (here / "configs").mkdir()
    (here / "configs" / "deep.yaml").write_text("description: " + nested(5000) + "\n")
    (here / "configs" / "ok.yaml").write_text("description: fine\n")
    listed = invoke("list")
    assert listed.exit_code == 2 and listed.stdout.split() == ["ok", "fine"]
    assert "nested deeper than 32" in refused(listed)
    assert time.process_time() - c0 < 3 * QUICK and time.monotonic() - t0 < 3 * HANG
    assert not (here / "results").exists()


def test_files_too_large_or_not_regular_are_refused_without_reading_them(here):
    with open(here / "big.yaml", "wb") as f:
        f.write(b"# " + b"x" * (10 << 20) + b"\n")
    os.mkfifo(here / "fifo.yaml")
    t0, c0 = time.monotonic(), time.process_time()
    refused(invoke("run", "big.yaml"), "big.yaml", "larger than a config may be")
    refused(invoke("run", "fifo.yaml"), "fifo.yaml", "not a regular file")
    refused(invoke("run", "/dev/zero"), "/dev/zero", "not a regular file")
    assert time.process_time() - c0 < QUICK and time.monotonic() - t0 < HANG
    assert not (here / "results").exists()


def test_merge_keys_share_settings_between_variants(here):
    (here / "m.yaml").write_text(
        "variants:\n"
        "  soft: &soft {controller: {mu: 0.4, friction_margin: 0.1}}\n"
        "  softer:\n    <<: *soft\n    sim: {friction: 0.5}\n"
        "  stiff:\n    <<: *soft\n    controller: {mu: 0.7}\n"
    )
    listed = invoke("list", "--configs", ".")
    assert listed.exit_code == 0 and listed.stdout.split() == ["m"], listed.output
    from pidexp.config import variant_configs

    configs = variant_configs(load_config(here / "m.yaml"))
    assert configs["softer"].controller.mu == 0.4 and configs["softer"].sim.friction == 0.5
    assert configs["stiff"].controller.mu == 0.7  # own keys win over merged ones
    assert configs["stiff"].controller.friction_margin == 0.0  # a mapping is replaced whole
    dup = "variants:\n  a: &c {sim: {friction: 0.5}}\n  b: {<<: *c, sim: {}, sim: {}}\n"
    (here / "d.yaml").write_text(dup)
    refused(invoke("run", "d.yaml"), "duplicate key 'sim'")


# ----------------------------------------------------------------------------- output folders


@pytest.mark.parametrize("out, fragments", [
    ("", ["--out ''", "empty"]),
    ("   ", ["--out", "empty"]),
    ("a_file", ["a_file", "exists and is not a folder"]),
    ("a_file/below", ["a_file/below", "is a file, not a folder"]),
    ("/dev/null", ["/dev/null", "exists and is not a folder"]),
    ("x" * 300, ["longer than the filesystem allows"]),
])
def test_bad_output_folder_is_refused_before_anything_is_written(here, out, fragments):
    (here / "r.yaml").write_text("duration: 0.05\n")
    (here / "a_file").write_text("keep me")
    before = everything(here)
    refused(invoke("run", "r.yaml", "--out", out), *fragments)
    refused(invoke("sweep", "r.yaml", "--grid", "controller.mu=0.5", "--out", out), *fragments)
    assert everything(here) == before
    assert (here / "a_file").read_text() == "keep me"


@pytest.fixture
def read_only_folder(tmp_path):
    """A read-only tmpfs (CI runs as root, for whom chmod does not make a folder read-only)."""
    folder = tmp_path / "ro"
    folder.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=1m", "tmpfs", str(folder)],
                          capture_output=True, text=True)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a read-only tmpfs here: {done.stderr.strip()}")
    try:
        yield folder
    finally:
        subprocess.run(["umount", str(folder)], check=False)


def test_read_only_filesystem_is_refused_in_one_line(here, read_only_folder):
    (here / "r.yaml").write_text("duration: 0.05\n")
    refused(invoke("run", "r.yaml", "--out", read_only_folder / "out"), "read-only filesystem")
    refused(invoke("sweep", "r.yaml", "--out", read_only_folder / "s"), "read-only filesystem")
    assert not list(read_only_folder.iterdir())


# ----------------------------------------------------------------------------- result files


@pytest.fixture
def finished(here, no_figures):
    (here / "r.yaml").write_text("duration: 0.05\n")
    assert invoke("run", "r.yaml", "--out", "out").exit_code == 0
    return here / "out"


def test_malformed_result_files_are_one_line_naming_the_file(finished, monkeypatch):
    metrics = finished / "default" / "metrics.json"
    good = metrics.read_text()
    for text in ("[]", '{"ticks": 3}', "{trunc", "\x00\x01\xff"):
        metrics.write_text(text, encoding="latin-1")
        refused(invoke("check", finished), str(metrics))
    metrics.write_text(good)
    verdict = finished / "verdict.json"
    verdict.write_text(verdict.read_text()[:25])  # truncated
    refused(invoke("report", finished.parent, "--check"), str(verdict), "unreadable")
    verdict.write_text("[1, 2]")  # without --check: the page, the line, exit 0
    refused(invoke("report", finished.parent), str(verdict), "not a JSON object", code=0)
    monkeypatch.undo()  # the real figures: plot reads the CSV
    csv = finished / "default" / "timeseries.csv"
    csv.write_bytes(bytes(range(256)) * 16)  # garbage: 16 newlines (random bytes once
    # held exactly as many lines as the run's 20 ticks, and the row check let them pass)
    refused(invoke("plot", finished), str(csv), "the file was cut or written over")
    csv.write_text("a,b\n1,2\n")
    refused(invoke("plot", finished), str(csv), "1 rows, but the run logged 20 ticks")
    csv.write_text("a,b\n" + "1,2\n" * 20)  # as many rows as ticks, but not a timeseries
    refused(invoke("plot", finished), str(csv), "no column 't'")


# ----------------------------------------------------------------------------- plans


def test_a_large_grid_is_refused_before_it_is_expanded(here):
    (here / "s.yaml").write_text("duration: 0.05\nvariants: {a: {}, b: {}}\n")
    values = ",".join(f"{0.3 + i / 1000:g}" for i in range(100))
    t0, c0 = time.monotonic(), time.process_time()
    line = refused(invoke("sweep", "s.yaml", "--grid", f"controller.mu={values}",
                          "--grid", f"sim.friction={values}"))
    assert time.process_time() - c0 < QUICK and time.monotonic() - t0 < HANG
    assert "20000 runs (10000 grid points x 2 variants)" in line and "--max-runs 2000" in line
    line = refused(invoke("sweep", "s.yaml", "--grid", "controller.mu=0.4,0.5",
                          "--max-runs", "3"))
    assert "4 runs (2 grid points x 2 variants)" in line
    assert not (here / "results").exists()


def test_a_sweep_says_its_size_before_it_starts(here):
    (here / "s.yaml").write_text("duration: 0.0025\n")
    result = invoke("sweep", "s.yaml", "--grid", "controller.mu=0.4,0.5", "--out", "sw")
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert lines[0] == "s: 2 runs (2 grid points x 1 variant) into sw"
    assert lines[-1].startswith("s: 2 runs (2 run now")


# ----------------------------------------------------------------------------- command line


@pytest.mark.parametrize("args, fragments", [
    (["run", "--nope", "x.yaml"], ["No such option: --nope", "run --help"]),
    (["run"], ["Missing argument 'CONFIG'"]),
    (["rn"], ["No such command 'rn'", "Did you mean 'run'?"]),
    (["run", "x.yaml", "--workers", "two"], ["'--workers'", "integer"]),
    (["sweep", "x.yaml", "--max-runs", "0"], ["'--max-runs'"]),
    (["sweep", "x.yaml", "--backend", "ray"], ["--backend 'ray': must be one of local, dask"]),
    (["bench", "--placo-python", "/nonexistent/python", "--ticks", "1"],
     ["--placo-python '/nonexistent/python': not an executable Python"]),
])
def test_option_errors_are_one_line(args, fragments):
    result = invoke(*args)
    refused(result, *fragments)
    assert not result.stdout, result.stdout  # nothing before the error (e.g. no plan)


def test_help_shows_units_and_python_m_pidexp_runs_the_cli():
    shown = invoke("run", "--help")
    assert shown.exit_code == 0 and "Simulated time [s]." in shown.stdout, shown.stdout
    done = subprocess.run([sys.executable, "-m", "pidexp", "sweep", "--help"],
                          capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 0 and "Usage: pidexp sweep" in done.stdout, done.stderr
    assert "Simulated time [s]." in done.stdout
