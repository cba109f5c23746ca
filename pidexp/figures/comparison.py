"""Plots of the controller comparisons (`sweep.plot.kind` of a study over controller.kind),
from its sweep.csv rows, one colour per controller (`pidexp.analysis.comparison`):

- ``held_polar``: (a) the region of pushes each controller holds: per direction, the
  largest magnitude with every smaller one held; (b) the peak measured cone usage of
  each magnitude's runs over all directions, a cross where a run did not hold;
- ``pairs``: metrics[1] against metrics[0], a line per controller through the values
  of ``x`` (the hierarchy: swing-foot error against torso deflection);
- ``bars``: a panel per metric, bars per value of ``x`` and controller (walking seeds).
"""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np

from pidexp.analysis import comparison as C
from pidexp.analysis.holds import RULE_TEXT

COLORS = {"hierarchical": "#1f77b4", "wbqp": "#d62728", "joint_pd": "#2ca02c"}


def _style(label: str, group: list) -> dict:
    """A controller's colour; dashed without F̂; the paper's lines wider and lighter, so
    that a baseline drawn on top of them leaves them visible."""
    kind = C.kind_of(group[0])
    dashed = "(no F̂)" in label
    style = {"color": COLORS.get(kind, "0.3"), "ls": "--" if dashed else "-"}
    if kind == "hierarchical":
        style.update(lw=4.5, alpha=0.55)
    return style


def _lw(style: dict) -> dict:
    return {"lw": 2, **style}


def _scaled(metric: str) -> tuple[str, float]:
    return C.shown(metric)


def held_polar(rows, x, y, facet, metrics, rule: str = "standing") -> plt.Figure:
    rows = C.ran(rows)  # a run not ended (pending) is no result
    fig = plt.figure(figsize=(13.0, 5.8), layout="constrained")
    ax = fig.add_subplot(1, 2, 1, projection="polar")
    bx = fig.add_subplot(1, 2, 2)
    magnitudes = sorted({round(C.polar(r, x)[1], 6) for r in rows}) or [1.0]
    held_most = max((h.held_up_to for g in C.by_controller(rows).values()
                     for h in C.held_by_direction(g, x)), default=0.0)
    # the radius up to the first magnitude above every region held: the regions fill the plot
    top = next((m for m in magnitudes if m > held_most), magnitudes[-1])
    for label, group in C.by_controller(rows).items():
        held = C.held_by_direction(group, x)
        style = _style(label, group)
        angles = [math.radians(h.direction_deg) for h in held] + [math.radians(held[0].direction_deg)]
        radii = [h.held_up_to for h in held] + [held[0].held_up_to]
        mean = np.mean([h.held_up_to for h in held])
        ax.plot(angles, radii, marker="o", label=f"{label}: mean {mean:.0f} N", **_lw(style))
        ax.fill(angles, radii, alpha=0.08, color=style["color"])
        by_mag: dict[float, list] = {}
        for r in group:
            by_mag.setdefault(round(C.polar(r, x)[1], 6), []).append(r)
        mags = sorted(by_mag)
        peak = [max((C.number(r, "cone_max_measured") for r in by_mag[m]), default=np.nan)
                for m in mags]
        bx.plot(mags, peak, marker="o", label=label, **_lw(style))
        lost = [(m, p) for m, p in zip(mags, peak) if not all(C.holds(r) for r in by_mag[m])]
        if lost:
            bx.plot(*zip(*lost), "X", ms=9, color=style["color"], mec="black", mew=0.6)
    ax.set_rlim(0, 1.08 * top)
    ax.set_rlabel_position(112)
    ax.set_title("(a) pushes held: per direction the largest magnitude [N]\n"
                 f"with every smaller one held ({RULE_TEXT[rule]})", fontsize=10, pad=18)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.07), ncols=2, fontsize=8)
    bx.axhline(1.0, color="black", ls=":", lw=1.2)
    bx.set_xlabel("push magnitude [N]")
    bx.set_ylabel("peak measured cone usage over all directions [-]")
    bx.set_title("(b) friction-cone usage (MuJoCo's forces); X: some direction does not hold",
                 fontsize=10)
    bx.legend(fontsize=8)
    return fig


