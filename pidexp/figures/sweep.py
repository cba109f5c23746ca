"""The plot of a sweep, drawn from its sweep.csv rows (`sweep.plot` of the study config).

Whether a run holds is sweep.csv's `holds`, by the study's rule (`sweep.holds`,
`pidexp.analysis.holds`: ``standing`` or ``claims``); the captions say which.

- ``polar``: a force-vector key as direction (angle) and magnitude (radius); colour
  the first metric, marker the survival (dot: holds, cross: it does not);
  one polar panel per value of ``facet``.
- ``lines``: each metric against ``x``, one line per value of ``y``; a row per ``facet``;
  a red cross where the run does not hold (by the ``claims`` rule: where it fails this
  panel's metric's claim, falls or did not complete; a red ring where it fails another);
- ``region``: ``x`` against ``y``, green where the robot holds, red where not, the first
  metric written in each cell; a panel per ``facet``;
- ``held_polar``, ``pairs``, ``bars``: the controller comparisons (pidexp.figures.comparison).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from pidexp.analysis.comparison import incomplete, number
from pidexp.analysis.holds import RULE_TEXT, failed_claim_metrics
from pidexp.config.loading import extended_path, load_config, variant_configs
from pidexp.figures import comparison
from pidexp.figures.claim_map import plot_map
from pidexp.figures.panels import DPI, STYLE

CONE_CMAP = "viridis"
HOLD_COLORS = {True: "#9fd89f", False: "#f4a6a6", None: "0.85"}


def plot_sweep(path: Path, plan: Any, rows: list[dict[str, Any]]) -> Path:
    """Draw the study's plot into `path` (PNG) from run rows (`pidexp.orchestration.sweep_rows._row`);
    a claim map's is `pidexp.figures.claim_map.plot_map`."""
    if plan.cfg.sweep.slices:
        return plot_map(path, plan.cfg, rows, figure_configs(plan.source))
    with plt.rc_context(STYLE):
        fig = sweep_figure(plan, rows)
        fig.savefig(path, dpi=DPI)
        plt.close(fig)
    return path


def figure_configs(source: str) -> list | None:
    """A claim map's figure: the config per variant of the file the map `extends` (its
    own point), or None when the map extends no file."""
    base = Path(source).is_file() and extended_path(source)
    return list(variant_configs(load_config(base)).values()) if base else None


def sweep_figure(plan: Any, rows: list[dict[str, Any]]) -> plt.Figure:
    """The study's plot (not a claim map's) as a figure, not saved."""
    spec = plan.cfg.sweep.plot
    keys = list(plan.grid)
    kind = spec.kind if spec is not None else ("region" if len(keys) >= 2 else "lines")
    x = (spec.x if spec is not None else None) or (keys[0] if keys else None)
    rest = [k for k in keys if k != x]
    y = spec.y if spec is not None and spec.y else (rest[0] if rest and kind != "polar" else None)
    rest = [k for k in rest if k != y]
    facet = spec.facet if spec is not None and spec.facet else (rest[0] if rest else None)
    metrics = list(spec.metrics) if spec is not None else ["cone_max_measured"]
    if kind in comparison.DRAW:
        fig = comparison.DRAW[kind](rows, x, y, facet, metrics, plan.cfg.sweep.holds)
    else:
        draw = {"polar": _polar, "lines": _lines, "region": _region}[kind]
        fig = draw(rows, x, y, facet, metrics, plan.cfg.sweep.holds, plan.cfg.expect)
    if kind == "lines":
        _claim_lines(fig, metrics, plan.cfg.expect)
    what = _what_ran(plan)
    title = plan.cfg.name + (f" — {what}" if what else "")
    if incomplete(rows):
        title += f"\n({incomplete(rows)}: drawn from the runs done)"
    fig.suptitle(title, fontsize=12, fontweight="bold")
    return fig


def _what_ran(plan: Any) -> str:
    """The study's description, or, where ``--grid`` replaced or added keys, the grid
    that ran (the description tells of the study file's own grid)."""
    if not plan.grid_given:
        return plan.cfg.description or ""
    return "run over " + "; ".join(f"{k} = {', '.join(_short(v) for v in values)}"
                                   for k, values in plan.grid.items()) + " (--grid)"


def value(row: dict[str, Any], key: str | None) -> Any:
    """A row's grid value (sweep.csv stores JSON text)."""
    if key is None:
        return None
    text = row.get(key)
    try:
        return json.loads(text) if isinstance(text, str) else text
    except ValueError:
        return text


