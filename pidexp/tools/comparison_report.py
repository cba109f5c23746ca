"""The report's comparison with the baseline controllers: every sweep folder whose grid
has ``controller.kind`` (configs/ablations/compare_*.yaml), its plot, a one-paragraph
reading with the numbers (`pidexp.analysis.comparison.reading`) and a summary table
per controller. `pidexp.tools.report` lays them out side by side in one section.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, NamedTuple, Optional

from pidexp.analysis import comparison as C
from pidexp.analysis.holds import RULE_TEXT, RULES
from pidexp.io import read_csv_rows
from pidexp.tools.result_files import plain_config

TITLE = "Comparison with baseline controllers"
INTRO = (
    "The paper's hierarchical controller against two baselines in the same harness "
    "(docs/BASELINES.md): wbqp, a weighted whole-body QP over joint accelerations, contact "
    "forces and torques (TSID / placo's formulation), and joint_pd, joint-space PD with "
    "gravity compensation on inverse-kinematics targets. All three get the same references, "
    "the same closed-loop stiffness and damping (the one gain rule), the same friction "
    "pyramid where they have one, and the same physics and metrics. Whether a run holds "
    "is its study's rule (`sweep.holds`), named with each study."
)


class Study(NamedTuple):
    name: str
    image: Optional[Path]  # relative to the results folder
    reading: str
    table: tuple[list[str], list[list[str]]]  # header, rows


def comparison_spec(sweep_dir: Path) -> Optional[dict[str, Any]]:
    """The ``sweep`` block of a comparison study's config.yaml, or None for another sweep
    (and for a config that cannot be read whole or names no hold rule: its sweep section
    says it is unreadable)."""
    sweep = plain_config(sweep_dir).get("sweep")
    if not isinstance(sweep, dict) or not C.is_comparison(sweep.get("grid") or {}):
        return None
    return sweep if sweep.get("holds", "standing") in RULES else None


def _fmt(value: float, digits: int = 0) -> str:
    return "–" if not math.isfinite(value) else f"{value:.{digits}f}"


def summary_table(kind: str, rows: list[dict], x: str, y: Optional[str],
                  metrics: tuple[str, ...]) -> tuple[list[str], list[list[str]]]:
    """Per controller: what the study's plot shows, as numbers."""
    groups = C.by_controller(rows)
    if kind == "held_polar":
        held = {label: C.held_by_direction(g, x) for label, g in groups.items()}
        dirs = [h.direction_deg for h in next(iter(held.values()), [])]
        header = ["controller"] + [f"{d:g}° [N]" for d in dirs] + ["mean [N]", "cone at held"]
        body = [[label] + [_fmt(h.held_up_to) for h in hs]
                + [_fmt(sum(h.held_up_to for h in hs) / max(len(hs), 1)),
                   _fmt(max((h.cone_at_held for h in hs if math.isfinite(h.cone_at_held)),
                            default=math.nan), 2)]
                for label, hs in held.items()]
        return header, body
    if kind == "region" and y:
        ys = sorted({C.number(r, y) for r in rows})
        header = ["controller"] + [f"largest {x} held, {y} {v:g}" for v in ys] + ["held"]
        body = []
        for label, g in groups.items():
            cells = []
            for v in ys:
                xs = [C.number(r, x) for r in g if C.number(r, y) == v and C.holds(r)]
                cells.append(_fmt(max(xs)) if xs else "none")
            body.append([label] + cells + [f"{sum(C.holds(r) for r in g)} of {len(g)}"])
        return header, body
    vector = any(isinstance(C.cell(r, x), list) for r in rows)
    header = (["controller", f"{x} (magnitude)" if vector else x]
              + [C.shown(m)[0] for m in metrics] + ["holds"])
    digits = {m: 0 if all(float(v).is_integer() for v in _finite(rows, m)) else 3
              for m in metrics}  # a count (strikes, phases) reads as one
    body = []
    for label, g in groups.items():
        for r in sorted(g, key=lambda r: C._magnitude(C.cell(r, x))):
            body.append([label, f"{C._magnitude(C.cell(r, x)):.3g}"]
                        + [_fmt(C.shown(m)[1] * C.number(r, m), digits[m]) for m in metrics]
                        + ["yes" if C.holds(r) else "no"])
    return header, body


def _finite(rows: list[dict], metric: str) -> list[float]:
    """The finite values of `metric` (as shown) over `rows`."""
    scale = C.shown(metric)[1]
    return [v for v in (scale * C.number(r, metric) for r in rows) if math.isfinite(v)]


def comparison_studies(results: Path, sweep_dirs: list[Path]) -> list[Study]:
    """A `Study` for each comparison sweep among `sweep_dirs`."""
    out = []
    for d in sweep_dirs:
        spec = comparison_spec(d)
        if spec is None:
            continue
        plot = spec.get("plot") or {}
        kind, x, y = plot.get("kind", "lines"), plot.get("x"), plot.get("y")
        metrics = tuple(plot.get("metrics") or ("cone_max_measured",))
        every = read_csv_rows(d / "sweep.csv")
        rows, note = C.ran(every), C.incomplete(every)
        rule = spec.get("holds", "standing")
        text = C.reading(kind, rows, x, y, metrics, rule)
        text = f"A run holds here when it completes: {RULE_TEXT[rule]}. " + text
        if note and rows:
            text = (f"The study is {note}; the numbers are of the runs done (a push "
                    "direction whose larger magnitudes did not run holds at least what is "
                    "shown). " + text)
        image = d / f"{d.name}.png"
        out.append(Study(d.name, image.relative_to(results) if image.is_file() else None,
                         text,
                         summary_table(kind, rows, x, y, metrics) if rows and x else ([], [])))
    return out
