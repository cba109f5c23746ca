"""`pidexp verdicts`: the paper figures against committed verdicts.

``results/verdicts.json`` holds, per figure config, the verdict label and the
outcome of every expectation at the quick horizon (``ci.duration``). Quick runs
may drop pushes that start after the horizon, so these verdicts are their own
reference. A figure whose label or any outcome changes is a regression: a claim
that stopped reproducing, or a known failure that started passing.

``--full`` runs every figure at full length against its committed
``results/<figure>/verdict.json``, and the guard points of every claim map
(`pidexp.analysis.regions.guard_points`: pairs of neighbours on either side of a
boundary of the committed ``sweep.csv``) at full length against their committed
outcomes.
"""

from __future__ import annotations

import contextlib
import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, Optional

from pidexp.analysis import regions
from pidexp.analysis.metrics import clean
from pidexp.config import load_config
from pidexp.errors import ExperimentError
from pidexp.io import read_csv_rows, write_json_atomic
from pidexp.orchestration.batch import run_experiments, run_in_turn
from pidexp.orchestration.experiment import plan_experiments
from pidexp.orchestration.sweep import add_points, map_specs, plan_sweep, run_sweep

REFERENCE = Path("results") / "verdicts.json"
FIGURE_GLOB = "configs/*.yaml"  # every config that claims something about the paper
QUICK_OUT = Path("results") / "quick"
FULL_OUT = Path("results") / "full"
MAP_GLOB = "configs/ablations/*.yaml"


def figure_configs(pattern: str = FIGURE_GLOB) -> list[Path]:
    paths = sorted(Path().glob(pattern)) if not Path(pattern).is_absolute() else sorted(
        Path(pattern).parent.glob(Path(pattern).name)
    )
    if not paths:
        raise ExperimentError(f"{pattern}: no figure configs match")
    return paths


def verdict_entry(path: Path, duration: float, verdict: Any) -> dict[str, Any]:
    """What the reference keeps of one figure's verdict."""
    return {
        "config": path.as_posix(),
        "duration": duration,
        "label": verdict.label,
        "items": [
            {"variant": i.variant, "metric": i.metric, "op": i.op, "outcome": i.outcome}
            for i in verdict.items
        ],
    }


def quick_verdicts(
    paths: Sequence[Path],
    out: Path = QUICK_OUT,
    progress_factory: Optional[Callable] = None,
    log: Callable[[str], None] = lambda line: None,
) -> dict[str, dict[str, Any]]:
    """Run every config with --quick into ``out/<name>`` (figures included); name -> entry."""
    plans = [plan._replace(exp_dir=out / plan.cfg.name)
             for plan in plan_experiments(paths, None, (), None, None, True)]
    entries = {}
    bars = (lambda: contextlib.nullcontext(progress_factory)) if progress_factory else None
    for (verdict, written), path, plan in zip(run_in_turn(plans, bars), paths, plans):  # to its end
        cfg = plan.cfg
        entries[cfg.name] = verdict_entry(path, cfg.duration, verdict)
        log(f"{cfg.name}: verdict at {cfg.duration:g} s: {verdict.label} ({written.figure})")
    return entries


def write_reference(entries: dict[str, dict], path: Path = REFERENCE,
                    merge: bool = False) -> Path:
    """Write the reference; with `merge` (a subset of the configs was run) the entries
    replace only their own figures' in the reference as it is (none yet: just them)."""
    figures = {**(load_reference(path, checked=False) if merge and path.is_file() else {}),
               **entries}
    return write_json_atomic(path, clean({"horizon": "quick (ci.duration)",
                                          "figures": dict(sorted(figures.items()))}))


def compare(
    entries: dict[str, dict], reference: dict[str, dict], every_figure: bool = True,
    horizon: str = "the quick horizon",
) -> tuple[list[str], list[str]]:
    """``(problems, notes)``: one problem line per figure whose verdict label or the outcome
    of an expectation in both differs from the reference (none: all agree), one note per
    figure or expectation that is new or gone (no reference to regress from).

    With `every_figure`, a reference figure that was not run is a note too.
    """
    problems, notes = [], []
    for name, entry in entries.items():
        ref = reference.get(name)
        if ref is None:
            notes.append(f"{name}: new figure, not in the reference")
            continue
        changes, added = [], []
        if entry["label"] != ref["label"]:
            changes.append(f"verdict {ref['label']!r} -> {entry['label']!r}")
        if entry.get("duration") != ref.get("duration"):
            changes.append(f"horizon {ref.get('duration')} -> {entry.get('duration')} s")
        old = {(i["variant"], i["metric"], i["op"]): i["outcome"] for i in ref["items"]}
        new = {(i["variant"], i["metric"], i["op"]): i["outcome"] for i in entry["items"]}
        for key in list(old) + [k for k in new if k not in old]:
            if old.get(key) != new.get(key):
                line = f"{key[0]}: {key[1]} {key[2]}: {old.get(key, 'absent')} -> " + str(
                    new.get(key, "absent"))
                (changes if key in old and key in new else added).append(line)
        if changes:
            problems.append(f"{name}: verdict changed at {horizon}: " + "; ".join(changes))
        if added:
            notes.append(f"{name}: expectations added or removed: " + "; ".join(added))
    for name in reference if every_figure else ():
        if name not in entries:
            notes.append(f"{name}: in the reference but not run (its config is gone?)")
    return problems, notes


