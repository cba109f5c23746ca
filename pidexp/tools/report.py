"""`pidexp report`: one page over a results folder, as Markdown and as HTML.

For each experiment folder (``<results>/<name>/verdict.json``): its figure, the
paper's claims (the expectations' descriptions) with their outcomes, the verdict
and the key metrics of each variant. For each sweep folder
(``<results>/<name>/sweep.csv`` or ``<results>/ablations/<name>/sweep.csv``, nothing
deeper): its plot and a summary table of its runs. The pages open from the file
(relative image links, or ``embed=True`` for one self-contained HTML file with the
images inlined as base64).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from pidexp.analysis.holds import RULE_TEXT
from pidexp.analysis.metrics import load_metrics
from pidexp.analysis.region_files import REGIONS_JSON
from pidexp.errors import ExperimentError, PidexpError
from pidexp.io import write_text_atomic
from pidexp.orchestration.rundir import STALE, checked_metrics, load_run_dir
from pidexp.tools.comparison_report import INTRO as COMPARISON_INTRO
from pidexp.tools.comparison_report import TITLE as COMPARISON_TITLE
from pidexp.tools.comparison_report import Study, comparison_studies
from pidexp.tools.report_render import Section, Table, render_html, render_markdown
from pidexp.tools.result_files import (Unreadable, plain_config, read_json_object,
                                       read_study_config, read_sweep_rows)

REPORT_MD = "REPORT.md"
REPORT_HTML = "report.html"
RESULT_FILES = ("verdict.json", "sweep.csv")  # in the folder given: not a results folder
FIGURE_METRICS = (
    "cone_max_measured", "cone_max_pred", "slip_max", "fall", "torso_dev_max",
    "swing_dev_max", "fext_hat_error_rms",
)
SWEEP_COLUMNS = ("status", "verdict", "holds", "cone_max_measured", "slip_max", "fall",
                 "wall_s")


def fmt(value: Any) -> str:
    if value is None or value == "":
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return "–" if not math.isfinite(value) else f"{value:.3g}"
    if isinstance(value, str):
        try:
            number = float(value)
        except ValueError:
            return value
        return fmt(number) if any(c in value for c in ".eE") else value
    return str(value)


def _variant_metrics(exp_dir: Path) -> tuple[dict[str, dict], list[str]]:
    """Each variant's metrics.json, checked against the experiment's config (a stale one:
    status "stale"); with notes when the folder cannot be checked (an older schema, a
    variant without metrics: every metrics.json found is shown, unchecked)."""
    try:
        cfg, variant_dirs = load_run_dir(exp_dir)
        return checked_metrics(cfg, variant_dirs, exp_dir), []
    except PidexpError as exc:
        found = {d.name: load_metrics(d) for d in sorted(exp_dir.iterdir())  # never raises:
                 if (d / "metrics.json").is_file()}  # a corrupt one is status "unreadable"
        return found, [f"Results not checked against the experiment's config: {exc}"]


def figure_section(results: Path, exp_dir: Path) -> Section:
    """An experiment folder: figure, claims with outcomes, verdict, key metrics; a variant
    whose results are not from the experiment's config is shown as stale."""
    unfinished = not (exp_dir / "verdict.json").is_file()  # a run killed (or still running)
    verdict = {"label": "incomplete"} if unfinished else read_json_object(exp_dir / "verdict.json")
    bad = [verdict] if isinstance(verdict, Unreadable) else []
    judged = not (unfinished or bad)  # its claims table says what the verdict holds
    verdict = {"label": "unreadable"} if bad else verdict
    name = verdict.get("experiment", exp_dir.name)
    description = _description(exp_dir)
    claims = Table(["variant", "claim (paper)", "metric", "measured", "op", "target", "outcome"],
                   [])
    notes = []
    for item in verdict.get("items", []):
        target = item.get("target")
        target_text = f"{item['other']} {fmt(target)}" if item.get("other") else fmt(target)
        claims.rows.append([item.get("variant", ""), item.get("description", ""),
                            item.get("metric", ""), fmt(item.get("measured")), item.get("op", ""),
                            target_text, item.get("outcome", "").replace("_", " ")])
        if item.get("known_failure"):
            notes.append(f"{item.get('variant')}: {item.get('metric')}: {item['known_failure']}")
    metric_names = list(FIGURE_METRICS)
    for item in verdict.get("items", []):
        if item.get("metric") not in metric_names and "." not in item.get("metric", ""):
            metric_names.append(item["metric"])
    metrics = Table(["variant", "status"] + metric_names, [])
    by_variant, checks = _variant_metrics(exp_dir)
    for variant, m in by_variant.items():
        metrics.rows.append([variant, m.get("status", "")]
                            + [fmt(m.get(k)) for k in metric_names])
    stale = {v: m.get("reason") for v, m in by_variant.items() if m.get("status") == STALE}
    image = exp_dir / f"{name}.png"
    paragraphs = [description] if description else []
    paragraphs += [f"Known failure — {n}" for n in notes]
    paragraphs += checks + [f"Stale — {reason}" for reason in stale.values()]
    paragraphs += [f"Interrupted — {v}: {m.get('reason')}; its metrics are of the part that ran."
                   for v, m in by_variant.items() if m.get("status") == "interrupted"]
    paragraphs += [f"Unreadable — {u.line()}" for u in bad]  # verdict.json
    for v, m in by_variant.items():  # load_metrics' reason: "<path>: <why>"
        if m.get("status") == "unreadable":
            where, _, why = m["reason"].partition(": ")
            bad.append(Unreadable(Path(where), why))
            paragraphs.append(f"Unreadable — {v}: {bad[-1].line()}")
    if unfinished:
        paragraphs.append("Incomplete — no verdict.json: its last run did not finish; rerun it.")
    tables = [("The paper's claims", claims)] if judged or claims.rows else []
    if metrics.rows:
        tables.append(("Key metrics", metrics))
    label = ("unreadable" if bad else "stale" if stale  # stale: its verdict.json is not
             else verdict.get("label"))                  # of this config
    found = verdict.get("regions") or []
    maps = tuple(dict.fromkeys(Path(r["plot"]) for r in found
                               if r.get("plot") and (results / r["plot"]).is_file()))
    lines = tuple(f"{r.get('map')}, {r.get('slice')}: {r.get('line')}" for r in found)
    return Section(name, "figure", image.relative_to(results) if image.is_file() else None,
                   label, paragraphs, tables, maps, lines, unreadable=tuple(bad))


