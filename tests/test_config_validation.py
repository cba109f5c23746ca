"""Config validation: a bad value names its key, value and rule in one line; mutated
configs load or raise ConfigError; unknown keys; solver names."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pidexp.config import ExperimentConfig, dump_config, load_config_dict, variant_configs
from pidexp.errors import ConfigError
from _trees import mutate
from _configs import FULL, load, error_of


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




# ----------------------------------------------------------------------------- property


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
    mutate(config, data, junk, steps=4, key_size=8)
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
