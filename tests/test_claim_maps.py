"""Claim maps: slices and their points, the refinement pass, region lines, guard points,
study files that extend a figure's config, and a small map end to end (real runs)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from pidexp.analysis import regions
from pidexp.cli import app
from pidexp.config import load_config, load_config_dict
from pidexp.errors import ConfigError
from pidexp.io import read_csv_rows, write_csv_atomic
from pidexp.orchestration import regression

MAP = {
    "name": "m",
    "expect": [{"metric": "fall", "op": "==", "value": 0}],
    "sweep": {
        "axes": {"sim.friction": {"label": "floor friction"},
                 "terrain.slope_deg": {"label": "slope", "unit": "°"}},
        "slices": {
            "plane": {"grid": {"sim.friction": {"start": 0.3, "stop": 0.5, "step": 0.1},
                               "terrain.slope_deg": [10.0, 15.0, 20.0]},
                      "set": {"terrain.kind": "slope"},
                      "x": "sim.friction", "y": "terrain.slope_deg"},
            "pushes": {"grid": {"disturbances.0.force": {
                "magnitude": {"start": 20, "stop": 40, "step": 20}, "direction_deg": [0, 90]},
                "profile": {"cases": {"step": {"disturbances.0.duration": 1.0},
                                      "ramp": {"disturbances.0.rise": 0.5,
                                               "disturbances.0.fall": 0.5}}}},
                       "x": "disturbances.0.force@magnitude", "y": "profile"},
        },
    },
}


def sweep_of(data: dict = MAP):
    return load_config_dict(data, "m").sweep


def row(point: regions.MapPoint, failed: str = "", status: str = "complete") -> dict:
    """A sweep.csv row of a judged point, as the file holds it (JSON text cells)."""
    r = {"point": regions.point_folder(point), "slice": json.dumps(point.slice),
         "refined": json.dumps(point.refined), "status": status, "claims": "3",
         "claims_failed": failed, "claims_missing": ""}
    r.update({k: json.dumps(v) for k, v in point.coords})
    return r


def plane(x: float, y: float, refined: bool = False) -> regions.MapPoint:
    return regions.MapPoint("plane", (("sim.friction", x), ("terrain.slope_deg", y)), refined)


def test_range_grids_are_uniform_and_rounded() -> None:
    sweep = sweep_of()
    assert sweep.slices["plane"].grid["sim.friction"].values() == [0.3, 0.4, 0.5]
    steps = load_config_dict({"sweep": {"grid": {"sim.friction": {
        "start": 0.3, "stop": 0.6, "step": 0.02}}}}, "r").sweep.grid["sim.friction"].values()
    assert len(steps) == 16 and steps[-1] == 0.6 and steps[7] == 0.44
    with pytest.raises(ConfigError, match=r"sweep\.grid\.x\.stop: 0\.1: must be >= start"):
        load_config_dict({"sweep": {"grid": {"x": {"start": 0.3, "stop": 0.1, "step": 1}}}}, "r")


def test_slices_have_axes_points_and_overrides() -> None:
    sweep = sweep_of()
    axes = regions.slice_axes(sweep.slices["pushes"].grid, sweep.axes)
    assert [a.name for a in axes] == ["disturbances.0.force@magnitude",
                                      "disturbances.0.force@direction", "profile"]
    points = regions.map_points(sweep)
    assert len(points) == 9 + 2 * 2 * 2
    ramp = next(p for p in points if p.slice == "pushes" and dict(p.coords)["profile"] == "ramp"
                and dict(p.coords)["disturbances.0.force@direction"] == 90)
    assert regions.point_overrides(sweep, ramp) == [
        "disturbances.0.force=[0.0,20.0,0.0]", "disturbances.0.rise=0.5",
        "disturbances.0.fall=0.5"]
    assert regions.point_overrides(sweep, plane(0.4, 15.0)) == [
        'terrain.kind="slope"', "sim.friction=0.4", "terrain.slope_deg=15.0"]
    assert regions.point_folder(plane(0.4, 15.0)) == "plane__sim.friction-0.4__terrain.slope_deg-15.0"
    with pytest.raises(ConfigError, match="sweep.slices.plane.x: 'sim.mu': must be an axis"):
        bad = json.loads(json.dumps(MAP))
        bad["sweep"]["slices"]["plane"]["x"] = "sim.mu"
        load_config_dict(bad, "m")


def test_refinement_adds_midpoints_where_neighbours_differ() -> None:
    sweep = sweep_of()
    rows = [row(plane(0.3, 10.0), "1"), row(plane(0.4, 10.0)), row(plane(0.5, 10.0)),
            row(plane(0.3, 15.0), "1"), row(plane(0.4, 15.0), "1 2"), row(plane(0.5, 15.0), "1 2"),
            row(plane(0.3, 20.0), "1"), row(plane(0.4, 20.0), "1"), row(plane(0.5, 20.0), "1")]
    extra = regions.refinement(sweep, rows)
    assert extra == [plane(0.35, 10.0, True)]  # the region's boundary only
    rows.append(row(extra[0]))
    assert regions.refinement(sweep, rows) == extra  # from the first pass only
    nowhere = [r for r in rows if r["claims_failed"]]  # nothing holds: where claims flip
    assert regions.refinement(sweep, nowhere) == [plane(0.35, 15.0, True)]


def test_region_lines_state_intervals_per_value_of_y() -> None:
    sweep = sweep_of()
    rows = [row(plane(0.3, 10.0), "1"), row(plane(0.4, 10.0)), row(plane(0.5, 10.0)),
            row(plane(0.35, 10.0, True)),
            row(plane(0.3, 15.0), "1"), row(plane(0.4, 15.0)), row(plane(0.5, 15.0)),
            row(plane(0.3, 20.0)), row(plane(0.4, 20.0), "1"), row(plane(0.5, 20.0), "2")]
    region = regions.slice_region(sweep, rows, "plane")
    assert region.line == (
        "holds for floor friction 0.35–0.5 at slope 10°; 0.4–0.5 at slope 15°; 0.3 at slope 20° "
        "(floor friction 0.3–0.5 step 0.1 x slope 10–20°, 10 points, floor friction refined to "
        "half a step at the boundaries)")
    assert (region.points, region.holding, region.missing) == (10, 6, 0)

    rows = [row(plane(x, y), "1") for x in (0.3, 0.4, 0.5) for y in (10.0, 15.0, 20.0)]
    rows[4] = row(plane(0.4, 15.0), "", status="failed")
    nowhere = regions.slice_region(sweep, rows, "plane")
    assert nowhere.line == ("holds nowhere in the map (floor friction 0.3–0.5 step 0.1 x slope "
                            "10–20°, 9 points, 1 did not complete)")
    same = [row(plane(x, y), "" if x < 0.45 else "1") for x in (0.3, 0.4, 0.5)
            for y in (10.0, 15.0, 20.0)]
    assert regions.slice_region(sweep, same, "plane").line.startswith(
        "holds for floor friction 0.3–0.4 at slope 10–20° (")
    first_nowhere = [row(plane(x, y), "1" if y == 10.0 or x > 0.35 else "")
                     for x in (0.3, 0.4, 0.5) for y in (10.0, 15.0, 20.0)]
    assert regions.slice_region(sweep, first_nowhere, "plane").line.startswith(
        "holds nowhere at slope 10°; for floor friction 0.3 at slope 15–20° (")
    pushes = [a.label for a in regions.slice_axes(sweep.slices["pushes"].grid, {
        "disturbances.0.force@magnitude": regions.AxisLabel(label="push", unit=" N")})]
    assert pushes[:2] == ["push", "push direction"]  # never the raw key


def test_guard_points_straddle_a_boundary() -> None:
    sweep = sweep_of()
    rows = [row(plane(x, y), "" if x < 0.35 + (y > 12) * 0.1 else "1")
            for x in (0.3, 0.4, 0.5) for y in (10.0, 15.0, 20.0)]
    guards = regions.guard_points(sweep, rows)
    assert len(guards) == 4
    pairs = [guards[:2], guards[2:]]
    for a, b in pairs:
        assert a.y == b.y and {a.state, b.state} == {"holds", "fails"}
    assert [g.point for g in guards[:2]] == [plane(0.4, 15.0), plane(0.5, 15.0)]  # the middle y


def test_studies_extend_a_figure_config(tmp_path: Path) -> None:
    (tmp_path / "fig.yaml").write_text(yaml.safe_dump({
        "name": "figx", "description": "the figure", "duration": 2.0,
        "sim": {"friction": 0.5}, "controller": {"mu": 0.45, "use_fext_hat": False},
        "variants": {"a": {}, "b": {"controller": {"use_fext_hat": True}}},
        "expect": [{"metric": "fall", "variant": "a", "op": "==", "value": 0}]}))
    (tmp_path / "ablations").mkdir()
    study = tmp_path / "ablations" / "study.yaml"
    study.write_text("extends: ../fig.yaml\nduration: 1.0\ncontroller: {mu: null, "
                     "mu_fraction: 0.9}\n")
    cfg = load_config(study)
    assert cfg.name == "study" and cfg.description == ""  # not the figure's
    assert cfg.duration == 1.0 and cfg.controller.mu == 0.45 and not cfg.controller.use_fext_hat
    assert list(cfg.variants) == ["a", "b"] and cfg.expect[0].variant == "a"
    study.write_text("extends: ../fig.yaml\nvariants: null\nexpect: [{metric: fall, op: '==', "
                     "value: 0}]\n")
    assert load_config(study).variants == {} and load_config(study).expect[0].variant is None
    study.write_text("extends: study.yaml\n")
    with pytest.raises(ConfigError, match="a cycle of extends"):
        load_config(study)
    study.write_text("extends: ../nothing.yaml\n")
    with pytest.raises(ConfigError, match="nothing.yaml: no such file"):
        load_config(study)


FIGURE = """\
name: tinyfig
description: "standing on a slope"
duration: 0.2
terrain: {kind: slope, slope_deg: 10.0}
sim: {friction: 0.5}
controller: {mu: 0.45}
expect:
  - {metric: cone_max_measured, op: "<", value: 0.6, description: "feet inside 60 % of their cone"}
  - {metric: fall, op: "==", value: 0, description: "the robot keeps standing"}
