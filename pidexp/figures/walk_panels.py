"""Panels of the walk figures (`pidexp.figures.walking`): the path seen from above,
the feet's heights, the knees' bends, the touch-down detection, the cone usage, the
heading of a turn and the pushes of a walk under pushes."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Rectangle

from pidexp.analysis.metrics import FEET, column, flag, vector
from pidexp.figures import panels as P
from pidexp.gait.metrics import swing_push, text_column
from pidexp.sim.terrain import random_blocks

TOUCHDOWN_STYLE = {  # kind: marker, colour, label
    "planned": ("o", "tab:green", "planned touch-down"),
    "early": ("v", "tab:red", "early touch-down (obstacle)"),
    "late": ("s", "tab:orange", "late touch-down (searched down)"),
    "none": ("X", "black", "search gave up"),
}
BLOCK_COLOR = "0.8"
KNEE_CLAIM = 0.5  # [rad] the walks' claim: no knee bends less (configs/fig09, fig11, walk_*)
FALL_VIEW = 0.25  # [s] a fallen run's axes show it until this long before the fall
LOST_FOOT_SPEED = 1.5  # [m/s] or until a foot first moves this fast (a swing: < 0.5 m/s)
TUMBLE = 1.0  # [s] ... in the tumble: this long before the fall (earlier, a push may whip a swing)


def touchdown_events(df: pd.DataFrame) -> list[tuple[str, str, int]]:
    """(foot, kind, tick) of every touch-down in the timeseries."""
    events = []
    for foot in FEET:
        name = f"touchdown_{foot}"
        if name not in df:
            continue
        kinds = df[name].astype(object).where(df[name].notna(), "").astype(str).str.strip()
        for tick in np.flatnonzero(kinds.to_numpy() != ""):
            events.append((foot, kinds.iloc[tick], int(tick)))
    return events


def blocks_of(cfg: Any) -> list:
    if cfg is None or getattr(cfg.terrain, "kind", "flat") != "blocks":
        return []
    return list(random_blocks(cfg.terrain.blocks, cfg.terrain.seed))


def path_panel(ax, df: pd.DataFrame, cfg: Any) -> None:
    """Top view: blocks, feet tracks, touch-downs by kind, torso actual and desired."""
    for block in blocks_of(cfg):
        (cx, cy), (sx, sy) = block.centre, block.size
        ax.add_patch(Rectangle((cx - sx / 2, cy - sy / 2), sx, sy, fc=BLOCK_COLOR, ec="0.5",
                               lw=0.8, zorder=0))
        ax.text(cx, cy, f"{100 * block.height:.0f}", ha="center", va="center", fontsize=7,
                color="0.35", zorder=1)
    for foot, color in P.FOOT_COLORS.items():
        xy = vector(df, f"foot_{foot}")
        ax.plot(xy[:, 0], xy[:, 1], color=color, lw=0.8, alpha=0.6)
    for foot, kind, tick in touchdown_events(df):
        marker, color, _ = TOUCHDOWN_STYLE.get(kind, TOUCHDOWN_STYLE["none"])
        p = vector(df, f"foot_{foot}")[tick]
        ax.plot(p[0], p[1], marker=marker, color=color, ms=7, mec="k", mew=0.6, ls="")
    base, des = vector(df, "base"), vector(df, "torso_des")
    ax.plot(base[:, 0], base[:, 1], color=P.ACTUAL_COLOR, lw=2.2)
    ax.plot(des[:, 0], des[:, 1], color=P.DESIRED_COLOR, lw=1.0, ls="--")
    ax.plot(base[-1, 0], base[-1, 1], marker=">", color=P.ACTUAL_COLOR, ms=8)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")


def heights_panel(ax, df: pd.DataFrame) -> None:
    """Feet heights over time with touch-downs marked by kind; the swing target dashed."""
    t = column(df, "t")
    for foot, color in P.FOOT_COLORS.items():
        ax.plot(t, column(df, f"foot_{foot}_z"), color=color, lw=1.3)
    ax.plot(t, column(df, "swing_des_z"), color="0.25", lw=0.9, ls="--")
    for foot, kind, tick in touchdown_events(df):
        marker, color, _ = TOUCHDOWN_STYLE.get(kind, TOUCHDOWN_STYLE["none"])
        ax.plot(t[tick], column(df, f"foot_{foot}_z")[tick], marker=marker, color=color, ms=7,
                mec="k", mew=0.6, ls="")
    ax.set_ylabel("foot contact-point height [m]")


def verr_panel(ax, df: pd.DataFrame, threshold: float | None) -> None:
    """Swing foot |v - v_des| against the touch-down threshold."""
    t = column(df, "t")
    ax.plot(t, column(df, "swing_verr"), color="tab:brown", lw=1.1)
    if threshold is not None:
        ax.axhline(threshold, color="k", ls=":", lw=1.2)
        ax.text(t[0], threshold, " touch-down threshold", va="bottom", fontsize=8.5)
    for foot, kind, tick in touchdown_events(df):
        marker, color, _ = TOUCHDOWN_STYLE.get(kind, TOUCHDOWN_STYLE["none"])
        ax.axvline(t[tick], color=color, lw=0.7, alpha=0.6)
    ax.set_ylabel("swing foot |v − v_des| [m/s]")
    top = np.nanmax(column(df, "swing_verr")) if np.isfinite(column(df, "swing_verr")).any() else 1
    ax.set_ylim(0, min(max(2.5 * (threshold or 0.1), 1.1 * top), 1.0))


def cone_panel(ax, df: pd.DataFrame) -> None:
    """Measured cone usage of the stance feet in contact (QP prediction dashed)."""
    t = column(df, "t")
    for foot, color in P.FOOT_COLORS.items():
        stance = flag(df, f"stance_{foot}")
        ax.plot(t, np.where(stance, column(df, f"cone_{foot}"), np.nan), color=color, lw=1.2)
        ax.plot(t, np.where(stance, column(df, f"cone_pred_{foot}"), np.nan), color=color,
                lw=0.9, ls="--", alpha=0.7)
    ax.axhline(1.0, color="k", lw=1.2, ls=":")
    ax.set_ylim(0, P.CONE_YMAX)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("|f_t| / (μ f_n)")


def view_end(df: pd.DataFrame, fall_time: float) -> tuple[float, str]:
    """[s] Where a fallen run's walk is shown to, and why: FALL_VIEW before the fall, or the
    first tick in the TUMBLE before it that a foot moves faster than LOST_FOOT_SPEED (the
    tumble itself, legs whipping, would squeeze the walk into a corner)."""
    t = column(df, "t")
    end, why = fall_time - FALL_VIEW, f"{FALL_VIEW:g} s before"
    if len(t) > 1:
        dt = np.diff(t)
        speeds = [np.linalg.norm(np.diff(vector(df, f"foot_{f}"), axis=0), axis=1) / dt
                  for f in FEET]
        fast = (np.nan_to_num(np.max(speeds, axis=0)) > LOST_FOOT_SPEED) & (
            t[1:] >= fall_time - TUMBLE)
        if fast.any() and t[np.argmax(fast)] < end:
            end = float(t[np.argmax(fast)])
            why = f"{end:.2f} s: a foot > {LOST_FOOT_SPEED:g} m/s"
    return end, why


def view_until_fall(ax_path, ax_h, df: pd.DataFrame, fall_time: float) -> None:
    """Limit the path and height axes to the walk up to `view_end` (the path panel was drawn
    from those ticks only)."""
    t = column(df, "t")
    end, why = view_end(df, fall_time)
    before = t < end
    if before.sum() < 2:
        return
    tracks = [vector(df, f"foot_{f}")[before] for f in FEET] + [vector(df, "base")[before]]
    points = np.vstack(tracks)
    lo, hi = np.nanmin(points, axis=0), np.nanmax(points, axis=0)
    pad = 0.1
    ax_path.set_aspect("equal", adjustable="box")
    ax_path.set_xlim(lo[0] - pad, hi[0] + pad)
    ax_path.set_ylim(lo[1] - pad, hi[1] + pad)
    z = np.concatenate([column(df, f"foot_{f}_z")[before] for f in FEET])
    ax_h.set_ylim(np.nanmin(z) - 0.02, np.nanmax(z) + 0.05)
    ax_path.set_title(ax_path.get_title() + f"\n(falls at t = {fall_time:.2f} s; shown until"
                      f" {why})", fontsize=10)


def legend_handles() -> list:
    handles = [Line2D([], [], color=c, lw=2.5, label=f) for f, c in P.FOOT_COLORS.items()]
    handles += [Line2D([], [], marker=m, color=c, mec="k", ls="", ms=8, label=label)
                for m, c, label in TOUCHDOWN_STYLE.values()]
    handles += [Line2D([], [], color=P.ACTUAL_COLOR, lw=2, label="torso actual"),
                Line2D([], [], color=P.DESIRED_COLOR, lw=1.5, ls="--", label="torso desired"),
                Line2D([], [], color="0.25", lw=1, ls="--", label="swing-foot target"),
                Line2D([], [], color="k", lw=1.2, ls="--", label="cone: QP prediction"),
                Line2D([], [], color="k", lw=1.2, ls=":", label="threshold / cone edge"),
                Line2D([], [], color="tab:red", lw=1.0, ls="--",
                       label=f"knee claim: bent >= {KNEE_CLAIM:g} rad"),
                Patch(fc=BLOCK_COLOR, ec="0.5", label="block (height in cm)")]
    return handles


def knee_panel(ax, df: pd.DataFrame, margin: float | None) -> None:
    """Each leg's knee bend from straight (0 = the singularity) against the claims' margin."""
    t = column(df, "t")
    for foot, color in P.FOOT_COLORS.items():
        ax.plot(t, column(df, f"knee_{foot}"), color=color, lw=1.1)
    if margin is not None:
        ax.axhline(margin, color="k", ls=":", lw=1.2)
        ax.text(t[0], margin, f" {margin:g} rad: no plan bends a knee less", va="bottom",
                fontsize=8.5)
    ax.axhline(KNEE_CLAIM, color="tab:red", ls="--", lw=1.0)
    ax.set_ylim(0, 2.6)
    ax.set_ylabel("knee bend from straight [rad]")


def yaw_panel(ax, df: pd.DataFrame) -> None:
    """The torso's heading (measured, solid; desired, dashed) over time [deg]."""
    t = column(df, "t")
    ax.plot(t, np.degrees(np.unwrap(np.nan_to_num(column(df, "base_yaw")))),
            color=P.ACTUAL_COLOR, lw=2.0)
    des = np.degrees(np.unwrap(np.nan_to_num(column(df, "torso_des_yaw"))))
    if np.isfinite(column(df, "torso_des_yaw")).any():
        ax.plot(t, des, color=P.DESIRED_COLOR, lw=1.0, ls="--")
    for target in (80, 90, 100):
        ax.axhline(target, color="0.5", lw=0.8, ls=":" if target != 90 else "-")
    ax.set_ylabel("torso yaw [deg]")


