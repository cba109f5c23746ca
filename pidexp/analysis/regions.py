"""Claim maps: where every claim of a figure holds, slice by slice.

A map is a study whose ``sweep.slices`` are 2-D slices of the unstated parameters:
each slice is a grid over two axes (uniform `RangeGrid` values, a list, a polar key's
magnitude and direction, or labelled cases), the other parameters fixed by its
``set``. Every grid point runs the figure's variants and is judged by the figure's
expectations. A point **holds** when the comparison of every expectation is true there,
known failures included: the region is where the paper's claim holds, whatever the
figure's own point says. A point whose runs did not complete is ``missing`` (not a hold).

With ``sweep.refine`` a second pass runs the midpoint between every two neighbours
along x (same y) of the first pass on either side of the region's boundary (where
nothing holds: whose failing claims differ), so each boundary is known to half a step.

The region of a slice is stated along x for each value of y: the x-intervals of grid
points where every claim holds, e.g. ``floor friction 0.30-0.36 at slope 10-12°``. An
interval names the outermost holding grid points; the boundary lies between them and the
next point (the grid's step, or half of it where refined).
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Iterable, Sequence
from typing import Any, NamedTuple, Optional

from pidexp.config import (
    AxisLabel,
    CaseGrid,
    PolarGrid,
    RangeGrid,
    SweepConfig,
    axis_values,
    polar_vector,
)

HOLDS, FAILS, MISSING = "holds", "fails", "missing"


class Axis(NamedTuple):
    """One axis of a slice."""

    name: str  # a dotted key, ``<key>@magnitude`` / ``<key>@direction``, or a cases label
    key: str  # the grid key it comes from
    part: str  # value | magnitude | direction | case
    values: tuple  # in grid order
    step: Optional[float]  # of a RangeGrid axis
    label: str
    unit: str

    @property
    def numeric(self) -> bool:
        return self.part != "case" and all(_is_number(v) for v in self.values)

    def text(self, value: Any) -> str:
        """A value with its unit: ``0.3``, ``15°``, ``40 N``, ``step``."""
        if not _is_number(value):
            return str(value)
        return f"{value:.4g}" + ("" if self.unit in ("", "°") else " ") + self.unit


class MapPoint(NamedTuple):
    """A grid point of a slice: its axis coordinates, in the slice's axis order."""

    slice: str
    coords: tuple[tuple[str, Any], ...]
    refined: bool = False  # added by the refinement pass

    def columns(self) -> tuple[tuple[str, Any], ...]:
        """What sweep.csv records of it (before the run's own columns)."""
        return (("slice", self.slice), *self.coords, ("refined", self.refined))


class Sample(NamedTuple):
    """A judged point: its x and y, whether every claim holds, which do not (1-based)."""

    x: Any
    y: Any
    state: str  # holds | fails | missing
    failed: tuple[int, ...]
    refined: bool
    point: MapPoint


class SliceRegion(NamedTuple):
    slice: str
    line: str  # "holds for ..." or "holds nowhere in the map (...)"
    points: int
    holding: int
    missing: int


# ----------------------------------------------------------------------------- slices


def slice_axes(grid: dict[str, Any], labels: dict[str, AxisLabel]) -> list[Axis]:
    """The axes of a slice's grid, in grid order; a polar key gives two."""
    out = []
    for key, values in grid.items():
        if isinstance(values, PolarGrid):
            parts = (("magnitude", values.magnitude), ("direction", values.direction_deg))
        elif isinstance(values, CaseGrid):
            parts = (("case", list(values.cases)),)
        else:
            parts = (("value", values),)
        for part, vals in parts:
            name = f"{key}@{part}" if part in ("magnitude", "direction") else key
            step = vals.step if isinstance(vals, RangeGrid) else None
            magnitude = labels.get(f"{key}@magnitude")  # "push direction", not the raw key
            default = {"direction": AxisLabel(
                label=f"{magnitude.label if magnitude else key} direction", unit="°")}.get(
                part, AxisLabel(label=name))
            label = labels.get(name, default)
            out.append(Axis(name, key, part, tuple(axis_values(vals)), step, label.label,
                            label.unit))
    return out