def load_reference(path: Path = REFERENCE, checked: bool = True) -> dict[str, dict]:
    """The reference's figures; ExperimentError (one line) when it is missing, unreadable
    or not a reference (``{"figures": {name: {...}}}``), or (`checked`: to compare with)
    an entry is not a figure's verdict."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ExperimentError(
            f"{path}: missing; create it with `pidexp verdicts --write`"
        ) from None
    except (OSError, ValueError) as exc:
        raise ExperimentError(f"{path}: unreadable: {' '.join(str(exc).split())}") from None
    figures = data.get("figures") if isinstance(data, dict) else None
    if not isinstance(figures, dict):
        raise ExperimentError(f"{path}: not a verdicts reference (a JSON object whose "
                              "'figures' maps each figure to its verdict)")
    for name, entry in figures.items() if checked else ():
        items = entry.get("items") if isinstance(entry, dict) else None
        if not (isinstance(items, list) and isinstance(entry.get("label"), str) and all(
                isinstance(i, dict) and ITEM_KEYS <= i.keys() for i in items)):
            raise ExperimentError(f"{path}: figures.{name}: not a figure's verdict (a label "
                                  f"and items of {', '.join(sorted(ITEM_KEYS))})")
    return figures


ITEM_KEYS = {"variant", "metric", "op", "outcome"}  # of an expectation in the reference


def check(
    entries: dict[str, dict], path: Path = REFERENCE, every_figure: bool = True
) -> tuple[list[str], list[str]]:
    return compare(entries, load_reference(path), every_figure)



# ----------------------------------------------------------------------------- full length


def full_verdicts(
    paths: Sequence[Path], out: Path = FULL_OUT, workers: int = 1,
    log: Callable[[str], None] = lambda line: None,
) -> dict[str, dict[str, Any]]:
    """Run every config at full length into ``out/<name>``; name -> entry."""
    plans = [plan._replace(exp_dir=out / plan.cfg.name) for plan in plan_experiments(paths)]
    results = run_experiments(plans, workers, log) if workers > 1 else run_in_turn(plans)
    entries = {}
    for (verdict, written), path, plan in zip(results, paths, plans):
        cfg = plan.cfg
        entries[cfg.name] = verdict_entry(path, None, verdict)
        log(f"{cfg.name}: verdict at full length: {verdict.label} ({written.figure})")
    return entries


def committed_verdicts(names: Sequence[str], results: Path = Path("results")) -> dict[str, dict]:
    """The committed full-run verdicts ``results/<name>/verdict.json`` as reference entries."""
    reference = {}
    for name in names:
        path = results / name / "verdict.json"
        if not path.is_file():
            continue
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise ExperimentError(f"{path}: unreadable: {exc}") from None
        reference[name] = {"label": data["label"], "duration": None, "items": [
            {k: i[k] for k in ("variant", "metric", "op", "outcome")} for i in data["items"]]}
    return reference


def map_configs(pattern: str = MAP_GLOB) -> list[Path]:
    """The study configs that are claim maps (a ``sweep.slices`` block)."""
    return [p for p in sorted(Path().glob(pattern)) if load_config(p).sweep.slices]


def check_guards(
    paths: Sequence[Path], out: Path = FULL_OUT, workers: int = 1,
    log: Callable[[str], None] = lambda line: None,
) -> tuple[list[str], list[str]]:
    """``(problems, notes)``: run each map's guard points at full length into ``out/<map>``;
    a problem per point whose outcome (every claim holds, or which fail) differs from the
    map's committed sweep.csv."""
    problems, notes = [], []
    for path in paths:
        plan = plan_sweep(path)
        committed = plan.out_dir / "sweep.csv"
        name, sweep = plan.cfg.name, plan.cfg.sweep
        if not committed.is_file():
            notes.append(f"{name}: no committed {committed}: no guard points")
            continue
        guards = regions.guard_points(sweep, read_csv_rows(committed))
        if not guards:
            notes.append(f"{name}: no boundary in {committed}: no guard points")
            continue
        empty = plan._replace(out_dir=out / name, points={}, point_configs={}, runs=[])
        guard_plan = add_points(empty, map_specs(plan.cfg, [g.point for g in guards]))
        rows = run_sweep(guard_plan, workers).rows
        fresh = {(s.point.slice, s.point.coords): s
                 for slice_name in sweep.slices for s in regions.samples(sweep, rows, slice_name)}
        for g in guards:
            now = fresh[(g.point.slice, g.point.coords)]
            where = ", ".join(f"{k}={v}" for k, v in g.point.coords)
            was, is_ = _outcome(g), _outcome(now)
            log(f"{name}: guard {g.point.slice} ({where}): {is_}")
            if was != is_:
                problems.append(f"{name}: {g.point.slice} ({where}): {was} -> {is_}")
    return problems, notes


def _outcome(s: regions.Sample) -> str:
    if s.state == regions.FAILS:
        return "claims " + " ".join(str(i) for i in s.failed) + " fail"
    return "every claim holds" if s.state == regions.HOLDS else "missing"


def check_full(
    paths: Sequence[Path], maps: str = MAP_GLOB, out: Path = FULL_OUT, workers: int = 1,
    log: Callable[[str], None] = lambda line: None,
) -> tuple[list[str], list[str], int]:
    """``(problems, notes, figures)`` of `pidexp verdicts --check --full`: every figure at
    full length against its committed verdict.json, then every map's guard points."""
    entries = full_verdicts(paths, out, workers, log)
    problems, notes = compare(entries, committed_verdicts(list(entries)), False, "full length")
    guard_problems, guard_notes = check_guards(map_configs(maps), out, workers, log)
    return problems + guard_problems, notes + guard_notes, len(entries)