def heading_arrows(ax, df: pd.DataFrame, every: float = 2.0) -> None:
    """Top view: the torso's heading as arrows every `every` seconds."""
    t = column(df, "t")
    base, yaw = vector(df, "base"), np.nan_to_num(column(df, "base_yaw"))
    for tick in np.searchsorted(t, np.arange(t[0], t[-1], every)):
        ax.arrow(base[tick, 0], base[tick, 1], 0.15 * np.cos(yaw[tick]),
                 0.15 * np.sin(yaw[tick]), width=0.004, color=P.ACTUAL_COLOR, alpha=0.7)


def push_panel(ax, df: pd.DataFrame) -> None:
    """|applied push| on the torso and on the swing foot (solid) and the controller's
    estimates |F-hat_x| and |F-hat_swing| (dashed)."""
    t = column(df, "t")
    torso = np.linalg.norm(np.nan_to_num(vector(df, "fext_body_base")), axis=1)
    applied, estimate = swing_push(df)
    P.shade_pushes(ax, df)
    ax.plot(t, torso, color="tab:blue", lw=1.4)
    ax.plot(t, np.linalg.norm(vector(df, "fext_hat"), axis=1), color="tab:blue", lw=1.0,
            ls="--")
    ax.plot(t, np.linalg.norm(applied, axis=1), color="tab:red", lw=1.4)
    ax.plot(t, np.linalg.norm(estimate, axis=1), color="tab:red", lw=1.0, ls="--")
    biggest = max(float(np.max(torso, initial=0.0)), float(np.max(np.linalg.norm(applied, axis=1),
                                                                  initial=0.0)))
    ax.set_ylim(0, 3.0 * biggest if biggest > 0 else 1.0)  # a fall's estimates go far beyond
    ax.set_ylabel("|push| [N]")


def push_legend() -> list:
    return [Line2D([], [], color="tab:blue", lw=1.5, label="push on the torso / F̂_x (dashed)"),
            Line2D([], [], color="tab:red", lw=1.5,
                   label="push on the swing foot / its estimate (dashed)")]
