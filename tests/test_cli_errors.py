"""The command line: bad input is one line on stderr, exit 2, and no folder; list; run wiring."""

from __future__ import annotations

import importlib
import json
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

import pidexp
from pidexp.cli import app
from pidexp.orchestration.runner import Runnable

ROOT = Path(__file__).resolve().parents[1]

EXPERIMENT = """\
description: two variants of a push
duration: 3.0
disturbances:
  - {start: 1.0, duration: 1.0, force: [0, 80, 0]}
  - {start: 2.5, duration: 0.2, force: [0, 10, 0]}
expect:
  - {metric: cone_max, variant: with_fx, op: "<", value: 1.0}
  - {metric: cone_max, variant: with_fx, op: "<", other: without_fx}
variants:
  without_fx: {controller: {use_fext_hat: false}}
  with_fx: {}
ci: {duration: 2.0}
"""


@pytest.fixture
def cli(tmp_path, monkeypatch):
    """Run the CLI inside tmp_path (so the default results/ lands there)."""
    monkeypatch.chdir(tmp_path)
    runner = CliRunner()
    return lambda *args: runner.invoke(app, [str(a) for a in args])


@pytest.fixture
def experiment(tmp_path):
    path = tmp_path / "push.yaml"
    path.write_text(EXPERIMENT)
    return path


def assert_bad_input(result, *fragments):
    assert result.exit_code == 2, result.output
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("error: ")
    assert "Traceback" not in result.output
    for fragment in fragments:
        assert fragment in lines[0]


def folders(root: Path) -> list[Path]:
    return sorted(p for p in root.rglob("*") if p.is_dir())


@pytest.mark.parametrize(
    "args, fragments",
    [
        (["nope.yaml"], ["nope.yaml", "no such file"]),
        (["push.yaml", "--set", "contol.mu=1"],
         ["unknown key 'contol'", "did you mean 'control'?"]),
        (["push.yaml", "--set", "controller.mu=-1"], ["controller.mu", "-1", "must be > 0"]),
        (["push.yaml", "--set", "controller.mu"], ["expected dotted.key=value"]),
        (["push.yaml", "--set", "variants.with_fx.sim.dt=0"],
         ["variants.with_fx.sim.dt", "must be > 0"]),
        (["push.yaml", "--variant", "with_fz"], ["with_fz", "without_fx, with_fx"]),
        (["push.yaml", "--quick", "--duration", "1"], ["--quick", "--duration"]),
        (["push.yaml", "--duration", "-1"], ["duration", "must be"]),
        (["push.yaml", "push.yaml", "--out", "x"], ["--out takes exactly one CONFIG"]),
        (["push.yaml", "push.yaml"], ["two configs write to"]),
        (["push.yaml", "broken.yaml"], ["broken.yaml", "unknown key 'scenaro'"]),
    ],
)
def test_run_bad_input_is_one_line_exit_2_no_folder(cli, experiment, tmp_path, args, fragments):
    (tmp_path / "broken.yaml").write_text("scenaro: stand\n")
    before = folders(tmp_path)
    assert_bad_input(cli("run", *args), *fragments)
    assert folders(tmp_path) == before
    assert not (tmp_path / "results").exists() and not (tmp_path / "x").exists()


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("", "empty"),
        ("[1, 2]\n", "top level is list"),
        ("sim: {dt: [\n", "not valid YAML"),
        ("control: {dt: 0.0011}\n", "control.dt: 0.0011: must be a whole multiple of sim.dt"),
        ("sim: {dt: 0.0003}\n", "sim.dt: 0.0003: must be 1 / a whole number of steps per second"),
        ("controller: {torso: {stiffness: [1, 2]}}\n", "controller.torso.stiffness"),
    ],
)
def test_run_bad_files(cli, tmp_path, text, fragment):
    (tmp_path / "bad.yaml").write_text(text)
    assert_bad_input(cli("run", "bad.yaml"), "bad.yaml", fragment)
    assert not (tmp_path / "results").exists()


@pytest.mark.parametrize("command", ["plot", "check"])
def test_plot_and_check_need_a_run_folder(cli, tmp_path, command):
    assert_bad_input(cli(command, tmp_path / "missing"), "no such run folder")
    (tmp_path / "empty").mkdir()
    assert_bad_input(cli(command, tmp_path / "empty"), "no variant folders")


def test_list_shows_name_and_description_recursively(cli, tmp_path):
    (tmp_path / "cfgs" / "sub").mkdir(parents=True)
    (tmp_path / "cfgs" / "a_stand.yaml").write_text("description: stand still\n")
    (tmp_path / "cfgs" / "sub" / "b_push.yml").write_text("name: pushed\ndescription: a push\n")
    (tmp_path / "cfgs" / "notes.txt").write_text("not a config")
    result = cli("list", "--configs", tmp_path / "cfgs")
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert len(lines) == 2
    assert lines[0].split() == ["a_stand", "stand", "still"]
    assert lines[1].split() == ["pushed", "a", "push"]