def map_points(sweep: SweepConfig) -> list[MapPoint]:
    """The first pass: every grid point of every slice (the Cartesian product of its axes)."""
    points = []
    for name, spec in sweep.slices.items():
        axes = slice_axes(spec.grid, sweep.axes)
        for combo in itertools.product(*(a.values for a in axes)):
            points.append(MapPoint(name, tuple(zip((a.name for a in axes), combo))))
    return points


def point_overrides(sweep: SweepConfig, point: MapPoint) -> list[str]:
    """The ``--set`` texts of a point: its slice's `set`, then each grid key's value."""
    spec = sweep.slices[point.slice]
    coords = dict(point.coords)
    texts = [f"{k}={_text(v)}" for k, v in spec.set.items()]
    for key, values in spec.grid.items():
        if isinstance(values, PolarGrid):
            vector = polar_vector(coords[f"{key}@magnitude"], coords[f"{key}@direction"], values.z)
            texts.append(f"{key}={_text(vector)}")
        elif isinstance(values, CaseGrid):
            texts += [f"{k}={_text(v)}" for k, v in values.cases[coords[key]].items()]
        else:
            texts.append(f"{key}={_text(coords[key])}")
    return texts


def point_folder(point: MapPoint) -> str:
    """The point's folder name (filesystem-safe pieces ``axis-value`` after the slice)."""
    pieces = [point.slice]
    for name, value in point.coords:
        safe = "".join(c if c.isalnum() or c in ".+-" else "_" for c in f"{name}-{_text(value)}")
        pieces.append(safe.strip("_"))
    return "__".join(pieces)


# ----------------------------------------------------------------------------- samples


def samples(sweep: SweepConfig, rows: Iterable[dict[str, Any]], name: str) -> list[Sample]:
    """The judged points of one slice from sweep.csv rows (a row per run, JSON text cells).

    A point is missing when one of its runs did not complete or a claim could not be judged.
    """
    spec = sweep.slices[name]
    axes = slice_axes(spec.grid, sweep.axes)
    by_point: dict[str, list[dict[str, Any]]] = {}
    for row in rows:
        if _cell(row.get("slice")) == name:
            by_point.setdefault(row.get("point"), []).append(row)
    out = []
    for point_rows in by_point.values():
        row = point_rows[0]
        coords = tuple((a.name, _cell(row.get(a.name))) for a in axes)
        point = MapPoint(name, coords, _cell(row.get("refined")) in (True, 1, "1", "true"))
        failed = tuple(int(i) for i in str(row.get("claims_failed") or "").split())
        judged = row.get("claims") not in (None, "") and not str(row.get("claims_missing") or "")
        complete = all(r.get("status") == "complete" for r in point_rows)
        state = MISSING if not (judged and complete) else FAILS if failed else HOLDS
        c = dict(coords)
        out.append(Sample(c[spec.x], c.get(spec.y), state, failed, point.refined, point))
    return out


def refinement(sweep: SweepConfig, rows: Sequence[dict[str, Any]]) -> list[MapPoint]:
    """The second pass: the midpoint between every two first-pass x-neighbours (same y)
    on either side of the region's boundary (one holds, the other not), on every slice
    with a numeric x axis; in a slice where nothing holds, between neighbours whose
    failing claims differ (where each claim flips)."""
    out = []
    for name, spec in sweep.slices.items():
        x_axis = next(a for a in slice_axes(spec.grid, sweep.axes) if a.name == spec.x)
        if not x_axis.numeric:
            continue
        first = [s for s in samples(sweep, rows, name) if not s.refined]
        anywhere = any(s.state == HOLDS for s in first)
        for _, group in _by_y(first):
            group = sorted(group, key=lambda s: s.x)
            for a, b in zip(group, group[1:]):
                if MISSING in (a.state, b.state) or (
                        a.state == b.state if anywhere else a.failed == b.failed):
                    continue
                out.append(_midpoint(a.point, spec.x, a.x, b.x))
    return out