def holds(row: dict[str, Any]) -> bool | None:
    v = row.get("holds")
    if v in (None, ""):
        return None
    return bool(int(v)) if isinstance(v, str) else bool(v)


def _groups(rows: list[dict[str, Any]], facet: str | None) -> dict[str, list[dict[str, Any]]]:
    """Rows per facet value (and per variant when there are several)."""
    variants = {r["variant"] for r in rows}
    out: dict[str, list] = {}
    for r in rows:
        parts = [f"{facet} = {_short(value(r, facet))}"] if facet else []
        if len(variants) > 1:
            parts.append(f"variant {r['variant']}")
        out.setdefault(", ".join(parts) or "all runs", []).append(r)
    return out


def _short(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, bool):
        return str(v).lower()
    return json.dumps(v) if isinstance(v, list) else str(v)


def _polar(rows, x, y, facet, metrics, rule, expect) -> plt.Figure:
    groups = _groups(rows, facet)
    metric = metrics[0]
    fig, axes = plt.subplots(1, len(groups), figsize=(5.2 * len(groups) + 1.5, 5.6),
                             subplot_kw={"projection": "polar"}, squeeze=False,
                             layout="constrained")
    scatter = None
    vmin, vmax = color_range(rows, metric, expect)
    for ax, (label, group) in zip(axes[0], groups.items()):
        for r in group:
            vec = value(r, x)
            if not isinstance(vec, list) or len(vec) < 2:
                continue
            angle, radius = math.atan2(vec[1], vec[0]), math.hypot(vec[0], vec[1])
            ok = holds(r) and not number(r, "fall") > 0
            c = number(r, metric)
            scatter = ax.scatter([angle], [radius], c=[c if math.isfinite(c) else np.nan],
                                 cmap=CONE_CMAP, vmin=vmin, vmax=vmax,
                                 s=170 if ok else 130, marker="o" if ok else "X",
                                 edgecolors="black" if ok else "red", linewidths=1.0)
            if math.isfinite(c):
                ax.annotate(f"{c:.2f}", (angle, radius), xytext=(0, 9),
                            textcoords="offset points", ha="center", fontsize=7.5)
        ax.set_title(f"{label}\nangle: direction, radius: |{x}|", fontsize=10, pad=22)
        ax.set_rlabel_position(112)
        radii = [math.hypot(*value(r, x)[:2]) for r in group if isinstance(value(r, x), list)]
        ax.set_rlim(0, 1.15 * max(radii, default=1.0) or 1.0)
    if scatter is not None:
        fig.colorbar(scatter, ax=axes[0].tolist(), shrink=0.75, label=f"{metric} [-]")
    fig.supxlabel(f"dot: the run holds ({RULE_TEXT[rule]})   red cross: it does not (or the "
                  "run fails);  numbers: " + metric, fontsize=9)
    return fig


def color_range(rows: list[dict[str, Any]], metric: str, expect) -> tuple[float, float]:
    """The colour scale of `metric`: from 0 to the larger of its largest value and its
    claims' thresholds (a cone usage at most 1 and a claim "< 1.0": 0 to 1.0)."""
    values = [number(r, metric) for r in rows]
    top = [v for v in values if math.isfinite(v)]
    top += [float(e.value) for e in expect or () if e.metric == metric
            and isinstance(e.value, (int, float)) and not isinstance(e.value, bool)]
    vmax = max(top, default=1.0)
    return 0.0, vmax if vmax > 0.0 else 1.0


