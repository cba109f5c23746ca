"""Config overrides (dotted --set keys) and variants (merge, names, lists)."""

from __future__ import annotations

import copy

import pytest

from pidexp.config import apply_overrides, select_variant, variant_configs
from pidexp.errors import ExperimentError
from _configs import FULL, load, error_of


# ----------------------------------------------------------------------------- overrides


def test_overrides_set_nested_keys_and_list_items():
    cfg = load(FULL, [
        "duration=5",
        "controller.mu=0.3",
        "controller.torso.stiffness=[1, 2, 3, 4, 5, 6]",
        "disturbances.0.force=[0, -50, 0]",
        "disturbances.1.force.2=7",
        "disturbances.2={start: 4.5, duration: 0.2}",
        "stance.swing_leg=null",
        "variants.with_fx.controller.mu=0.5",
    ])
    assert cfg.duration == 5.0 and cfg.controller.mu == 0.3
    assert cfg.controller.torso.stiffness == (1, 2, 3, 4, 5, 6)
    assert cfg.disturbances[0].force == (0, -50, 0)
    assert cfg.disturbances[1].force == (0, 0, 7)
    assert cfg.disturbances[2].start == 4.5
    assert cfg.stance.swing_leg is None
    assert variant_configs(cfg)["with_fx"].controller.mu == 0.5
    assert variant_configs(cfg)["without_fx"].controller.mu == 0.3


def test_overrides_create_missing_sections_and_variants():
    data = apply_overrides({"name": "t"}, [
        "controller.gravity_comp.start=0.5",
        "variants.low.sim.friction=0.3",
        "disturbances.0.start=1",
    ])
    assert data["controller"] == {"gravity_comp": {"start": 0.5}}
    assert data["variants"] == {"low": {"sim": {"friction": 0.3}}}
    assert data["disturbances"] == [{"start": 1}]


def test_variant_list_override_starts_from_the_base_list():
    cfg = load(FULL, ["variants.with_fx.disturbances.0.force.1=-80"])
    pushes = variant_configs(cfg)["with_fx"].disturbances
    assert [p.force for p in pushes] == [(0, -80, 0), (0, 0, 0)]
    assert [p.start for p in pushes] == [1.0, 3.0]
    assert cfg.disturbances[0].force == (0, 80, 0)


def test_overrides_do_not_mutate_input():
    data = {"name": "t", "controller": {"mu": 0.6}}
    apply_overrides(data, ["controller.mu=0.1"])
    assert data == {"name": "t", "controller": {"mu": 0.6}}


@pytest.mark.parametrize(
    "override, expected",
    [
        ("contrl.mu=1", "unknown key 'contrl' (did you mean 'control'?)"),
        ("controller.mux=1", "controller.mux: unknown key 'mux' (did you mean 'mu'?)"),
        ("variants.with_fx.controller.mux=1", "unknown key 'mux' (did you mean 'mu'?)"),
        ("disturbances.5.start=1", "must be an index 0..2"),
        ("disturbances.x.start=1", "must be an index"),
        ("duration.x=1", "duration is 6.0, not a mapping"),
        ("controller.mu", "expected dotted.key=value"),
        ("=3", "expected dotted.key=value"),
        ("controller..mu=1", "empty part"),
        ("controller.mu=[1, 2", "not valid YAML"),
        ("controller.mu=-1", "--set controller.mu=-1: controller.mu: -1: must be > 0"),
        ("variants.with_fx.controller.mu=0", "variants.with_fx.controller.mu: 0: must be > 0"),
    ],
)
def test_bad_overrides(override, expected):
    data = {**FULL, "duration": 6.0}
    assert expected in error_of(data, [override])


# ----------------------------------------------------------------------------- variants


def test_variant_configs_merge_and_name():
    cfg = load(FULL)
    configs = variant_configs(cfg)
    assert list(configs) == ["without_fx", "with_fx"]
    off, on = configs["without_fx"], configs["with_fx"]
    assert off.controller.use_fext_hat is False and on.controller.use_fext_hat is True
    assert off.variant == "without_fx" and off.variants == {} and off.name == "push_test"
    assert off.controller.gravity_comp.start == 0.5  # deep merge keeps the base's siblings
    assert off.expect == cfg.expect


def test_no_variants_is_default():
    cfg = load({"name": "t"})
    assert variant_configs(cfg) == {"default": cfg}
    assert select_variant(cfg, "default") is cfg


def test_select_variant_names_the_available_ones():
    cfg = load(FULL)
    assert select_variant(cfg, "with_fx").variant == "with_fx"
    with pytest.raises(ExperimentError) as info:
        select_variant(cfg, "with_fz")
    assert "with_fz" in str(info.value) and "without_fx, with_fx" in str(info.value)


def test_variant_lists_replace_the_base_list():
    data = copy.deepcopy(FULL)
    data["variants"]["with_fx"] = {"disturbances": [{"start": 0.5, "duration": 0.1}]}
    pushes = variant_configs(load(data))["with_fx"].disturbances
    assert len(pushes) == 1 and pushes[0].start == 0.5