def sweep_section(results: Path, sweep_dir: Path) -> Section:
    """A sweep folder: its plot, a count of what held, a table of its runs (a claim map:
    its region lines and a table of its slices instead, the runs are in its sweep.csv)."""
    if (sweep_dir / REGIONS_JSON).is_file():
        return map_section(results, sweep_dir)
    rows = read_sweep_rows(sweep_dir / "sweep.csv")
    if isinstance(rows, Unreadable):
        return _unreadable_section(results, sweep_dir, rows)
    config = read_study_config(sweep_dir)
    rule = config if isinstance(config, Unreadable) else _hold_rule(config, sweep_dir)
    if isinstance(rule, Unreadable):
        return _unreadable_section(results, sweep_dir, rule)
    fixed = {"point", "variant", "reason", "run_dir"} | set(SWEEP_COLUMNS)
    metric_like = {"completed", "fall_time", "cone_max_pred", "torso_dev_max",
                   "fext_hat_error_rms"}
    keys = [k for k in (rows[0] if rows else {}) if k not in fixed | metric_like]
    variants = sorted({r["variant"] for r in rows})
    header = keys + (["variant"] if len(variants) > 1 else []) + list(SWEEP_COLUMNS)
    table = Table(header, [])
    for r in rows:
        table.rows.append([_grid_cell(r.get(k, "")) for k in keys]
                          + ([r["variant"]] if len(variants) > 1 else [])
                          + [_sweep_cell(c, r.get(c, "")) for c in SWEEP_COLUMNS])
    holding = sum(r.get("holds") == "1" for r in rows)
    complete = sum(r.get("status") == "complete" for r in rows)
    wall = sum(_number(r.get("wall_s")) for r in rows)
    name = sweep_dir.name
    description = config.get("description")
    paragraphs = ([description] if isinstance(description, str) and description else []) + [
        f"{len(rows)} runs over {', '.join(_grid_keys(config, keys)) or 'no grid keys'}: "
        f"{complete} complete, "
        f"it holds ({RULE_TEXT[rule]}) in {holding}; {wall:.0f} s of run time."
    ]
    image = sweep_dir / f"{name}.png"
    return Section(name, "sweep", image.relative_to(results) if image.is_file() else None, None,
                   paragraphs, [("Runs", table)])


