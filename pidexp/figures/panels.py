"""Shared panels, colours and styles of the paper-style figures (`pidexp.figures`).

Each panel draws one view of one variant's ``timeseries.csv`` (a DataFrame) into a
matplotlib axes; the figure functions of `pidexp.figures` lay them out.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Polygon

from pidexp.analysis.metrics import FEET, column, flag, push_mask, runs, vector

DPI = 120
FOOT_COLORS = {"LF": "tab:blue", "RF": "tab:orange", "LH": "tab:green", "RH": "tab:purple"}
AXIS_COLORS = {"x": "tab:blue", "y": "tab:red", "z": "tab:gray"}
PUSH_COLOR = "tab:green"
ACTUAL_COLOR = "tab:blue"
DESIRED_COLOR = "tab:red"
GRF_COLOR = "navy"
MAX_ARROW = 0.3  # [m] longest force arrow in a top view
CONE_YMAX = 2.0  # cone-usage axes stop here: beyond it a foot is far outside its cone
STYLE = {
    "font.size": 10,
    "axes.titlesize": 11,
    "axes.labelsize": 10,
    "legend.fontsize": 8.5,
    "axes.grid": True,
    "grid.alpha": 0.3,
}

Frames = dict[str, "pd.DataFrame | None"]


# Figures


# Panels


def cone_usage_panel(ax, df: pd.DataFrame) -> None:
    """|f_t| / (mu f_n) per stance foot: measured in MuJoCo (solid), QP prediction (dashed)."""
    t = column(df, "t")
    shade_pushes(ax, df)
    for foot, color in FOOT_COLORS.items():
        stance = flag(df, f"stance_{foot}")
        ax.plot(t, np.where(stance, column(df, f"cone_{foot}"), np.nan), color=color, lw=1.5)
        ax.plot(t, np.where(stance, column(df, f"cone_pred_{foot}"), np.nan), color=color,
                lw=1.2, ls="--")
    ax.axhline(1.0, color="black", lw=1.2, ls=":")
    ax.text(t[-1], 1.0, "cone edge ", va="bottom", ha="right", fontsize=8.5)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("cone usage |f_t| / (μ f_n) [-]")
    ax.set_ylim(0.0, min(max(1.15, ax.get_ylim()[1]), CONE_YMAX))


def ground_projection_panel(ax, df: pd.DataFrame) -> None:
    """Top view at the end of the first push: feet and support polygon, torso path vs its
    target, the push on the torso and the feet's horizontal contact forces (same scale)."""
    tick = reference_tick(df)
    feet = vector_at(df, "foot", tick)
    stance = [f for f in FEET if flag(df, f"stance_{f}")[tick] and np.isfinite(feet[f]).all()]
    if len(stance) >= 3:
        ax.add_patch(Polygon(support_polygon([feet[f][:2] for f in stance]), closed=True,
                             fc="0.92", ec="0.55", lw=1))
    for foot in FEET:
        if np.isfinite(feet[foot]).all():
            color = FOOT_COLORS[foot]
            ax.plot(*feet[foot][:2], "o", ms=9, color=color,
                    mfc=color if foot in stance else "white")
            ax.annotate(foot, feet[foot][:2], xytext=(-6, 7), textcoords="offset points",
                        ha="right")
    draw_torso(ax, df, tick)
    scale = force_scale(df)
    draw_push_arrow(ax, df, tick, scale)
    draw_grf_arrows(ax, df, tick, stance, feet, scale)
    ax.margins(0.12)
    ax.set_xlabel("x [m] (forward)")
    ax.set_ylabel("y [m] (left)")
    torso_zoom(ax, df, tick)


def draw_torso(ax, df: pd.DataFrame, tick: int) -> None:
    """Torso path, actual (blue) vs desired (red dashed); dots at the drawn tick."""
    base, des = vector(df, "base"), vector(df, "torso_des")
    ax.plot(des[:, 0], des[:, 1], color=DESIRED_COLOR, ls="--", lw=1.5)
    ax.plot(base[:, 0], base[:, 1], color=ACTUAL_COLOR, lw=1.8)
    ax.plot(*des[tick, :2], "o", color=DESIRED_COLOR, ms=7)
    ax.plot(*base[tick, :2], "o", color=ACTUAL_COLOR, ms=7)


