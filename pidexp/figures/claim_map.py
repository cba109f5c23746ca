"""The plot of a claim map (`pidexp.analysis.regions`), drawn from its sweep.csv rows.

One panel per slice, in its two axes (a polar panel for a push's magnitude x direction
all around the robot):
each grid point is a cell, green where every claim of the figure holds, orange to red as
more claims fail (the numbers in a cell are the failing claims, listed under the
panels), grey where a run did not complete. Refinement points split their neighbours'
cells. A star marks each of the figure config's own points (per variant, per push) that lies
in a slice; the legend says when none does.
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path
from typing import Any, Optional

import matplotlib.pyplot as plt
from matplotlib import colormaps
from matplotlib.patches import Patch, Rectangle

from pidexp.analysis.regions import HOLDS, MISSING, Axis, Sample, samples, slice_axes
from pidexp.analysis.threshold import lookup
from pidexp.config import ExperimentConfig
from pidexp.figures.panels import DPI, STYLE

HOLD_COLOR = "#6cc46c"
MISSING_COLOR = "0.8"
FAIL_CMAP = colormaps["OrRd"]


def plot_map(path: Path, cfg: Any, rows: list[dict[str, Any]],
             figures: Optional[list[ExperimentConfig]] = None) -> Path:
    """Draw the map's region plot into `path` (PNG); the stars at the points of
    `figures` (the figure's config per variant; the map's own config without them)."""
    with plt.rc_context(STYLE):
        fig = map_figure(cfg, rows, figures)
        fig.savefig(path, dpi=DPI)
        plt.close(fig)
    return path


def map_figure(cfg: Any, rows: list[dict[str, Any]],
               figures: Optional[list[ExperimentConfig]] = None) -> plt.Figure:
    """The map's region plot as a figure, not saved (`plot_map`)."""
    sweep = cfg.sweep
    own = [f.model_dump(mode="json") for f in figures or [cfg]]
    starred = []  # stars per panel
    names = list(sweep.slices)
    ncols = min(2, len(names))
    nrows = math.ceil(len(names) / ncols)
    claims = [f"{i}  {e.variant + ': ' if e.variant else ''}{e.description or e.metric} "
              f"({e.metric} {e.op} {e.other if e.other else e.value})"
              for i, e in enumerate(cfg.expect, 1)]
    legend_h = 0.22 * sum(len(textwrap.wrap(c, 150)) for c in claims) + 0.9
    fig = plt.figure(figsize=(max(6.4 * ncols, 10.0), 4.9 * nrows + legend_h),
                     layout="constrained")
    grid = fig.add_gridspec(nrows + 1, ncols, height_ratios=[4.9] * nrows + [legend_h])
    for k, name in enumerate(names):
        spec = sweep.slices[name]
        axes = {a.name: a for a in slice_axes(spec.grid, sweep.axes)}
        x, y = axes[spec.x], axes.get(spec.y) if spec.y else None
        found = samples(sweep, rows, name)
        # a polar panel for a push's magnitude x direction all around; over a half-plane
        # (a symmetric robot) a grid in magnitude and direction reads better
        polar = y is not None and {x.part, y.part} == {"magnitude", "direction"} \
            and x.key == y.key and _span_deg(x if x.part == "direction" else y) > 180
        ax = fig.add_subplot(grid[k // ncols, k % ncols], projection="polar" if polar else None)
        stars = figure_points(own, spec, axes)
        starred.append(len(stars))
        if polar:
            radius = x if x.part == "magnitude" else y
            _polar(ax, found, radius, len(claims),
                   [(p[f"{radius.key}@magnitude"], p[f"{radius.key}@direction"]) for p in stars])
        else:
            _cartesian(ax, found, x, y, len(claims),
                       [(p[x.name], p.get(y.name) if y else None) for p in stars])
        held = sum(s.state == HOLDS for s in found)
        ax.set_title(f"{spec.title or name}\nevery claim holds at {held} of {len(found)} "
                     "points", fontsize=10)
    legend = fig.add_subplot(grid[nrows, :])
    legend.axis("off")
    handles = [Patch(color=HOLD_COLOR, label="every claim holds"),
               Patch(color=FAIL_CMAP(0.3), label="one claim fails"),
               Patch(color=FAIL_CMAP(0.85), label="more claims fail (darker: more; darkest: all)"),
               Patch(color=MISSING_COLOR, label="a run did not complete")]
    legend.legend(handles=handles, loc="upper left", ncols=4, frameon=False, fontsize=8.5)
    text = "\n".join(line for c in claims for line in textwrap.wrap(c, 150,
                                                                    subsequent_indent="    "))
    star_text = ("the stars: the figure's own points (its variants' or pushes')"
                 if max(starred) > 1 else "the star: the figure's own point" if any(starred)
                 else "no star: the figure's own point lies outside the map's axes")
    legend.text(0.0, 0.72, "claims of the figure (cell numbers: the ones that fail there; "
                f"{star_text}):\n" + text, transform=legend.transAxes,
                va="top", fontsize=8)
    title = cfg.name + (f" — {cfg.description}" if cfg.description else "")
    fig.suptitle(title, fontsize=12, fontweight="bold")
    return fig


def _color(s: Sample, n_claims: int) -> Any:
    if s.state == HOLDS:
        return HOLD_COLOR
    if s.state == MISSING:
        return MISSING_COLOR
    return FAIL_CMAP(0.3 + 0.55 * (len(s.failed) - 1) / max(n_claims - 1, 1))


def _label(s: Sample) -> str:
    if s.state == MISSING:
        return "n/a"
    return " ".join(str(i) for i in s.failed)


def _positions(axis: Axis, values: list) -> list[float]:
    return [float(v) if axis.numeric else float(axis.values.index(v)) for v in values]


def _bounds(centres: list[float], half: float) -> list[tuple[float, float]]:
    """Cell edges halfway between sorted centres; `half` beyond the outer ones."""
    edges = [centres[0] - half] + [(a + b) / 2 for a, b in zip(centres, centres[1:])] \
        + [centres[-1] + half]
    return list(zip(edges, edges[1:]))


def _cartesian(ax, found: list[Sample], x: Axis, y: Optional[Axis], n_claims: int,
               stars: list[tuple]) -> None:
    xs_all = sorted(set(_positions(x, list(x.values))))
    x_half = (xs_all[1] - xs_all[0]) / 2 if len(xs_all) > 1 else 0.5
    ys_grid = sorted(set(_positions(y, list(y.values)))) if y is not None else [0.0]
    y_half = (ys_grid[1] - ys_grid[0]) / 2 if len(ys_grid) > 1 else 0.5
    y_cells = dict(zip(ys_grid, _bounds(ys_grid, y_half)))
    rows: dict[float, list[Sample]] = {}
    for s in found:
        yp = _positions(y, [s.y])[0] if y is not None else 0.0
        rows.setdefault(yp, []).append(s)
    small = 6.5 if len(xs_all) > 10 else 8
    for yp, group in rows.items():
        group.sort(key=lambda s: _positions(x, [s.x])[0])
        centres = [_positions(x, [s.x])[0] for s in group]
        y0, y1 = y_cells.get(yp, (yp - y_half, yp + y_half))
        for s, (x0, x1), xc in zip(group, _bounds(centres, x_half), centres):
            ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, facecolor=_color(s, n_claims),
                                   edgecolor="white", lw=0.6))
            ax.text(xc, (y0 + y1) / 2, _label(s), ha="center", va="center", fontsize=small,
                    rotation=90 if s.refined and len(_label(s)) > 1 else 0)
    for sx, sy in stars:
        ax.plot(_positions(x, [sx]), _positions(y, [sy]) if y is not None else [0.0], marker="*",
                ms=15, color="black", mec="white", ls="none")
    ax.set_xlim(xs_all[0] - x_half, xs_all[-1] + x_half)
    ax.set_ylim(ys_grid[0] - y_half, ys_grid[-1] + y_half)
    ax.set_xlabel(_axis_label(x))
    ax.grid(False)
    if not x.numeric:
        ax.set_xticks(range(len(x.values)), [str(v) for v in x.values])
    if y is None:
        ax.set_yticks([])
    else:
        ax.set_ylabel(_axis_label(y))
        if y.numeric:
            ax.set_yticks(ys_grid)
        else:
            ax.set_yticks(range(len(y.values)), [str(v) for v in y.values])


