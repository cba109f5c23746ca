"""pidexp's own MCAP channels: JSON messages laid out from declared signals.

A `MessageLayout` is built once from a tree of fields, each naming the columns of a
block it is taken from; it gives the channel's JSON schema (one type per field, never
null: ``number``, ``boolean``, ``string`` or an array of numbers) and, block by block,
each tick's message. Numbers are float32 (7 significant digits: a viewer's precision;
timeseries.csv holds the float64 values) unless a field is `exact`; orjson writes a
numpy float32 by its shortest text. A field whose value is NaN or inf in a tick (a
swing foot in four-feet stance, a foot not in stance) is left out of that tick's
message; a categorical value is its label, a flag a boolean. Per-foot signals ((4,) or (4, k), `FEET` order) are
objects keyed by foot.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from pidexp.log.columns import FLAG
from pidexp.model.robot import FEET


class Field(NamedTuple):
    """One leaf of a message: ``path`` of keys, its kind, the block columns it reads."""

    path: tuple[str, ...]
    kind: str  # number | boolean | label | array | text
    columns: slice  # into the block's value matrix (text: the text column's index)
    unit: str = ""
    meaning: str = ""
    labels: tuple[str, ...] = ()
    omit: str = ""  # a label that stands for absence (e.g. "none")
    exact: bool = False  # float64 (else float32: the viewer's precision, 7 digits)


def signal_fields(prefix: tuple[str, ...], signal, start: int) -> list[Field]:
    """The fields of one declared signal whose values start at column `start`."""
    shape, unit, meaning = tuple(signal.shape), signal.unit, signal.meaning
    path = (*prefix, signal.name)
    if signal.labels:
        kind = "boolean" if tuple(signal.labels) == FLAG else "label"
        if shape == ():
            return [Field(path, kind, slice(start, start + 1), unit, meaning, signal.labels)]
        return [Field((*path, FEET[k] if shape[0] == len(FEET) else str(k)), kind,
                      slice(start + k, start + k + 1), unit, meaning, signal.labels)
                for k in range(shape[0])]
    if shape == ():
        return [Field(path, "number", slice(start, start + 1), unit, meaning)]
    if len(shape) == 1 and shape[0] != len(FEET):
        return [Field(path, "array", slice(start, start + shape[0]), unit, meaning)]
    rows, width = shape[0], int(np.prod(shape[1:], dtype=int))
    keys = FEET if rows == len(FEET) else [str(k) for k in range(rows)]
    kind = "number" if width == 1 else "array"
    return [Field((*path, key), kind, slice(start + k * width, start + (k + 1) * width),
                  unit, meaning) for k, key in enumerate(keys)]


class MessageLayout:
    """A channel's message tree: its JSON schema and its messages from blocks."""

    def __init__(self, name: str, description: str, fields: Sequence[Field]):
        self.name = name
        self.description = description
        self.fields = tuple(fields)
        containers: dict[tuple[str, ...], int] = {(): 0}
        self._containers: list[tuple[int, str]] = []  # (parent container, key), in order
        self._leaves: list[tuple[int, str, int, Field]] = []  # (container, key, field no.)
        for i, f in enumerate(self.fields):
            for depth in range(1, len(f.path)):
                sub = f.path[:depth]
                if sub not in containers:
                    containers[sub] = len(containers)
                    self._containers.append((containers[sub[:-1]], sub[-1]))
            self._leaves.append((containers[f.path[:-1]], f.path[-1], i, f))
        self._children: list[list[int]] = [[] for _ in range(len(containers))]
        for c, (parent, _) in enumerate(self._containers, start=1):
            self._children[parent].append(c)

    def schema(self) -> dict:
        """The JSON schema of the messages (nested objects; no field is required)."""
        root: dict = {"title": self.name, "description": self.description,
                      "type": "object", "properties": {}}
        for f in self.fields:
            node = root
            for key in f.path[:-1]:
                node = node["properties"].setdefault(
                    key, {"type": "object", "properties": {}})
            node["properties"][f.path[-1]] = _leaf_schema(f)
        return root

    def messages(self, values: np.ndarray, texts: Sequence[list] = ()) -> list[dict]:
        """The message of each row of `values` ((n, columns) floats; `texts`: the text
        columns, lists of n str | None).

        Each field's values are taken for the whole block at once (numpy); the messages
        are then put together for each run of ticks in which the same fields are present
        (a few per block), container by container, with dict(zip(...))."""
        n = len(values)
        if not n:
            return []
        finite = np.isfinite(values)  # NaN or inf: absent (JSON has neither)
        with np.errstate(over="ignore"):  # beyond float32 (a diverging run): absent too
            values32 = values.astype(np.float32)
        finite32 = np.isfinite(values32)
        present = np.ones((n, len(self.fields)), dtype=bool)
        columns: list[list] = []
        for i, f in enumerate(self.fields):
            if f.kind == "text":
                column = texts[f.columns.start]
                present[:, i] = [bool(x) for x in column]
            else:
                block = values[:, f.columns]
                present[:, i] = (finite if f.exact else finite32)[:, f.columns].all(axis=1)
                if f.kind == "array":
                    column = block.tolist() if f.exact else list(values32[:, f.columns])
                elif f.kind == "boolean":
                    column = (block[:, 0] > 0.5).tolist()
                elif f.kind == "label":
                    codes = np.where(present[:, i], block[:, 0], 0).astype(int)
                    column = [f.labels[c] for c in codes.tolist()]
                    present[:, i] &= np.array([x != f.omit for x in column], dtype=bool)
                else:
                    column = block[:, 0].tolist() if f.exact else list(values32[:, f.columns.start])
            columns.append(column)
        change = np.flatnonzero((present[1:] != present[:-1]).any(axis=1)) + 1
        bounds = [0, *change.tolist(), n]
        out: list[dict] = []
        for a, b in zip(bounds[:-1], bounds[1:]):
            out += self._assemble(columns, present[a].tolist(), a, b)
        return out

    def _assemble(self, columns: list[list], present: list[bool], a: int, b: int) -> list[dict]:
        """The messages of ticks a..b-1, in which the fields `present` are."""
        parts: list[list[tuple[str, list]]] = [[] for _ in range(len(self._containers) + 1)]
        for container, key, i, _ in self._leaves:
            if present[i]:
                parts[container].append((key, columns[i][a:b]))
        built: dict[int, list[dict]] = {}
        for c in range(len(self._containers), -1, -1):  # children before their parents
            items = parts[c] + [(self._containers[d - 1][1], built.pop(d))
                                for d in self._children[c]]
            built[c] = _dicts(items, b - a)
        return built[0]


def _dicts(items: list[tuple[str, list]], n: int) -> list[dict]:
    """n dicts from (key, n values) pairs."""
    if not items:
        return [{} for _ in range(n)]
    keys = [k for k, _ in items]
    return [dict(zip(keys, row)) for row in zip(*(v for _, v in items))]


def _leaf_schema(f: Field) -> dict:
    about = f.meaning + (f" [{f.unit}]" if f.unit else "")
    if f.kind == "array":
        return {"type": "array", "items": {"type": "number"}, "description": about}
    if f.kind == "boolean":
        return {"type": "boolean", "description": about}
    if f.kind in ("label", "text"):
        schema = {"type": "string", "description": about}
        if f.labels:
            schema["enum"] = [x for x in f.labels if x != f.omit]
        return schema
    return {"type": "number", "description": about}
