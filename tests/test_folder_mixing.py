"""A results folder never mixes two studies or two configs: a sweep with another grid into
a study's folder is refused before anything is written; a figure rerun with other variants
leaves no folder of the variants it no longer has (real runs, through the CLI)."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from pidexp.cli import app
from pidexp.io import read_csv_rows

STUDY = """\
name: tinymix
duration: 0.05
expect:
  - {metric: fall, op: "==", value: 0}
sweep:
  grid:
    controller.mu: [0.4, 0.6]
"""

FIGURE = """\
name: tinyvariants
duration: 0.05
expect:
  - {metric: fall, op: "==", value: 0, variant: a}
variants:
  a: {controller: {mu: 0.4}}
  %s: {controller: {mu: 0.6}}
"""


def files(folder: Path) -> dict[str, int]:
    return {str(p.relative_to(folder)): p.stat().st_mtime_ns for p in folder.rglob("*")
            if p.is_file() and p.name != ".lock"}


@pytest.fixture(scope="module")
def swept(tmp_path_factory) -> tuple[Path, Path]:
    """The study's 2 points, swept through the CLI."""
    study = tmp_path_factory.mktemp("study") / "tinymix.yaml"
    study.write_text(STUDY)
    out = study.parent / "out"
    result = CliRunner().invoke(app, ["sweep", str(study), "--out", str(out)])
    assert result.exit_code == 0, result.output
    return study, out


def test_a_sweep_with_another_grid_is_refused_before_anything_is_written(swept) -> None:
    study, out = swept
    before = files(out)
    result = CliRunner().invoke(app, ["sweep", str(study), "--out", str(out),
                                      "--grid", "controller.mu=0.5"])
    assert result.exit_code == 2
    assert result.output == (
        f"error: {out}: holds 2 run folders this sweep does not have (controller.mu-0.4, "
        "controller.mu-0.6): sweep.grid.controller.mu [0.4, 0.6] before, [0.5] now; a "
        "folder never mixes two studies: give another --out folder or remove it\n")
    assert files(out) == before

    added = CliRunner().invoke(app, ["sweep", str(study), "--out", str(out),
                                     "--grid", "sim.friction=0.8"])  # a key more: new points
    assert added.exit_code == 2 and "sweep.grid.sim.friction absent before, [0.8] now" in (
        added.output)
    assert files(out) == before


def test_the_same_grid_resumes_and_other_configs_of_its_points_run_again(swept) -> None:
    study, out = swept
    again = CliRunner().invoke(app, ["sweep", str(study), "--out", str(out)])
    assert again.exit_code == 0 and "(0 run now, 2 already done" in again.output
    other = CliRunner().invoke(app, ["sweep", str(study), "--out", str(out),
                                     "--set", "sim.friction=0.5"])
    assert other.exit_code == 0 and "(2 run now, 0 already done" in other.output
    assert [r["point"] for r in read_csv_rows(out / "sweep.csv")] == [
        "controller.mu-0.4", "controller.mu-0.6"]


def test_a_sweep_folder_with_a_variant_the_study_lacks_is_refused(swept, tmp_path) -> None:
    study, out = swept
    stray = out / "controller.mu-0.4" / "b"  # a variant of an earlier version of the study
    stray.mkdir()
    (stray / "metrics.json").write_text('{"status": "complete"}')
    try:
        result = CliRunner().invoke(app, ["sweep", str(study), "--out", str(out)])
    finally:
        (stray / "metrics.json").unlink()
        stray.rmdir()
    assert result.exit_code == 2
    assert "holds 1 run folder this sweep does not have (controller.mu-0.4/b)" in result.output


@pytest.mark.parametrize("folder", ["controller.mu-0.4", "extra"])
def test_a_run_into_a_folder_of_a_sweep_is_refused_and_writes_nothing(swept, folder) -> None:
    """`pidexp run` of the study's config into a grid point's folder (or a new one beside
    them) used to replace the point's run with one of another config (the default mu)
    under a sweep.csv that still described the point's."""
    study, out = swept
    before = files(out)
    result = CliRunner().invoke(app, ["run", str(study), "--out", str(out / folder)])
    assert result.exit_code == 2
    assert result.output == (f"error: {out / folder}: is inside the sweep folder {out} "
                             "(sweep.csv), whose runs are the sweep's; give another --out "
                             "folder\n")
    assert files(out) == before


def test_a_figure_rerun_with_other_variants_keeps_only_its_own(tmp_path: Path,
                                                                no_figures) -> None:
    config, out = tmp_path / "fig.yaml", tmp_path / "fig"
    config.write_text(FIGURE % "b")
    first = CliRunner().invoke(app, ["run", str(config), "--out", str(out)])
    assert first.exit_code == 0, first.output
    assert (out / "b" / "metrics.json").is_file()
    (out / "b" / "notes.txt").write_text("the user's own")  # not a run's file: kept

    config.write_text(FIGURE % "c")
    second = CliRunner().invoke(app, ["run", str(config), "--out", str(out)])
    assert second.exit_code == 0, second.output
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == ["a", "b", "c"]
    assert [p.name for p in (out / "b").iterdir()] == ["notes.txt"]
    assert (out / "c" / "metrics.json").is_file() and (out / "a" / "metrics.json").is_file()

    config.write_text(FIGURE.replace("0.6", "0.4") % "b")  # b is a's run: no folder of its own
    third = CliRunner().invoke(app, ["run", str(config), "--out", str(out)])
    assert third.exit_code == 0, third.output
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == ["a", "b"]
    assert not (out / "c").exists() and [p.name for p in (out / "b").iterdir()] == ["notes.txt"]


MAP = """\
name: tinymixmap
duration: 0.05
expect:
  - {metric: fall, op: "==", value: 0}
sweep:
  refine: true
  slices:
    friction:
      grid: {sim.friction: [0.4, 0.7]}
      x: sim.friction
"""


def test_a_claim_map_keeps_its_refinement_points_and_refuses_another_maps(tmp_path) -> None:
    """A map's folder may hold the midpoints its refinement pass adds (not in its first
    plan); a point of another map (another slice, another grid) is refused, named."""
    study, out = tmp_path / "map.yaml", tmp_path / "out"
    study.write_text(MAP)
    (out / "friction__sim.friction-0.55" / "default").mkdir(parents=True)  # a midpoint
    result = CliRunner().invoke(app, ["sweep", str(study), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == [
        "friction__sim.friction-0.4", "friction__sim.friction-0.55", "friction__sim.friction-0.7"]

    study.write_text(MAP.replace("friction:\n      grid", "floor:\n      grid"))
    before = files(out)
    refused = CliRunner().invoke(app, ["sweep", str(study), "--out", str(out)])
    assert refused.exit_code == 2
    assert refused.output.startswith(f"error: {out}: holds 3 run folders this sweep does not "
                                     "have (friction__sim.friction-0.4, ")
    assert "sweep.slices.friction removed; sweep.slices.floor added; a folder" in refused.output
    assert files(out) == before
