"""A run's recorder: the tick log and the files written from it, block by block.

`RunFiles(sim, run_dir)` (a context manager) declares the run's signals at its first
tick (the controller's declared signals and the scenario's `columns`), records each
tick into the `RunLog`, and hands every finished block to its files:
``timeseries.csv`` (pyarrow) and ``run.mcap`` (foxglove-sdk), written by
`pidexp.log.blockfiles.BlockFiles` in a writer process of the run (``log.writer:
process``, `pidexp.log.writer`) or in the run's own (``inline``). `frame()` gives the
documented table of the whole run from memory, for its metrics.
"""

from __future__ import annotations

import gc
from collections.abc import Callable
from pathlib import Path

import pandas as pd

from pidexp.log.blockfiles import BlockFiles, Declaration
from pidexp.log.csvfile import timeseries_table, to_frame
from pidexp.log.runlog import RunLog, run_groups


def declared_groups(sim, controller_signals):
    """The run's groups (`run_groups`), the scenario's keys (its tick columns, then its
    block columns), its text keys and its block keys."""
    columns = getattr(sim.scenario, "columns", None)  # its ScenarioColumns
    scenario_keys = list(columns.keys) if columns is not None else []
    text_keys = list(columns.text_keys) if columns is not None else []
    block = getattr(sim.scenario, "block_columns", None)  # the state's functions
    block_keys = list(sim.scenario.BLOCK_COLUMNS) if block is not None else []
    numbers = [k for k in scenario_keys if k not in text_keys] + block_keys
    groups = run_groups(sim.joint_names, sim.push_bodies, tuple(controller_signals), numbers)
    return groups, scenario_keys + block_keys, text_keys, block_keys


class RunFiles:
    """The tick log of a `Simulation` and its CSV and MCAP, written a block at a time."""

    def __init__(self, sim, run_dir: str | Path, controller_signals,
                 stopped: Callable[[], bool] = lambda: False):
        self.sim = sim
        self.stopped = stopped  # whether the run was stopped (its writer waits less)
        self.controller_signals = tuple(controller_signals)  # what the controller declares
        self.run_dir = Path(run_dir)
        self.writer = sim.cfg.log.writer  # process | inline
        self.log: RunLog | None = None
        self.files = None  # BlockFiles, or a WriterProcess that feeds one
        self.scenario_keys: list[str] = []
        self.text_keys: list[str] = []
        self._columns = getattr(sim.scenario, "columns", None)  # its ScenarioColumns
        self._collector = False  # the cyclic collector was on at `__enter__`

    def __enter__(self) -> "RunFiles":
        # Python's cyclic collector paused while the run's files are open (reference
        # counting still frees): the loop's short-lived objects started ~100 young
        # collections per 2-s run (~40 µs per tick in the first run of a process, measured
        # with gc.callbacks at load 6), and a run leaves few cycles (~30 objects per
        # simulated second, collected once the files close)
        self._collector = gc.isenabled()
        gc.disable()
        try:
            if self.writer == "process":
                from pidexp.log.writer import WriterProcess

                self.files = WriterProcess(self.sim, self.run_dir, self.stopped)
            else:
                self.files = BlockFiles(self.sim, self.run_dir)
        except BaseException:
            self.close()  # (the collector on again)
            raise
        return self

    def __exit__(self, kind, exc, tb) -> None:
        if kind is None:
            self.finish()  # (the run waits for them with `close`)
        else:
            self.close()

    @property
    def writer_cpu_s(self) -> float | None:
        """The writer process's CPU time [s] (user + system, all its threads), once
        closed; None inline."""
        return getattr(self.files, "cpu_s", None)

    def _declare(self) -> None:
        sim = self.sim
        groups, self.scenario_keys, self.text_keys, block_keys = declared_groups(
            sim, self.controller_signals)
        block = getattr(sim.scenario, "block_columns", None)  # the state's functions
        mu, friction = sim.cfg.controller.mu, sim.world.friction
        self.log = RunLog(groups, mu, friction, sim.world.foot_contact_block(),
                          sim.kinematics.contact_kinematics_of,
                          sinks=[self.files.write_block], text_columns=self.text_keys,
                          block_columns=block, block_keys=block_keys,
                          capacity=sim.ticks)  # (the run's rows in one array)
        self.files.declare(Declaration(tuple(groups), mu, friction, tuple(self.scenario_keys),
                                       tuple(self.text_keys), tuple(block_keys)))

    def record(self, t, ref, values, tau_joints, wrench) -> None:
        """Log one tick: the state it was computed at (`sim.state_at_tick`; the feet's
        contact points and velocities there copied from the scenario's `tick_feet` when
        they are of this state and these normals, else computed a block at a time,
        `sim.kinematics`), the controller's declared signals (`values`, flat), the joint
        torques applied, the applied wrench, and MuJoCo's contacts after its steps (read
        here: call it right after the tick)."""
        sim = self.sim
        if self.log is None:
            self._declare()
        q, v = sim.state_at_tick
        feet = getattr(sim.scenario, "tick_feet", None)  # (pidexp.scenarios)
        if feet is not None and not (feet[0] is q and feet[1] is v and feet[2] is ref.normals):
            feet = None  # not this state's, or not with these normals
        self.log.record(t, q, v, ref, wrench, sim.pushes, values, self._columns,
                        None if feet is None else feet[3:])

    def flush(self) -> None:
        """Write the open block (the run's last)."""
        if self.log is not None:
            self.log.flush()

    def finish(self) -> None:
        """Write the open block and ask for the files' close: inline, they are closed now;
        a writer process closes them while the run goes on, and `close` waits for it."""
        try:
            self.flush()
            if self.files is not None:
                self.files.finish()
        except BaseException:
            self.close()  # (the writer reaped; its error is the one raised)
            raise

    def close(self) -> None:
        """The files finished (a writer process: once it says so; its error raised here)
        and the collector on again; again: nothing."""
        try:
            self.flush()
        finally:
            try:
                if self.files is not None:
                    self.files.close()
            finally:
                if self._collector:
                    self._collector = False
                    gc.enable()

    @property
    def ticks(self) -> int:
        return self.log.ticks if self.log is not None else 0

    def frame(self) -> pd.DataFrame:
        """The run's documented columns (those of timeseries.csv), from memory."""
        if self.log is None or not self.log.ticks:
            return pd.DataFrame()
        rows, derived, texts = self.log.all_rows()
        return to_frame(timeseries_table(self.log, rows, derived, texts,
                                         self.sim.joint_names, self.scenario_keys))

