"""Config loading: documented defaults, YAML files, the dump's round trip, quick and
--duration."""

from __future__ import annotations

import copy
import math

import numpy as np
import pydantic
import pytest
import yaml

from pidexp.config import (
    GravityCompConfig,
    dump_config,
    load_config,
    load_config_dict,
    quick,
    variant_configs,
    with_duration,
)
from pidexp.errors import ConfigError
from _configs import MINIMAL, FULL, write, load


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
