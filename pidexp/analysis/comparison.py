"""The controller comparisons read from a study's sweep.csv rows (docs/BASELINES.md).

A comparison study has ``controller.kind`` among its grid keys; its rows are grouped by
controller (`controller_label`: the kind, and F-hat where a study's variants switch
``use_fext_hat``). The figures (`pidexp.figures.comparison`) and the report's reading
of each study (`reading`) use the same numbers from here.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable
from typing import Any, NamedTuple

KIND_KEY = "controller.kind"
ORDER = ("hierarchical", "wbqp", "joint_pd")
NAMES = {"hierarchical": "paper (hierarchical)", "wbqp": "wbqp", "joint_pd": "joint_pd"}
FX_VARIANTS = {"with_fx": " + F̂", "without_fx": " (no F̂)"}  # variants that switch use_fext_hat
UNITS = {"slip_max": ("mm", 1e3), "torso_dev_max_push": ("mm", 1e3),
         "swing_dev_max_push": ("mm", 1e3), "walk_distance": ("m", 1.0),
         "torso_dev_max": ("mm", 1e3), "swing_dev_max": ("mm", 1e3)}  # metric -> shown as


def shown(metric: str) -> tuple[str, float]:
    """(``metric [unit]``, the factor from the metric's SI value) of how a metric is shown."""
    unit, scale = UNITS.get(metric, ("", 1.0))
    return (f"{metric} [{unit}]" if unit else metric), scale


def cell(row: dict[str, Any], key: str) -> Any:
    """A row's value: grid values are JSON text in sweep.csv, metrics plain numbers."""
    text = row.get(key)
    if isinstance(text, str):
        try:
            return json.loads(text)
        except ValueError:
            return text
    return text


def number(row: dict[str, Any], key: str) -> float:
    v = cell(row, key)
    if isinstance(v, bool):
        return float(v)
    try:
        return float(v) if v not in (None, "") else math.nan
    except (TypeError, ValueError):
        return math.nan


RAN = ("complete", "failed")  # a row's run ended with a result; others (pending, ...) did not run


def ran(rows: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """The rows whose run ended (complete or failed): what a study's numbers are read from."""
    return [r for r in rows if r.get("status") in RAN]


def incomplete(rows: list[dict[str, Any]]) -> str:
    """``""``, or ``"incomplete: 116 of 320 runs"`` when some rows' runs have not ended."""
    done = len(ran(rows))
    return "" if done == len(rows) else f"incomplete: {done} of {len(rows)} runs"


def holds(row: dict[str, Any]) -> bool:
    """sweep.csv's `holds`: by the study's rule (`sweep.holds`, pidexp.analysis.holds)."""
    v = row.get("holds")
    return v in (True, "1", "True", 1)


def why_not(row: dict[str, Any], rule: str = "standing") -> str:
    """What kept a run from holding by the study's `rule`: it failed, fell, a stance foot
    slid (how far: ``standing``) or which of its claims fail (``claims``)."""
    if row.get("status") != "complete":
        return "the run failed"
    if number(row, "fall") > 0:
        return "falls"
    if rule == "claims":
        failed = (row.get("claims_failed") or "").split()
        unjudged = (row.get("claims_missing") or "").split()
        return "; ".join(part for part in (
            f"claim{'s' * (len(failed) > 1)} {', '.join(failed)} fail{'s' * (len(failed) == 1)}"
            if failed else "",
            f"claim{'s' * (len(unjudged) > 1)} {', '.join(unjudged)} not judged"
            if unjudged else "") if part) or "no claim judged"
    return f"a stance foot slides {_f(1e3 * number(row, 'slip_max'), 1)} mm"


def kind_of(row: dict[str, Any]) -> str:
    return cell(row, KIND_KEY) or "hierarchical"


def controller_label(row: dict[str, Any]) -> str:
    """``paper (hierarchical) + F̂``, ``wbqp (no F̂)``, ``joint_pd`` ... of a row."""
    kind = kind_of(row)
    suffix = FX_VARIANTS.get(row.get("variant", ""), "") if kind != "joint_pd" else ""
    return NAMES.get(kind, kind) + suffix


def by_controller(rows: Iterable[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    """Rows per controller label, the paper's first, then wbqp, joint_pd."""
    out: dict[str, list] = {}
    for r in sorted(rows, key=lambda r: (ORDER.index(kind_of(r)) if kind_of(r) in ORDER else 9,
                                         r.get("variant", ""))):
        out.setdefault(controller_label(r), []).append(r)
    return out


def is_comparison(grid_keys: Iterable[str]) -> bool:
    return KIND_KEY in set(grid_keys)


class Held(NamedTuple):
    """One controller, one push direction."""

    direction_deg: float
    held_up_to: float  # [N] the largest magnitude with every magnitude up to it held (0: none)
    cone_at_held: float  # measured cone usage of the run at held_up_to (NaN: none held)
    first_failure: str  # what ended it at the next magnitude: falls | slides | failed | ""


def polar(row: dict[str, Any], key: str) -> tuple[float, float]:
    """(direction [deg] in [0, 360), magnitude) of a row's force-vector grid value."""
    vec = cell(row, key)
    angle = math.degrees(math.atan2(vec[1], vec[0])) % 360.0
    return round(angle, 6) % 360.0, math.hypot(vec[0], vec[1])


def held_by_direction(rows: list[dict[str, Any]], key: str) -> list[Held]:
    """Per direction: the largest push held with all smaller ones held too, its cone usage."""
    runs: dict[float, list[tuple[float, dict]]] = {}
    for r in rows:
        angle, magnitude = polar(r, key)
        runs.setdefault(angle, []).append((magnitude, r))
    out = []
    for angle in sorted(runs):
        up_to, cone, failure = 0.0, math.nan, ""
        for magnitude, r in sorted(runs[angle], key=lambda x: x[0]):
            if not holds(r):
                failure = ("failed" if r.get("status") != "complete"
                           else "falls" if number(r, "fall") > 0 else "slides")
                break
            up_to, cone = magnitude, number(r, "cone_max_measured")
        out.append(Held(angle, up_to, cone, failure))
    return out


def _mean(values: list[float]) -> float:
    finite = [v for v in values if math.isfinite(v)]
    return sum(finite) / len(finite) if finite else math.nan


def _f(value: float, digits: int = 0, unit: str = "") -> str:
    if not math.isfinite(value):
        return "–"
    return f"{value:.{digits}f}{unit}"


def paper_label(groups: dict[str, list]) -> str | None:
    """The paper's controller among the groups: with F-hat where its variants switch it."""
    labels = [label for label, g in groups.items() if kind_of(g[0]) == "hierarchical"]
    with_fx = [label for label in labels if FX_VARIANTS["with_fx"] in label]
    return (with_fx or labels or [None])[0]


def read_push(rows: list[dict[str, Any]], key: str) -> str:
    """The push-recovery study in one paragraph, with its numbers."""
    groups = by_controller(rows)
    held_of = {label: held_by_direction(g, key) for label, g in groups.items()}
    paper = paper_label(groups)
    parts = []
    for label, group in groups.items():
        held = held_of[label]
        worst = min(held, key=lambda h: h.held_up_to)
        best = max(held, key=lambda h: h.held_up_to)
        cones = [number(r, "cone_max_measured") for r in group if holds(r)]
        parts.append(
            f"{label} holds {_f(_mean([h.held_up_to for h in held]))} N on average over the "
            f"{len(held)} directions ({_f(worst.held_up_to)} N at {worst.direction_deg:g}°, "
            f"{_f(best.held_up_to)} N at {best.direction_deg:g}°), peak measured cone usage "
            f"of its held pushes {_f(max(cones, default=math.nan), 2)}")
    text = _sentence("Push recovery (largest push held in each direction, every smaller "
                     "one held too)", parts)
    if paper is not None:
        ref = {h.direction_deg: h.held_up_to for h in held_of[paper]}
        versus = []
        for label, held in held_of.items():
            if label == paper:
                continue
            more = sum(h.held_up_to > ref.get(h.direction_deg, 0.0) for h in held)
            same = sum(h.held_up_to == ref.get(h.direction_deg, 0.0) for h in held)
            versus.append(f"{label} holds more in {more}, as much in {same}, less in "
                          f"{len(held) - more - same}")
        text += f" Against {paper}, direction by direction: " + "; ".join(versus) + "."
    return text


def read_region(rows: list[dict[str, Any]], x: str, y: str) -> str:
    """A held / not-held region (slope x friction) per controller in one paragraph."""
    groups = by_controller(rows)
    paper = paper_label(groups)
    parts = []
    for label, group in groups.items():
        held = [r for r in group if holds(r)]
        limits = []
        for yv in sorted({number(r, y) for r in group}):
            xs = [number(r, x) for r in held if number(r, y) == yv]
            limits.append(f"{_f(max(xs), 0) if xs else 'none'} at {yv:g}")
        cones = [number(r, "cone_max_measured") for r in held]
        parts.append(f"{label} holds {len(held)} of {len(group)} cases (largest {x} held per "
                     f"{y}: {', '.join(limits)}; peak measured cone usage where it holds "
                     f"{_f(max(cones, default=math.nan), 2)})")
    text = _sentence(f"Holding region over {x} x {y}", parts)
    if paper is not None:
        def cells(group: list, held: bool) -> set:
            return {(number(r, x), number(r, y)) for r in group if holds(r) == held}

        ref_held, ref_lost = cells(groups[paper], True), cells(groups[paper], False)
        versus = []
        for label, group in groups.items():
            if label == paper:
                continue
            gains = sorted(cells(group, True) & ref_lost)
            losses = sorted(cells(group, False) & ref_held)
            versus.append(f"{label} holds where the paper's does not at "
                          f"{_cells(gains, x, y)} and does not where it does at "
                          f"{_cells(losses, x, y)}")
        text += " " + "; ".join(versus) + "."
    return text


def _cells(cells: list, x: str, y: str) -> str:
    if not cells:
        return "none"
    return ", ".join(f"({a:g}, {b:g})" for a, b in cells) + f" ({x}, {y})"


def read_pairs(rows: list[dict[str, Any]], metrics: tuple[str, ...], x: str,
               rule: str = "standing") -> str:
    """Two metrics per controller at the largest value of the grid key `x`."""
    parts = []
    for label, group in by_controller(rows).items():
        top = max(group, key=lambda r: _magnitude(cell(r, x)))
        cells = []
        for m in metrics[:2]:
            name, scale = shown(m)
            cells.append(f"{name} {_f(scale * number(top, m), 1)}")
        parts.append(f"{label}: {', '.join(cells)}" + ("" if holds(top) else
                                                        f" (does not hold: {why_not(top, rule)})"))
    top = max(_magnitude(cell(r, x)) for r in rows)
    text = _sentence(f"At the largest {x} (magnitude {_f(top)})", parts)
    groups = by_controller(rows)
    paper = paper_label(groups)
    if paper is not None and len(metrics) > 1:
        name, scale = shown(metrics[1])
        ref = {round(_magnitude(cell(r, x)), 6): number(r, metrics[1]) for r in groups[paper]}
        versus = []
        for label, group in groups.items():
            if label == paper:
                continue
            diffs = [scale * (number(r, metrics[1]) - ref[round(_magnitude(cell(r, x)), 6)])
                     for r in group if round(_magnitude(cell(r, x)), 6) in ref]
            worst = max(diffs, key=abs, default=math.nan)
            lost = sum(not holds(r) for r in group)
            versus.append(f"{label} {_f(worst, 2)} ({lost} of {len(group)} runs do not hold)")
        text += (f" {name} minus the paper's at the same push, the largest difference: "
                 + "; ".join(versus) + ".")
    return text


def read_bars(rows: list[dict[str, Any]], metrics: tuple[str, ...], x: str) -> str:
    """Each metric's mean (and falls' sum) over the values of `x` per controller."""
    parts = []
    for label, group in by_controller(rows).items():
        cells = []
        for m in metrics:
            name, scale = shown(m)
            values = [scale * number(r, m) for r in group]
            total = m in ("falls", "fall") or m.startswith("touchdowns")
            value = sum(v for v in values if math.isfinite(v)) if total else _mean(values)
            cells.append(f"{name} {'total' if total else 'mean'} {_f(value, 0 if total else 2)}")
        falls = [number(r, "fall_time") for r in group if math.isfinite(number(r, "fall_time"))]
        first, last = _f(min(falls), 1) if falls else "", _f(max(falls), 1) if falls else ""
        when = (f", {len(falls)} of {len(group)} fall at "
                f"{first if first == last else f'{first}-{last}'} s" if falls else ", no fall")
        parts.append(f"{label} over {len(group)} {x} values: {', '.join(cells)}{when}")
    return _sentence("Per controller", parts)


def reading(kind: str, rows: list[dict[str, Any]], x: str | None, y: str | None,
            metrics: tuple[str, ...], rule: str = "standing") -> str:
    """The one-paragraph reading of a comparison study drawn as `kind` (its plot kind);
    `rule`: the study's `sweep.holds`, what its `holds` column says."""
    if not rows:
        return "No runs yet."
    if kind == "held_polar" and x:
        return read_push(rows, x)
    if kind == "region" and x and y:
        return read_region(rows, x, y)
    if kind == "pairs" and x:
        return read_pairs(rows, metrics, x, rule)
    if kind == "bars" and x:
        return read_bars(rows, metrics, x)
    return ""


def _magnitude(v: Any) -> float:
    if isinstance(v, list):
        return math.hypot(*v[:2])
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def _sentence(head: str, parts: list[str]) -> str:
    return f"{head}: " + "; ".join(parts) + "."