def _polar(ax, found: list[Sample], radius: Axis, n_claims: int, stars: list[tuple]) -> None:
    for s in found:
        coords = dict(s.point.coords)
        m = coords[f"{radius.key}@magnitude"]
        a = math.radians(coords[f"{radius.key}@direction"])
        ax.scatter([a], [m], s=60 if s.refined else 150, marker="s", color=_color(s, n_claims),
                   edgecolors="0.3", linewidths=0.5, zorder=3)
        if _label(s):
            ax.annotate(_label(s), (a, m), xytext=(0, 8), textcoords="offset points",
                        ha="center", fontsize=6.5)
    for m, a in stars:
        ax.plot([math.radians(a)], [m], marker="*", ms=15, color="black", mec="white", zorder=4)
    ax.set_rlim(0, 1.12 * max(radius.values))
    ax.set_rticks(sorted(radius.values))  # the grid's magnitudes
    directions = sorted({dict(s.point.coords)[f"{radius.key}@direction"] % 360 for s in found})
    ax.set_rlabel_position(_widest_gap(directions))  # the radii's labels clear of the points
    ax.set_xlabel(f"angle: push direction (from +x), radius: {_axis_label(radius)}", fontsize=9)


def _span_deg(direction: Axis) -> float:
    """How far around the circle a direction axis reaches [deg]."""
    return 360 - _gap_width(sorted({float(v) % 360 for v in direction.values}))


