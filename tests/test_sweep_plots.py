"""What the shipped studies' plots are built from: the colour scale, the title."""

from pathlib import Path

import matplotlib.pyplot as plt
import pytest

from pidexp.analysis.comparison import number
from pidexp.config.loading import load_config
from pidexp.figures.claim_map import map_figure
from pidexp.figures.sweep import color_range, figure_configs, sweep_figure
from pidexp.io import read_csv_rows
from pidexp.orchestration.sweep import plan_sweep

ROOT = Path(__file__).resolve().parents[1]


def _plan(study: str, tmp_path: Path, grid=()):
    return plan_sweep(ROOT / "configs" / "ablations" / f"{study}.yaml", grid,
                      out=tmp_path / study)


def _rows(study: str) -> list[dict]:
    return read_csv_rows(ROOT / "results" / "ablations" / study / "sweep.csv")


def test_push_sweep_colour_scale_ends_at_the_data_and_the_claim(tmp_path: Path) -> None:
    plan, rows = _plan("push_sweep", tmp_path), _rows("push_sweep")
    fig = sweep_figure(plan, rows)
    norms = {(c.norm.vmin, c.norm.vmax) for ax in fig.axes for c in ax.collections
             if c.get_array() is not None and len(c.get_array())}
    plt.close(fig)
    top = max(number(r, "cone_max_measured") for r in rows)
    claim = [e.value for e in plan.cfg.expect if e.metric == "cone_max_measured"]
    assert claim == [1.0] and top == pytest.approx(1.0, abs=1e-6)
    assert norms == {(0.0, max(top, 1.0))}


def test_colour_range_takes_the_larger_of_data_and_threshold() -> None:
    plan_expect = [type("Claim", (), {"metric": "cone_max_measured", "value": 1.0})()]
    low = [{"cone_max_measured": "0.4"}, {"cone_max_measured": "0.7"}]
    high = low + [{"cone_max_measured": "1.3"}, {"cone_max_measured": ""}]
    assert color_range(low, "cone_max_measured", plan_expect) == (0.0, 1.0)
    assert color_range(high, "cone_max_measured", plan_expect) == (0.0, 1.3)
    assert color_range(low, "cone_max_measured", []) == (0.0, 0.7)


def test_seeds_title_says_the_grid_that_ran(tmp_path: Path) -> None:
    rows = _rows("rough_terrain_seeds")
    own = sweep_figure(_plan("rough_terrain_seeds", tmp_path), rows)
    other = sweep_figure(_plan("rough_terrain_seeds", tmp_path / "b",
                               ["terrain.seed=16,17,18"]), rows)
    titles = own.get_suptitle(), other.get_suptitle()
    plt.close(own)
    plt.close(other)
    assert titles[0] == "rough_terrain_seeds — Fig. 9's walk on five further block fields"
    assert "five" not in titles[1]
    assert titles[1].startswith("rough_terrain_seeds — run over terrain.seed = 16, 17, 18 (--grid)")


def _stars(fig) -> list[set]:
    """The star marks of each map panel (the legend's panel draws no patch)."""
    return [{(float(a), float(b)) for a, b in _stars_of(ax)} for ax in fig.axes if ax.patches]


def _legend_text(fig) -> str:
    return " ".join(t.get_text() for ax in fig.axes for t in ax.texts if "claims of" in t.get_text())


def test_fig11a_map_stars_the_figure_pushes_at_its_friction() -> None:
    source = ROOT / "configs" / "ablations" / "fig11a_map.yaml"
    cfg, rows = load_config(source), _rows("fig11a_map")
    fig = map_figure(cfg, rows, figure_configs(str(source)))
    stars = _stars(fig)
    inside = [ax.get_xlim()[0] <= a <= ax.get_xlim()[1] and ax.get_ylim()[0] <= b <= ax.get_ylim()[1]
              for ax in fig.axes for a, b in _stars_of(ax)]
    legend = _legend_text(fig)
    plt.close(fig)
    # the figure pushes 50 N (push_50N) and 15 N (push_15N) up, down and across, friction 0.5
    assert stars == [{(50.0, 0.5), (15.0, 0.5)}] * 3
    assert inside and all(inside)
    assert "the stars: the figure's own points" in legend
    # the map's own push (0 N, a placeholder for its grid) is outside: no star, and it says so
    bare = map_figure(cfg, rows)
    assert _stars(bare) == [set()] * 3
    assert "no star: the figure's own point lies outside the map's axes" in _legend_text(bare)
    plt.close(bare)


def _stars_of(ax) -> list[tuple]:
    return [(a, b) for line in ax.lines if line.get_marker() == "*"
            for a, b in zip(line.get_xdata(), line.get_ydata())]


def test_fig10_map_star_stays_at_the_figure_point() -> None:
    source = ROOT / "configs" / "ablations" / "fig10_map.yaml"
    fig = map_figure(load_config(source), _rows("fig10_map"), figure_configs(str(source)))
    stars, legend = _stars(fig), _legend_text(fig)
    plt.close(fig)
    assert stars == [{(0.38, 15.0)}, {(0.38, 0.0)}]
    assert "the star: the figure's own point" in legend
