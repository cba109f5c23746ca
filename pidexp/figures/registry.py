"""The figure registry: ``cfg.figure`` -> the function that draws it, and `plot_experiment`.

A figure function takes ``(frames, titles, cfg)``: ``{variant: DataFrame | None}``
(None: the run left no timeseries), ``{variant: panel title}`` and the experiment's
config, and returns a matplotlib Figure. It registers with the decorator::

    @figure("fig05")
    def plot_fig05(frames, titles, cfg): ...

``snapshots=True`` adds a column of the variants' rendered snapshots on the right
(the paper shows the robot). A config without a known ``figure:`` gets
``timeseries``. `pidexp.figures` imports every figure module, so importing it fills
`FIGURES`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import pandas as pd
from matplotlib.figure import Figure

from pidexp.errors import ExperimentError
from pidexp.figures.panels import DPI, STYLE, Frames

FigureFunction = Callable[[Frames, dict[str, str], Any], Figure]
FIGURES: dict[str, FigureFunction] = {}
"""figure name -> figure function, filled by @figure."""
SNAPSHOT_FIGURES: set[str] = set()
"""Figures that show the variants' rendered snapshots beside the plots."""
DEFAULT_FIGURE = "timeseries"


def figure(*names: str, snapshots: bool = False) -> Callable[[FigureFunction], FigureFunction]:
    """Decorator: the function draws the figures `names` (``cfg.figure``)."""

    def register(draw: FigureFunction) -> FigureFunction:
        for name in names:
            if FIGURES.get(name, draw) is not draw:
                raise ValueError(f"figure {name!r} registered twice ({FIGURES[name]}, {draw})")
            FIGURES[name] = draw
            if snapshots:
                SNAPSHOT_FIGURES.add(name)
        return draw

    return register


def plot_experiment(exp_dir: str | Path, cfg: Any, variant_dirs: dict[str, Path],
                    verdict: Any = None) -> Path:
    """Draw the figure named by ``cfg.figure`` into ``exp_dir/<cfg.name>.png``.

    `verdict` (optional, a `pidexp.analysis.verdict.Verdict`) puts each variant's outcome
    in its panel titles.
    """
    frames = {name: read_timeseries(Path(d)) for name, d in variant_dirs.items()}
    titles = {name: variant_title(name, verdict) for name in frames}
    draw = FIGURES.get(getattr(cfg, "figure", None) or "", FIGURES[DEFAULT_FIGURE])
    path = Path(exp_dir) / f"{cfg.name}.png"
    path.parent.mkdir(parents=True, exist_ok=True)
    with plt.rc_context(STYLE):
        fig = draw(frames, titles, cfg)
        if getattr(cfg, "figure", None) in SNAPSHOT_FIGURES:
            add_snapshots(fig, variant_dirs)
        heading = cfg.name + (f" — {cfg.description}" if getattr(cfg, "description", "") else "")
        fig.suptitle(heading, fontsize=12, fontweight="bold")
        fig.savefig(path, dpi=DPI)
        plt.close(fig)
    return path


def snapshot_time(path: Path) -> float:
    """[s] the simulated time in a ``snapshot_<t>.png`` name (in time order, not by text:
    6.00 before 12.00)."""
    try:
        return float(path.stem.removeprefix("snapshot_"))
    except ValueError:
        return math.inf


def add_snapshots(fig: Figure, variant_dirs: dict[str, Path]) -> None:
    """A column of the variants' rendered snapshots (``snapshot_*.png``, pidexp.tools.render) to
    the right of the plots, as the paper's figures show the robot; nothing when none exist."""
    shots = [(name, path) for name, d in variant_dirs.items()
             for path in sorted(Path(d).glob("snapshot_*.png"), key=snapshot_time)]
    if not shots:
        return
    images = [plt.imread(path) for _, path in shots]
    width, height = fig.get_size_inches()
    aspect = max(im.shape[1] / im.shape[0] for im in images)
    strip = min(0.5 * width, 0.94 * height / len(shots) * aspect)
    fig.set_size_inches(width + strip, height)
    left = width / (width + strip)
    engine = fig.get_layout_engine()
    if engine is not None and hasattr(engine, "set") and "rect" in engine.get():
        engine.set(rect=(0, 0, left, 1))
    else:
        fig.subplots_adjust(right=left * 0.95)
    cell = 0.94 / len(shots)
    for i, ((name, path), image) in enumerate(zip(shots, images)):
        ax = fig.add_axes((left, 0.94 - (i + 1) * cell, 1 - left, cell * 0.93))
        ax.imshow(image)
        ax.set_axis_off()
        ax.set_title(f"{name}: rendered at t = {path.stem.removeprefix('snapshot_')} s",
                     fontsize=10)


def read_timeseries(run_dir: Path) -> pd.DataFrame | None:
    """A variant's timeseries, or None when the run left none (or an empty one)."""
    path = run_dir / "timeseries.csv"
    if not path.is_file():
        return None
    try:
        df = pd.read_csv(path, low_memory=False)  # a text column blank for a while: one type
    except pd.errors.EmptyDataError:
        return None
    except (OSError, ValueError) as exc:  # ValueError: pandas' ParserError, UnicodeDecodeError
        raise ExperimentError(f"{path}: not a readable timeseries: {_one_line(exc)}") from None
    if len(df) and "t" not in df:
        raise ExperimentError(f"{path}: not a timeseries of pidexp (no column 't')")
    return df if len(df) else None


def _one_line(exc: Exception) -> str:
    return " ".join(str(exc).split())[:160]


def variant_title(name: str, verdict: Any) -> str:
    outcome = verdict.variant_outcome(name) if verdict is not None else None
    return f"{name} — {outcome}" if outcome else name
