"""A run's peak memory, estimated before it starts, and the refusal when runs at once
would not fit in the machine's available memory.

A run keeps its whole tick log in memory (a float64 row of `row_width` columns per
tick), and after the loop builds the metrics' frame and the figure from it; its peak
resident size grows by `ROW_FACTOR` times the row's bytes per tick over a fixed part.
Measured on fig07 (width 287, 400 ticks/s; peak RSS of ``run --duration 10`` and ``30``,
session 9, the rows in one array): 440 -> 505 MB inline, 432 -> 498 MB with the writer
process, whose own peak stayed 189 MB: 8.1-8.3 kB per tick = 3.5-3.6 row bytes
(docs/MEMORY.md).
"""

from __future__ import annotations

import math
import os

from pidexp.errors import ExperimentError

ROW_FACTOR = 4.0  # peak bytes per tick / row bytes per tick (measured 3.5-3.6, rounded up)
BASE_BYTES = 410 * 2**20  # a run's process before its first tick, and its figure's share
WRITER_BYTES = 200 * 2**20  # a writer process (``log.writer: process``), flat in the ticks


def row_width(sim, controller_signals) -> int:
    """The columns of the run's tick-log row (`pidexp.log.recorder.RunFiles`' groups)."""
    from pidexp.log.recorder import declared_groups

    groups, _, _, _ = declared_groups(sim, controller_signals)
    return sum(math.prod(s.shape) for g in groups for s in g.signals)


def peak_bytes(sim) -> int:
    """The estimated peak resident size [bytes] of `sim`'s run (its writer's included)."""
    width = row_width(sim, sim.controller.layout.signals)
    writer = WRITER_BYTES if sim.cfg.log.writer == "process" else 0
    return int(BASE_BYTES + writer + ROW_FACTOR * 8 * width * sim.ticks)


def available_bytes() -> int | None:
    """MemAvailable of /proc/meminfo [bytes], else the free pages (os.sysconf); None
    where neither is known."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError):
        return None


def check_memory(peaks: list[int], workers: int, what: str = "the runs") -> None:
    """Raise ExperimentError (one line naming --duration and --workers) when the
    `workers` largest of the runs' estimated peaks [bytes] (the runs at once) exceed the
    available memory."""
    available = available_bytes()
    if not peaks or available is None:
        return
    at_once = min(max(workers, 1), len(peaks))
    need = sum(sorted(peaks, reverse=True)[:at_once])
    if need > available:
        gb = 2**30
        raise ExperimentError(
            f"{what} would need about {need / gb:.1f} GB at once ({at_once} at a time, "
            f"{max(peaks) / gb:.1f} GB the largest; its tick log is in memory), "
            f"{available / gb:.1f} GB is available: shorten --duration or lower --workers")
