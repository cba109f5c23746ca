"""The tick log: declared signals in preallocated columns, filled a row per tick.

Every producer of a run (the world's state and contacts, the scenario's references and
gait, the disturbances, the controller) declares the signals it logs (`Signal` of
`pidexp.control.interface`: name, shape, unit, meaning; labels for a categorical one) in
a `Group`. A `TickLog` lays all
groups out side by side in one float64 row and keeps a block of rows (`BLOCK_TICKS`),
NaN-filled: each tick, producers copy their vectors into the row's views (one
assignment per signal). When the block is full, the sinks (the CSV and MCAP writers)
get it, and the log keeps the finished block in memory for the run's metrics.

A value that does not exist in a tick stays NaN (a swing foot in four-feet stance); a
categorical signal holds the index of its label; a flag holds 0.0 / 1.0.
"""

from __future__ import annotations

import gc
import math
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import NamedTuple

import numpy as np

from pidexp.control.interface import Signal  # the one declared-signal type (a controller's too)

BLOCK_TICKS = 256  # rows per block: what a sink writes at once (0.64 s at 400 Hz)
FLAG = ("false", "true")  # the labels of a flag (a 0/1 signal)


def flag(name: str, meaning: str, shape: tuple[int, ...] = ()) -> Signal:
    """A 0/1 signal (its labels are `FLAG`)."""
    return Signal(name, shape, "", meaning, FLAG)


@contextmanager
def collector_paused() -> Iterator[None]:
    """Python's cyclic garbage collector paused (reference counting still frees).

    A block's messages are some 30 000 short-lived dicts, lists and SDK objects without
    cycles; each 700 of them started a collection that walked the run's whole heap
    (pinocchio, MuJoCo, numba), which cost more than building them (measured: the
    block's JSON dicts 555 -> 155 µs per tick)."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


class Group(NamedTuple):
    """The signals of one producer, logged under its name (an MCAP message field)."""

    name: str
    signals: tuple  # of Signal (or any object with its fields)


class Slot(NamedTuple):
    """Where one signal sits in the row."""

    group: str
    signal: Signal
    columns: slice


class TickLog:
    """Preallocated rows of the declared groups; finished blocks go to `sinks` and stay
    in memory (`columns`).

    ``row = log.next_row()`` gives the tick's row (NaN-filled); ``log.view(row, group,
    name)`` or the precomputed ``log.slot(group, name).columns`` place a signal in it.
    `flush` hands the filled rows of the open block to the sinks (the run calls it at
    the end; a full block is handed on by the next `next_row`)."""

    def __init__(self, groups: Sequence[Group], block_ticks: int = BLOCK_TICKS,
                 sinks: Sequence[Callable[[np.ndarray, int], None]] = (), capacity: int = 0):
        self.groups = tuple(groups)
        self.slots: dict[tuple[str, str], Slot] = {}
        start = 0
        for group in self.groups:
            for s in group.signals:
                key = (group.name, s.name)
                if key in self.slots:
                    raise ValueError(f"signal {group.name}.{s.name} declared twice")
                size = math.prod(s.shape)
                self.slots[key] = Slot(group.name, s, slice(start, start + size))
                start += size
        self.width = start
        self.block_ticks = block_ticks
        self.sinks = list(sinks)
        self._block = np.full((block_ticks, self.width), np.nan)
        self._filled = 0  # rows of the open block in use
        self._first = 0  # tick index of the open block's first row
        # the run's finished rows, in one array of `capacity` ticks (its pages touched as
        # the blocks fill it: no copy of the whole log at its end); rows beyond it (or
        # without one) as copies in `_done`, in order
        self._all = np.empty((capacity, self.width)) if capacity else None
        self._done: list[np.ndarray] = []

    @property
    def ticks(self) -> int:
        return self._first + self._filled

    def slot(self, group: str, name: str) -> Slot:
        return self.slots[(group, name)]

    def has(self, group: str, name: str) -> bool:
        return (group, name) in self.slots

    def view(self, rows: np.ndarray, group: str, name: str) -> np.ndarray:
        """The signal's values in `rows` ((width,) or (n, width)), in its declared shape
        per row."""
        slot = self.slots[(group, name)]
        return rows[..., slot.columns].reshape(rows.shape[:-1] + tuple(slot.signal.shape))

    def next_row(self) -> np.ndarray:
        """The next tick's row, all NaN (a view into the block)."""
        if self._filled == self.block_ticks:
            self.flush()
        row = self._block[self._filled]
        self._filled += 1
        return row

    def flush(self) -> None:
        """Hand the filled rows of the open block to every sink (first tick index with
        them), keep them, and start a new block."""
        if not self._filled:
            return
        first = self._first
        if self._all is not None and not self._done and first + self._filled <= len(self._all):
            rows = self._all[first : first + self._filled]
            rows[:] = self._block[: self._filled]
        else:
            rows = self._block[: self._filled].copy()
            self._done.append(rows)
        self._first += self._filled
        self._filled = 0
        self._block.fill(np.nan)
        with collector_paused():
            for sink in self.sinks:
                sink(rows, first)

    def columns(self) -> np.ndarray:
        """Every finished row so far, (ticks, width) (call `flush` first for all)."""
        if self._all is not None:
            kept = self._all[: self._first - sum(len(d) for d in self._done)]
            if not self._done:
                return kept
            self._all, self._done = None, [kept, *self._done]
        if not self._done:
            return np.empty((0, self.width))
        if len(self._done) > 1:
            self._done = [np.concatenate(self._done)]
        return self._done[0]


class ScenarioColumns:
    """A scenario's own per-tick columns, declared once: `keys` in their order, of which
    `text_keys` hold text. The scenario keeps `numbers` (the other keys', in order; NaN:
    absent) and `text` (a tuple, "" blank) current, in place as its state changes; the
    log copies both each tick (one vector copy, one tuple kept)."""

    def __init__(self, keys: Sequence[str], text_keys: Sequence[str] = ()):
        self.keys = tuple(keys)
        self.text_keys = tuple(k for k in self.keys if k in text_keys)
        self.number_keys = tuple(k for k in self.keys if k not in text_keys)
        self.numbers = np.full(len(self.number_keys), np.nan)
        self.text = ("",) * len(self.text_keys)
        self._at = {k: i for i, k in enumerate(self.number_keys)}

    def set_number(self, key: str, value: float | None) -> None:
        self.numbers[self._at[key]] = math.nan if value is None else value

    def value(self, key: str) -> float | str:
        """The current value of `key` (a number, or a text)."""
        if key in self._at:
            return float(self.numbers[self._at[key]])
        return self.text[self.text_keys.index(key)]
