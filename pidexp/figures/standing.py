"""Figures of the standing experiments: Figs. 5, 6, 7 and 8 (the slope's, Figs. 10 and
11(a), are `pidexp.figures.slope`).

Each function takes ``{variant: DataFrame | None}``, the panel titles (with the
verdict's outcome) and the experiment config, and returns a Figure, as the
functions of `pidexp.figures.panels` do.
"""

from __future__ import annotations

import math
import textwrap
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Ellipse, Patch, Polygon

from pidexp.analysis.metrics import FEET, column, push_mask, runs, swing_mask, vector
from pidexp.config import select_variant
from pidexp.figures import panels as P
from pidexp.figures.registry import figure

CONE_COLOR = "tab:green"
NORM_COLORS = {"fext_hat_norm": "tab:blue", "f_motion_norm": "tab:red",
               "gravity_norm": "goldenrod"}
NORM_LABELS = {"fext_hat_norm": "estimated external force |F̂_x|",
               "f_motion_norm": "motion controller force |F_2|",
               "gravity_norm": "gravity compensation term"}
SAGITTAL_COLOR, CORONAL_COLOR = "tab:blue", "tab:red"
WRAP = 62  # characters per title line


def wrap(text: str, width: int = WRAP) -> str:
    return "\n".join(textwrap.wrap(text, width)) if text else text


def panel_title(ax, variant_title: str, what: str) -> None:
    ax.set_title(f"{wrap(variant_title)}\n{what}", fontsize=10)


# Fig. 5


@figure("fig05")
def plot_fig05(frames: P.Frames, titles: dict[str, str], cfg: Any = None) -> Figure:
    """Fig. 5: norms of F̂_x, the motion force and the gravity term over time (top), the
    gravity-compensation scale, and the measured cone usage (bottom)."""
    fig, axes = plt.subplots(2, len(frames), figsize=(7.5 * len(frames) + 2.6, 8.5),
                             squeeze=False, sharex="col", layout="constrained",
                             gridspec_kw={"height_ratios": [1.4, 1]})
    for col, (name, df) in enumerate(frames.items()):
        top, bottom = axes[0, col], axes[1, col]
        panel_title(top, titles[name], "force norms of the torso task [N, Nm]")
        bottom.set_title("friction-cone usage of the stance feet")
        if df is None:
            P.no_data(top), P.no_data(bottom)
            continue
        t = column(df, "t")
        for key, color in NORM_COLORS.items():
            top.plot(t, column(df, key), color=color, lw=2)
        top.set_ylabel("force norm [N]")
        scale = top.twinx()
        scale.plot(t, 100 * column(df, "gravity_comp"), color="0.4", lw=1.2, ls=":")
        scale.set_ylabel("gravity compensation in the model [%]", color="0.4")
        scale.set_ylim(-5, 105)
        scale.grid(False)
        P.cone_usage_panel(bottom, df)
    handles = [Line2D([], [], color=c, lw=2.5, label=NORM_LABELS[k])
               for k, c in NORM_COLORS.items()]
    handles.append(Line2D([], [], color="0.4", lw=1.2, ls=":", label="gravity compensation [%]"))
    P.outside_legend(axes[0, -1], handles)
    P.outside_legend(axes[1, -1], P.cone_legend(False))
    axes[0, -1].get_legend().set_bbox_to_anchor((1.12, 1.0))
    return fig


# Fig. 6

TORSO_HALF = (0.2655, 0.135)  # [m] half length / width of ANYmal's base box (MuJoCo model)


def variant_K(cfg: Any, name: str) -> np.ndarray | None:
    """The torso's linear 2-D stiffness (x, y) of variant `name`, (2, 2)."""
    try:
        return select_variant(cfg, name).controller.torso.K()[:2, :2]
    except Exception:  # noqa: BLE001 - a figure without its config still draws
        return None


