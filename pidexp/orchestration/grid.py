"""A sweep's grid as text: ``--grid`` options, the values of a grid key (a polar grid's
force vectors), a value's override / sweep.csv text and a grid point's folder name.
"""

from __future__ import annotations

import hashlib
import json
import re
from collections.abc import Sequence
from typing import Any

from pidexp.config import (PolarGrid, RangeGrid, apply_overrides, check_variant_names,
                           parse_yaml)
from pidexp.errors import ConfigError

MAX_NAME = 120  # characters of a point's folder name before it is shortened with a hash


def parse_grid(items: Sequence[str]) -> dict[str, list]:
    """``key=v1,v2,...`` options -> {key: [values]}; values are YAML (``[0,40,0],[40,0,0]``)."""
    grid: dict[str, list] = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key or not text.strip():
            raise ConfigError(f"--grid {item!r}: expected dotted.key=value1,value2,...")
        values = parse_yaml(f"[{text}]", f"--grid {key}")
        if not values:
            raise ConfigError(f"--grid {item!r}: no values")
        if key in grid:
            raise ConfigError(f"--grid {key}: given twice")
        grid[key] = values
    return grid


def grid_values(value: Any) -> list:
    """A grid key's values: a list as given, a polar or range grid expanded."""
    return value.values() if isinstance(value, (PolarGrid, RangeGrid)) else list(value)


def value_text(value: Any) -> str:
    """A grid value as the YAML (JSON) text of an override and of its sweep.csv cell."""
    return json.dumps(value, separators=(",", ":"))


def point_name(overrides: Sequence[tuple[str, Any]]) -> str:
    """Folder name of a grid point: ``key-value`` pieces joined by ``__``, filesystem-safe."""
    if not overrides:
        return "base"
    pieces = []
    for key, value in overrides:
        text = re.sub(r"[^A-Za-z0-9.+-]+", "_", value_text(value)).strip("_") or "_"
        pieces.append(f"{key}-{text}")
    name = "__".join(pieces)
    if len(name) > MAX_NAME:
        digest = hashlib.sha1(name.encode()).hexdigest()[:10]
        name = f"{name[:MAX_NAME - 11]}_{digest}"
    return name


NOT_GRID_KEYS = {
    "variants": "every grid point runs the study's variants (variants.NAME.KEY is a key)",
    "sweep": "the grid is the sweep's",
}
"""Keys (with those below them) no grid varies: their points' runs would not be what
sweep.csv's rows say (variant: `apply_overrides` refuses it)."""


def check_key(key: str, values: list, data: dict) -> None:
    """Refuse a key that is not in the schema (the message of apply_overrides, as --grid),
    or one of `NOT_GRID_KEYS`."""
    top = key.split(".")[0]
    if top in NOT_GRID_KEYS and (top == "sweep" or key == top):
        raise ConfigError(f"--grid {key}: not a grid key: {NOT_GRID_KEYS[top]}")
    try:
        check_variant_names(data, [f"{key}={value_text(values[0])}"])
        apply_overrides(data, [f"{key}={value_text(values[0])}"])
    except ConfigError as exc:
        raise ConfigError(str(exc).replace("--set ", "--grid ", 1)) from None
