"""Configs and helpers shared by the config tests (test_config_*.py)."""

from __future__ import annotations

import copy

import pytest

from pidexp.config import load_config_dict
from pidexp.errors import ConfigError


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