def pairs(rows, x, y, facet, metrics, rule: str = "standing") -> plt.Figure:
    rows = C.ran(rows)  # a run not ended (pending) is no result
    a, b = metrics[:2]
    (xl, xs), (yl, ys) = _scaled(a), _scaled(b)
    fig, ax = plt.subplots(figsize=(11.0, 6.0), layout="constrained")
    for label, group in C.by_controller(rows).items():
        group = sorted(group, key=lambda r: C._magnitude(C.cell(r, x)))
        px = [xs * C.number(r, a) for r in group]
        py = [ys * C.number(r, b) for r in group]
        style = _style(label, group)
        ax.plot(px, py, marker="o", label=label, **_lw(style))
        for r, u, v in zip(group, px, py):
            ax.annotate(f"{C._magnitude(C.cell(r, x)):.0f}", (u, v), xytext=(4, 4),
                        textcoords="offset points", fontsize=7.5, color=style["color"])
            if not C.holds(r):
                ax.plot([u], [v], "X", ms=9, color=style["color"], mec="black", mew=0.6)
    ax.set_xlabel(xl)
    ax.set_ylabel(yl)
    ax.set_title(f"{b} against {a} (point labels: push magnitude [N])\nX: the run does "
                 f"not hold (a run holds with {RULE_TEXT[rule]})", fontsize=10)
    ax.legend(fontsize=8)
    return fig


def bars(rows, x, y, facet, metrics, rule: str = "standing") -> plt.Figure:
    rows = C.ran(rows)  # a run not ended (pending) is no result
    groups = C.by_controller(rows)
    values = sorted({json_key(C.cell(r, x)) for r in rows})
    ncols = min(3, len(metrics))  # rows of three panels: readable at a page's width
    nrows = math.ceil(len(metrics) / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.6 * ncols, 3.4 * nrows + 0.6),
                             squeeze=False, layout="constrained")
    for ax in axes.flat[len(metrics):]:
        ax.set_visible(False)
    width = 0.8 / max(len(groups), 1)
    for ax, metric in zip(axes.flat, metrics):
        label_text, scale = _scaled(metric)
        for j, (label, group) in enumerate(groups.items()):
            at = {json_key(C.cell(r, x)): r for r in group}
            heights = [scale * C.number(at[v], metric) if v in at else np.nan for v in values]
            style = _style(label, group)
            pos = np.arange(len(values)) + (j - (len(groups) - 1) / 2) * width
            ax.bar(pos, heights, width, color=style["color"],
                   hatch="//" if style["ls"] == "--" else None, alpha=0.85,
                   label=label if ax is axes.flat[0] else None)
            for p, v in zip(pos, values):
                if v in at and not C.holds(at[v]):
                    ax.text(p, 0, "fall" if C.number(at[v], "fall") > 0 else "X", rotation=90,
                            ha="center", va="bottom", fontsize=7)
        if not any(C.number(r, metric) for r in rows):
            ax.set_ylim(0, 1)  # every value zero: the axis starts at it
        ax.set_xticks(range(len(values)), values)
        ax.set_xlabel(x)
        ax.set_ylabel(label_text)
        ax.set_title(metric, fontsize=10)
    fig.legend(loc="outside lower center", ncols=max(len(groups), 1), fontsize=8,
               title=f"at a bar's foot: fall, or X: the run does not hold (a run holds with "
                     f"{RULE_TEXT[rule]})",
               title_fontsize=8)
    return fig


def json_key(v) -> str:
    return f"{v:g}" if isinstance(v, (int, float)) and not isinstance(v, bool) else str(v)


DRAW = {"held_polar": held_polar, "pairs": pairs, "bars": bars}
