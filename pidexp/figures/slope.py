"""Figures of the standing experiments on a slope: Figs. 10 and 11(a).

Each foot's contact force against its friction cone in the slope's plane, and the
slip of the stance feet, one column per variant.
"""

from __future__ import annotations

import math
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Polygon

from pidexp.analysis.metrics import FEET, column, loaded_mask, push_mask, stance_slide, vector
from pidexp.figures import panels as P
from pidexp.figures.registry import figure

from pidexp.figures.standing import CONE_COLOR, wrap


def slope_frame(cfg: Any) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Terrain normal, up-slope tangent, simulated friction and the QP's mu."""
    theta = math.radians(cfg.terrain.slope_deg) if cfg and cfg.terrain.kind == "slope" else 0.0
    normal = np.array([-math.sin(theta), 0.0, math.cos(theta)])
    tangent = np.array([math.cos(theta), 0.0, math.sin(theta)])
    friction = cfg.sim.friction if cfg else 0.8
    mu = cfg.controller.mu if cfg else 0.6
    return normal, tangent, friction, mu


def contact_components(df: pd.DataFrame, foot: str, normal: np.ndarray, tangent: np.ndarray):
    """Measured contact force of `foot` as (signed |f_t|, f_n) [N]: the sign is that of
    the up-slope component, so the cone's edges are |f_t| = mu f_n."""
    f = vector(df, f"grf_{foot}")
    fn = f @ normal
    ft_vec = f - fn[:, None] * normal
    sign = np.where(ft_vec @ tangent >= 0, 1.0, -1.0)
    return sign * np.linalg.norm(ft_vec, axis=1), fn


def cone_picture(ax, df: pd.DataFrame, foot: str, cfg: Any, fn_max: float) -> None:
    """One foot's measured contact force against its friction cone, in the contact plane:
    the history (grey), the tick of highest cone usage (arrow) and the final tick (dot)."""
    normal, tangent, friction, mu = slope_frame(cfg)
    ft, fn = contact_components(df, foot, normal, tangent)
    loaded = loaded_mask(df, foot)
    top = 1.15 * fn_max
    ax.add_patch(Polygon([[0, 0], [friction * top, top], [-friction * top, top]], closed=True,
                         fc=CONE_COLOR, alpha=0.18, ec=CONE_COLOR, lw=1.5))
    ax.plot([0, mu * top], [0, top], color=CONE_COLOR, ls="--", lw=1)
    ax.plot([0, -mu * top], [0, top], color=CONE_COLOR, ls="--", lw=1)
    if loaded.any():
        ax.plot(np.where(loaded, ft, np.nan), np.where(loaded, fn, np.nan), color="0.55", lw=0.8)
        usage = column(df, f"cone_{foot}")
        usage = np.where(loaded & np.isfinite(usage), usage, np.nan)  # inf: no normal force
        worst = int(np.nanargmax(usage)) if np.isfinite(usage).any() else int(np.argmax(loaded))
        color = "tab:red" if usage[worst] > 1 else P.GRF_COLOR
        ax.annotate("", xy=(ft[worst], fn[worst]), xytext=(0, 0),
                    arrowprops=dict(arrowstyle="-|>", color=color, lw=2))
        last = np.flatnonzero(loaded)[-1]
        ax.plot(ft[last], fn[last], "o", color=P.GRF_COLOR, ms=5)
        ax.set_title(f"{foot}: max usage {usage[worst]:.2f}\nat t = {column(df, 't')[worst]:.2f} s",
                     color=P.FOOT_COLORS[foot], fontsize=9.5)
    else:
        ax.text(0.5, 0.5, "never loaded", transform=ax.transAxes, ha="center")
        ax.set_title(foot, color=P.FOOT_COLORS[foot], fontsize=9.5)
    ax.set_xlim(-friction * top * 1.05, friction * top * 1.05)
    ax.set_ylim(0, top)
    ax.set_xlabel("f_t [N] (+ up the slope)", fontsize=8.5)
    ax.tick_params(labelsize=7.5)


def slip_panel(ax, df: pd.DataFrame, limit: float = 0.003) -> None:
    t = column(df, "t")
    P.shade_pushes(ax, df)
    for foot, color in P.FOOT_COLORS.items():
        ax.plot(t, 1000 * stance_slide(df, foot), color=color, lw=1.5)
    ax.axhline(1000 * limit, color="black", lw=1.2, ls=":")
    ax.text(t[-1], 1000 * limit, f"{1000 * limit:.0f} mm ", va="bottom", ha="right", fontsize=8.5)
    ax.set_yscale("symlog", linthresh=0.01)
    ax.set_ylim(0, max(ax.get_ylim()[1], 10))
    ax.set_xlabel("time [s]")
    ax.set_ylabel("slip since stance began [mm]")


