"""Config schema: defaults, YAML loading, overrides, variants, round-trip, errors."""

from __future__ import annotations

import copy
import math

import numpy as np
import pydantic
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pidexp.config import (
    ExperimentConfig,
    GravityCompConfig,
    apply_overrides,
    dump_config,
    load_config,
    load_config_dict,
    quick,
    select_variant,
    variant_configs,
    with_duration,
)
from pidexp.errors import ConfigError, ExperimentError
from _trees import key_paths

MINIMAL = "scenario: stand\n"

FULL = {
    "name": "push_test",
    "description": "a push with and without F_x",
    "scenario": "stand",
    "figure": "fig04",
    "duration": 4.0,
    "controller": {
        "mu": 0.6,
        "torso": {"stiffness": [[4, 1, 0, 0, 0, 0], [1, 4, 0, 0, 0, 0], [0, 0, 4, 0, 0, 0],
                                [0, 0, 0, 4, 0, 0], [0, 0, 0, 0, 4, 0], [0, 0, 0, 0, 0, 4]]},
        "gravity_comp": {"start": 0.5, "end": 1.0, "t_start": 1.0, "t_end": 2.0},
    },
    "terrain": {"kind": "blocks", "blocks": {"count": 3}},
    "stance": {"swing_leg": "LF"},
    "disturbances": [
        {"start": 1.0, "duration": 1.0, "force": [0, 80, 0]},
        {"start": 3.0, "duration": 0.5, "torque": [0, 0, 5]},
    ],
    "expect": [
        {"metric": "cone_max_measured", "variant": "with_fx", "op": "<", "value": 1.0},
        {"metric": "slip_max", "variant": "with_fx", "op": "<=", "other": "without_fx",
         "known_failure": "needs a longer push"},
    ],
    "variants": {
        "without_fx": {"controller": {"use_fext_hat": False}},
        "with_fx": {},
    },
    "ci": {"duration": 2.0},
}


