"""`pidexp report` over results files that are cut or corrupt: each unreadable file is
named, with why, in its section and in one stderr line; `--check` exits 2; nothing of
an unreadable file is shown as if it were whole.

The folders are copies of the committed results (real files of real runs), damaged as a
killed copy, a full disk or another program would damage them. No run is made.
"""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from pidexp.cli import app

ROOT = Path(__file__).resolve().parents[1]
COPIED = {"fig05_gravity_ramp": "results/fig05_gravity_ramp",
          "model_error": "results/ablations/model_error",
          "fig10_map": "results/ablations/fig10_map",
          "compare_push": "results/ablations/compare_push"}
HEADINGS = {"fig05_gravity_ramp": "## fig05_gravity_ramp — ", "model_error": "## model_error (",
            "fig10_map": "## fig10_map (", "compare_push": "compare_push — "}  # a comparison


@pytest.fixture
def results(tmp_path: Path) -> Path:
    out = tmp_path / "results"
    for name, source in COPIED.items():
        shutil.copytree(ROOT / source, out / name)
    return out


def report(results: Path, *extra: str):
    return CliRunner().invoke(app, ["report", str(results), *extra])


def test_an_intact_folder_reports_without_a_line_on_stderr(results: Path) -> None:
    result = report(results, "--check")
    assert result.exit_code == 0, result.output
    assert result.stderr == ""
    md = (results / "REPORT.md").read_text()
    assert "Unreadable" not in md and "## fig05_gravity_ramp — reproduced" in md
    assert "15 runs over controller.model.mass_scale" in md


def _cut_mid_row(path: Path) -> None:
    text = path.read_text()
    path.write_text(text[:text.index("\n", 1500) - 40])  # inside a row, not at its end


def _cut_last_field(path: Path) -> None:
    path.write_text(path.read_text()[:-1])  # only the last line end: every field is there


def _extra_field(path: Path) -> None:
    lines = path.read_text().splitlines(keepends=True)
    lines[3] = lines[3].replace(",", ",,", 1)
    path.write_text("".join(lines))


def _one_field_more(path: Path) -> str:
    """What `_extra_field` makes of the committed file's line 4 (its header's count + 1)."""
    n = len(path.read_text().splitlines()[0].split(","))
    return f"line 4 has {n + 1} fields, the header {n}"


def _header_only(path: Path) -> None:
    path.write_text(path.read_text().split("\n", 1)[0] + "\n")  # cut at its first line end


def _remove(path: Path) -> None:
    path.unlink()


def _cut_before_sweep(path: Path) -> None:
    text = path.read_text()
    path.write_text(text[:text.index("\nsweep:") + 1])  # cut at a line end: still YAML


def _unknown_hold_rule(path: Path) -> None:
    text = path.read_text()
    path.write_text(text.replace("\nsweep:\n", "\nsweep:\n  holds: clams\n", 1)
                    if "holds:" not in text else re.sub(r"holds: \w+", "holds: clams", text))


def _not_utf8(path: Path) -> None:
    path.write_bytes(path.read_bytes() + b"\xff\xfe,\n")


def _truncate_json(path: Path) -> None:
    path.write_text(path.read_text()[:200])