def _fn_scale(df: pd.DataFrame, foot: str) -> float:
    """The scale of a foot's cone picture: the 99th percentile of its loaded normal force
    (the impacts of a falling robot last a few ticks and would squash the cone)."""
    fn = column(df, f"grf_{foot}_z")[loaded_mask(df, foot)]
    fn = fn[np.isfinite(fn)]
    return float(np.percentile(fn, 99)) if fn.size else 1.0


def cone_figure(frames: P.Frames, titles: dict[str, str], cfg: Any, pictures: bool) -> Figure:
    """Per variant: each foot's force in its cone (optional), cone usage and slip over time."""
    n = len(frames)
    fig = plt.figure(figsize=(7.2 * n + 2.4, 11.5 if pictures else 8), layout="constrained")
    subfigs = np.atleast_1d(fig.subfigures(1, n, wspace=0.03))
    rows = [0.9, 1, 1] if pictures else [1, 1]
    time_axes = []
    for sub, (name, df) in zip(subfigs, frames.items()):
        grid = sub.add_gridspec(len(rows), 4, height_ratios=rows)
        title = titles[name]
        if df is not None and cfg is not None and column(df, "t")[-1] < cfg.duration - 0.01:
            title += f" — the run ended at t = {column(df, 't')[-1]:.2f} s (diverged or fell)"
        sub.suptitle(wrap(title, 70), fontsize=11, color="tab:red" if title != titles[name]
                     else "black")
        r = 0
        if pictures:
            fn_max = max(_fn_scale(df, f) for f in FEET) if df is not None else 1.0
            for i, foot in enumerate(FEET):  # one scale per variant: its own loads
                ax = sub.add_subplot(grid[0, i])
                if df is None:
                    P.no_data(ax)
                else:
                    cone_picture(ax, df, foot, cfg, fn_max)
                if i == 0:
                    ax.set_ylabel("f_n [N]")
            r = 1
        cone_ax = sub.add_subplot(grid[r, :])
        slip_ax = sub.add_subplot(grid[r + 1, :], sharex=cone_ax)
        cone_ax.set_title("friction-cone usage (measured: solid, QP: dashed)")
        slip_ax.set_title("slip of the stance feet (integrated sliding velocity)")
        if df is None:
            P.no_data(cone_ax), P.no_data(slip_ax)
        else:
            P.cone_usage_panel(cone_ax, df)
            slip_panel(slip_ax, df)
        time_axes.append((cone_ax, slip_ax))
    for row in zip(*time_axes):
        P.share_ylim(row)
    has_push = any(df is not None and push_mask(df).any() for df in frames.values())
    handles = P.cone_legend(has_push)
    if pictures:
        _, _, friction, mu = slope_frame(cfg)
        handles += [Patch(fc=CONE_COLOR, alpha=0.3, ec=CONE_COLOR,
                          label=f"friction cone (μ = {friction:g})"),
                    Line2D([], [], color=CONE_COLOR, ls="--", label=f"QP's cone (μ = {mu:g})"),
                    Line2D([], [], color="0.55", lw=0.8, label="contact force history"),
                    Line2D([], [], color=P.GRF_COLOR, lw=2, label="at max usage (red: outside)"),
                    Line2D([], [], color=P.GRF_COLOR, marker="o", ls="", label="at the end")]
    time_axes[-1][0].legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0),
                            borderaxespad=0, fontsize=8)
    return fig


@figure("fig10", snapshots=True)
def plot_fig10(frames: P.Frames, titles: dict[str, str], cfg: Any = None) -> Figure:
    """Fig. 10: per foot, the contact force against its friction cone; cone usage and slip
    over time; (a) without, (b) with the constrained-space controller."""
    return cone_figure(frames, titles, cfg, pictures=True)


@figure("fig11", snapshots=True)
def plot_fig11(frames: P.Frames, titles: dict[str, str], cfg: Any = None) -> Figure:
    """Fig. 11(a): pushes on the slope: forces in the cones, cone usage, slip, pushes."""
    fig = cone_figure(frames, titles, cfg, pictures=True)
    return fig