def map_section(results: Path, map_dir: Path) -> Section:
    """A claim map's folder: its region plot, one line per slice, where it was computed."""
    data = read_json_object(map_dir / REGIONS_JSON)
    if isinstance(data, Unreadable):
        return _unreadable_section(results, map_dir, data)
    table = Table(["slice", "points", "every claim holds", "did not complete"], [
        [s.get("slice", ""), fmt(s.get("points")), fmt(s.get("holding")), fmt(s.get("missing"))]
        for s in data.get("slices", [])])
    paragraphs = [p for p in (_description(map_dir),) if p] + [
        f"Claim map of {data.get('figure')}: {fmt(data.get('runs'))} runs, computed on "
        f"{data.get('computed_on') or 'an unknown commit'} (runs in sweep.csv)."]
    lines = tuple(f"{s.get('slice')}: {s.get('line')}" for s in data.get("slices", []))
    image = map_dir / (data.get("plot") or f"{map_dir.name}.png")
    return Section(map_dir.name, "sweep", image.relative_to(results) if image.is_file() else None,
                   None, paragraphs, [("Slices", table)], regions=lines)


def _unreadable_section(results: Path, folder: Path, bad: Unreadable) -> Section:
    """A sweep or map whose file cannot be read: what it is, which file and why; neither
    its table nor its plot (drawn from the file before it was damaged, or not)."""
    paragraphs = [p for p in (_description(folder),) if p] + [
        f"Unreadable — {bad.line()}; nothing of it is shown, its plot neither."]
    return Section(folder.name, "sweep", None, "unreadable", paragraphs, [], unreadable=(bad,))


def _number(text: Any) -> float:
    try:
        value = float(text)
    except (TypeError, ValueError):
        return 0.0
    return value if math.isfinite(value) else 0.0


def _description(folder: Path) -> str:
    text = plain_config(folder).get("description")
    return text if isinstance(text, str) else ""


def _grid_keys(config: dict, columns: list[str]) -> list[str]:
    """The columns that are the study's grid keys (its config's `sweep.grid`); all of
    `columns` when the config does not say."""
    grid = config["sweep"].get("grid")
    return [k for k in columns if k in grid] if isinstance(grid, dict) and grid else columns


def _hold_rule(config: dict, folder: Path) -> str | Unreadable:
    """The study's `sweep.holds` (pidexp.analysis.holds); absent: the default, ``standing``
    (a study written before the key existed); another value: its config is unreadable."""
    rule = config["sweep"].get("holds", "standing")
    if rule in RULE_TEXT:
        return rule
    return Unreadable(folder / "config.yaml", f"sweep.holds {rule!r} is not a hold rule "
                                               f"({', '.join(RULE_TEXT)})")


def _grid_cell(text: str) -> str:
    """A grid value (JSON text) for a table: vectors with 3 significant digits."""
    try:
        v = json.loads(text)
    except ValueError:
        return text
    if isinstance(v, list) and all(isinstance(x, (int, float)) for x in v):
        return "[" + ", ".join(f"{x:.3g}" for x in v) + "]"
    return text


def _sweep_cell(column: str, text: str) -> str:
    if column in ("holds", "fall"):
        return {"1": "yes", "0": "no", "True": "yes", "False": "no"}.get(text, text or "–")
    return fmt(text)