def torso_zoom(ax, df: pd.DataFrame, tick: int) -> None:
    """Inset: the torso path in [cm] around its first target, opposite the push."""
    base, des = vector(df, "base"), vector(df, "torso_des")
    origin = des[0, :2] if np.isfinite(des[0, :2]).all() else base[0, :2]
    push_y = np.nan_to_num(vector(df, "fext")[tick, 1])
    inset = ax.inset_axes([0.35, 0.1 if push_y >= 0 else 0.62, 0.3, 0.26])
    for path, color, ls in ((des, DESIRED_COLOR, "--"), (base, ACTUAL_COLOR, "-")):
        xy = 100 * (path[:, :2] - origin)
        inset.plot(xy[:, 0], xy[:, 1], lw=1.5, color=color, ls=ls)
        inset.plot(*xy[tick], "o", ms=5, color=color)
    inset.set_aspect("equal", adjustable="datalim")
    inset.margins(0.25)
    inset.set_xlabel("torso path, zoom [cm]", fontsize=8.5, labelpad=1)
    inset.tick_params(labelsize=7.5)
    inset.patch.set_alpha(0.9)


def torso_panel(ax, df: pd.DataFrame) -> None:
    """Torso position relative to its first target, actual (solid) vs desired (dashed)."""
    t = column(df, "t")
    base, des = vector(df, "base"), vector(df, "torso_des")
    origin = des[0] if np.isfinite(des[0]).all() else base[0]
    shade_pushes(ax, df)
    for i, (axis, color) in enumerate(AXIS_COLORS.items()):
        ax.plot(t, base[:, i] - origin[i], color=color, lw=1.5)
        ax.plot(t, des[:, i] - origin[i], color=color, lw=1.2, ls="--")
    ax.set_ylabel("position − initial target [m]")


def fext_panel(ax, df: pd.DataFrame) -> None:
    """Applied external force (solid, ground truth) vs the estimate F̂_x (dashed)."""
    t = column(df, "t")
    fext, fhat = vector(df, "fext"), vector(df, "fext_hat")
    shade_pushes(ax, df)
    for i, (axis, color) in enumerate(AXIS_COLORS.items()):
        ax.plot(t, fext[:, i], color=color, lw=1.5)
        ax.plot(t, fhat[:, i], color=color, lw=1.2, ls="--")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("force [N]")


def no_data(ax) -> None:
    ax.text(0.5, 0.5, "no timeseries (the run did not finish)", ha="center", va="center",
            transform=ax.transAxes, color="tab:red")
    ax.set_xticks([]), ax.set_yticks([])


def cone_legend(has_push: bool) -> list:
    handles = [Line2D([], [], color=c, lw=2.5, label=f) for f, c in FOOT_COLORS.items()]
    handles += [Line2D([], [], color="k", lw=1.5, label="measured (MuJoCo)"),
                Line2D([], [], color="k", lw=1.2, ls="--", label="predicted (QP)"),
                Line2D([], [], color="k", lw=1.2, ls=":", label="cone edge")]
    if has_push:
        handles.append(Patch(color=PUSH_COLOR, alpha=0.2, label="push applied"))
    return handles


def projection_legend() -> list:
    return [
        Patch(fc="0.92", ec="0.55", label="support polygon"),
        Line2D([], [], color="0.3", marker="o", ls="", ms=8, label="stance foot"),
        Line2D([], [], color="0.3", marker="o", mfc="white", ls="", ms=8, label="swing foot"),
        Line2D([], [], color=ACTUAL_COLOR, lw=1.8, marker="o", label="torso actual"),
        Line2D([], [], color=DESIRED_COLOR, lw=1.5, ls="--", marker="o", label="torso desired"),
        Line2D([], [], color=PUSH_COLOR, lw=3, label="push on the torso"),
        Line2D([], [], color=GRF_COLOR, lw=1.8, label="contact force\n(horizontal, measured)"),
    ]


def axis_legend(solid: str, dashed: str) -> list:
    handles = [Line2D([], [], color=c, lw=2.5, label=a) for a, c in AXIS_COLORS.items()]
    return handles + [Line2D([], [], color="k", lw=1.5, label=solid),
                      Line2D([], [], color="k", lw=1.2, ls="--", label=dashed)]


def outside_legend(ax, handles: list) -> None:
    """Legend to the right of the last panel of a row."""
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0)


# Helpers


