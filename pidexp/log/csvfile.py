"""``timeseries.csv``: the documented columns of a run's tick log, written by pyarrow.

`timeseries_table` names the columns (docs/INTERFACES.md) and takes them from a block of
rows and its derived columns; `TimeseriesWriter` appends each block with pyarrow's CSV
writer (on a thread of its own) and flushes it, so a run killed mid-way leaves every
finished block readable.
Numbers are pyarrow's shortest round-trip text (they decode to the logged float64
values exactly), NaN is a blank cell, flags are 0 / 1, labels their text.
"""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.csv as pacsv

from pidexp.log.columns import FLAG
from pidexp.log.runlog import SWING_LABELS, Derived, RunLog
from pidexp.model.robot import FEET

CSV_NAME = "timeseries.csv"
_XYZ = ("x", "y", "z")


def _xyz(prefix: str, values: np.ndarray) -> dict[str, np.ndarray]:
    """``<prefix>_x/_y/_z`` of an (n, 3) array."""
    return {f"{prefix}_{a}": values[:, i] for i, a in enumerate(_XYZ)}


def _labels(codes: np.ndarray, labels: Sequence[str], blank: str = "") -> np.ndarray:
    """Label texts of categorical codes, None for NaN and for `blank`."""
    names = np.array([None if x == blank else x for x in labels], dtype=object)
    out = np.full(len(codes), None, dtype=object)
    ok = np.isfinite(codes)
    out[ok] = names[codes[ok].astype(int)]
    return out


def timeseries_table(log: RunLog, rows: np.ndarray, derived: Derived,
                     texts: dict[str, list], joint_names: Sequence[str],
                     scenario_keys: Sequence[str]) -> dict[str, np.ndarray]:
    """The CSV's columns (name -> (n,) array), in the documented order: floats (NaN
    blank), flags as int8, texts as objects (None blank)."""
    view = lambda group, name: log.view(rows, group, name)  # noqa: E731
    n = len(rows)
    nan3 = np.full((n, 3), np.nan)
    q = view("state", "q")
    ctrl = {s.name: s for s in log.controller_signals}
    signal = (lambda name, shape: view("controller", name) if name in ctrl  # noqa: E731
              else np.full((n, *shape), np.nan))
    out: dict[str, np.ndarray] = {"t": view("state", "t")}
    out.update(_xyz("base", q[:, :3]))
    out.update(zip(("base_roll", "base_pitch", "base_yaw"), derived.base_rpy.T))
    out.update(_xyz("torso_des", view("reference", "torso_pos")))
    out["swing_leg"] = _labels(view("reference", "swing_leg"), SWING_LABELS, blank="none")
    out.update(_xyz("swing", derived.swing_actual))
    out.update(_xyz("swing_des", view("reference", "swing_pos")))
    stance, contact = view("reference", "stance"), view("contact", "in_contact")
    foot, grf, pred = view("feet", "pos"), view("contact", "grf"), signal("contact_force", (4, 3))
    cone = view("contact", "cone")
    for k, leg in enumerate(FEET):
        out[f"stance_{leg}"] = stance[:, k].astype(np.int8)
        out[f"contact_{leg}"] = contact[:, k].astype(np.int8)
        out.update(_xyz(f"foot_{leg}", foot[:, k]))
        out.update(_xyz(f"grf_{leg}", grf[:, k]))
        out.update(_xyz(f"grf_pred_{leg}", np.where(stance[:, k, None] > 0.5, pred[:, k], nan3)))
        out.update(_xyz(f"slidevel_{leg}", derived.slidevel[:, k]))
        out[f"cone_{leg}"] = cone[:, k]
        out[f"cone_pred_{leg}"] = derived.cone_pred[:, k]
    out.update(_xyz("fext", view("disturbance", "wrench")[:, :3]))
    for (group, name), _ in log.log.slots.items():
        if group == "disturbance" and name.startswith("force_"):
            out.update(_xyz(f"fext_body_{name[len('force_'):]}", view(group, name)))
    fext_hat = signal("fext_hat", (6,))
    out.update(_xyz("fext_hat", fext_hat[:, :3]))
    tau = signal("tau_joints", (len(joint_names),))
    out.update((f"tau_{name}", tau[:, i]) for i, name in enumerate(joint_names))
    out["tau_base_norm"] = np.linalg.norm(signal("tau", (6,))[:, :6], axis=1)
    out["gravity_comp"] = view("reference", "gravity_comp")
    out["f_motion_norm"] = np.linalg.norm(signal("F_2", (6,)), axis=1)
    out["fext_hat_norm"] = np.linalg.norm(fext_hat, axis=1)
    out["gravity_norm"] = signal("gravity_norm", ())
    out.update(_xyz("fext_hat_swing", signal("fext_hat_swing", (3,))))
    for key in scenario_keys:
        out[key] = (np.array(texts[key], dtype=object) if key in texts
                    else view("scenario", key))
    status = ctrl.get("qp_status")
    out["qp_status"] = (_labels(view("controller", "qp_status"), status.labels)
                        if status is not None else np.full(n, "off", dtype=object))
    out["qp_us"] = (np.nan_to_num(signal("qp_build_us", ()))  # NaN: a build timed in tasks_us
                    + signal("qp_solve_us", ()))
    out["tick_us"] = signal("tick_us", ())
    for s in log.controller_signals:  # the controller's other scalars, under their names
        if s.shape == () and s.name not in out:
            values = view("controller", s.name)
            out[s.name] = (values.astype(np.int8) if s.labels == FLAG else
                           _labels(values, s.labels) if s.labels else values)
    return out


