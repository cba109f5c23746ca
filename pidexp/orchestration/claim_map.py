"""`pidexp sweep MAP`: run a claim map (a study with ``sweep.slices``), find its regions,
and give them to the figure whose claims it locates.

A map runs as a sweep (`pidexp.orchestration.sweep`): the first pass is every grid
point of every slice; with ``sweep.refine`` a second pass adds the boundary midpoints
(`pidexp.analysis.regions.refinement`), resumed like any sweep. Then::

    <out>/regions.json     one line per slice (`regions.slice_region`), the commits its
                           runs were computed on (from their identities: a resume that
                           reuses runs keeps theirs), the commit that found the regions
                           and this invocation's wall time
    <results>/<figure>/verdict.json   gains ``regions`` (when it exists: the figure's
                           folder beside ``ablations/``, results/ by default)

and a figure run finds its maps' regions the same way
(`pidexp.analysis.region_files.regions_for`).
"""

from __future__ import annotations

import contextlib
import json
import subprocess
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import ContextManager, NamedTuple, Optional

from pidexp.analysis import regions
from pidexp.analysis.metrics import clean
from pidexp.analysis.region_files import REGIONS_JSON, attach_regions, regions_for
from pidexp.io import write_json_atomic
from pidexp.orchestration.identity import IDENTITY_KEY
from pidexp.orchestration.sweep import (
    Progress,
    SweepPlan,
    SweepResult,
    add_points,
    map_specs,
    run_sweep,
)

ProgressFor = Callable[[str], ContextManager[Progress]]
"""``progress_for(label)``: a context yielding the progress callback of one pass."""


class MapResult(NamedTuple):
    sweep: SweepResult  # of the last pass (its rows are every run's)
    plan: SweepPlan  # with the refinement points
    regions: list[regions.SliceRegion]
    path: Path  # regions.json
    figure_verdict: Optional[Path]  # the figure's verdict.json that got the regions
    ran: int  # runs simulated by this call (both passes)


def run_map(
    plan: SweepPlan,
    workers: int = 1,
    backend: str = "local",
    scheduler: Optional[str] = None,
    retry_failed: bool = False,
    progress_for: Optional[ProgressFor] = None,
) -> MapResult:
    """Both passes of a map, then its regions (regions.json, the figure's verdict.json)."""
    start = time.perf_counter()
    commit = source_commit()  # of the code the runs use (before anything may change it)
    sweep = plan.cfg.sweep
    passes = [("first pass", plan)]
    ran = 0
    result = None
    for i in range(2):
        label, current = passes[-1]
        with _progress(progress_for, f"{plan.cfg.name} {label}") as progress:
            result = run_sweep(current, workers, backend, scheduler, retry_failed, progress)
        ran += result.ran
        if i == 1 or not sweep.refine:
            break
        extra = regions.refinement(sweep, result.rows)
        passes.append(("refinement", add_points(current, map_specs(plan.cfg, extra))))
    plan = passes[-1][1]
    found = [regions.slice_region(sweep, result.rows, name) for name in sweep.slices]
    runs_on = runs_commits(plan.runs)
    known = [c for c in runs_on if c != UNKNOWN]
    if UNKNOWN in runs_on:  # runs older than run identities: what the map's file said
        known.append(_previous_computed_on(plan.out_dir / REGIONS_JSON) or commit or UNKNOWN)
    payload = {
        "map": plan.cfg.name,
        "figure": sweep.figure,
        "computed_on": ", ".join(known) or commit,
        "runs_computed_on": runs_on,
        "regions_by": commit,
        "runs": len(plan.runs),
        "ran_now": ran,
        "wall_s": time.perf_counter() - start,
        "plot": result.plot.name if result.plot is not None else None,
        "slices": [r._asdict() for r in found],
    }
    path = write_json_atomic(plan.out_dir / REGIONS_JSON, clean(payload))
    return MapResult(result, plan, found, path, attach_to_figure(plan), ran)


def attach_to_figure(plan: SweepPlan) -> Optional[Path]:
    """Write the regions of every map of the plan's figure into the figure's verdict.json
    (``results/<figure>/`` beside ``results/ablations/<map>/``); its path, or None without
    a figure or its verdict."""
    figure = plan.cfg.sweep.figure
    results = plan.out_dir.parent.parent
    if not figure or not (results / figure / "verdict.json").is_file():
        return None
    return attach_regions(results / figure / "verdict.json", regions_for(results, figure))


def sweep_lines(name: str, result: SweepResult, mapped: Optional[MapResult]) -> list[str]:
    """What `pidexp sweep` prints when done: the runs, then a map's regions."""
    failed = sum(row["status"] != "complete" for row in result.rows)
    ran = mapped.ran if mapped else result.ran
    rows = len(result.rows)
    lines = [f"{name}: {rows} run{'s' * (rows != 1)} ({ran} run now, {len(result.rows) - ran} "
             f"already done, {failed} not complete), {result.csv}"
             + (f", plot {result.plot}" if result.plot else "")]
    if mapped is not None:
        lines += [f"  {region.slice}: {region.line}" for region in mapped.regions]
        lines.append(f"  regions {mapped.path}"
                     + (f", verdict {mapped.figure_verdict}" if mapped.figure_verdict else ""))
    return lines


@contextlib.contextmanager
def _progress(progress_for: Optional[ProgressFor], label: str) -> Iterator[Optional[Progress]]:
    if progress_for is None:
        yield None
    else:
        with progress_for(label) as progress:
            yield progress


UNKNOWN = "unknown"  # a run without an identity in its metrics.json


def _previous_computed_on(path: Path) -> Optional[str]:
    try:
        return json.loads(path.read_text(encoding="utf-8")).get("computed_on")
    except (OSError, ValueError, AttributeError):
        return None


def runs_commits(runs: list) -> dict[str, int]:
    """How many of the map's runs each commit computed (from each run's own identity in
    its metrics.json: a resumed map keeps the commits of the runs it reused)."""
    counts: dict[str, int] = {}
    for run in runs:
        try:
            identity = json.loads((Path(run.run_dir) / "metrics.json").read_text(
                encoding="utf-8")).get(IDENTITY_KEY) or {}
        except (OSError, ValueError):
            continue
        commit = str(identity.get("git_commit") or UNKNOWN)[:10]
        commit += "+dirty" if identity.get("git_dirty") else ""
        counts[commit] = counts.get(commit, 0) + 1
    return counts


def source_commit() -> Optional[str]:
    """The commit of the pidexp checkout that computed the map (``+dirty`` with local
    changes), or None outside a git checkout."""
    root = str(Path(__file__).resolve().parents[2])
    try:
        head = subprocess.run(["git", "-C", root, "rev-parse", "--short=10", "HEAD"],
                              capture_output=True, text=True, timeout=10, check=True).stdout
        dirty = subprocess.run(["git", "-C", root, "status", "--porcelain", "--", "pidexp",
                                "experiments"], capture_output=True, text=True, timeout=10,
                               check=True).stdout
    except (OSError, subprocess.SubprocessError):
        return None
    return head.strip() + ("+dirty" if dirty.strip() else "")
