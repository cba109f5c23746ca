"""A run's files written from the tick log's finished blocks: ``timeseries.csv``
(pyarrow) and ``run.mcap`` (foxglove-sdk: /tick and the 3D channels).

`BlockFiles` is the one sink of a `RunLog`, called in the run's process (``log.writer:
inline``) or in its writer process (``process``, `pidexp.log.writer`), which gets the
same calls over a pipe. It opens both files at once, learns the tick log's layout from
a `Declaration` (what the run declared at its first tick: it can be pickled), writes each
block to the CSV, then the MCAP (finished chunk, flushed), and `close` finishes both.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

from pidexp.log.csvfile import CSV_NAME, TimeseriesWriter, timeseries_table
from pidexp.log.description import viewer_urdf
from pidexp.log.foxglove import FoxgloveScene, SceneBlock, SceneRates
from pidexp.log.mcapfile import (
    MCAP_NAME, TOPIC_TICK, RunMcap, block_values, tick_layout, time_ns,
)
from pidexp.log.runlog import SWING_LABELS, RunLog


class Declaration(NamedTuple):
    """The tick log's layout, as the run declares it at its first tick."""

    groups: tuple  # pidexp.log.columns.Group of the run (`run_groups`)
    mu: float  # the controller's friction coefficient
    friction: float  # the world's
    scenario_keys: tuple[str, ...]  # the scenario's tick columns, then its block columns
    text_keys: tuple[str, ...]  # those of its tick columns that hold text
    block_keys: tuple[str, ...]  # its block columns


def scene_rates(cfg) -> SceneRates:
    """The 3D channels' periods [s] from the config's rates [Hz]."""
    rates = cfg.log
    return SceneRates(1 / rates.tf_rate, 1 / rates.forces_rate, 1 / rates.robot_rate)


class BlockFiles:
    """``timeseries.csv`` and ``run.mcap`` of a `Simulation`'s run, a block at a time."""

    def __init__(self, sim, run_dir: str | Path):
        self.sim = sim
        self.run_dir = Path(run_dir)
        self.csv: TimeseriesWriter | None = None
        self.mcap: RunMcap | None = None
        self.scene: FoxgloveScene | None = None
        self.log: RunLog | None = None  # the layout only (`declare`)
        self.declaration: Declaration | None = None
        try:
            self._open()
        except BaseException:
            self.close()
            raise

    def _open(self) -> None:
        self.run_dir.mkdir(parents=True, exist_ok=True)
        cfg = self.sim.cfg
        self.csv = TimeseriesWriter(self.run_dir / CSV_NAME)
        metadata = {"config": cfg.name, "variant": cfg.variant or "default",
                    "scenario": cfg.scenario, "duration_s": repr(cfg.duration),
                    "control_dt_s": repr(cfg.control.dt), "sim_dt_s": repr(cfg.sim.dt)}
        self.mcap = RunMcap(self.run_dir / MCAP_NAME, viewer_urdf(), metadata)
        self.scene = FoxgloveScene(self.sim, self.mcap.context, scene_rates(cfg))

    def declare(self, declaration: Declaration) -> None:
        """The tick log's layout (a `RunLog` of the declared groups, for its column
        places) and /tick's channel with its schema."""
        d = self.declaration = declaration
        self.log = RunLog(d.groups, d.mu, d.friction, None, None,
                          text_columns=d.text_keys, block_keys=d.block_keys)
        self.mcap.add_layout(TOPIC_TICK, tick_layout(self.log, list(d.scenario_keys),
                                                     list(d.text_keys)))

    def write_block(self, rows, derived, texts, first) -> None:
        """One finished block (`RunLog`'s sink): its CSV rows, /tick messages and every
        3D message due in it."""
        d = self.declaration
        table = timeseries_table(self.log, rows, derived, texts, self.sim.joint_names,
                                 list(d.scenario_keys))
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
                              [texts[k] for k in d.text_keys])

    def settle(self) -> None:
        """Wait until the last block handed to the CSV's thread is on disk (nothing else
        is written: the MCAP stays without its summary)."""
        if self.csv is not None:
            self.csv.settle()

    def finish(self) -> None:
        """`close` (inline, the files are finished at once)."""
        self.close()

    def close(self) -> None:
        """Finish both files (the CSV's last block, the MCAP's summary and footer);
        again: nothing."""
        try:
            if self.csv is not None:
                self.csv.close()
        finally:
            if self.mcap is not None:
                self.mcap.close()
