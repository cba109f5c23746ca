"""Inputs shared by the gait tests (test_gait*.py, test_foot_kinematics.py,
test_torso_path.py): the nominal feet, the 15° slope and a walk's config."""

from __future__ import annotations

import math

import numpy as np

from pidexp.config import load_config_dict

SLOPE = math.radians(15.0)
NOMINAL = {"LF": (0.364, 0.2), "RF": (0.364, -0.2), "LH": (-0.362, 0.2), "RH": (-0.362, -0.2)}


def feet_on(height) -> dict[str, np.ndarray]:
    """The nominal feet (x, y) with z = height(x, y)."""
    return {leg: np.array([x, y, height(x, y)]) for leg, (x, y) in NOMINAL.items()}


def walk_config(duration: float, **terrain) -> object:
    data = {"name": "walk_test", "scenario": "walk", "duration": duration}
    if terrain:
        data["terrain"] = terrain
    return load_config_dict(data, "walk_test.yaml")