ci: {duration: 0.1}
"""

TINY_MAP = """\
extends: ../tinyfig.yaml
description: "where the feet stay inside 60 % of their cone"
controller: {mu: null, mu_fraction: 0.9}
sweep:
  holds: claims
  figure: tinyfig
  refine: true
  axes: {sim.friction: {label: floor friction}}
  slices:
    friction:
      grid: {sim.friction: [0.4, 0.7], terrain.slope_deg: [5.0]}
      x: sim.friction
"""


def test_a_small_map_end_to_end(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Runs, refinement, regions.json, the figure's verdict, the plot and the guards."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "configs" / "ablations").mkdir(parents=True)
    (tmp_path / "configs" / "tinyfig.yaml").write_text(FIGURE)
    study = tmp_path / "configs" / "ablations" / "tinymap.yaml"
    study.write_text(TINY_MAP)
    figure = CliRunner().invoke(app, ["run", "configs/tinyfig.yaml"])
    assert figure.exit_code == 1, figure.output  # at its own point the cone claim fails

    result = CliRunner().invoke(app, ["sweep", str(study)])
    assert result.exit_code == 0, result.output
    out = tmp_path / "results" / "ablations" / "tinymap"
    rows = read_csv_rows(out / "sweep.csv")
    assert [(r["sim.friction"], r["refined"], r["claims_failed"]) for r in rows] == [
        ("0.4", "false", "1"), ("0.7", "false", ""), ("0.55", "true", "1")]  # the midpoint
    assert [r["holds"] for r in rows] == ["0", "1", "0"]  # the map's rule: every claim holds
    assert all(float(r["cone_max_measured"]) > 0.6 for r in rows if r["claims_failed"])
    line = ("holds for floor friction 0.7 (floor friction 0.4–0.7, terrain.slope_deg 5, 3 "
            "points, floor friction refined to half a step at the boundaries)")
    assert line in result.output
    stored = json.loads((out / "regions.json").read_text())
    assert stored["figure"] == "tinyfig" and stored["runs"] == 3 and stored["ran_now"] == 3
    assert sum(stored["runs_computed_on"].values()) == 3  # each run's own commit
    assert stored["computed_on"] == ", ".join(stored["runs_computed_on"])
    assert [s["line"] for s in stored["slices"]] == [line]
    assert (out / "tinymap.png").stat().st_size > 10_000

    verdict = json.loads((tmp_path / "results" / "tinyfig" / "verdict.json").read_text())
    assert [(r["map"], r["slice"], r["line"], r["plot"]) for r in verdict["regions"]] == [
        ("tinymap", "friction", line, "ablations/tinymap/tinymap.png")]
    again = CliRunner().invoke(app, ["run", "configs/tinyfig.yaml"])  # a figure run keeps them
    assert again.exit_code == 1
    verdict = json.loads((tmp_path / "results" / "tinyfig" / "verdict.json").read_text())
    assert verdict["regions"][0]["line"] == line and verdict["label"] == "failed"

    problems, notes = regression.check_guards([study], tmp_path / "full")
    assert (problems, notes) == ([], [])
    entries = regression.full_verdicts([Path("configs/tinyfig.yaml")], tmp_path / "full")
    assert entries["tinyfig"]["label"] == "failed"  # as committed: `--check --full` agrees
    assert regression.compare(entries, regression.committed_verdicts(["tinyfig"]), False) == (
        [], [])
    guards = read_csv_rows(tmp_path / "full" / "tinymap" / "sweep.csv")
    assert sorted(r["sim.friction"] for r in guards) == ["0.55", "0.7"]  # either side
    changed = [dict(r, claims_failed="2") if r["sim.friction"] == "0.7" else r for r in rows]
    write_csv_atomic(out / "sweep.csv", changed)
    problems, _ = regression.check_guards([study], tmp_path / "full")
    assert problems == ["tinymap: friction (sim.friction=0.7, terrain.slope_deg=5.0): "
                        "claims 2 fail -> every claim holds"]

    # a rule change needs no rerun: the point at 0.7 reads a peak within round-off of the
    # claim's 0.6 (at the threshold, where "<" does not hold): judged again from sweep.csv
    write_csv_atomic(out / "sweep.csv", [dict(r, cone_max_measured=repr(0.6 * (1 + 1e-12)))
                                         if r["sim.friction"] == "0.7" else r for r in rows])
    before = {p.name: p.stat().st_mtime_ns for p in out.glob("*/*/metrics.json")}
    again = CliRunner().invoke(app, ["sweep", str(study), "--recompute"])
    assert again.exit_code == 0, again.output
    assert "3 runs judged again" in again.output and "1 points changed" in again.output
    assert {p.name: p.stat().st_mtime_ns for p in out.glob("*/*/metrics.json")} == before
    judged = read_csv_rows(out / "sweep.csv")
    assert [(r["sim.friction"], r["claims_failed"], r["verdict"]) for r in judged] == [
        ("0.4", "1", "failed"), ("0.7", "1", "failed"), ("0.55", "1", "failed")]
    assert [r["holds"] for r in judged] == ["0", "0", "0"]  # rewritten by the map's rule
    nowhere = ("holds nowhere in the map (floor friction 0.4–0.7, terrain.slope_deg 5, 3 "
               "points, floor friction refined to half a step at the boundaries)")
    recomputed = json.loads((out / "regions.json").read_text())
    assert [s["line"] for s in recomputed["slices"]] == [nowhere]
    assert recomputed["ran_now"] == 0 and recomputed["computed_on"] == stored["computed_on"]
    assert recomputed["refine_not_run"] == []
    point = json.loads((out / "friction__sim.friction-0.7__terrain.slope_deg-5.0" /
                        "verdict.json").read_text())
    assert point["items"][0]["at_threshold"] is True and point["items"][0]["outcome"] == "fails"
    verdict = json.loads((tmp_path / "results" / "tinyfig" / "verdict.json").read_text())
    assert verdict["regions"][0]["line"] == nowhere
    refused = CliRunner().invoke(app, ["sweep", str(study), "--recompute", "--duration", "1"])
    assert refused.exit_code == 2 and "--recompute judges" in refused.output
    write_csv_atomic(out / "sweep.csv", rows)  # the measured values back: the region back
    back = CliRunner().invoke(app, ["sweep", str(study), "--recompute"])
    assert back.exit_code == 0 and line in back.output, back.output
    # a truncated sweep.csv is refused (one line), never read as a run
    text = (out / "sweep.csv").read_bytes()
    (out / "sweep.csv").write_bytes(text[: len(text) - 40])
    cut = CliRunner().invoke(app, ["sweep", str(study), "--recompute"])
    assert cut.exit_code == 2 and "ends inside a row" in cut.output, cut.output
    assert "Traceback" not in cut.output and len(cut.output.strip().splitlines()) == 1
    # a plan point with no row is missing, and the regions say so: not "holds nowhere"
    write_csv_atomic(out / "sweep.csv", [r for r in rows if r["sim.friction"] != "0.7"])
    short = CliRunner().invoke(app, ["sweep", str(study), "--recompute"])
    assert short.exit_code == 0, short.output
    lacking = json.loads((out / "regions.json").read_text())
    assert lacking["runs"] == 2 and lacking["missing"] == 1
    assert lacking["slices"][0]["missing"] == 1
    assert "1 of the grid's points have no row in sweep.csv" in lacking["slices"][0]["line"]
    write_csv_atomic(out / "sweep.csv", [r for r in rows if r["sim.friction"] == "0.55"])
    alone = CliRunner().invoke(app, ["sweep", str(study), "--recompute"])
    assert "not judged: no point has a judged run" not in alone.output  # 0.55 is judged
    write_csv_atomic(out / "sweep.csv", rows[:0] + [dict(rows[0], status="failed")])
    none = CliRunner().invoke(app, ["sweep", str(study), "--recompute"])
    assert none.exit_code == 0 and "not judged: no point has a judged run" in none.output
    assert "holds nowhere" not in none.output, none.output
    write_csv_atomic(out / "sweep.csv", rows)
    assert CliRunner().invoke(app, ["sweep", str(study), "--recompute"]).exit_code == 0
    # a known failure that holds: the row says which claim passed unexpectedly
    study.write_text(TINY_MAP + 'expect:\n  - {metric: cone_max_measured, op: "<", value: 0.6}\n'
                     '  - {metric: fall, op: "==", value: 0, known_failure: "a stale note"}\n')
    stale = CliRunner().invoke(app, ["sweep", str(study), "--recompute"])
    assert stale.exit_code == 0, stale.output
    judged = read_csv_rows(out / "sweep.csv")
    assert [(r["sim.friction"], r["verdict"], r["claims_failed"], r["claims_unexpected_pass"])
            for r in judged] == [("0.4", "failed", "1", "2"), ("0.7", "failed", "", "2"),
                                 ("0.55", "failed", "1", "2")]
    study.write_text(TINY_MAP)
    assert CliRunner().invoke(app, ["sweep", str(study), "--recompute"]).exit_code == 0

    report = CliRunner().invoke(app, ["report", "results"])
    assert report.exit_code == 0, report.output
    md = (tmp_path / "results" / "REPORT.md").read_text()
    assert "![claim map of tinyfig](ablations/tinymap/tinymap.png)" in md
    assert f"- tinymap, friction: {line}" in md
    assert "class='beside'" in (tmp_path / "results" / "report.html").read_text()
    assert "## tinymap (sweep)" in md and "| friction | 3 | 1 | 0 |" in md
    assert f"- friction: {line}" in md