def write(tmp_path, text, name="exp.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def load(data, overrides=()):
    return load_config_dict(copy.deepcopy(data), "test.yaml", overrides)


def error_of(data, overrides=()) -> str:
    with pytest.raises(ConfigError) as info:
        load(data, overrides)
    message = str(info.value)
    assert len(message.splitlines()) == 1
    return message


# ----------------------------------------------------------------------------- defaults


def test_minimal_file_gets_documented_defaults(tmp_path):
    cfg = load_config(write(tmp_path, MINIMAL, "fig99_stand.yaml"))
    assert cfg.name == "fig99_stand"
    assert cfg.duration == 6.0
    assert cfg.variant is None and cfg.variants == {} and cfg.disturbances == ()
    assert (cfg.sim.dt, cfg.sim.friction, cfg.sim.noslip_iterations) == (0.0005, 0.8, 20)
    assert cfg.control.dt == 0.0025
    assert cfg.terrain.kind == "flat" and cfg.terrain.blocks.region == (0.5, 3.0, -0.6, 0.6)
    assert cfg.controller.mu == 0.6 and cfg.controller.epsilon == 1e-10
    assert cfg.controller.use_fext_hat is True and cfg.controller.nullspace == "consistent"
    assert cfg.stance.swing_lift == (0.0, 0.0, 0.10)
    assert cfg.ci.duration == 2.0


def test_gains_are_numpy_matrices():
    cfg = load({"name": "g"})
    torso_k = np.diag([1500, 1500, 2000, 400, 400, 300])
    np.testing.assert_array_equal(cfg.controller.torso.K(), torso_k)
    np.testing.assert_array_equal(cfg.controller.swing.D(), 40 * np.eye(3))
    full = load(FULL).controller.torso.K()
    assert full.shape == (6, 6) and full[0, 1] == 1.0


def test_gravity_comp_ramp():
    ramp = GravityCompConfig(start=0.2, end=1.0, t_start=1.0, t_end=3.0)
    assert ramp.scale(0.0) == pytest.approx(0.2)
    assert ramp.scale(2.0) == pytest.approx(0.6)
    assert ramp.scale(3.0) == pytest.approx(1.0)
    assert ramp.scale(10.0) == pytest.approx(1.0)
    step = GravityCompConfig(start=0.0, end=1.0, t_start=1.0, t_end=1.0)
    assert step.scale(0.999) == 0.0 and step.scale(1.0) == 1.0


def test_configs_are_frozen():
    cfg = load({"name": "f"})
    with pytest.raises(pydantic.ValidationError):
        cfg.duration = 1.0  # type: ignore[misc]


def test_yaml_exponent_without_dot_is_a_number(tmp_path):
    cfg = load_config(write(tmp_path, "controller:\n  epsilon: 1e-8\n"))
    assert cfg.controller.epsilon == 1e-8


# ----------------------------------------------------------------------------- files


@pytest.mark.parametrize(
    "text, expected",
    [
        ("", "empty"),
        ("# only a comment\n", "empty"),
        ("- a\n- b\n", "top level is list"),
        ("just a string\n", "top level is str"),
        ("sim: [1, 2\n", "not valid YAML"),
        ("sim: {dt: 0.001}\nsim: {dt: 0.002}\n", "duplicate key 'sim'"),
        ("\x00\x01binary", "not valid YAML"),
        ("x: !!python/object:os.system {}\n", "not valid YAML"),
    ],
)
def test_bad_files_give_one_line(tmp_path, text, expected):
    path = write(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        load_config(path)
    message = str(info.value)
    assert len(message.splitlines()) == 1 and str(path) in message and expected in message


def test_missing_file_and_folder(tmp_path):
    with pytest.raises(ConfigError, match="no such file"):
        load_config(tmp_path / "nope.yaml")
    with pytest.raises(ConfigError, match="is a folder"):
        load_config(tmp_path)


# ----------------------------------------------------------------------------- bad values


BAD = [
    ({"contol": {}}, "test.yaml: contol: unknown key 'contol' (did you mean 'control'?)"),
    ({"controller": {"muu": 1.0}}, "controller.muu: unknown key 'muu' (did you mean 'mu'?)"),
    ({"zzzz": 1}, "zzzz: unknown key 'zzzz' (allowed: ci, control"),
    ({"duration": 0}, "duration: 0: must be > 0"),
    ({"sim": {"dt": -0.001}}, "sim.dt: -0.001: must be > 0"),
    ({"sim": {"dt": float("nan")}}, "sim.dt: nan: must be a finite number"),
    ({"sim": {"friction": float("inf")}}, "sim.friction: inf: must be a finite number"),
    ({"sim": {"friction": 0.0}}, "sim.friction: 0.0: must be > 0"),
    ({"control": {"dt": 0.0012}}, "control.dt: 0.0012: must be a whole multiple of sim.dt"),
    ({"control": {"dt": 0.0001}}, "control.dt: 0.0001: must be a whole multiple of sim.dt"),
    ({"controller": {"mu": 0}}, "controller.mu: 0: must be > 0"),
    ({"controller": {"friction_margin": 1.0}}, "controller.friction_margin: 1.0: must be < 1"),
    ({"controller": {"friction_margin": -0.1}}, "controller.friction_margin: -0.1: must be >= 0"),
    ({"controller": {"use_fext_hat": "yes"}},
     "controller.use_fext_hat: 'yes': must be true or false"),
    ({"controller": {"pyramid": "round"}}, "controller.pyramid: 'round': must be one of"),
    ({"terrain": {"slope_deg": 90}}, "terrain.slope_deg: 90: must be < 90"),
    ({"terrain": {"slope_deg": -1}}, "terrain.slope_deg: -1: must be >= 0"),
    ({"terrain": {"kind": "hills"}},
     "terrain.kind: 'hills': must be one of 'flat', 'slope' or 'blocks'"),
    ({"terrain": {"blocks": {"height": [0.1, 0.05]}}},
     "terrain.blocks.height: [0.1, 0.05]: must be [min, max]"),
    ({"controller": {"gravity_comp": {"start": 1.5}}},
     "controller.gravity_comp.start: 1.5: must be <= 1"),
    ({"controller": {"gravity_comp": {"end": -0.5}}},
     "controller.gravity_comp.end: -0.5: must be >= 0"),
    ({"controller": {"gravity_comp": {"t_start": 2.0, "t_end": 1.0}}},
     "controller.gravity_comp.t_end: 1.0: must be >= t_start (2.0)"),
    ({"controller": {"torso": {"stiffness": [1, 2, 3]}}},
     "controller.torso.stiffness: [1, 2, 3]: must be a list of 6 non-negative numbers"),
    ({"controller": {"swing": {"stiffness": [1, -2, 3]}}},
     "controller.swing.stiffness: [1, -2, 3]"),
    ({"controller": {"swing": {"damping": [1, float("nan"), 3]}}},
     "controller.swing.damping: [1, nan, 3]"),
    ({"controller": {"swing": {"damping": [[1, 0, 0], [0.5, 1, 0], [0, 0, 1]]}}}, "not symmetric"),
    ({"controller": {"swing": {"stiffness": [[1, 2, 0], [2, 1, 0], [0, 0, 1]]}}},
     "negative eigenvalue"),
    ({"controller": {"swing": {"damping": [[1, 0], [0, 1]]}}},
     "symmetric positive semi-definite 3x3"),
    ({"stance": {"swing_leg": "XY"}},
     "stance.swing_leg: 'XY': must be one of 'LF', 'RF', 'LH' or 'RH'"),
    ({"disturbances": [{"start": 6.0, "duration": 1.0}]},
     "disturbances.0.start: 6.0: must be < duration (6.0)"),
    ({"disturbances": [{"start": 1.0, "duration": 0.0}]},
     "disturbances.0.duration: 0.0: must be > 0"),
    ({"disturbances": [{"start": 1.0, "duration": 1.0, "force": [0, 80]}]},
     "disturbances.0.force: [0, 80]: must be a list of 3 numbers"),
    ({"disturbances": [{"start": 1.0, "duration": 1.0, "offset": [0, 0, 0, 0]}]},
     "disturbances.0.offset"),
    ({"disturbances": [{"duration": 1.0}]}, "disturbances.0.start: missing: required key"),
    ({"expect": [{"metric": "m", "op": "!=", "value": 1}]}, "expect.0.op: '!=': must be one of"),
    ({"expect": [{"metric": "m", "op": "<"}]},
     "expect.0.value: None: give exactly one of value or other"),
    ({"expect": [{"metric": "m", "op": "<", "value": 1, "known_failure": 7}]},
     "expect.0.known_failure: 7: must be a string"),
    ({"expect": [{"metric": "m", "op": "<", "value": 1, "other": "a"}]},
     "give exactly one of value or other"),
    ({"name": "a/b"}, "name: 'a/b': must be a folder name"),
    ({"variants": {"a": {}}, "expect": [{"metric": "m", "op": "<", "value": 1}]},
     "expect.0.variant: None: must be one of ['a']"),
    ({"variants": {"a": {}}, "expect": [{"metric": "m", "variant": "b", "op": "<", "value": 1}]},
     "expect.0.variant: 'b': must be one of ['a']"),
    ({"variants": {"a": {}}, "expect": [{"metric": "m", "variant": "a", "op": "<", "other": "c"}]},
     "expect.0.other: 'c': must be one of ['a']"),
    ({"variants": {"a": {"controller": {"mu": -1}}}}, "variants.a.controller.mu: -1: must be > 0"),
    ({"variants": {"a": {"controler": {}}}},
     "variants.a.controler: unknown key 'controler' (did you mean"),
    ({"variants": {"a": {"variants": {}}}}, "variants.a.variants: {}: cannot be set by a variant"),
    ({"variants": {"a.b": {}}}, "variants.'a.b': 'a.b': variant names use up to 100 letters"),
    ({"variants": {"a": []}}, "variants.a: []: must be a mapping"),
]


@pytest.mark.parametrize("data, expected", BAD, ids=[b[1][:40] for b in BAD])
def test_bad_values_name_key_value_and_rule(data, expected):
    message = error_of({"name": "t", **data})
    assert message.startswith("test.yaml: ")
    assert expected in message


def test_several_errors_still_one_line():
    message = error_of({"name": "t", "sim": {"dt": -1, "friction": -1}})
    assert "sim.dt" in message and "(and 1 more)" in message


@pytest.mark.parametrize("dt", [0.0005, 0.001, 0.0025, 0.0035, 0.01])
def test_whole_multiples_of_sim_dt_are_accepted(dt):
    assert load({"name": "t", "control": {"dt": dt}}).control.dt == dt


def test_psd_matrix_within_tolerance_is_accepted():
    k = [[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 0.0]]  # eigenvalues 2, 0, 0
    cfg = load({"name": "t", "controller": {"swing": {"stiffness": k, "damping": k}}})
    np.testing.assert_array_equal(cfg.controller.swing.K(), np.array(k))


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


# ----------------------------------------------------------------------------- dump, quick


def test_dump_round_trips(tmp_path):
    cfg = load(FULL)
    assert load_config_dict(yaml.safe_load(dump_config(cfg)), "x.yaml") == cfg
    for resolved in variant_configs(cfg).values():
        path = write(tmp_path, dump_config(resolved), "resolved.yaml")
        assert load_config(path) == resolved


def test_dump_is_fully_resolved():
    dumped = yaml.safe_load(dump_config(load({"name": "t"})))
    assert dumped["controller"]["swing"]["stiffness"] == [800.0, 800.0, 800.0]
    assert dumped["sim"]["dt"] == 0.0005 and dumped["variant"] is None


def test_quick_uses_ci_duration_and_drops_late_pushes():
    data = copy.deepcopy(FULL)
    data["variants"]["with_fx"] = {"duration": 5.0,
                                   "disturbances": [{"start": 2.5, "duration": 1.0}]}
    short = quick(load(data))
    assert short.duration == 2.0
    assert [p.start for p in short.disturbances] == [1.0]
    resolved = variant_configs(short)
    assert resolved["with_fx"].duration == 2.0 and resolved["with_fx"].disturbances == ()
    assert resolved["without_fx"].disturbances[0].duration == 1.0  # not clipped


def test_with_duration_rejects_nonsense():
    with pytest.raises(ConfigError):
        with_duration(load({"name": "t"}), -1.0)
    with pytest.raises(ConfigError):
        with_duration(load({"name": "t"}), math.nan)


# ----------------------------------------------------------------------------- property


def _at(node, path):
    for part in path:
        node = node[part]
    return node


junk = st.one_of(
    st.none(), st.booleans(), st.integers(-10**6, 10**6), st.integers(),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8),
    st.lists(st.floats(allow_nan=True), max_size=7),
    st.lists(st.lists(st.integers(-5, 5), max_size=6), max_size=6),
    st.dictionaries(st.text(max_size=5), st.integers(), max_size=3),
    st.just(float("nan")),
)


@settings(  # the same 300 examples on every run (derandomize): a CI run never fails at random
    max_examples=300, deadline=None, database=None, derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(st.data())
def test_mutated_configs_load_or_raise_config_error(data):
    config = copy.deepcopy(FULL)
    for _ in range(data.draw(st.integers(1, 4))):
        paths = list(key_paths(config))
        if not paths:
            break
        parent, key = data.draw(st.sampled_from(paths))
        container = _at(config, parent)
        action = data.draw(st.sampled_from(["drop", "unknown", "junk"]))
        if action == "drop":
            del container[key]
        elif action == "unknown" and isinstance(container, dict):
            container[data.draw(st.text(min_size=1, max_size=8))] = data.draw(junk)
        else:
            container[key] = data.draw(junk)
    try:
        cfg = load_config_dict(config, "mutated.yaml")
    except ConfigError as exc:
        assert len(str(exc).splitlines()) == 1
        return
    assert isinstance(cfg, ExperimentConfig)
    assert load_config_dict(yaml.safe_load(dump_config(cfg)), "again.yaml") == cfg
    for resolved in variant_configs(cfg).values():
        assert isinstance(resolved, ExperimentConfig)


@pytest.mark.parametrize("data, place", [
    ({"scenario": "stand", "<": None}, "'<'"),
    ({"scenario": "stand", "controller": {"<x": 1}}, "controller.'<x'"),
])
def test_an_unknown_key_that_reads_like_a_validator_tag_is_named(data, place):
    """pydantic's own location tags look like ``<...>``; a user's key of that form is still
    the key the one-line error names (it raised IndexError: hypothesis found '<')."""
    with pytest.raises(ConfigError) as info:
        load_config_dict(data, "x.yaml")
    assert str(info.value).startswith(f"x.yaml: {place}: unknown key")


def test_solver_names_are_checked_without_importing_qpsolvers():
    """The solvers pidexp drives directly are checked by finding their modules (loading a
    config must not import qpsolvers and every solver it knows); any other name still
    goes to qpsolvers, and an unknown one is refused."""
    import subprocess
    import sys

    from pidexp.control.config import DIRECT_SOLVERS
    from pidexp.control.qp_solvers import BACKENDS

    assert set(DIRECT_SOLVERS) == set(BACKENDS)
    probe = ("import sys; from pidexp.config import load_config_dict; "
             "load_config_dict({'scenario': 'stand', 'controller': {'solver': 'piqp'}}, 'x.yaml'); "
             "print('qpsolvers' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "False", out.stderr
    other = load_config_dict({"scenario": "stand", "controller": {"solver": "clarabel"}}, "x.yaml")
    assert other.controller.solver == "clarabel"
    with pytest.raises(ConfigError, match="must be a QP solver installed for qpsolvers"):
        load_config_dict({"scenario": "stand", "controller": {"solver": "nope"}}, "x.yaml")