def to_frame(table: dict[str, np.ndarray]) -> pd.DataFrame:
    """The table as pandas reads the CSV back: blank -> NaN (floats) or None (texts)."""
    return pd.DataFrame(table)


def _arrow(table: dict[str, np.ndarray]) -> pa.Table:
    columns = {}
    for name, values in table.items():
        if values.dtype == object:
            columns[name] = pa.array(values.tolist(), type=pa.string())
        else:
            columns[name] = pa.array(values, from_pandas=True)  # NaN -> null (blank)
    return pa.table(columns)


class TimeseriesWriter:
    """Appends blocks of the table to ``timeseries.csv`` (the header with the first).

    pyarrow converts and formats a block on the writer's own thread (it lets go of the
    GIL while it formats numbers) while the run goes on; one block is in flight at a
    time, in order, and `close` waits for the last."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._file = open(self.path, "wb")
        self._writer: pacsv.CSVWriter | None = None
        self._schema: pa.Schema | None = None
        self._pool = ThreadPoolExecutor(1, "timeseries-csv")
        self._pending: Future | None = None

    def write(self, table: dict[str, np.ndarray]) -> None:
        """Hand a block to the writer's thread (after the previous one is on disk)."""
        self._wait()
        self._pending = self._pool.submit(self._write, table)

    def settle(self) -> None:
        """Wait until every block handed over is on disk (its error raised here)."""
        self._wait()

    def _wait(self) -> None:
        if self._pending is not None:
            pending, self._pending = self._pending, None
            pending.result()  # the block's error, if any, raised here

    def _write(self, table: dict[str, np.ndarray]) -> None:
        try:
            self._append(table)
        except OSError as exc:  # (a full disk: the OS's error names no file)
            raise OSError(f"writing {self.path.name} failed: {exc}") from exc

    def _append(self, table: dict[str, np.ndarray]) -> None:
        data = _arrow(table)
        if self._writer is None:
            self._schema = data.schema
            self._writer = pacsv.CSVWriter(self._file, data.schema,
                                           write_options=pacsv.WriteOptions(quoting_style="none"))
        self._writer.write_table(data.cast(self._schema))
        self._file.flush()

    def close(self) -> None:
        """Wait for the last block, then close the file (the first error raised)."""
        error = None
        try:
            self._wait()
        except BaseException as exc:  # noqa: BLE001 (raised below, after the close)
            error = exc
        self._pool.shutdown()
        try:
            if self._writer is not None:
                writer, self._writer = self._writer, None
                writer.close()
            if not self._file.closed:
                self._file.close()
        except OSError as exc:
            error = error or OSError(f"writing {self.path.name} failed: {exc}")
        if error is not None:
            raise error


def read_timeseries(path: str | Path) -> pd.DataFrame:
    """A run's ``timeseries.csv`` (pandas' parser: shortest round-trip floats decode
    exactly)."""
    return pd.read_csv(path)