def _lines(rows, x, y, facet, metrics, rule, expect) -> plt.Figure:
    groups = _groups(rows, facet)
    fig, axes = plt.subplots(len(groups), len(metrics), figsize=(4.8 * len(metrics) + 1.8,
                             3.6 * len(groups) + 0.6), squeeze=False, layout="constrained")
    for row_axes, (label, group) in zip(axes, groups.items()):
        series: dict[str, list] = {}
        for r in group:
            series.setdefault(_short(value(r, y)) if y else "", []).append(r)
        for ax, metric in zip(row_axes, metrics):
            for name, rs in series.items():
                rs = sorted(rs, key=lambda r: _sort_key(value(r, x)))
                xs = [_numeric(value(r, x)) for r in rs]
                ys = [number(r, metric) for r in rs]
                line, = ax.plot(xs, ys, marker="o", label=f"{y} = {name}" if y else None)
                for xv, yv, r in zip(xs, ys, rs):
                    if holds(r):
                        continue
                    here = (rule != "claims" or holds(r) is None or number(r, "fall") > 0
                            or metric in failed_claim_metrics(r, expect))
                    ax.plot([xv], [yv], "X" if here else "o", ms=9 if here else 12,
                            color="red", mfc="red" if here else "none", mew=1.5)
            grid = sorted({v for v in map(_numeric, (value(r, x) for r in group))
                           if math.isfinite(v)})
            if grid and all(v.is_integer() for v in grid) and len(grid) <= 12:
                ax.set_xticks(grid)  # seeds, counts: no ticks between them
            ax.set_xlabel(x or "")
            ax.set_ylabel(metric + (" [m]" if metric.startswith("slip_") else ""))
            ax.set_title(label if len(groups) > 1 else metric, fontsize=10)
            if metric.startswith("cone"):
                ax.axhline(1.0, color="black", ls=":", lw=1.2)
            if y:
                ax.legend(fontsize=8)
    fig.supxlabel(_lines_caption(rule), fontsize=9)
    return fig


def _lines_caption(rule: str) -> str:
    if rule == "claims":  # in two lines: a plot of two panels is narrower than one
        return ("the study's claims (dashed lines): a red cross where the run fails this "
                "panel's claim, falls or does not complete;\na red ring where it fails "
                "another of its claims; no mark: it holds (every claim)")
    return f"red cross: the run fails or does not hold (a run holds with {RULE_TEXT[rule]})"


def _claim_lines(fig: plt.Figure, metrics: list[str], expect) -> None:
    """Each claim's threshold on its metric's panels (dashed, labelled with its op)."""
    for ax in fig.axes:
        metric = ax.get_ylabel().split(" ")[0]  # the metric's name, then its unit
        for claim in expect or ():
            if claim.metric == metric and isinstance(claim.value, (int, float)):
                ax.axhline(claim.value, color="tab:red", ls="--", lw=1.0)
                ax.text(ax.get_xlim()[0], claim.value, f" claim {claim.op} {claim.value:g}",
                        va="bottom", fontsize=8, color="tab:red")


def _region(rows, x, y, facet, metrics, rule, expect) -> plt.Figure:
    groups = _groups(rows, facet)
    metric = metrics[0]
    fig, axes = plt.subplots(1, len(groups), figsize=(4.8 * len(groups) + 1.0, 4.6),
                             squeeze=False, layout="constrained")
    for ax, (label, group) in zip(axes[0], groups.items()):
        xs = sorted({_short(value(r, x)) for r in group}, key=_sort_text)
        ys = sorted({_short(value(r, y)) for r in group}, key=_sort_text)
        for r in group:
            i, j = xs.index(_short(value(r, x))), ys.index(_short(value(r, y)))
            ax.add_patch(plt.Rectangle((i - 0.5, j - 0.5), 1, 1, color=HOLD_COLORS[holds(r)]))
            c = number(r, metric)
            text = ("holds" if holds(r) else "falls" if number(r, "fall") > 0
                    else "slides" if rule == "standing" else "fails a claim")
            if r.get("status") not in ("complete", None):
                text = str(r.get("status"))
            if math.isfinite(c):
                text += f"\n{metric.split('_')[0]} {c:.2f}"
            ax.text(i, j, text, ha="center", va="center", fontsize=8)
        ax.set_xticks(range(len(xs)), xs)
        ax.set_yticks(range(len(ys)), ys)
        ax.set_xlim(-0.5, len(xs) - 0.5)
        ax.set_ylim(-0.5, len(ys) - 0.5)
        ax.set_xlabel(x or "")
        ax.set_ylabel(y or "")
        ax.grid(False)
        ax.set_title(label, fontsize=10)
    fig.supxlabel(f"green: the run holds ({RULE_TEXT[rule]}); cell text: {metric}",
                  fontsize=9)
    return fig


def _numeric(v: Any) -> float:
    if isinstance(v, bool):
        return float(v)
    if isinstance(v, (int, float)):
        return float(v)
    return math.nan


def _sort_key(v: Any) -> tuple:
    n = _numeric(v)
    return (0, n, "") if math.isfinite(n) else (1, 0.0, json.dumps(v))


def _sort_text(text: str) -> tuple:
    try:
        return (0, float(text), "")
    except ValueError:
        return (1, 0.0, text)