def ellipsoid_panel(ax, df: pd.DataFrame, K: np.ndarray | None, K_ref: float) -> None:
    """Top view: feet, support polygon, torso box, push at its point of action, and the
    torso's stiffness ellipse (semi-axes proportional to the stiffness, red)."""
    tick = P.reference_tick(df)
    feet = P.vector_at(df, "foot", 0)
    ax.add_patch(Polygon(P.support_polygon([feet[f][:2] for f in FEET]), closed=True,
                         fc="0.92", ec="0.55", lw=1))
    for foot in FEET:
        ax.plot(*feet[foot][:2], "o", ms=9, color=P.FOOT_COLORS[foot])
        ax.annotate(foot, feet[foot][:2], xytext=(-6, 7), textcoords="offset points", ha="right")
    base = vector(df, "base")[0, :2]
    yaw = column(df, "base_yaw")[0]
    c, s_ = math.cos(yaw), math.sin(yaw)
    R = np.array([[c, -s_], [s_, c]])
    hx, hy = TORSO_HALF
    box = (R @ np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]]).T).T + base
    ax.add_patch(Polygon(box, closed=True, fill=False, ec="0.3", lw=1.5))
    if K is not None:
        values, vectors = np.linalg.eigh(K)
        scale = 0.12 / K_ref
        angle = math.degrees(math.atan2(vectors[1, 1], vectors[0, 1]))
        ax.add_patch(Ellipse(base, 2 * scale * values[1], 2 * scale * values[0], angle=angle,
                             fill=False, ec="tab:red", lw=2.2))
        ax.text(base[0], base[1] - hy - 0.01, f"K_x = {K[0, 0]:.0f} N/m\nK_y = {K[1, 1]:.0f} N/m",
                ha="center", va="top", color="tab:red", fontsize=9)
    force = vector(df, "fext")[tick]
    if np.linalg.norm(force[:2]) > 0:
        corner = base + R @ np.array([hx, hy])
        vec = 0.2 * force[:2] / np.linalg.norm(force[:2])
        ax.annotate("", xy=corner, xytext=corner - vec,
                    arrowprops=dict(arrowstyle="-|>", color=P.PUSH_COLOR, lw=3,
                                    mutation_scale=22))
        ax.annotate(f"{np.linalg.norm(force):.0f} N", corner - vec, xytext=(0, 6),
                    textcoords="offset points", color=P.PUSH_COLOR, fontweight="bold",
                    ha="center")
        ax.update_datalim([corner - vec])
    ax.set_aspect("equal", adjustable="datalim")
    ax.margins(0.1)
    ax.set_xlabel("x [m] (forward, sagittal)")
    ax.set_ylabel("y [m] (left, coronal)")


def sagittal_coronal_panel(ax, df: pd.DataFrame) -> None:
    """Torso x (sagittal, blue) and y (coronal, red) relative to the first target [cm]:
    desired solid, actual dashed (as in the paper)."""
    t = column(df, "t")
    base, des = vector(df, "base"), vector(df, "torso_des")
    origin = des[0]
    P.shade_pushes(ax, df)
    lines = []
    for i, color, lw, label in ((0, SAGITTAL_COLOR, 3.5, "sagittal"),
                                (1, CORONAL_COLOR, 1.8, "coronal")):
        ax.plot(t, 100 * (des[:, i] - origin[i]), color=color, lw=1.5)
        ax.plot(t, 100 * (base[:, i] - origin[i]), color=color, lw=lw, ls="--")
        lines.append(f"{label}: {100 * np.nanmax(np.abs(base[:, i] - des[:, i])):.1f} cm")
    ax.text(0.02, 0.04, "max deflection\n" + "\n".join(lines), transform=ax.transAxes,
            va="bottom", fontweight="bold", bbox=dict(fc="white", ec="0.7", alpha=0.9))
    ax.set_xlabel("time [s]")
    ax.set_ylabel("torso position − initial target [cm]")


