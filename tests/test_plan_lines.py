"""What a plan says before its runs: a sweep's plan line counts its runs as its end line
does (variants that are one run once, and says so once); a walk that plans less than its
command is said once per distinct note, in a sweep as in `pidexp run` (real runs, CLI)."""

from __future__ import annotations

from pathlib import Path

from typer.testing import CliRunner

from pidexp.cli import app

ROOT = Path(__file__).resolve().parents[1]
WALK = ROOT / "configs" / "walk_turn.yaml"

SHARED = """\
name: shared
duration: 0.05
expect:
  - {metric: fall, op: "==", value: 0, variant: a}
variants:
  a: {controller: {constrained_space: true}}
  b: {controller: {constrained_space: false}}
sweep:
  grid:
    controller.mu: [0.5, 0.6]
"""


def test_variants_that_are_one_run_count_once_in_the_plan_and_end_lines(tmp_path) -> None:
    study = tmp_path / "shared.yaml"
    study.write_text(SHARED)
    result = CliRunner().invoke(app, ["sweep", str(study), "--out", str(tmp_path / "out"),
                                      "--set", "controller.kind=wbqp"])  # a, b: one run
    assert result.exit_code == 0, result.output
    plan, end = result.output.splitlines()[0], result.output.splitlines()[-1]
    assert plan == (f"shared: 2 runs (2 grid points x 2 variants; variants a and b are one "
                    f"run) into {tmp_path / 'out'}")
    assert end.startswith("shared: 2 runs (2 run now, 0 already done, 0 not complete)")
    assert result.output.count("are one run") == 1


def test_each_walk_that_plans_less_is_said_once_in_a_sweep(tmp_path) -> None:
    study = tmp_path / "walks.yaml"
    study.write_text(f"extends: {WALK}\nname: walks\nsweep:\n  grid:\n"
                     "    walk.velocity: [[0.6, 0.0], [0.7, 0.0], [0.05, 0.0]]\n"
                     "    controller.mu: [0.5, 0.6]\n")
    result = CliRunner().invoke(app, ["sweep", str(study), "--out", str(tmp_path / "out"),
                                      "--duration", "0.05"])
    assert result.exit_code == 0, result.output
    lines = result.output.splitlines()
    said = [line for line in lines if "the gait plans" in line]
    assert [line.split(": the gait plans")[0] for line in said] == [
        "note: walks walk.velocity-0.6_0.0__controller.mu-0.5, "
        "walk.velocity-0.6_0.0__controller.mu-0.6",
        "note: walks walk.velocity-0.7_0.0__controller.mu-0.5, "
        "walk.velocity-0.7_0.0__controller.mu-0.6",
        "note: walks walk.velocity-0.05_0.0__controller.mu-0.5, "
        "walk.velocity-0.05_0.0__controller.mu-0.6"]
    assert "12% of the command" in said[0] and "walk.velocity = [0.7, 0.0] m/s" in said[1]
    assert lines.index(said[-1]) < len(lines) - 1 and lines[-1].startswith("walks: 6 runs (6 run")


def test_variants_of_one_walk_share_its_note_in_a_run(tmp_path) -> None:
    config = tmp_path / "walkvariants.yaml"
    config.write_text(f"extends: {WALK}\nname: wv\nexpect:\n"
                      "  - {metric: falls, op: '==', value: 0, variant: a}\n"
                      "variants:\n  a: {controller: {mu: 0.5}}\n  b: {controller: {mu: 0.6}}\n")
    result = CliRunner().invoke(app, ["run", str(config), "--out", str(tmp_path / "wv"),
                                      "--duration", "0.05", "--set", "walk.velocity=[0.6, 0.0]"])
    assert result.exit_code == 0, result.output
    said = [line for line in result.output.splitlines() if "the gait plans" in line]
    assert len(said) == 1 and said[0].startswith("note: wv/a, wv/b: the gait plans 12% "), said
