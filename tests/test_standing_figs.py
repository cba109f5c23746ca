"""The standing experiments (Figs. 5-8, 10, 11a): each config loads and runs its short
CI horizon without NaN; the random pushes of Fig. 8 are seeded."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pidexp.sim.pushes import all_disturbances, expand_random_pushes
from pidexp.config import RandomPushesConfig, load_config, quick, variant_configs
from pidexp.orchestration.runner import run_variant

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
STANDING = ["fig05_gravity_ramp", "fig06_stiffness_ellipsoid", "fig07_hierarchical_push",
            "fig08_random_interaction", "fig10_slope_stand", "fig11_slope_interaction"]


@pytest.mark.parametrize("name", STANDING)
def test_config_loads_with_figure_and_expectations(name):
    cfg = load_config(CONFIGS / f"{name}.yaml")
    assert cfg.figure and cfg.expect
    assert any(e.metric.startswith("cone_max_measured") for e in cfg.expect)
    assert variant_configs(quick(cfg))


@pytest.mark.parametrize("name", STANDING)
def test_ci_horizon_runs_without_nan(name, tmp_path):
    """The first variant at the config's ci.duration (the full runs are `pidexp run`)."""
    cfg = quick(load_config(CONFIGS / f"{name}.yaml"))
    variant, resolved = next(iter(variant_configs(cfg).items()))
    result = run_variant(resolved, tmp_path / variant)
    assert result.status == "complete", result.metrics.get("reason")
    df = pd.read_csv(tmp_path / variant / "timeseries.csv")
    numeric = df[["base_x", "base_y", "base_z", "fext_hat_x", "gravity_norm"]].to_numpy(float)
    assert len(df) and np.isfinite(numeric).all()
    # a variant the figure claims slides (Fig. 10 without tau_c, at friction 0.38) may fall
    # with it; every other variant stands
    claims_slide = any(e.metric == "slip_max" and e.variant == variant and e.op == ">"
                       for e in cfg.expect)
    assert claims_slide or not result.metrics["fall"]


def spec(seed: int) -> RandomPushesConfig:
    return RandomPushesConfig(seed=seed, count=6, window=(1.0, 7.0), duration=(0.3, 0.6),
                              force=(15.0, 30.0), vertical=0.3,
                              targets=[{"body": "base"}, {"body": "RF_SHANK"}])


def test_random_pushes_same_seed_same_pushes():
    assert expand_random_pushes(spec(3)) == expand_random_pushes(spec(3))
    assert expand_random_pushes(spec(3)) != expand_random_pushes(spec(4))


def test_random_pushes_respect_their_ranges_and_do_not_overlap():
    pushes = expand_random_pushes(spec(5))
    assert len(pushes) == 6
    assert [p.body for p in pushes] == ["base", "RF_SHANK"] * 3
    for i, p in enumerate(pushes):
        magnitude = float(np.linalg.norm(p.force))
        assert 15.0 - 1e-9 <= magnitude <= 30.0 + 1e-9
        assert abs(p.force[2]) <= 0.3 * magnitude + 1e-9
        assert 0.3 - 1e-9 <= p.duration <= 0.6 + 1e-9
        assert 1.0 + i <= p.start and p.start + p.duration <= 2.0 + i + 1e-9


def test_fig08_config_expands_its_random_pushes():
    cfg = load_config(CONFIGS / "fig08_random_interaction.yaml")
    pushes = all_disturbances(cfg)
    assert len(pushes) == 8 and {p.body for p in pushes} == {"base", "RF_SHANK"}