def refinement_candidates(sweep: SweepConfig) -> list[MapPoint]:
    """Every point `refinement` may add: the midpoint of every two x-neighbours of every
    slice with a numeric x axis (a map's folder may hold them from an earlier pass)."""
    out = []
    for point in map_points(sweep):
        spec = sweep.slices[point.slice]
        x_axis = next(a for a in slice_axes(spec.grid, sweep.axes) if a.name == spec.x)
        if not x_axis.numeric:
            continue
        xs, x = sorted(x_axis.values), dict(point.coords)[spec.x]
        if x != xs[-1]:
            out.append(_midpoint(point, spec.x, x, xs[xs.index(x) + 1]))
    return out


def _midpoint(point: MapPoint, x_name: str, x_a: Any, x_b: Any) -> MapPoint:
    """The refinement point halfway between `point` (at x `x_a`) and its neighbour `x_b`."""
    mid = round((x_a + x_b) / 2, 9) + 0.0
    return MapPoint(point.slice, tuple((k, mid if k == x_name else v) for k, v in point.coords),
                    refined=True)


# ----------------------------------------------------------------------------- regions


def slice_region(sweep: SweepConfig, rows: Sequence[dict[str, Any]], name: str) -> SliceRegion:
    """The region of one slice where every claim holds, as one line."""
    spec = sweep.slices[name]
    axes = {a.name: a for a in slice_axes(spec.grid, sweep.axes)}
    x_axis, y_axis = axes[spec.x], axes.get(spec.y) if spec.y else None
    found = samples(sweep, rows, name)
    holding = sum(s.state == HOLDS for s in found)
    planned = math.prod(len(a.values) for a in axes.values())  # the first pass's grid
    absent = max(0, planned - sum(not s.refined for s in found))  # points without a row
    missing = sum(s.state == MISSING for s in found) + absent
    fixed = [a for a in axes.values() if a.name not in (spec.x, spec.y)]
    extent = _extent(x_axis, y_axis, fixed, len(found), any(s.refined for s in found),
                     missing - absent, absent)
    if holding == 0 and len(found) + absent == missing:  # nothing judged: no claim about it
        return SliceRegion(name, f"not judged: no point has a judged run ({extent})",
                           len(found), 0, missing)
    if holding == 0:
        return SliceRegion(name, f"holds nowhere in the map ({extent})", len(found), 0, missing)
    if holding == len(found) and not absent:
        return SliceRegion(name, f"holds everywhere in the map ({extent})", len(found),
                           holding, missing)
    parts: list[tuple[str, list]] = []  # (x text, y values), consecutive y with one text merged
    for y, group in _by_y(found, y_axis):
        text = _x_text(x_axis, sorted(group, key=lambda s: _order(x_axis, s.x)))
        if parts and parts[-1][0] == text:
            parts[-1][1].append(y)
        else:
            parts.append((text, [y]))
    pieces, named = [], False  # the x axis named once, before its first holding values
    for text, ys in parts:
        where = f" at {y_axis.label} {_values_text(y_axis, ys)}" if y_axis is not None else ""
        if text != "nowhere" and not named:
            text, named = f"for {x_axis.label} {text}", True
        pieces.append(f"{text}{where}")
    line = "holds " + "; ".join(pieces) + f" ({extent})"
    return SliceRegion(name, line, len(found), holding, missing)


def _x_text(axis: Axis, group: list[Sample]) -> str:
    """The holding x values of one row: intervals of consecutive holding samples."""
    runs, current = [], []
    for s in group:
        if s.state == HOLDS:
            current.append(s.x)
        elif current:
            runs.append(current)
            current = []
    if current:
        runs.append(current)
    if not runs:
        return "nowhere"
    if not axis.numeric:
        return ", ".join(axis.text(v) for run in runs for v in run)
    return ", ".join(axis.text(r[0]) if len(r) == 1 else _span(axis, r[0], r[-1]) for r in runs)


