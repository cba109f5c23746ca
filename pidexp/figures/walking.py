"""Figures of the walks: Fig. 9 (random blocks), Fig. 11(b) (up the 15° slope), the walk up
the slope under pushes, the turn on the spot (panels in `pidexp.figures.walk_panels`).

One column per variant. Figs. 9, 11(b) and the lateral walk: the path seen from above
with the feet's touch-downs and the blocks, the feet's heights with every touch-down
marked by its kind, the knees' bends from straight, the swing foot's velocity error
against the touch-down threshold, and the stance feet's friction-cone usage. The walk
under pushes shows the pushes and their estimates in place of the velocity error; the
turn shows the torso's heading in place of the feet's heights.
"""

from __future__ import annotations

from typing import Any

import matplotlib.pyplot as plt
from matplotlib.figure import Figure

from pidexp.analysis.metrics import FALL_HEIGHT, FALL_TILT_DEG, column, fall_metrics
from pidexp.figures import panels as P
from pidexp.figures import walk_panels as W
from pidexp.figures.registry import figure
from pidexp.figures.standing import panel_title
from pidexp.sim.terrain import Terrain

ROWS = {  # figure: its rows (top to bottom)
    "walk": ("path", "heights", "knees", "verr", "cone"),
    "pushes": ("path", "heights", "knees", "pushes", "cone"),
    "turn": ("path", "yaw", "knees", "cone"),
}
HEIGHTS = {"path": 1.5, "heights": 1.0, "yaw": 1.0, "knees": 0.8, "verr": 0.8, "pushes": 0.9,
           "cone": 0.9}
TITLES = {
    "path": "torso path and touch-downs (top view)",
    "heights": "feet heights; touch-downs by kind",
    "yaw": "torso heading",
    "knees": "knee bends (0 = straight, singular)",
    "verr": "touch-down detection: swing-foot velocity error",
    "pushes": "pushes on the torso and the swing foot, and their estimates",
    "cone": "friction-cone usage of the stance feet (measured, MuJoCo)",
}


def draw_walk(frames: P.Frames, titles: dict[str, str], cfg: Any, kind: str) -> Figure:
    """The walk figure `kind` (a key of ROWS), one column per variant."""
    rows = ROWS[kind]
    n = len(frames)
    width = 8.0 if n <= 2 else 5.5  # [in] per variant: many variants, narrower columns
    fig, axes = plt.subplots(len(rows), n, figsize=(width * n + 2.8, 3.4 * sum(
        HEIGHTS[r] for r in rows)), squeeze=False, layout="constrained",
        gridspec_kw={"height_ratios": [HEIGHTS[r] for r in rows]})
    walk = getattr(cfg, "walk", None)
    threshold = walk.touchdown_threshold if walk is not None else None
    margin = walk.knee_margin if walk is not None else None
    terrain = Terrain.from_config(cfg.terrain) if cfg is not None else None
    for col, (name, df) in enumerate(frames.items()):
        ax = dict(zip(rows, axes[:, col]))
        panel_title(ax["path"], titles[name], TITLES["path"])
        for row in rows[1:]:
            ax[row].set_title(TITLES[row])
        if df is None:
            for a in axes[:, col]:
                P.no_data(a)
            continue
        fall_time = fall_metrics(df, FALL_HEIGHT, FALL_TILT_DEG, terrain)["fall_time"]
        seen = df  # the path seen from above: the walk, not the tumble after it
        if fall_time is not None:
            seen = df[column(df, "t") < W.view_end(df, fall_time)[0]]
        W.path_panel(ax["path"], seen if len(seen) > 1 else df, cfg)
        if kind == "turn":
            W.heading_arrows(ax["path"], seen if len(seen) > 1 else df)
            W.yaw_panel(ax["yaw"], df)
        else:
            W.heights_panel(ax["heights"], df)
        W.knee_panel(ax["knees"], df, margin)
        if "verr" in ax:
            W.verr_panel(ax["verr"], df, threshold)
        if "pushes" in ax:
            W.push_panel(ax["pushes"], df)
        W.cone_panel(ax["cone"], df)
        timed = [ax[r] for r in rows[1:]]
        if fall_time is not None:
            if "heights" in ax:
                W.view_until_fall(ax["path"], ax["heights"], df, fall_time)
            for a in timed:
                a.axvline(fall_time, color="k", lw=1.5)
                a.text(fall_time, a.get_ylim()[1], " fall", va="top", fontsize=9)
        for a in timed[:-1]:
            a.sharex(timed[-1])
    handles = W.legend_handles() + (W.push_legend() if kind == "pushes" else [])
    P.outside_legend(axes[0, -1], handles)
    return fig


@figure("fig09", "fig11b", snapshots=True)
def plot_walk(frames: P.Frames, titles: dict[str, str], cfg: Any = None) -> Figure:
    """Figs. 9 and 11(b) (and the lateral walk): path, feet heights and touch-downs, knees,
    detection, cone usage."""
    return draw_walk(frames, titles, cfg, "walk")


@figure("walk_pushes", snapshots=True)
def plot_walk_pushes(frames: P.Frames, titles: dict[str, str], cfg: Any = None) -> Figure:
    """The walk up the slope under pushes: path, feet heights, knees, pushes, cone usage."""
    return draw_walk(frames, titles, cfg, "pushes")


@figure("walk_turn", snapshots=True)
def plot_walk_turn(frames: P.Frames, titles: dict[str, str], cfg: Any = None) -> Figure:
    """The turn on the spot: feet tracks and headings from above, the heading, knees, cone."""
    return draw_walk(frames, titles, cfg, "turn")