@figure("fig06")
def plot_fig06(frames: P.Frames, titles: dict[str, str], cfg: Any = None) -> Figure:
    """Fig. 6: stiffness ellipse of the torso (top view, (a)/(c)) and its sagittal and
    coronal position, desired vs actual ((b)/(d)), one column per variant."""
    fig, axes = plt.subplots(2, len(frames), figsize=(5.8 * len(frames) + 2.4, 10),
                             squeeze=False, layout="constrained",
                             gridspec_kw={"height_ratios": [1.25, 1]})
    Ks = {name: variant_K(cfg, name) if cfg is not None else None for name in frames}
    K_ref = max((float(np.linalg.eigvalsh(K)[-1]) for K in Ks.values() if K is not None),
                default=1.0)
    for col, (name, df) in enumerate(frames.items()):
        top, bottom = axes[0, col], axes[1, col]
        panel_title(top, titles[name], "stiffness ellipse of the torso (top view)")
        bottom.set_title("torso position: sagittal (x) and coronal (y)")
        if df is None:
            P.no_data(top), P.no_data(bottom)
            continue
        ellipsoid_panel(top, df, Ks[name], K_ref)
        sagittal_coronal_panel(bottom, df)
    P.share_limits(axes[0])
    P.share_ylim(axes[1])
    P.outside_legend(axes[0, -1], [
        Patch(fc="0.92", ec="0.55", label="support polygon"),
        Patch(fill=False, ec="0.3", label="torso"),
        Line2D([], [], color="tab:red", lw=2.2, label="stiffness ellipse\n(axes ∝ K)"),
        Line2D([], [], color=P.PUSH_COLOR, lw=3, label="push at the corner")])
    P.outside_legend(axes[1, -1], [
        Line2D([], [], color=SAGITTAL_COLOR, lw=2.5, label="sagittal x"),
        Line2D([], [], color=CORONAL_COLOR, lw=2.5, label="coronal y"),
        Line2D([], [], color="k", lw=1.5, label="desired"),
        Line2D([], [], color="k", lw=1.8, ls="--", label="actual"),
        Patch(color=P.PUSH_COLOR, alpha=0.2, label="push applied")])
    return fig


# Fig. 7


def swing_panel(ax, df: pd.DataFrame) -> None:
    """Swing foot x, y, z relative to its stance position [cm]: desired solid, actual dashed."""
    t = column(df, "t")
    swinging = swing_mask(df)
    act, des = vector(df, "swing"), vector(df, "swing_des")
    first = np.flatnonzero(swinging)
    if not first.size:
        ax.text(0.5, 0.5, "no swing leg", transform=ax.transAxes, ha="center")
        return
    origin = des[first[0]]
    P.shade_pushes(ax, df)
    for i, (axis, color) in enumerate(P.AXIS_COLORS.items()):
        ax.plot(t, 100 * (des[:, i] - origin[i]), color=color, lw=1.5)
        ax.plot(t, 100 * (act[:, i] - origin[i]), color=color, lw=1.8, ls="--")
    err = np.linalg.norm(act - des, axis=1)
    push = push_mask(df) & swinging
    if push.any():
        ax.text(0.02, 0.95, f"max |error| during the push: {1000 * np.nanmax(err[push]):.1f} mm",
                transform=ax.transAxes, va="top", fontweight="bold")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("swing foot − lift-off point [cm]")


def torso_xy_panel(ax, df: pd.DataFrame) -> None:
    """Torso x, y relative to the first target [cm]: desired solid, actual dashed."""
    t = column(df, "t")
    base, des = vector(df, "base"), vector(df, "torso_des")
    origin = des[0]
    P.shade_pushes(ax, df)
    for i, (axis, color) in enumerate(list(P.AXIS_COLORS.items())[:2]):
        ax.plot(t, 100 * (des[:, i] - origin[i]), color=color, lw=1.5)
        ax.plot(t, 100 * (base[:, i] - origin[i]), color=color, lw=1.8, ls="--")
    err = np.linalg.norm(base - des, axis=1)
    push = push_mask(df)
    if push.any():
        ax.text(0.02, 0.95, f"max |error| during the push: {100 * np.nanmax(err[push]):.1f} cm",
                transform=ax.transAxes, va="top", fontweight="bold")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("torso − initial target [cm]")


@figure("fig07")
def plot_fig07(frames: P.Frames, titles: dict[str, str], cfg: Any = None) -> Figure:
    """Fig. 7: (a) torso x/y and (b) swing-foot x/y/z, desired vs actual, push shaded."""
    fig, axes = plt.subplots(2, len(frames), figsize=(7.5 * len(frames) + 2.4, 8.5),
                             squeeze=False, sharex="col", layout="constrained")
    for col, (name, df) in enumerate(frames.items()):
        panel_title(axes[0, col], titles[name], "(a) torso position (secondary task)")
        axes[1, col].set_title("(b) swing-foot position (primary task)")
        if df is None:
            P.no_data(axes[0, col]), P.no_data(axes[1, col])
            continue
        torso_xy_panel(axes[0, col], df)
        swing_panel(axes[1, col], df)
        axes[0, col].set_xlabel("")
    handles = [Line2D([], [], color=c, lw=2.5, label=a) for a, c in P.AXIS_COLORS.items()]
    handles += [Line2D([], [], color="k", lw=1.5, label="desired"),
                Line2D([], [], color="k", lw=1.8, ls="--", label="actual"),
                Patch(color=P.PUSH_COLOR, alpha=0.2, label="push on the torso")]
    P.outside_legend(axes[0, -1], handles)
    return fig


