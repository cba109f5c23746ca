"""Per-tick recording: one CSV row and one MCAP message per topic.

`RunRecorder` writes ``timeseries.csv`` (flat, one row per control tick) and
``run.mcap`` (JSON messages, one channel per topic, a jsonschema per channel
inferred from the topic's first message). Floats are written with ``repr``
precision and nothing time-dependent goes into either file, so a rerun of the
same config gives byte-identical files.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from mcap.reader import make_reader
from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap.writer import CompressionType, Writer

CSV_NAME = "timeseries.csv"
MCAP_NAME = "run.mcap"
SCHEMA_PREFIX = "pidexp."


def to_jsonable(value: Any) -> Any:
    """Plain-Python copy of `value`: arrays -> lists, numpy scalars -> Python, NaN/inf -> None."""
    convert = _JSONABLE.get(type(value))  # exact-type fast paths; same result as the generic path
    return convert(value) if convert is not None else _to_jsonable(value)


def _float_jsonable(value: float) -> float | None:
    return value if value - value == 0.0 else None


def _float64_jsonable(value: np.float64) -> float | None:
    value = float(value)
    return value if value - value == 0.0 else None


def _dict_jsonable(value: dict) -> dict:
    return {k if type(k) is str else str(k): to_jsonable(v) for k, v in value.items()}


def _array_jsonable(value: np.ndarray) -> Any:
    if value.dtype.kind not in "biuf":
        return _to_jsonable(value)
    if value.dtype.kind != "f" or np.isfinite(value).all():
        return value.tolist()
    return to_jsonable(value.tolist())


def _list_jsonable(value: list) -> list:
    if all(type(v) is float and v - v == 0.0 for v in value):
        return list(value)
    return [to_jsonable(v) for v in value]


def _same(value: Any) -> Any:
    return value


_JSONABLE = {
    float: _float_jsonable, np.float64: _float64_jsonable, dict: _dict_jsonable,
    np.ndarray: _array_jsonable, list: _list_jsonable, str: _same, bool: _same, int: _same,
    type(None): _same,
}


def _to_jsonable(value: Any) -> Any:
    """The generic conversion behind `to_jsonable`."""
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return value if math.isfinite(value) else None
    return value


def json_schema(value: Any) -> dict:
    """A jsonschema describing `value` (a message already passed through `to_jsonable`)."""
    if isinstance(value, dict):
        return {
            "type": "object",
            "properties": {k: json_schema(v) for k, v in value.items()},
        }
    if isinstance(value, list):
        return {"type": "array", "items": json_schema(value[0]) if value else {}}
    if isinstance(value, bool):
        return {"type": "boolean"}
    if isinstance(value, (int, float)):
        return {"type": ["number", "null"]}  # non-finite floats are written as null
    if isinstance(value, str):
        return {"type": "string"}
    return {}


def schema_name(topic: str) -> str:
    """Schema name of a topic: ``/state`` -> ``pidexp.state``."""
    return SCHEMA_PREFIX + topic.strip("/").replace("/", ".")


def time_ns(t: float) -> int:
    """Simulated time [s] -> MCAP log time [ns]."""
    return int(round(t * 1e9))


def format_cell(value: Any) -> str:
    """CSV text of one cell: floats at repr precision, None/NaN blank, bools 0/1."""
    kind = type(value)
    if kind is float or kind is np.float64:
        value = float(value)
        return "" if value != value else repr(value)
    if value is None:
        return ""
    if isinstance(value, (bool, np.bool_)):
        return "1" if value else "0"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return "" if math.isnan(value) else repr(value)
    return str(value)


def _float_cell(value: float) -> str:
    return "" if value != value else float.__repr__(value)


def _bool_cell(value: bool) -> str:
    return "1" if value else "0"


def _none_cell(value: None) -> str:
    return ""


_CELL = {  # exact-type fast paths of format_cell (np.float64 is a float: float.__repr__ works)
    float: _float_cell, np.float64: _float_cell, int: int.__repr__, bool: _bool_cell,
    type(None): _none_cell, str: str.__str__,
}


def format_row(row: dict[str, Any], columns: list[str]) -> list[str]:
    """The CSV cells of `row` in `columns` order (`format_cell` of each, blank when absent)."""
    get, cell = row.get, _CELL.get
    return [(cell(type(v)) or format_cell)(v) for v in map(get, columns)]


class RunRecorder:
    """Context manager writing ``timeseries.csv`` and ``run.mcap`` into `run_dir`.

    The CSV columns are those of the first row, in its order; a later row may
    leave columns out (blank cells) but may not add any. Topics get a channel
    the first time they appear. Both files are finished on close, also when
    the ``with`` block raises.
    """

    def __init__(self, run_dir: str | Path, csv_buffer: int = 1 << 20):
        self.run_dir = Path(run_dir)
        self.csv_path = self.run_dir / CSV_NAME
        self.mcap_path = self.run_dir / MCAP_NAME
        self._csv_buffer = csv_buffer
        self._columns: list[str] | None = None
        self._column_set: frozenset[str] = frozenset()
        self._channels: dict[str, int] = {}
        self._plain: set[str] = set()
        self._ticks = 0
        self._csv_file = None
        self._csv = None
        self._mcap_file = None
        self._mcap: Writer | None = None

    @property
    def columns(self) -> list[str]:
        return list(self._columns or [])

    @property
    def ticks(self) -> int:
        return self._ticks

    def open(self) -> "RunRecorder":
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self._csv_file = open(self.csv_path, "w", newline="", buffering=self._csv_buffer)
        self._csv = csv.writer(self._csv_file, lineterminator="\n")
        self._mcap_file = open(self.mcap_path, "wb")
        self._mcap = Writer(self._mcap_file, compression=CompressionType.ZSTD)
        self._mcap.start(profile="", library="pidexp")
        return self

    def __enter__(self) -> "RunRecorder":
        return self.open()

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close()

    def log_tick(
        self, t: float, row: dict[str, Any], messages: dict[str, dict] | None = None
    ) -> None:
        """Append one CSV row and one MCAP message per topic at simulated time `t` [s]."""
        if self._csv is None or self._mcap is None:
            raise RuntimeError("RunRecorder is not open; use it as a context manager")
        self._write_row(row)
        log_time = time_ns(t)
        for topic, message in (messages or {}).items():
            data = message if topic in self._plain else to_jsonable(message)
            channel_id = self._channel(topic, data)
            payload = json.dumps(data, separators=(",", ":"), allow_nan=False).encode()
            self._mcap.add_message(
                channel_id, log_time=log_time, data=payload,
                publish_time=log_time, sequence=self._ticks,
            )
        self._ticks += 1

    def add_channel(self, topic: str, schema_name: str, schema: dict, plain: bool = False) -> None:
        """Register `topic` with a given JSON schema and name (e.g. Foxglove's well-known
        ``foxglove.SceneUpdate``) instead of the one inferred from its first message.
        `plain`: its messages are already plain finite JSON values (no `to_jsonable` pass)."""
        if plain:
            self._plain.add(topic)
        if self._mcap is None:
            raise RuntimeError("RunRecorder is not open; use it as a context manager")
        schema_id = self._mcap.register_schema(
            name=schema_name, encoding=SchemaEncoding.JSONSchema,
            data=json.dumps(schema, separators=(",", ":")).encode(),
        )
        self._channels[topic] = self._mcap.register_channel(
            topic=topic, message_encoding=MessageEncoding.JSON, schema_id=schema_id,
        )

    def close(self) -> None:
        """Finish the MCAP (summary, index) and flush the CSV; safe to call twice."""
        try:
            if self._mcap is not None:
                self._mcap.finish()
        finally:
            self._mcap = None
            for handle in (self._mcap_file, self._csv_file):
                if handle is not None:
                    handle.close()
            self._mcap_file = self._csv_file = self._csv = None

    def _write_row(self, row: dict[str, Any]) -> None:
        if self._columns is None:
            self._columns = list(row)
            self._column_set = frozenset(self._columns)
            self._csv.writerow(self._columns)
        if not row.keys() <= self._column_set:
            extra = [k for k in row if k not in self._column_set]
            raise KeyError(
                f"tick {self._ticks} has columns {extra} not in the first row; "
                "the CSV columns are fixed by the first row"
            )
        self._csv.writerow(format_row(row, self._columns))

    def _channel(self, topic: str, first_message: dict) -> int:
        if topic not in self._channels:
            schema = {"title": topic, **json_schema(first_message)}
            schema_id = self._mcap.register_schema(
                name=schema_name(topic),
                encoding=SchemaEncoding.JSONSchema,
                data=json.dumps(schema, separators=(",", ":")).encode(),
            )
            self._channels[topic] = self._mcap.register_channel(
                topic=topic, message_encoding=MessageEncoding.JSON, schema_id=schema_id,
            )
        return self._channels[topic]


def read_mcap(path: str | Path) -> dict[str, list[tuple[int, dict]]]:
    """Every message of an MCAP file: topic -> [(log_time [ns], JSON dict), ...], time order."""
    out: dict[str, list[tuple[int, dict]]] = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        if summary is not None:
            for channel in summary.channels.values():
                out.setdefault(channel.topic, [])
        for _, channel, message in reader.iter_messages(log_time_order=True):
            out.setdefault(channel.topic, []).append((message.log_time, json.loads(message.data)))
    return out


@dataclass(frozen=True)
class ChannelSummary:
    topic: str
    schema_name: str
    message_encoding: str
    message_count: int


@dataclass(frozen=True)
class McapSummary:
    channels: dict[str, ChannelSummary] = field(default_factory=dict)
    message_count: int = 0
    start_ns: int = 0
    end_ns: int = 0

    @property
    def duration(self) -> float:
        """[s] between the first and the last message."""
        return (self.end_ns - self.start_ns) * 1e-9

    def to_dict(self) -> dict:
        return {
            "channels": {
                t: {"schema": c.schema_name, "encoding": c.message_encoding,
                    "messages": c.message_count}
                for t, c in self.channels.items()
            },
            "message_count": self.message_count,
            "start_ns": self.start_ns,
            "end_ns": self.end_ns,
        }


def mcap_summary(path: str | Path) -> McapSummary:
    """Channels, message counts per topic and time range of an MCAP file, from its summary."""
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    if summary is None or summary.statistics is None:
        raise ValueError(f"{path}: MCAP has no summary section (was the recorder closed?)")
    stats = summary.statistics
    channels = {}
    for cid, channel in sorted(summary.channels.items()):
        schema = summary.schemas.get(channel.schema_id)
        channels[channel.topic] = ChannelSummary(
            topic=channel.topic,
            schema_name=schema.name if schema is not None else "",
            message_encoding=channel.message_encoding,
            message_count=stats.channel_message_counts.get(cid, 0),
        )
    return McapSummary(channels, stats.message_count, stats.message_start_time,
                       stats.message_end_time)