def shade_pushes(ax, df: pd.DataFrame) -> None:
    """Shade the time intervals where the applied external force is non-zero."""
    t = column(df, "t")
    for start, stop in runs(push_mask(df)):
        ax.axvspan(t[start], t[stop - 1], color=PUSH_COLOR, alpha=0.15, lw=0)


def reference_tick(df: pd.DataFrame) -> int:
    """Tick drawn in the top view: the end of the first push (where it has acted longest),
    else the last tick."""
    pushes = runs(push_mask(df))
    return int(pushes[0][1] - 1) if pushes else len(df) - 1


def vector_at(df: pd.DataFrame, prefix: str, tick: int) -> dict[str, np.ndarray]:
    """``<prefix>_<foot>_x/y/z`` of every foot at one tick."""
    return {f: vector(df, f"{prefix}_{f}")[tick] for f in FEET}


def support_polygon(points: list[np.ndarray]) -> np.ndarray:
    """Convex hull of 2-D points (monotone chain), counter-clockwise, (k, 2)."""
    pts = sorted(map(tuple, points))

    def turn(o, a, b) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    def half(seq):
        hull: list[tuple] = []
        for p in seq:
            while len(hull) >= 2 and turn(hull[-2], hull[-1], p) <= 0:
                hull.pop()
            hull.append(p)
        return hull[:-1]

    return np.array(half(pts) + half(reversed(pts)))


def force_scale(df: pd.DataFrame) -> float:
    """[m/N] so that the largest push (or the largest horizontal GRF) is drawn 0.2 m long."""
    largest = np.nanmax(np.linalg.norm(vector(df, "fext")[:, :2], axis=1), initial=0.0)
    if largest <= 0:
        grf = [np.linalg.norm(vector(df, f"grf_{f}")[:, :2], axis=1) for f in FEET]
        largest = np.nanmax(np.concatenate(grf), initial=0.0)
    return 0.2 / largest if largest > 0 else 0.0


def draw_arrow(ax, tail: np.ndarray, force: np.ndarray, scale: float, **style) -> np.ndarray:
    """Arrow for the horizontal part of `force` [N] at `tail` [m], at most MAX_ARROW long;
    its tip counts towards the axes' data limits. Returns the tip."""
    vec = scale * force[:2]
    length = np.linalg.norm(vec)
    if length > MAX_ARROW:
        vec *= MAX_ARROW / length
    tip = tail + vec
    ax.annotate("", xy=tip, xytext=tail, arrowprops=dict(arrowstyle="-|>", **style))
    ax.update_datalim([tip])
    return tip


def draw_push_arrow(ax, df: pd.DataFrame, tick: int, scale: float) -> None:
    force = vector(df, "fext")[tick]
    if not (scale and np.isfinite(force).all() and np.linalg.norm(force[:2]) > 0):
        return
    tip = draw_arrow(ax, vector(df, "base")[tick, :2], force, scale, color=PUSH_COLOR, lw=3,
                     mutation_scale=22)
    ax.annotate(f"{np.linalg.norm(force):.0f} N", tip, xytext=(8, 0), textcoords="offset points",
                color=PUSH_COLOR, fontweight="bold", va="center")


def draw_grf_arrows(ax, df: pd.DataFrame, tick: int, stance: list[str],
                    feet: dict[str, np.ndarray], scale: float) -> None:
    """Horizontal part of each stance foot's measured contact force, at the feet."""
    grf = vector_at(df, "grf", tick)
    for foot in stance:
        if scale and np.isfinite(grf[foot]).all():
            draw_arrow(ax, feet[foot][:2], grf[foot], scale, color=GRF_COLOR, lw=1.8)


def share_ylim(axes) -> None:
    """Same y range on a row of panels, so variants compare at a glance."""
    live = [ax for ax in axes if ax.has_data()]
    if live:
        lo = min(ax.get_ylim()[0] for ax in live)
        hi = max(ax.get_ylim()[1] for ax in live)
        for ax in live:
            ax.set_ylim(lo, hi)


def share_limits(axes) -> None:
    """Same x and y range, equal axis scales, on a row of top views."""
    live = [ax for ax in axes if ax.has_data()]
    if not live:
        return
    lo = np.min([ax.dataLim.min for ax in live], axis=0)
    hi = np.max([ax.dataLim.max for ax in live], axis=0)
    for ax in live:
        ax.update_datalim([lo, hi])
        ax.set_aspect("equal", adjustable="datalim")
        ax.autoscale_view()
