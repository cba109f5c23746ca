"""`pidexp sweep MAP --recompute`: a claim map's outcomes judged again from its sweep.csv.

A change of the verdict rule (`pidexp.analysis.verdict`) or of a claim's comparison
needs no rerun when sweep.csv holds every metric the claims read (a map's rows keep the
key metrics and each claim's metric, full precision): every point is judged again by the
map config's claims as they are now, from its rows, and sweep.csv (each row's
``verdict`` and claim columns), the points' verdict.json (where their folders exist),
``regions.json``, the region plot and the figure's verdict.json ``regions`` are written
again. The runs, their metrics and ``computed_on`` (the commits that simulated them) are
kept; ``regions_by`` is the commit that judged them now, ``recomputed`` says so.

The refinement pass's midpoints were chosen on the boundaries of the rule the map ran
on: midpoints the new boundaries would add and the map has not run are listed
(``refine_not_run``); `pidexp sweep MAP` runs them.
"""

from __future__ import annotations

import json
from pathlib import Path
from collections.abc import Callable
from typing import Any, NamedTuple, Optional

from pidexp.analysis import regions
from pidexp.analysis import verdict as verdicts
from pidexp.analysis.holds import run_holds
from pidexp.analysis.metrics import clean
from pidexp.analysis.region_files import REGIONS_JSON
from pidexp.analysis.threshold import ROUND_OFF_REL
from pidexp.errors import ConfigError, ExperimentError
from pidexp.figures.sweep import plot_sweep
from pidexp.io import read_csv_rows, write_csv_atomic, write_json_atomic
from pidexp.orchestration.claim_map import attach_to_figure, source_commit
from pidexp.orchestration.sweep import SWEEP_CSV, SweepPlan, add_points, map_specs


class Recomputed(NamedTuple):
    rows: list[dict[str, Any]]
    csv: Path
    plot: Path
    regions: list[regions.SliceRegion]
    path: Path  # regions.json
    figure_verdict: Optional[Path]
    changed: list[str]  # points whose failing claims changed: "<point>: 1 2 -> 2"
    refine_not_run: list[regions.MapPoint]


def recompute_map(plan: SweepPlan) -> Recomputed:
    """Judge every point of the map's committed sweep.csv again (module docstring).

    Raises ExperimentError (one line): no sweep.csv, or a claim's metric is not in it.
    """
    cfg, out = plan.cfg, plan.out_dir
    csv_path = out / SWEEP_CSV
    if not csv_path.is_file():
        raise ExperimentError(f"{csv_path}: missing: run the map first (pidexp sweep {plan.source})")
    rows = _checked_rows(csv_path)
    columns = set(rows[0]) if rows else set()
    absent = sorted({e.metric for e in cfg.expect} - columns)
    if absent:
        raise ExperimentError(f"{csv_path}: no column {', '.join(absent)} (a claim's metric): "
                              f"rerun the map (pidexp sweep {plan.source})")
    found = [s.point for name in cfg.sweep.slices
             for s in regions.samples(cfg.sweep, rows, name)]
    plan = add_points(plan, map_specs(cfg, found))  # the refinement points it ran
    by_run = {(row["point"], row["variant"]): row for row in rows}
    changed = []
    for name, point_cfg in plan.point_configs.items():
        runs = [r for r in plan.runs if r.point == name]
        own = [by_run.get((r.point, plan.runs[r.same_as].variant if r.same_as is not None
                           else r.variant)) for r in runs]
        if not runs or any(row is None for row in own):
            continue  # a first-pass point the map did not run (an interrupted map)
        by_variant = {r.variant: _metrics(row) for r, row in zip(runs, own)}
        result = verdicts.evaluate(point_cfg, by_variant)
        claims = result.claim_columns()
        was = own[0].get("claims_failed") or ""
        if was != claims["claims_failed"]:
            changed.append(f"{name}: claims failing {was or 'none'} -> "
                           f"{claims['claims_failed'] or 'none'}")
        for r, row in zip(runs, own):
            if r.same_as is None:
                row.update(verdict=result.label, **{k: str(v) for k, v in claims.items()},
                           holds=run_holds(cfg.sweep.holds, _metrics(row), claims))
        if (out / name).is_dir():
            verdicts.write_verdict(out / name / "verdict.json", result)
    write_csv_atomic(csv_path, rows)
    plot = plot_sweep(out / f"{cfg.name}.png", plan, rows)
    found_regions = [regions.slice_region(cfg.sweep, rows, n) for n in cfg.sweep.slices]
    have = {(p.slice, p.coords) for p in found}
    missing = [p for p in regions.refinement(cfg.sweep, rows) if (p.slice, p.coords) not in have]
    path = _write_regions(out / REGIONS_JSON, plan, plot, found_regions, missing, rows)
    return Recomputed(rows, csv_path, plot, found_regions, path, attach_to_figure(plan),
                      changed, missing)


