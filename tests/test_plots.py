"""plot_experiment draws non-blank PNGs from variant CSVs with every column."""

from types import SimpleNamespace

import matplotlib.image as mpimg
import numpy as np
import pandas as pd
import pytest

from pidexp.figures import FIGURES, plot_experiment
from pidexp.figures.panels import support_polygon
from pidexp.analysis.verdict import evaluate

DT = 0.01
FEET = {"LF": (0.34, 0.22), "RF": (0.34, -0.22), "LH": (-0.34, 0.22), "RH": (-0.34, -0.22)}
JOINTS = [f"{leg}_{j}" for leg in FEET for j in ("HAA", "HFE", "KFE")]
MU = 0.8


def push_run(cone_peak: float, pred_peak: float, duration=6.0, push=(2.0, 5.0), force=80.0):
    """A standing robot pushed along +y: torso drifts, left feet's cones fill up."""
    t = np.arange(0.0, duration, DT)
    n = len(t)
    on = (t >= push[0]) & (t < push[1])
    fext_y = np.where(on, force, 0.0)
    response = np.zeros(n)  # first-order drift of the torso under the push [m]
    for i in range(1, n):
        response[i] = response[i - 1] + DT / 0.15 * (0.05 * on[i] - response[i - 1])
    cols: dict[str, object] = {"t": t}
    for a, v in zip(["x", "y", "z", "roll", "pitch", "yaw"], [0.0, 0.0, 0.45, 0.0, 0.0, 0.0]):
        cols[f"base_{a}"] = np.full(n, v)
    cols["base_y"] = response
    cols["base_x"] = 0.1 * response
    cols["base_roll"] = -0.2 * response
    for a, v in zip("xyz", [0.0, 0.0, 0.45]):
        cols[f"torso_des_{a}"] = np.full(n, v)
    cols["swing_leg"] = [""] * n
    for a in "xyz":
        cols[f"swing_{a}"] = cols[f"swing_des_{a}"] = np.full(n, np.nan)
    fill = response / 0.05
    for (foot, (x, y)), share in zip(FEET.items(), (1.0, 0.45, 0.85, 0.35)):
        left = y > 0
        peak, pred = share * cone_peak, share * pred_peak
        fn = 85.0 + (-15.0 if left else 15.0) * fill
        cone = 0.04 + (peak - 0.04) * fill
        cone_pred = 0.04 + (pred - 0.04) * fill
        cols[f"stance_{foot}"] = np.ones(n, int)
        for a, v in zip("xyz", [x, y, 0.0]):
            cols[f"foot_{foot}_{a}"] = np.full(n, v)
        for name, usage in (("grf", cone), ("grf_pred", cone_pred)):
            cols[f"{name}_{foot}_x"] = 0.2 * usage * MU * fn
            cols[f"{name}_{foot}_y"] = -usage * MU * fn
            cols[f"{name}_{foot}_z"] = fn
        cols[f"cone_{foot}"] = cone
        cols[f"cone_pred_{foot}"] = cone_pred
        cols[f"contact_{foot}"] = np.ones(n, int)
    for a, v in zip("xyz", [0.0 * fext_y, fext_y, 0.0 * fext_y]):
        cols[f"fext_{a}"] = v
        cols[f"fext_hat_{a}"] = np.convolve(v, np.ones(20) / 20)[:n]
    for j in JOINTS:
        cols[f"tau_{j}"] = np.full(n, 5.0)
    cols.update(tau_base_norm=np.full(n, 1e-9), gravity_comp=np.ones(n),
                f_motion_norm=np.abs(response) * 1500, fext_hat_norm=np.abs(cols["fext_hat_y"]),
                gravity_norm=np.full(n, 340.0), qp_status=["solved"] * n,
                qp_us=np.full(n, 150.0), tick_us=np.full(n, 400.0))
    df = pd.DataFrame(cols)
    df.loc[(t > 3.0) & (t < 3.1), "cone_LF"] = np.nan  # blanks must not break the plot
    return df


def experiment(tmp_path, figure, name="fig04_push"):
    runs = {"without_fx": push_run(0.99, 0.55), "with_fx": push_run(0.62, 0.6)}
    dirs = {}
    for variant, df in runs.items():
        dirs[variant] = tmp_path / name / variant
        dirs[variant].mkdir(parents=True)
        df.to_csv(dirs[variant] / "timeseries.csv", index=False)
    cfg = SimpleNamespace(
        name=name, figure=figure,
        description="Contact-force QP without / with the estimated external force F̂_x (Fig. 4)",
        expect=[SimpleNamespace(metric="cone_max_measured", variant="with_fx", op="<", value=1.0,
                                other=None, known_failure=None, description="")],
    )
    return tmp_path / name, cfg, dirs


def assert_sane_png(path, min_w=500, min_h=400):
    assert path.is_file()
    image = mpimg.imread(path)
    h, w = image.shape[:2]
    assert w >= min_w and h >= min_h
    assert w <= 4000 and h <= 4000
    assert image[..., :3].std() > 0.05  # not blank


@pytest.mark.parametrize("figure", ["fig04", "timeseries", "fig99_unknown", None])
def test_plot_experiment_writes_a_png(tmp_path, figure):
    exp_dir, cfg, dirs = experiment(tmp_path, figure)
    path = plot_experiment(exp_dir, cfg, dirs)
    assert path == exp_dir / "fig04_push.png"
    assert_sane_png(path)


def test_fig04_with_verdict_in_titles(tmp_path):
    exp_dir, cfg, dirs = experiment(tmp_path, "fig04")
    metrics = {"with_fx": {"status": "complete", "cone_max_measured": 0.62},
               "without_fx": {"status": "complete", "cone_max_measured": 0.99}}
    path = plot_experiment(exp_dir, cfg, dirs, verdict=evaluate(cfg, metrics))
    assert_sane_png(path)


def test_missing_variant_timeseries_still_plots(tmp_path):
    exp_dir, cfg, dirs = experiment(tmp_path, "fig04")
    (dirs["with_fx"] / "timeseries.csv").unlink()
    assert_sane_png(plot_experiment(exp_dir, cfg, dirs))


def test_figures_registry():
    assert {"fig04", "timeseries"} <= set(FIGURES)


def test_support_polygon_is_the_convex_hull():
    square = [np.array(p) for p in [(1, 1), (-1, -1), (1, -1), (-1, 1), (0, 0)]]
    hull = support_polygon(square)
    assert len(hull) == 4 and {tuple(p) for p in hull} == {(1, 1), (-1, -1), (1, -1), (-1, 1)}
