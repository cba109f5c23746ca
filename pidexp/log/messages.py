"""pidexp's own MCAP channel: flat JSON messages laid out from declared signals.

A `MessageLayout` is built once from a list of fields, each naming the columns of a
block it is taken from; it gives the channel's JSON schema (one flat object, one type
per field, never null: ``number``, ``boolean``, ``string`` or an array of numbers) and,
block by block, each tick's message: one flat dict of the tick's values, so that orjson
writes a message in one call from numpy views of the block (no nested containers to put
together per tick). Numbers are float32 (7 significant digits: a viewer's precision;
timeseries.csv holds the float64 values) unless a field is `exact`; orjson writes a
numpy float32 by its shortest text. A field whose value is NaN or inf in a tick (a
swing foot in four-feet stance, a foot not in stance; for an array: any of its
elements) is left out of that tick's message; a categorical value is its label, a flag
a boolean. A per-foot signal ((4,) or (4, k), `FEET` order) is one field per foot,
``<name>_<foot>`` (e.g. ``cone_LF``, ``grf_LF[2]``), so that one foot's absence leaves
the other feet's values in the message.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from pidexp.log.columns import FLAG
from pidexp.model.robot import FEET


class Field(NamedTuple):
    """One key of a message: its name, its kind, the block columns it reads."""

    name: str
    kind: str  # number | boolean | label | array | text
    columns: slice  # into the block's value matrix (text: the text column's index)
    unit: str = ""
    meaning: str = ""
    labels: tuple[str, ...] = ()
    omit: str = ""  # a label that stands for absence (e.g. "none")
    exact: bool = False  # float64 (else float32: the viewer's precision, 7 digits)


def foot_key(name: str, leg: str) -> str:
    """The message key of a per-foot signal's foot: ``<name>_<foot>``."""
    return f"{name}_{leg}"


def signal_fields(signal, start: int, name: str | None = None) -> list[Field]:
    """The fields of one declared signal whose values start at column `start` (under
    `name`, default the signal's)."""
    shape, unit, meaning = tuple(signal.shape), signal.unit, signal.meaning
    name = name or signal.name
    per_foot = len(shape) >= 1 and shape[0] == len(FEET)
    if signal.labels:
        kind = "boolean" if tuple(signal.labels) == FLAG else "label"
        if shape == ():
            return [Field(name, kind, slice(start, start + 1), unit, meaning, signal.labels)]
        return [Field(foot_key(name, FEET[k]) if per_foot else f"{name}_{k}", kind,
                      slice(start + k, start + k + 1), unit, meaning, signal.labels)
                for k in range(shape[0])]
    if shape == ():
        return [Field(name, "number", slice(start, start + 1), unit, meaning)]
    if not per_foot:
        return [Field(name, "array", slice(start, start + int(np.prod(shape))), unit, meaning)]
    width = int(np.prod(shape[1:], dtype=int))
    kind = "number" if width == 1 else "array"
    return [Field(foot_key(name, leg), kind, slice(start + k * width, start + (k + 1) * width),
                  unit, meaning) for k, leg in enumerate(FEET)]


class MessageLayout:
    """A channel's flat message: its JSON schema and its messages from blocks."""

    def __init__(self, name: str, description: str, fields: Sequence[Field]):
        self.name = name
        self.description = description
        self.fields = tuple(fields)
        seen: set[str] = set()
        for f in self.fields:
            if f.name in seen:
                raise ValueError(f"{name}: field {f.name!r} declared twice")
            seen.add(f.name)
        self._keys = np.array([f.name for f in self.fields], dtype=object)

    def schema(self) -> dict:
        """The JSON schema of the messages (one flat object; no field is required)."""
        return {"title": self.name, "description": self.description, "type": "object",
                "properties": {f.name: _leaf_schema(f) for f in self.fields}}

    def messages(self, values: np.ndarray, texts: Sequence[list] = ()) -> list[dict]:
        """The message of each row of `values` ((n, columns) floats; `texts`: the text
        columns, lists of n str | None).

        Each field's values are taken for the whole block at once (numpy: a float32
        block, one view per tick and array field); each message is then one
        dict(zip(keys, values)) over the fields present in its run of ticks (the runs
        of ticks in which the same fields are present: a few per block)."""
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
                    column = (block[:, 0].tolist() if f.exact
                              else list(values32[:, f.columns.start]))
            columns.append(column)
        change = np.flatnonzero((present[1:] != present[:-1]).any(axis=1)) + 1
        bounds = [0, *change.tolist(), n]
        out: list[dict] = []
        for a, b in zip(bounds[:-1], bounds[1:]):
            kept = np.flatnonzero(present[a])
            if not len(kept):
                out += [{} for _ in range(b - a)]
                continue
            keys = self._keys[kept].tolist()
            out += [dict(zip(keys, row))
                    for row in zip(*(columns[i][a:b] for i in kept.tolist()))]
        return out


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
