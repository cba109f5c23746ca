"""A run's recorder: the tick log and the files written from it, block by block.

`RunFiles(sim, run_dir)` (a context manager) declares the run's signals at its first
tick (the controller's declared signals and the scenario's `tick_columns` keys are
known then), records each tick into the `RunLog` and the Foxglove scene, and writes
every finished block to ``timeseries.csv`` (pyarrow) and ``run.mcap`` (foxglove-sdk).
`frame()` gives the documented table of the whole run from memory, for its metrics.
"""

from __future__ import annotations

import gc
from pathlib import Path

import pandas as pd

from pidexp.log.csvfile import CSV_NAME, TimeseriesWriter, timeseries_table, to_frame
from pidexp.log.description import viewer_urdf
from pidexp.log.foxglove import FoxgloveScene, SceneBlock, SceneRates
from pidexp.log.mcapfile import (
    MCAP_NAME, TOPIC_TICK, RunMcap, block_values, tick_layout, time_ns,
)
from pidexp.log.runlog import SWING_LABELS, RunLog, run_groups


def scenario_kinds(row: dict | None) -> tuple[list[str], list[str]]:
    """The scenario's tick-column keys in order and those of them holding text (a key
    holds text or numbers, None standing for an absent number, on every tick)."""
    if not row:
        return [], []
    keys = list(row)
    return keys, [k for k in keys if isinstance(row[k], str)]


class RunFiles:
    """The tick log of a `Simulation` and its CSV and MCAP, written a block at a time."""

    def __init__(self, sim, run_dir: str | Path, controller_signals):
        self.sim = sim
        self.controller_signals = tuple(controller_signals)  # what the controller declares
        self.run_dir = Path(run_dir)
        rates = sim.cfg.log
        self.rates = SceneRates(1 / rates.tf_rate, 1 / rates.forces_rate, 1 / rates.robot_rate)
        self.log: RunLog | None = None
        self.csv: TimeseriesWriter | None = None
        self.mcap: RunMcap | None = None
        self.scene: FoxgloveScene | None = None
        self.scenario_keys: list[str] = []
        self.text_keys: list[str] = []
        self._columns = getattr(sim.scenario, "tick_columns", None)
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
            self._open()
        except BaseException:
            self.close()  # (what was opened, and the collector on again)
            raise
        return self

    def _open(self) -> None:
        self.run_dir.mkdir(parents=True, exist_ok=True)
        cfg = self.sim.cfg
        self.csv = TimeseriesWriter(self.run_dir / CSV_NAME)
        metadata = {"config": cfg.name, "variant": cfg.variant or "default",
                    "scenario": cfg.scenario, "duration_s": repr(cfg.duration),
                    "control_dt_s": repr(cfg.control.dt), "sim_dt_s": repr(cfg.sim.dt)}
        self.mcap = RunMcap(self.run_dir / MCAP_NAME, viewer_urdf(), metadata)
        self.scene = FoxgloveScene(self.sim, self.mcap.context, self.rates)

    def __exit__(self, *exc) -> None:
        self.close()

    def _declare(self, scenario_row: dict | None) -> None:
        sim = self.sim
        self.scenario_keys, self.text_keys = scenario_kinds(scenario_row)
        block = getattr(sim.scenario, "block_columns", None)  # the state's functions
        block_keys = list(sim.scenario.BLOCK_COLUMNS) if block is not None else []
        numbers = [k for k in self.scenario_keys if k not in self.text_keys] + block_keys
        self.scenario_keys += block_keys
        groups = run_groups(sim.joint_names, sim.push_bodies, self.controller_signals,
                            numbers)
        self.log = RunLog(groups, sim.cfg.controller.mu, sim.world.friction,
                          sim.world.foot_contact_block(),
                          sim.kinematics.contact_kinematics_of, sinks=[self._write_block],
                          text_columns=self.text_keys, block_columns=block,
                          block_keys=block_keys)
        self.mcap.add_layout(TOPIC_TICK, tick_layout(self.log, self.scenario_keys,
                                                     self.text_keys))

    def record(self, t, ref, values, tau_joints, wrench) -> None:
        """Log one tick: the state it was computed at (`sim.state_at_tick`; the feet's
        contact points and velocities there are computed a block at a time,
        `sim.kinematics`), the controller's declared signals (`values`, flat), the joint
        torques applied, the applied wrench, and MuJoCo's contacts after its steps (read
        here: call it right after the tick)."""
        sim = self.sim
        scenario_row = self._columns() if self._columns is not None else None
        if self.log is None:
            self._declare(scenario_row)
        q, v = sim.state_at_tick
        self.log.record(t, q, v, ref, wrench, sim.pushes, values, scenario_row)

    def _write_block(self, rows, derived, texts, first) -> None:
        table = timeseries_table(self.log, rows, derived, texts, self.sim.joint_names,
                                 self.scenario_keys)
        self.csv.write(table)
        times = [time_ns(t) for t in table["t"].tolist()]
        view = lambda group, name: self.log.view(rows, group, name)  # noqa: E731
        codes = view("reference", "swing_leg").astype(int).tolist()
        scene = SceneBlock(
            stance=view("reference", "stance") > 0.5,
            swing_leg=[None if c == 0 else SWING_LABELS[c] for c in codes],
            swing_target=view("reference", "swing_pos"),
            torso_target=view("reference", "torso_pos"),
            in_contact=view("contact", "in_contact") > 0.5, force=view("contact", "grf"),
            frame=view("contact", "frame"), cone=view("contact", "cone"))
        self.scene.log_block(table["t"].tolist(), view("state", "q"), view("state", "v"),
                             view("controller", "tau_joints"), scene)
        self.mcap.write_block(block_values(rows, derived), times,
                              [texts[k] for k in self.text_keys])

    def flush(self) -> None:
        """Write the open block (the run's last)."""
        if self.log is not None:
            self.log.flush()

    def close(self) -> None:
        try:
            self.flush()
        finally:
            try:
                if self.csv is not None:
                    self.csv.close()
                if self.mcap is not None:
                    self.mcap.close()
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