# Fig. 8


def force_pair_panel(ax, df: pd.DataFrame, applied: str, estimate: str, label: str) -> None:
    """Applied force on one body (solid, ground truth) vs its estimate (dashed), x/y/z [N];
    the pushes on this body shaded."""
    t = column(df, "t")
    force = vector(df, applied) if f"{applied}_x" in df else np.zeros((len(df), 3))
    acting = np.nan_to_num(np.linalg.norm(force, axis=1)) > 0
    for start, stop in runs(acting):
        ax.axvspan(t[start], t[stop - 1], color=P.PUSH_COLOR, alpha=0.15, lw=0)
    est = vector(df, estimate)
    for i, (axis, color) in enumerate(P.AXIS_COLORS.items()):
        ax.plot(t, force[:, i], color=color, lw=1.6)
        ax.plot(t, est[:, i], color=color, lw=1.2, ls="--")
    if acting.any():
        err = np.linalg.norm(est - force, axis=1)[acting]
        size = np.linalg.norm(force, axis=1)[acting]
        rel = np.sqrt(np.nanmean(err**2)) / np.sqrt(np.mean(size**2))
        rms = np.sqrt(np.nanmean(err**2))
        ax.text(0.02, 0.95, f"{label}: rms |error| while pushed = {rms:.1f} N"
                f" ({100 * rel:.0f} % of the applied rms)", transform=ax.transAxes, va="top",
                fontweight="bold", bbox=dict(fc="white", ec="0.7", alpha=0.9))
    ax.set_xlabel("time [s]")
    ax.set_ylabel("force [N]")


@figure("fig08")
def plot_fig08(frames: P.Frames, titles: dict[str, str], cfg: Any = None) -> Figure:
    """Fig. 8: force on (a) the swing leg and (b) the torso over time, applied vs estimated."""
    fig, axes = plt.subplots(3, len(frames), figsize=(8.5 * len(frames) + 2.4, 11),
                             squeeze=False, sharex="col", layout="constrained",
                             gridspec_kw={"height_ratios": [1, 1, 0.8]})
    for col, (name, df) in enumerate(frames.items()):
        panel_title(axes[0, col], titles[name], "(a) force on the swing foot")
        axes[1, col].set_title("(b) force on the torso")
        axes[2, col].set_title("stance: friction-cone usage (measured: solid, QP: dashed)")
        if df is None:
            for ax in axes[:, col]:
                P.no_data(ax)
            continue
        legs = [x for x in df.get("swing_leg", pd.Series([], dtype=str)).astype(str) if x in FEET]
        leg = legs[0] if legs else None
        if leg:
            force_pair_panel(axes[0, col], df, f"fext_body_{leg}_SHANK", "fext_hat_swing",
                             f"{leg} foot")
        else:
            axes[0, col].text(0.5, 0.5, "no swing leg", transform=axes[0, col].transAxes)
        force_pair_panel(axes[1, col], df, "fext_body_base", "fext_hat", "torso")
        P.cone_usage_panel(axes[2, col], df)
        for ax in axes[:2, col]:
            ax.set_xlabel("")
    P.share_ylim(axes[0:2, :].ravel())
    handles = [Line2D([], [], color=c, lw=2.5, label=a) for a, c in P.AXIS_COLORS.items()]
    handles += [Line2D([], [], color="k", lw=1.6, label="applied (ground truth)"),
                Line2D([], [], color="k", lw=1.2, ls="--", label="estimated (Eq. 21)"),
                Patch(color=P.PUSH_COLOR, alpha=0.2, label="push on this body")]
    P.outside_legend(axes[0, -1], handles)
    P.outside_legend(axes[2, -1], P.cone_legend(True))
    return fig
