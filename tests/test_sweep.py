"""Sweeps (grid expansion, resume, workers, Dask), the report page and the verdict check."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from pidexp.cli import app
from pidexp.io import read_csv_rows
from pidexp.orchestration.identity import code_digest, code_identity, code_label, other_code
from pidexp.orchestration.sweep import plan_sweep, point_name, run_sweep

TINY = """\
name: tiny
description: "a tiny study"
duration: 0.1
sim: {friction: 0.5}
expect:
  - {metric: fall, op: "==", value: 0, description: "the robot keeps standing"}
sweep:
  grid:
    controller.mu: [0.4, 0.6]
    controller.use_fext_hat: [true, false]
  plot: {kind: region, x: controller.mu, y: controller.use_fext_hat}
ci: {duration: 0.05}
"""


@pytest.fixture(scope="module")
def study(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("study") / "tiny.yaml"
    path.write_text(TINY)
    return path


@pytest.fixture(scope="module")
def finished_sweep(study: Path, tmp_path_factory) -> Path:
    """The 2 x 2 study, end to end through the CLI with two workers."""
    out = tmp_path_factory.mktemp("sweeps") / "tiny"
    result = CliRunner().invoke(app, ["sweep", str(study), "--workers", "2", "--out", str(out)])
    assert result.exit_code == 0, result.output
    return out


def test_grid_expansion_is_the_cartesian_product(study: Path, tmp_path: Path) -> None:
    plan = plan_sweep(study, ["sim.friction=0.3,0.8"], tmp_path)
    assert len(plan.runs) == 2 * 2 * 2
    assert list(plan.grid) == ["controller.mu", "controller.use_fext_hat", "sim.friction"]
    combos = {(r.cfg.controller.mu, r.cfg.controller.use_fext_hat, r.cfg.sim.friction)
              for r in plan.runs}
    assert len(combos) == 8
    names = [r.point for r in plan.runs]
    assert len(set(names)) == 8
    assert names[0] == "controller.mu-0.4__controller.use_fext_hat-true__sim.friction-0.3"
    assert plan_sweep(study, ["sim.friction=0.3,0.8"], tmp_path).runs[5].point == names[5]
    assert all(r.cfg.sweep.grid == {} for r in plan.runs)  # runs do not carry the grid
    assert not tmp_path.joinpath("tiny").exists()


def test_point_names_are_filesystem_safe() -> None:
    name = point_name((("disturbances.0.force", [40.0, -0.5, 0]), ("controller.solver", "a b/c")))
    assert name == "disturbances.0.force-40.0_-0.5_0__controller.solver-a_b_c"
    assert len(point_name((("x", "y" * 500),))) <= 120


def test_polar_grid_and_vector_values(study: Path, tmp_path: Path) -> None:
    cfg = study.parent / "polar.yaml"
    cfg.write_text(
        "duration: 0.1\ndisturbances: [{start: 0.0, duration: 0.1}]\nsweep:\n  grid:\n"
        "    disturbances.0.force: {magnitude: [10, 20], direction_deg: [0, 90]}\n"
    )
    forces = [r.cfg.disturbances[0].force for r in plan_sweep(cfg, (), tmp_path).runs]
    assert forces == [(10.0, 0.0, 0.0), (0.0, 10.0, 0.0), (20.0, 0.0, 0.0), (0.0, 20.0, 0.0)]
    grid = ["disturbances.0.force=[0,30,0],[30,0,0]"]
    forces = [r.cfg.disturbances[0].force for r in plan_sweep(cfg, grid, tmp_path).runs]
    assert forces == [(0.0, 30.0, 0.0), (30.0, 0.0, 0.0)]


@pytest.mark.parametrize("grid, message", [
    ("controller.mux=1,2", "--grid controller.mux=1: controller.mux: unknown key 'mux'"),
    ("controller.mu=-1", "controller.mu: -1: must be > 0"),
    ("controller.mu", "expected dotted.key=value1,value2"),
])
def test_bad_grid_is_refused_before_any_run(study: Path, tmp_path: Path, grid: str,
                                            message: str) -> None:
    out = tmp_path / "out"
    result = CliRunner().invoke(app, ["sweep", str(study), "--grid", grid, "--out", str(out)])
    assert result.exit_code == 2
    assert message in result.output
    assert len(result.output.strip().splitlines()) == 1
    assert not out.exists()


def test_two_by_two_sweep_with_two_workers(finished_sweep: Path) -> None:
    rows = read_csv_rows(finished_sweep / "sweep.csv")
    assert len(rows) == 4
    assert {r["status"] for r in rows} == {"complete"}
    assert {r["verdict"] for r in rows} == {"reproduced"}
    assert {(r["controller.mu"], r["controller.use_fext_hat"]) for r in rows} == {
        ("0.4", "true"), ("0.4", "false"), ("0.6", "true"), ("0.6", "false")}
    for r in rows:
        assert float(r["wall_s"]) > 0 and r["holds"] == "1" and float(r["cone_max_measured"]) < 1
        run_dir = finished_sweep / r["point"] / r["variant"]
        assert json.loads((run_dir / "metrics.json").read_text())["status"] == "complete"
        assert (finished_sweep / r["point"] / "verdict.json").is_file()
    assert (finished_sweep / "tiny.png").stat().st_size > 10_000
    assert not list(finished_sweep.glob(".*.tmp"))


def test_resume_skips_complete_runs_and_retries_failed_only_when_asked(
    study: Path, finished_sweep: Path, tmp_path: Path
) -> None:
    out = tmp_path / "tiny"
    plan = plan_sweep(study, (), out)
    assert run_sweep(plan).ran == 4
    mtimes = {r.run_dir: (r.run_dir / "metrics.json").stat().st_mtime_ns for r in plan.runs}
    again = run_sweep(plan)
    assert (again.ran, again.skipped) == (0, 4)
    assert {r.run_dir: (r.run_dir / "metrics.json").stat().st_mtime_ns for r in plan.runs} == mtimes

    # written before a key with a default existed, and its metrics.json with it
    stored = plan.runs[0].run_dir / "config.yaml"
    data = yaml.safe_load(stored.read_text())
    del data["controller"]["estimator"]
    stored.write_text(yaml.safe_dump(data))
    metrics_path = plan.runs[0].run_dir / "metrics.json"
    metrics = json.loads(metrics_path.read_text())
    metrics["identity"]["config_sha256"] = hashlib.sha256(stored.read_bytes()).hexdigest()
    metrics_path.write_text(json.dumps(metrics))
    assert run_sweep(plan).ran == 0
    metrics["identity"]["config_sha256"] = "0" * 64  # metrics.json of another run: stale
    metrics_path.write_text(json.dumps(metrics))
    assert run_sweep(plan).ran == 1

    failed = plan.runs[1].run_dir / "metrics.json"  # a failed run of this code
    identity = json.loads(failed.read_text())["identity"]
    failed.write_text(json.dumps({"status": "failed", "reason": "test", "identity": identity}))
    (plan.runs[2].run_dir / "metrics.json").unlink()  # a run killed before it finished
    result = run_sweep(plan)
    assert result.ran == 1 and [r["status"] for r in result.rows].count("failed") == 1
    result = run_sweep(plan, retry_failed=True)
    assert result.ran == 1 and {r["status"] for r in result.rows} == {"complete"}

    # other configs: run again
    changed = plan_sweep(study, (), out, overrides=["sim.friction=0.6"])
    assert run_sweep(changed).ran == 4


def test_a_resume_runs_again_the_runs_of_other_code_only(study: Path, tmp_path: Path) -> None:
    out = tmp_path / "tiny"
    sweep = ["sweep", str(study), "--quick", "--out", str(out)]
    first = CliRunner().invoke(app, sweep)
    assert first.exit_code == 0, first.output
    runs = plan_sweep(study, (), out, short=True).runs
    paths = [run.run_dir / "metrics.json" for run in runs]
    metrics = [json.loads(path.read_text()) for path in paths]
    assert {m["identity"]["code_sha256"] for m in metrics} == {code_digest()}
    # a complete run of other code, a failed one of other code, one older than digests
    metrics[0]["identity"]["code_sha256"] = "0" * 64
    metrics[1].update(status="failed", reason="a fall (by other code)")
    metrics[1]["identity"]["code_sha256"] = "1" * 64
    del metrics[2]["identity"]["code_sha256"]
    for path, m in zip(paths[:3], metrics[:3]):
        path.write_text(json.dumps(m))
    kept = paths[3].stat().st_mtime_ns

    check = CliRunner().invoke(app, ["check", str(runs[0].run_dir.parent)])
    assert check.exit_code == 0, check.output  # a result of other code is judged as it is
    assert "stale" not in check.output
    plot = CliRunner().invoke(app, ["plot", str(runs[0].run_dir.parent)])
    assert plot.exit_code == 0, plot.output  # and drawn

    again = CliRunner().invoke(app, sweep)
    assert again.exit_code == 0, again.output
    plan_line = again.output.splitlines()[0]
    assert "; 3 runs of other code run again (made by pidexp" in plan_line
    assert ", code 00000000; " in plan_line and ", code 11111111; " in plan_line
    assert "; 1 more; this is pidexp" in plan_line and plan_line.endswith(
        f", code {code_digest()[:8]})")
    assert "(3 run now, 1 already done, 0 not complete)" in again.output
    fresh = [json.loads(path.read_text()) for path in paths]
    assert [m["status"] for m in fresh] == ["complete"] * 4
    assert {m["identity"]["code_sha256"] for m in fresh} == {code_digest()}
    assert paths[3].stat().st_mtime_ns == kept  # the run of this code was not run again
    rows = read_csv_rows(out / "sweep.csv")
    assert [float(r["wall_s"]) for r in rows] == pytest.approx([m["wall_s"] for m in fresh])

    third = CliRunner().invoke(app, sweep)
    assert third.exit_code == 0, third.output
    assert "other code" not in third.output and "(0 run now, 4 already done" in third.output


def test_the_code_digest_is_of_the_sources_bytes_only(tmp_path: Path) -> None:
    (tmp_path / "pidexp" / "__pycache__").mkdir(parents=True)
    (tmp_path / "pidexp" / "a.py").write_text("x = 1\n")
    (tmp_path / "pyproject.toml").write_text("[project]\n")
    (tmp_path / "tests").mkdir()
    first = code_digest(tmp_path)
    (tmp_path / "pidexp" / "__pycache__" / "a.cpython-311.pyc").write_bytes(b"\0")
    (tmp_path / "pidexp" / ".a.py.swp").write_bytes(b"\0")
    (tmp_path / "tests" / "test_a.py").write_text("")  # not a run's code
    assert code_digest(tmp_path) == first
    (tmp_path / "pidexp" / "a.py").write_text("x = 2\n")
    assert code_digest(tmp_path) != first
    (tmp_path / "pidexp" / "a.py").write_text("x = 1\n")
    (tmp_path / "experiments").mkdir()
    (tmp_path / "experiments" / "walk.py").write_text("")
    assert code_digest(tmp_path) != first


def test_other_code_names_the_code_that_made_a_result_once() -> None:
    """A result of this code: None; of other code: its label; an identity without a digest
    (older): its label and that it has none; no identity: that alone, said once."""
    this = code_identity()
    assert other_code({"identity": dict(this)}) is None
    other = dict(this, code_sha256="ab" * 32)
    assert other_code({"identity": other}) == code_label(other)
    assert code_label(other).endswith(", code abababab")
    older = {k: v for k, v in this.items() if k != "code_sha256"}
    assert other_code({"identity": older}) == f"{code_label(older)}, no code digest"
    assert other_code({}) == "unknown code (no identity)"
    assert other_code({"identity": "junk"}) == "unknown code (no identity)"


def test_dask_backend_on_a_local_cluster(study: Path, tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    plan = plan_sweep(study, ["controller.use_fext_hat=true"], tmp_path / "tiny")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        result = run_sweep(plan, backend="dask", scheduler=cluster.scheduler_address)
    assert result.ran == 2
    assert [r["status"] for r in result.rows] == ["complete", "complete"]
    assert all((r.run_dir / "metrics.json").is_file() for r in plan.runs)


def test_report_on_a_small_results_folder(finished_sweep: Path, study: Path,
                                          tmp_path: Path) -> None:
    results = tmp_path / "results"
    run = CliRunner().invoke(app, ["run", str(study), "--out", str(results / "tiny_fig")])
    assert run.exit_code == 0, run.output
    sweeps = results / "ablations"
    sweeps.mkdir()
    (sweeps / "tiny").mkdir()
    for name in ("sweep.csv", "tiny.png", "config.yaml"):
        (sweeps / "tiny" / name).write_bytes((finished_sweep / name).read_bytes())
    result = CliRunner().invoke(app, ["report", str(results)])
    assert result.exit_code == 0, result.output
    md = (results / "REPORT.md").read_text()
    assert "## tiny — reproduced" in md
    assert "the robot keeps standing" in md and "holds" in md
    assert "![tiny](tiny_fig/tiny.png)" in md
    assert "## tiny (sweep)" in md and "![tiny](ablations/tiny/tiny.png)" in md
    assert md.count("| 0.4 | true |") == 1
    page = (results / "report.html").read_text()
    assert "<img src='tiny_fig/tiny.png'" in page
    for link in ("tiny_fig/tiny.png", "ablations/tiny/tiny.png"):
        assert (results / link).is_file()
    assert CliRunner().invoke(app, ["report", str(results), "--embed"]).exit_code == 0
    assert "data:image/png;base64," in (results / "report.html").read_text()
    empty = CliRunner().invoke(app, ["report", str(tmp_path / "nothing")])
    assert empty.exit_code == 2 and "no such results folder" in empty.output


def test_verdicts_check_detects_a_changed_verdict(study: Path, tmp_path: Path) -> None:
    figure = tmp_path / "figtiny.yaml"
    figure.write_text(TINY.replace("name: tiny", "name: figtiny"))
    ref = tmp_path / "verdicts.json"
    common = ["--configs", str(tmp_path / "fig*.yaml"), "--reference", str(ref),
              "--out", str(tmp_path / "quick")]
    written = CliRunner().invoke(app, ["verdicts", "--write", *common])
    assert written.exit_code == 0, written.output
    entry = json.loads(ref.read_text())["figures"]["figtiny"]
    assert entry["label"] == "reproduced" and entry["duration"] == 0.05
    assert (tmp_path / "quick" / "figtiny" / "figtiny.png").is_file()
    same = CliRunner().invoke(app, ["verdicts", "--check", *common])
    assert same.exit_code == 0, same.output

    data = json.loads(ref.read_text())
    added = json.loads(ref.read_text())
    added["figures"]["figtiny"]["items"] = []  # an expectation added since: a note, not an error
    ref.write_text(json.dumps(added))
    noted = CliRunner().invoke(app, ["verdicts", "--check", *common])
    assert noted.exit_code == 0, noted.output
    assert "note: figtiny: expectations added or removed: default: fall ==: absent -> holds" in (
        noted.output)

    data["figures"]["figtiny"]["items"][0]["outcome"] = "not_reproduced"
    data["figures"]["figtiny"]["label"] = "not reproduced"
    ref.write_text(json.dumps(data))
    changed = CliRunner().invoke(app, ["verdicts", "--check", *common])
    assert changed.exit_code == 1
    assert ("figtiny: verdict changed at the quick horizon: verdict 'not reproduced' -> "
            "'reproduced'; default: fall ==: not_reproduced -> holds") in changed.output


def test_verdicts_write_of_a_subset_merges_into_the_reference(study: Path, tmp_path: Path) -> None:
    """`--write --configs <one config>` updates that figure's entry and keeps the others."""
    figure = tmp_path / "figtiny.yaml"
    figure.write_text(TINY.replace("name: tiny", "name: figtiny"))
    ref = tmp_path / "verdicts.json"
    other = {"config": "configs/other.yaml", "duration": 1.0, "label": "reproduced", "items": []}
    ref.write_text(json.dumps({"horizon": "quick (ci.duration)",
                               "figures": {"other": other, "figtiny": {"label": "old"}}}))
    written = CliRunner().invoke(app, ["verdicts", "--write", "--configs", str(figure),
                                       "--reference", str(ref), "--out", str(tmp_path / "q")])
    assert written.exit_code == 0, written.output
    assert "(1 merged)" in written.output
    figures = json.loads(ref.read_text())["figures"]
    assert figures["other"] == other
    assert figures["figtiny"]["label"] == "reproduced"


def test_the_regression_checks_take_every_config_of_the_paper(monkeypatch) -> None:
    """`verdicts --check` (and `--full`) take every configs/*.yaml, walks included."""
    from pidexp.orchestration import regression

    root = Path(__file__).resolve().parents[1]
    monkeypatch.chdir(root)
    names = {p.name for p in regression.figure_configs()}
    assert {"walk_turn.yaml", "walk_lateral.yaml", "walk_slope_pushes.yaml",
            "fig04_push.yaml"} <= names
    assert names == {p.name for p in (root / "configs").glob("*.yaml")}
