"""Fig. 4 (cone usage and the torso's ground projection) and the generic time-series
figure that every config without a known ``figure:`` gets."""

from __future__ import annotations

import textwrap
from typing import Any

import matplotlib.pyplot as plt
from matplotlib.figure import Figure

from pidexp.analysis.metrics import column, push_mask
from pidexp.figures.panels import (
    Frames,
    axis_legend,
    cone_legend,
    cone_usage_panel,
    fext_panel,
    ground_projection_panel,
    no_data,
    outside_legend,
    projection_legend,
    reference_tick,
    share_limits,
    share_ylim,
    torso_panel,
)
from pidexp.figures.registry import figure


@figure("fig04", snapshots=True)
def plot_fig04(frames: Frames, titles: dict[str, str], cfg: Any = None) -> Figure:
    """Fig. 4: friction-cone usage over time (top) and torso ground projection (bottom),
    one column per variant (paper: (a) without, (b) with F̂_x in the QP)."""
    fig, axes = plt.subplots(2, len(frames), figsize=(5.6 * len(frames) + 2.6, 9.5),
                             squeeze=False, gridspec_kw={"height_ratios": [1, 1.3]},
                             layout="constrained")
    for col, (name, df) in enumerate(frames.items()):
        top, bottom = axes[0, col], axes[1, col]
        title = textwrap.fill(titles[name], 80)  # a known failure's reason is long
        top.set_title(f"{title}\nfriction-cone usage of the stance feet")
        bottom.set_title(f"{name}\ntorso ground projection (top view)")
        if df is None:
            no_data(top), no_data(bottom)
            continue
        t_drawn = column(df, "t")[reference_tick(df)]
        bottom.set_title(f"{name}\ntorso ground projection (top view), "
                         f"feet and forces at t = {t_drawn:.2f} s")
        cone_usage_panel(top, df)
        ground_projection_panel(bottom, df)
    share_ylim(axes[0])
    share_limits(axes[1])
    has_push = any(df is not None and push_mask(df).any() for df in frames.values())
    outside_legend(axes[0, -1], cone_legend(has_push))
    outside_legend(axes[1, -1], projection_legend())
    return fig


@figure("timeseries")
def plot_timeseries(frames: Frames, titles: dict[str, str], cfg: Any = None) -> Figure:
    """Generic figure: torso position vs its target, cone usage, applied vs estimated push."""
    fig, axes = plt.subplots(3, len(frames), figsize=(5.6 * len(frames) + 2.6, 10),
                             squeeze=False, sharex="col", layout="constrained")
    for col, (name, df) in enumerate(frames.items()):
        axes[0, col].set_title(f"{titles[name]}\ntorso position relative to its first target")
        axes[1, col].set_title("friction-cone usage of the stance feet")
        axes[2, col].set_title("external force on the torso")
        if df is None:
            for ax in axes[:, col]:
                no_data(ax)
            continue
        torso_panel(axes[0, col], df)
        cone_usage_panel(axes[1, col], df)
        fext_panel(axes[2, col], df)
    for row in axes:
        share_ylim(row)
    has_push = any(df is not None and push_mask(df).any() for df in frames.values())
    outside_legend(axes[0, -1], axis_legend("actual", "desired"))
    outside_legend(axes[1, -1], cone_legend(has_push))
    outside_legend(axes[2, -1], axis_legend("applied", "estimated F̂_x"))
    return fig
