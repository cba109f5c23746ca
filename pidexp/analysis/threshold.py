"""A claim's comparison with its threshold, and the dotted look-up of its metric.

A measured value within `ROUND_OFF_REL` (relative) of its threshold is AT the threshold
(``at_threshold`` in the item): there ``<`` and ``>`` do not hold, ``<=``, ``>=`` and
``==`` do. A simulator's bounded quantity sits on its bound up to round-off (a sliding
foot's MuJoCo contact force is ON its friction cone: usage 1 +- 2e-16), and a claim must
not be decided by the last bit of a float (docs/INTERFACES.md, "Verdicts").
"""

from __future__ import annotations

import math
import operator
from typing import Any

__all__ = ["HOLD_AT_THRESHOLD", "OPS", "ROUND_OFF_ABS", "ROUND_OFF_REL", "at_threshold",
           "compare", "lookup", "usable"]

OPS = {"<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge, "==": operator.eq}
HOLD_AT_THRESHOLD = frozenset({"<=", ">=", "=="})  # the operators true at the threshold
ROUND_OFF_REL = 1e-9  # a value this close (relative) to its threshold is at the threshold
ROUND_OFF_ABS = 1e-12  # ... or this close (absolute), for a threshold of 0


def lookup(data: Any, dotted: str) -> Any:
    """Value at a dotted key path (``slip_foot.LF``; a digit part indexes a list:
    ``disturbances.0.force``); None when any part is absent."""
    value: Any = data
    for key in dotted.split("."):
        if isinstance(value, list) and key.isdigit() and int(key) < len(value):
            value = value[int(key)]
        elif isinstance(value, dict) and key in value:
            value = value[key]
        else:
            return None
    return value


def usable(value: Any) -> bool:
    """A number or bool a comparison can use (not None, NaN, a dict or text)."""
    if isinstance(value, bool):
        return True
    return isinstance(value, (int, float)) and not math.isnan(value)


def at_threshold(measured: Any, target: Any) -> bool:
    """Whether two numbers (not bools) are equal up to round-off: within `ROUND_OFF_REL`
    of the larger magnitude, or `ROUND_OFF_ABS`."""
    if isinstance(measured, bool) or isinstance(target, bool):
        return False
    return math.isclose(measured, target, rel_tol=ROUND_OFF_REL, abs_tol=ROUND_OFF_ABS)


def compare(measured: Any, op: str, target: Any) -> tuple[bool, bool]:
    """``(holds, at_threshold)`` of ``measured op target``: at the threshold (up to
    round-off) ``<`` and ``>`` are false, ``<=``, ``>=`` and ``==`` true; elsewhere the
    plain comparison."""
    if at_threshold(measured, target):
        return op in HOLD_AT_THRESHOLD, True
    return bool(OPS[op](measured, target)), False
