"""Progress bars on stderr (rich) for the command line: simulated seconds per run
(`pidexp run`, `pidexp verdicts`) and runs per sweep pass (`pidexp sweep`)."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)


@contextlib.contextmanager
def sim_bars() -> Iterator:
    """A progress-bar factory in simulated seconds, with ETA, drawn on stderr."""
    columns = (
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn("{task.completed:6.2f}/{task.total:.2f} s sim"),
        TimeElapsedColumn(),
        TextColumn("eta"),
        TimeRemainingColumn(),
    )
    bars = None  # started by the first run, so a refusal before it stays one line

    def factory(label: str, total: float):
        nonlocal bars
        if bars is None:
            bars = Progress(*columns, console=Console(stderr=True))
            bars.start()
        task = bars.add_task(label, total=total)
        return lambda t_sim: bars.update(task, completed=min(t_sim, total))

    try:
        yield factory
    finally:
        if bars is not None:
            bars.stop()


@contextlib.contextmanager
def run_bar(label: str) -> Iterator:
    """A bar over a sweep's runs on stderr: done / not complete (failed or interrupted) /
    remaining, elapsed and ETA (the ``progress(done, failed, total)`` of
    `pidexp.orchestration.sweep.run_sweep`, whose `failed` counts every run not complete)."""
    bar = Progress(
        TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
        TextColumn("runs, {task.fields[failed]} not complete, {task.fields[remaining]} remaining"),
        TimeElapsedColumn(), TextColumn("eta"), TimeRemainingColumn(),
        console=Console(stderr=True),
    )
    task = None

    def update(done: int, failed: int, total: int) -> None:
        nonlocal task
        if task is None and total == 0:
            return
        if task is None:
            bar.start()
            task = bar.add_task(label, total=max(total, 1), failed=0, remaining=total)
        bar.update(task, completed=done, failed=failed, remaining=total - done)

    try:
        yield update
    finally:
        if task is not None:
            bar.stop()