def recompute_lines(planned: Callable[[], SweepPlan], changed_plan: Any) -> list[str]:
    """`pidexp sweep MAP --recompute`: recompute (`recompute_map`) and what to print.
    `changed_plan`: a --grid / --set / --variant / --duration / --quick / --retry-failed was
    given (refused before planning: the map is judged as it ran); `planned()`: the map's
    plan. Raises ConfigError / ExperimentError (one line)."""
    if changed_plan:
        raise ConfigError("--recompute judges the map's sweep.csv as it ran: give no "
                          "--grid, --set, --variant, --duration, --quick or --retry-failed")
    plan = planned()
    if not plan.cfg.sweep.slices:
        raise ConfigError(f"--recompute: {plan.source} is not a claim map (no sweep.slices)")
    done = recompute_map(plan)
    lines = [f"{plan.cfg.name}: {len(done.rows)} runs judged again from {done.csv} (none "
             f"run), {len(done.changed)} points changed their failing claims; plot {done.plot}"]
    lines += [f"  changed {line}" for line in done.changed]
    lines += [f"  {region.slice}: {region.line}" for region in done.regions]
    if done.refine_not_run:
        lines.append(f"  note: {len(done.refine_not_run)} refinement midpoints of the new "
                     f"boundaries not run (pidexp sweep {plan.source} runs them)")
    lines.append(f"  regions {done.path}"
                 + (f", verdict {done.figure_verdict}" if done.figure_verdict else ""))
    return lines


def _metrics(row: dict[str, str]) -> dict[str, Any]:
    """A run's metrics as its sweep.csv row keeps them (``status``, the key metrics and
    the claims' metrics; dotted columns nested again, cells parsed as JSON)."""
    metrics: dict[str, Any] = {"status": row.get("status")}
    for key, text in row.items():
        if key in ("point", "variant", "status") or text in (None, ""):
            continue
        try:
            value = json.loads(text)
        except ValueError:
            value = text
        node = metrics
        *parents, leaf = key.split(".")
        for part in parents:
            if not isinstance(node.get(part), dict):
                node[part] = {}
            node = node[part]
        node[leaf] = value
    return metrics


def _checked_rows(csv_path: Path) -> list[dict[str, str]]:
    """sweep.csv's rows; ExperimentError (one line) for a file that ends inside a row or a
    row with another number of cells than the header (a truncated or edited file)."""
    if not csv_path.read_bytes().endswith(b"\n"):
        raise ExperimentError(f"{csv_path}: ends inside a row (truncated?): rerun the map or "
                              "restore the file")
    rows = read_csv_rows(csv_path)
    for line, row in enumerate(rows, 2):
        if None in row or None in row.values() or not row.get("point"):
            raise ExperimentError(f"{csv_path}: row {line} is malformed (not one cell per "
                                  "column, or no point): rerun the map or restore the file")
    return rows


def _write_regions(path: Path, plan: SweepPlan, plot: Path, found: list, missing: list,
                   rows: list[dict[str, Any]]) -> Path:
    """regions.json with the new regions; the runs' provenance kept from the previous file."""
    try:
        previous = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        previous = {}
    sweep = plan.cfg.sweep
    have = {(row["point"], row["variant"]) for row in rows}
    payload = {
        "map": plan.cfg.name,
        "figure": sweep.figure,
        "computed_on": previous.get("computed_on", "unknown"),
        "runs_computed_on": previous.get("runs_computed_on", {}),
        "regions_by": source_commit(),
        "recomputed": "outcomes judged again from sweep.csv (pidexp sweep --recompute), "
                      "no run simulated",
        "rule": f"a value within {ROUND_OFF_REL:g} (relative) of its threshold is at "
                "the threshold",
        "runs": len(rows),  # the runs sweep.csv holds, and the map's runs it has no row of
        "missing": sum((r.point, r.variant) not in have for r in plan.runs if r.same_as is None),
        "ran_now": 0,
        "wall_s": previous.get("wall_s"),
        "plot": plot.name,
        "slices": [r._asdict() for r in found],
        "refine_not_run": [dict(p.coords, slice=p.slice) for p in missing],
    }
    return write_json_atomic(path, clean(payload))
