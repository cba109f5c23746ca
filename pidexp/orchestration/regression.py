"""`pidexp verdicts`: the paper figures at their short CI horizon, against committed verdicts.

``results/verdicts.json`` holds, per figure config, the verdict label and the
outcome of every expectation at the quick horizon (``ci.duration``). Quick runs
may drop pushes that start after the horizon, so these verdicts are their own
reference, not the full runs' (those are checked by the slow tests). A figure
whose label or any outcome changes is a regression: a claim that stopped
reproducing, or a known failure that started passing.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, Optional

from pidexp.analysis.metrics import clean
from pidexp.errors import ExperimentError
from pidexp.io import write_json_atomic
from pidexp.orchestration.experiment import plan_experiments, run_experiment

REFERENCE = Path("results") / "verdicts.json"
FIGURE_GLOB = "configs/fig*.yaml"
QUICK_OUT = Path("results") / "quick"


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
    plans = plan_experiments(paths, None, (), None, None, True)
    entries = {}
    for path, plan in zip(paths, plans):
        cfg = plan.cfg
        verdict, paths_written = run_experiment(cfg, out / cfg.name, progress_factory)
        entries[cfg.name] = verdict_entry(path, cfg.duration, verdict)
        log(f"{cfg.name}: verdict at {cfg.duration:g} s: {verdict.label} ({paths_written.figure})")
    return entries


def write_reference(entries: dict[str, dict], path: Path = REFERENCE) -> Path:
    return write_json_atomic(path, clean({"horizon": "quick (ci.duration)", "figures": entries}))


def compare(
    entries: dict[str, dict], reference: dict[str, dict], every_figure: bool = True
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
            problems.append(f"{name}: verdict changed at the quick horizon: " + "; ".join(changes))
        if added:
            notes.append(f"{name}: expectations added or removed: " + "; ".join(added))
    for name in reference if every_figure else ():
        if name not in entries:
            notes.append(f"{name}: in the reference but not run (its config is gone?)")
    return problems, notes


def load_reference(path: Path = REFERENCE) -> dict[str, dict]:
    try:
        return json.loads(path.read_text(encoding="utf-8"))["figures"]
    except FileNotFoundError:
        raise ExperimentError(
            f"{path}: missing; create it with `pidexp verdicts --write`"
        ) from None
    except (OSError, ValueError, KeyError) as exc:
        raise ExperimentError(f"{path}: unreadable: {exc}") from None


def check(
    entries: dict[str, dict], path: Path = REFERENCE, every_figure: bool = True
) -> tuple[list[str], list[str]]:
    return compare(entries, load_reference(path), every_figure)