def _values_text(axis: Axis, values: list) -> str:
    """y values of merged rows: a span when they are consecutive grid values."""
    if len(values) == 1 or not axis.numeric:
        return ", ".join(axis.text(v) for v in values)
    index = [axis.values.index(v) for v in values]
    if index == list(range(index[0], index[0] + len(index))):
        return _span(axis, values[0], values[-1])
    return ", ".join(axis.text(v) for v in values)


def _span(axis: Axis, lo: Any, hi: Any) -> str:
    unit = axis.text(hi)[len(f"{hi:.4g}"):]
    return f"{lo:.4g}–{hi:.4g}{unit}"


def _extent(x: Axis, y: Optional[Axis], fixed: list[Axis], n: int, refined: bool,
            missing: int, absent: int = 0) -> str:
    def one(axis: Axis) -> str:
        if not axis.numeric:
            return f"{axis.label} " + " / ".join(axis.text(v) for v in axis.values)
        lo, hi = min(axis.values), max(axis.values)
        if lo == hi:
            return f"{axis.label} {axis.text(lo)}"
        step = f" step {axis.step:g}" if axis.step else ""
        return f"{axis.label} {_span(axis, lo, hi)}{step}"

    text = one(x) + (f" x {one(y)}" if y is not None else "")
    text += "".join(f", {one(a)}" for a in fixed) + f", {n} points"
    if refined:
        text += f", {x.label} refined to half a step at the boundaries"
    if missing:
        text += f", {missing} did not complete"
    if absent:
        text += f", {absent} of the grid's points have no row in sweep.csv"
    return text


def _by_y(found: list[Sample], y_axis: Optional[Axis] = None) -> list[tuple[Any, list[Sample]]]:
    """Samples grouped by y, in the y axis's order."""
    groups: dict[str, list[Sample]] = {}
    for s in found:
        groups.setdefault(_text(s.y), []).append(s)
    out = [(g[0].y, g) for g in groups.values()]
    if y_axis is not None:
        out.sort(key=lambda item: _order(y_axis, item[0]))
    return out


def _order(axis: Axis, value: Any) -> tuple:
    if axis.numeric:
        return (0, float(value))
    return (1, axis.values.index(value) if value in axis.values else len(axis.values))


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _text(value: Any) -> str:
    """A value as the YAML (JSON) text of an override and of a sweep.csv cell."""
    return json.dumps(value, separators=(",", ":"))


def _cell(text: Any) -> Any:
    try:
        return json.loads(text) if isinstance(text, str) else text
    except ValueError:
        return text


# ----------------------------------------------------------------------------- guards


def guard_points(sweep: SweepConfig, rows: Sequence[dict[str, Any]], count: int = 4) -> list[Sample]:
    """Up to `count` judged points on either side of a boundary, as pairs of x-neighbours
    (same y) whose hold differs (or, where nothing holds, whose failing claims differ);
    pairs from different slices first, each slice's middle pair first. Re-running them
    at full length guards the map's boundaries (`pidexp verdicts --check --full`)."""
    per_slice: list[list[tuple[Sample, Sample]]] = []
    for name in sweep.slices:
        pairs: dict[int, list[tuple[Sample, Sample]]] = {0: [], 1: []}
        x_axis = next(a for a in slice_axes(sweep.slices[name].grid, sweep.axes)
                      if a.name == sweep.slices[name].x)
        for _, group in _by_y(samples(sweep, rows, name)):
            group = sorted(group, key=lambda s: _order(x_axis, s.x))
            for a, b in zip(group, group[1:]):
                if MISSING in (a.state, b.state):
                    continue
                if a.state != b.state:
                    pairs[0].append((a, b))
                elif a.failed != b.failed:
                    pairs[1].append((a, b))
        per_slice.append(pairs[0] or pairs[1])
    chosen: list[Sample] = []
    round_ = 0
    while len(chosen) + 2 <= count and any(len(p) > round_ for p in per_slice):
        for pairs in per_slice:
            if len(pairs) > round_ and len(chosen) + 2 <= count:
                order = sorted(range(len(pairs)), key=lambda i: abs(i - (len(pairs) - 1) / 2))
                a, b = pairs[order[round_]]
                chosen += [s for s in (a, b) if s not in chosen]
        round_ += 1
    return chosen