@pytest.mark.parametrize("file, damage, why", [
    ("model_error/sweep.csv", _cut_mid_row, "cut: its last line has no line end"),
    ("model_error/sweep.csv", _cut_last_field, "cut: its last line has no line end"),
    ("model_error/sweep.csv", _extra_field, _one_field_more),
    ("compare_push/sweep.csv", _not_utf8, "not UTF-8 text"),
    ("compare_push/sweep.csv", _header_only, "no rows: cut after its header"),
    ("model_error/sweep.csv", _header_only, "no rows: cut after its header"),
    # a study's config says its hold rule, grid and description: never guessed
    ("model_error/config.yaml", _remove, "No such file or directory"),
    ("model_error/config.yaml", _cut_before_sweep, "no sweep block"),
    ("model_error/config.yaml", _unknown_hold_rule, "'clams' is not a hold rule"),
    ("compare_push/config.yaml", _unknown_hold_rule, "'clams' is not a hold rule"),
    ("fig10_map/regions.json", _truncate_json, "bad JSON"),
    ("fig05_gravity_ramp/verdict.json", _truncate_json, "bad JSON"),
    ("fig05_gravity_ramp/default/metrics.json", _truncate_json, "bad JSON"),
])
def test_an_unreadable_file_is_named_in_the_report_and_on_stderr(results, file, damage, why):
    path = results / file
    why = why(path) if callable(why) else why  # (from the file as committed)
    damage(path)
    result = report(results)
    assert result.exit_code == 0, result.output  # a page was written: the others are shown
    assert "Traceback" not in result.output and "internal error" not in result.output
    lines = result.stderr.splitlines()
    assert lines == [lines[0]] and lines[0].startswith(f"error: {path}: unreadable: ")
    assert why in lines[0]
    md = (results / "REPORT.md").read_text()
    variant = "default: " * (path.name == "metrics.json")  # names the variant too
    assert f"Unreadable — {variant}{path}: unreadable: " in md
    assert f"- **Unreadable: {path}: unreadable: " in md  # above the summary table
    section = md.split(f"## {path.relative_to(results).parts[0]} — ", 1)[1]
    assert section.startswith("unreadable")  # its heading: not reproduced, not a sweep
    assert str(path) in (results / "report.html").read_text()
    others = [h for n, h in HEADINGS.items() if n != path.relative_to(results).parts[0]]
    assert all(h in md for h in others), others
    if file.endswith("verdict.json"):  # no claims table: an empty one reads "no claims"
        assert "The paper's claims" not in section.split("\n## ", 1)[0]
    if not file.startswith("fig05"):  # none of its rows, nor its plot, is shown
        own = section.split("\n## ", 1)[0]
        assert "runs over" not in own and "![" not in own and "| point" not in own
    checked = report(results, "--check")
    assert checked.exit_code == 2 and checked.stderr == result.stderr


def test_report_reads_a_results_folder_and_nothing_deeper(results: Path, tmp_path: Path) -> None:
    """A folder's own experiment and sweep folders and its `ablations/` studies are the
    report; a sweep deeper than that is not; a folder with no result is refused, unwritten."""
    ablations = results / "ablations"
    shutil.move(results / "model_error", ablations / "model_error")
    buried = results / "old" / "copy" / "push_sweep"  # not a study of this folder
    shutil.copytree(ROOT / "results/ablations/push_sweep", buried)
    result = report(results, "--check")
    assert result.exit_code == 0, result.output
    md = (results / "REPORT.md").read_text()
    assert all(h in md for h in HEADINGS.values()), md[:400]
    assert "![model_error](ablations/model_error/model_error.png)" in md
    assert "push_sweep" not in md
    for folder, why in ((results / "old", "not a results folder: no experiment folder"),
                        (results / "fig05_gravity_ramp", "holds verdict.json: an experiment "
                                                         "or sweep folder"),
                        (ablations / "model_error", "holds sweep.csv: an experiment or sweep")):
        before = sorted(p.name for p in folder.iterdir())
        refused = report(folder)
        assert refused.exit_code == 2, refused.output
        assert refused.output.startswith(f"error: {folder}: {why}")
        assert refused.output.count("\n") == 1 and "nothing written" in refused.output
        assert sorted(p.name for p in folder.iterdir()) == before


@pytest.mark.parametrize("command", ["check", "plot"])
def test_a_committed_study_folder_is_named_a_sweep(results: Path, command: str) -> None:
    """Its points' folders are not committed: it used to be 'no variant folders'."""
    folder = results / "compare_push"
    result = CliRunner().invoke(app, [command, str(folder)])
    assert result.exit_code == 2, result.output
    assert result.stderr == (f"error: {folder}: not an experiment folder (a sweep: sweep.csv; "
                             "its points' folders are not here: pidexp report reads its "
                             "sweep.csv)\n")