def test_list_reports_invalid_configs(cli, tmp_path):
    (tmp_path / "cfgs").mkdir()
    (tmp_path / "cfgs" / "good.yaml").write_text("description: fine\n")
    (tmp_path / "cfgs" / "bad.yaml").write_text("sim: {dt: -1}\n")
    result = cli("list", "--configs", tmp_path / "cfgs")
    assert result.exit_code == 2
    assert result.stdout.split() == ["good", "fine"]
    assert "bad.yaml: sim.dt: -1" in result.stderr


def test_list_missing_folder(cli, tmp_path):
    assert_bad_input(cli("list", "--configs", tmp_path / "nowhere"), "no such folder")


def _closed_stdout(args: list, cwd: Path) -> tuple[int, str]:
    """`python -m pidexp.cli ARGS` whose reader closed its output before it wrote a line
    (``| head -0``); (exit code, stderr)."""
    proc = subprocess.Popen([sys.executable, "-m", "pidexp.cli", *map(str, args)], cwd=cwd,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONPATH": str(ROOT)})
    proc.stdout.close()
    stderr = proc.stderr.read()
    return proc.wait(timeout=120), stderr


def test_a_closed_output_ends_a_command_quietly_with_its_own_exit_code(tmp_path):
    assert _closed_stdout(["list"], ROOT) == (0, "")
    assert _closed_stdout(["--help"], ROOT) == (0, "")
    assert _closed_stdout(["list", "--configs", ROOT / "configs" / "ablations"], ROOT) == (0, "")
    (tmp_path / "a.yaml").write_text("name: a\n")
    (tmp_path / "b.yaml").write_text("name: b\nduration: -1\n")
    code, stderr = _closed_stdout(["list", "--configs", tmp_path], ROOT)  # a real error stays
    assert code == 2 and stderr.startswith("error: ") and "duration" in stderr
    with open("/dev/full", "w") as full:  # a full disk is no closed reader: an error
        code = subprocess.run([sys.executable, "-m", "pidexp.cli", "list"], cwd=ROOT,
                              stdout=full, stderr=subprocess.DEVNULL,
                              env={**os.environ, "PYTHONPATH": str(ROOT)}).returncode
    assert code == 1


def test_default_configs_folder_is_relative_to_cwd(cli, tmp_path):
    (tmp_path / "configs").mkdir()
    (tmp_path / "configs" / "here.yaml").write_text("description: found\n")
    assert cli("list").stdout.split() == ["here", "found"]


# ----------------------------------------------------------------------------- run wiring


@dataclass
class FakeVerdict:
    holds: bool

    @property
    def exit_code(self) -> int:
        return 0 if self.holds else 1

    def to_dict(self) -> dict:
        return {"ok": self.holds}

    def summary_lines(self) -> list[str]:
        return ["all hold" if self.holds else "something fails"]


@pytest.fixture
def fakes(monkeypatch):
    """Stand-ins for runner, plots and verdict that record how they were called."""
    calls: dict[str, list] = {"run": [], "plot": [], "evaluate": []}

    def run_variant(cfg, out_dir, progress=None):
        out_dir.mkdir(parents=True)
        (out_dir / "config.yaml").write_text(pidexp.config.dump_config(cfg))
        (out_dir / "timeseries.csv").write_text("t\n0\n")
        (out_dir / "metrics.json").write_text(json.dumps({"status": "complete", "cone_max": 0.5}))
        progress(cfg.duration)
        calls["run"].append((cfg, out_dir))

    def plot_experiment(exp_dir, cfg, variant_dirs, verdict=None):
        calls["plot"].append((exp_dir, cfg, dict(variant_dirs)))
        path = exp_dir / f"{cfg.name}.png"
        path.write_bytes(b"png")
        return path

    def evaluate(cfg, metrics_by_variant):
        calls["evaluate"].append((cfg, metrics_by_variant))
        return FakeVerdict(holds=all(m["cone_max"] < 1 for m in metrics_by_variant.values()))

    def write_verdict(path, verdict, regions=(), horizon=None):
        path.write_text(json.dumps(verdict.to_dict()))
        return path

    modules = {
        "pidexp.orchestration.runner": {"run_variant": run_variant,
                                        "check_runnable": lambda cfg: Runnable((), 0)},
        "pidexp.figures": {"plot_experiment": plot_experiment},
        "pidexp.analysis.verdict": {"evaluate": evaluate, "write_verdict": write_verdict},
    }
    for name, attributes in modules.items():
        module = importlib.import_module(name)
        for attribute, value in attributes.items():
            monkeypatch.setattr(module, attribute, value)
    return calls


def test_run_writes_every_variant_figure_and_verdict(cli, experiment, tmp_path, fakes):
    result = cli("run", experiment, "--set", "controller.mu=0.4")
    assert result.exit_code == 0, result.output
    exp_dir = Path("results") / "push"
    assert [(c.variant, c.controller.mu, d) for c, d in fakes["run"]] == [
        ("without_fx", 0.4, exp_dir / "without_fx"),
        ("with_fx", 0.4, exp_dir / "with_fx"),
    ]
    assert fakes["run"][0][0].controller.use_fext_hat is False
    _, plotted_cfg, variant_dirs = fakes["plot"][0]
    assert plotted_cfg.name == "push" and set(variant_dirs) == {"without_fx", "with_fx"}
    assert json.loads((tmp_path / exp_dir / "verdict.json").read_text()) == {"ok": True}
    saved = yaml.safe_load((tmp_path / exp_dir / "config.yaml").read_text())
    assert set(saved["variants"]) == {"without_fx", "with_fx"}
    assert "all hold" in result.stdout


def test_run_out_quick_and_variant(cli, experiment, tmp_path, fakes):
    result = cli("run", experiment, "--out", tmp_path / "o", "--quick", "--variant", "with_fx")
    assert result.exit_code == 0, result.output
    [(cfg, out_dir)] = fakes["run"]
    assert out_dir == tmp_path / "o" / "with_fx" and cfg.duration == 2.0
    assert [p.start for p in cfg.disturbances] == [1.0]
    evaluated_cfg, metrics = fakes["evaluate"][0]
    assert list(metrics) == ["with_fx"]
    # the expectation comparing with without_fx is dropped
    assert [e.other for e in evaluated_cfg.expect] == [None]
    assert (tmp_path / "o" / "push.png").is_file()
    assert not (tmp_path / "results").exists()


def test_run_exit_1_when_an_expectation_fails_and_check_agrees(cli, experiment, tmp_path, fakes):
    assert cli("run", experiment, "--duration", "2").exit_code == 0
    exp_dir = tmp_path / "results" / "push"
    (exp_dir / "with_fx" / "metrics.json").write_text(
        json.dumps({"status": "complete", "cone_max": 3.0}))
    result = cli("check", exp_dir)
    assert result.exit_code == 1 and "something fails" in result.stdout
    assert json.loads((exp_dir / "verdict.json").read_text()) == {"ok": False}
    assert cli("plot", exp_dir).exit_code == 0
    assert fakes["plot"][-1][0] == exp_dir


def test_check_without_metrics_is_bad_input(cli, experiment, tmp_path, fakes):
    assert cli("run", experiment).exit_code == 0
    exp_dir = tmp_path / "results" / "push"
    (exp_dir / "with_fx" / "metrics.json").unlink()
    assert_bad_input(cli("check", exp_dir), "metrics.json", "did not finish")


MAP_STUDY = """\
expect: [{metric: fall, op: "==", value: 0}]
sweep:
  slices:
    f: {grid: {sim.friction: [0.4, 0.7]}, x: sim.friction}
"""


@pytest.mark.parametrize("args, fragments", [
    (["run", "map.yaml"], ["map.yaml: a claim map: use pidexp sweep map.yaml"]),
    (["sweep", "push.yaml"], ["push.yaml: no sweep grid", "pidexp run push.yaml"]),
    (["sweep", "map.yaml", "--recompute", "--grid", "sim.dt=0.001"], ["--recompute judges"]),
    (["sweep", "map.yaml", "--recompute", "--retry-failed"], ["--recompute judges"]),
    (["sweep", "map.yaml", "--recompute", "--set", "sim.dt=0.001"], ["--recompute judges"]),
])
def test_a_map_is_swept_and_a_figure_is_run(cli, experiment, tmp_path, args, fragments):
    """A claim map is refused by `run`, a config without a grid by `sweep`, and every
    change of the plan by `sweep --recompute`: one line, exit 2, nothing written."""
    (tmp_path / "map.yaml").write_text(MAP_STUDY)
    before = folders(tmp_path)
    assert_bad_input(cli(*args), *fragments)
    assert folders(tmp_path) == before


def test_plot_of_a_results_folder_and_a_report_with_one_corrupt_metrics(cli, tmp_path):
    """`pidexp plot results` names what is wrong (not an experiment folder); `pidexp
    report` reports the other experiments and marks the one whose metrics.json is corrupt."""
    for name in ("a", "b"):
        (tmp_path / f"{name}.yaml").write_text(f"name: {name}\nduration: 0.05\n"
                                               "expect: [{metric: fall, op: '==', value: 0}]\n")
        assert cli("run", f"{name}.yaml").exit_code == 0
    assert_bad_input(cli("plot", "results"), "results: not an experiment folder",
                     "give one of them")
    (tmp_path / "results" / "b" / "default" / "metrics.json").write_text("{not json")
    report = cli("report", "results")
    assert report.exit_code == 0, report.output
    md = (tmp_path / "results" / "REPORT.md").read_text()
    assert "## a — reproduced" in md
    assert "Unreadable — default:" in md and "metrics.json" in md