def collect(results: Path) -> list[Section]:
    """Sections for every experiment folder, then every sweep folder, by name: the folder's
    own children and its `ablations/` studies (`results_folders`); nothing deeper."""
    figures, sweeps = results_folders(results)
    sections = _distinct_titles([figure_section(results, d) for d in figures], figures, results)
    studies = comparison_studies(results, [d for d in sweeps if not isinstance(
        read_sweep_rows(d / "sweep.csv"), Unreadable)])  # an unreadable one: a sweep section
    if studies:
        sections.append(comparison_section(studies))
    compared = {s.name for s in studies}
    sections += [sweep_section(results, d) for d in sweeps if d.name not in compared]
    return sections


def results_folders(results: Path) -> tuple[list[Path], list[Path]]:
    """The experiment folders (``<name>/verdict.json``, or a run's config with a variant
    folder) and sweep folders (``<name>/sweep.csv``, ``ablations/<name>/sweep.csv``) of a
    results folder, each sorted; a folder with neither, or one that is itself an experiment
    or sweep folder, is refused (the report is written into `results`)."""
    if not results.is_dir():
        raise ExperimentError(f"{results}: " + ("not a folder" if results.exists()
                                                else "no such results folder"))
    own = [n for n in RESULT_FILES if _is_file(results / n)]
    if own:
        raise ExperimentError(f"{results}: holds {own[0]}: an experiment or sweep folder, not a "
                              "results folder: give the folder that holds it; nothing written")
    children = sorted(d for d in results.iterdir() if _is_folder(d))
    ablations = results / "ablations"
    studies = sorted(d for d in ablations.iterdir() if _is_folder(d)) if _is_folder(
        ablations) else []
    sweeps = [d for d in children + studies if _is_file(d / "sweep.csv")]
    figures = [d for d in children if d not in sweeps and (
        _is_file(d / "verdict.json") or _has_variant_folders(d))]
    if not figures and not sweeps:
        raise ExperimentError(
            f"{results}: not a results folder: no experiment folder (<name>/verdict.json) or "
            "sweep (<name>/sweep.csv, ablations/<name>/sweep.csv) in it; nothing written")
    return figures, sweeps


def _distinct_titles(sections: list[Section], folders: list[Path], results: Path
                     ) -> list[Section]:
    """Two folders of one experiment: each section titled with its folder too, so that
    each has its own heading and anchor."""
    titles = [s.title for s in sections]
    return [s._replace(title=f"{s.title} ({d.relative_to(results).as_posix()})")
            if titles.count(s.title) > 1 else s for s, d in zip(sections, folders)]


def comparison_section(studies: list[Study]) -> Section:
    """The comparison studies' plots side by side, a reading of each, their summaries."""
    return Section(
        COMPARISON_TITLE, "comparison", None, None,
        [COMPARISON_INTRO] + [f"{s.name} — {s.reading}" for s in studies],
        [(f"{s.name}: per controller", Table(*s.table)) for s in studies if s.table[0]],
        images=tuple((s.name, s.image) for s in studies if s.image is not None),
    )


def _has_variant_folders(folder: Path) -> bool:
    """An experiment folder whose run has not written its verdict (yet)."""
    return _is_file(folder / "config.yaml") and any(
        _is_file(d / "config.yaml") for d in folder.iterdir() if _is_folder(d))


def _is_file(path: Path) -> bool:
    """A file that can be looked at (an unreadable folder's entry is no result)."""
    try:
        return path.is_file()
    except OSError:
        return False


def _is_folder(path: Path) -> bool:
    try:
        return path.is_dir()
    except OSError:
        return False


def write_report(results: str | Path = "results", embed: bool = False
                 ) -> tuple[Path, Path, list[Unreadable]]:
    """Write ``<results>/REPORT.md`` and ``<results>/report.html``; returns both paths and
    the files that could not be read (each shown as unreadable in its section)."""
    results = Path(results)
    sections = collect(results)
    md, page = results / REPORT_MD, results / REPORT_HTML
    for path, text in ((md, render_markdown(sections)),
                       (page, render_html(sections, results, embed))):
        write_text_atomic(path, text)
    return md, page, [u for s in sections for u in s.unreadable]