def _gap_width(angles: list[float]) -> float:
    return max(((b - a) % 360 or 360) for a, b in zip(angles, angles[1:] + angles[:1]))


def _widest_gap(angles: list[float]) -> float:
    """The middle of the widest gap between sorted angles [deg] around the circle."""
    if not angles:
        return 100.0
    gaps = [((b - a) % 360 or 360, a) for a, b in zip(angles, angles[1:] + angles[:1])]
    width, start = max(gaps)
    return (start + width / 2) % 360


def _axis_label(axis: Axis) -> str:
    return axis.label + (f" [{axis.unit}]" if axis.unit else "")


def figure_points(figures: list[dict[str, Any]], spec: Any,
                  axes: dict[str, Axis]) -> list[dict[str, float]]:
    """Where the figure's own configs (`figures`: one resolved config per variant, as
    data) lie in a slice: their values on the slice's x and y axes, for each config whose
    values on the slice's other numeric axes and `set` keys are the slice's. A map that
    runs one push (``disturbances.<i>``) where the figure runs several takes each of the
    figure's pushes in its place. Points outside the slice's ranges are left out."""
    out: list[dict[str, float]] = []
    for data in figures:
        for view in _push_views(data, axes):
            point = _figure_point(view, spec, axes)
            if point is not None and point not in out:
                out.append(point)
    return out


def _push_views(data: dict[str, Any], axes: dict[str, Axis]) -> list[dict[str, Any]]:
    pushes = data.get("disturbances") or []
    keys = {a.key for a in axes.values()}
    slots = sorted({int(k.split(".")[1]) for k in keys
                    if k.startswith("disturbances.") and k.split(".")[1].isdigit()})
    if len(slots) != 1 or len(pushes) < 2 or slots[0] >= len(pushes):
        return [data]
    views = []
    for push in pushes:
        view = dict(data, disturbances=list(pushes))
        view["disturbances"][slots[0]] = push
        views.append(view)
    return views


def _figure_point(data: dict[str, Any], spec: Any,
                  axes: dict[str, Axis]) -> Optional[dict[str, float]]:
    """A config's values on the slice's axes, when it has the slice's `set` values and
    every numeric axis's value lies inside the slice's range."""
    if any(lookup(data, key) != value for key, value in spec.set.items()):
        return None
    out = {}
    for name, axis in axes.items():
        shown = name in (spec.x, spec.y)
        value = lookup(data, axis.key)
        if axis.part in ("magnitude", "direction") and isinstance(value, list):
            value = math.hypot(value[0], value[1]) if axis.part == "magnitude" else \
                math.degrees(math.atan2(value[1], value[0])) % 360
        if not axis.numeric:
            if shown:
                return None
            continue
        if not isinstance(value, (int, float)) or isinstance(value, bool):
            return None
        if not min(axis.values) - 1e-9 <= value <= max(axis.values) + 1e-9:
            return None
        if shown:
            out[name] = float(value)
    return out
