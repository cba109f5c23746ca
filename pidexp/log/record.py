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
from concurrent.futures import Future, ThreadPoolExecutor
import math
import re
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
import orjson
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import (
    Channel, Chunk, ChunkIndex, DataEnd, Footer, Header, Schema, Statistics,
    SummaryOffset,
)
from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap.writer import MCAP0_MAGIC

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
    kind = value.dtype.kind
    if kind == "f" and value.ndim == 1:  # (nested lists of a 2-d array: the generic path)
        values = value.tolist()
        total = sum(values)  # finite only when every value is (else: NaN/inf -> None below)
        return values if total - total == 0.0 else to_jsonable(values)
    if kind in "biu":
        return value.tolist()
    return _to_jsonable(value)


def _list_jsonable(value: list) -> list:
    if all(type(v) is float and v - v == 0.0 for v in value):
        return list(value)
    if all(type(v) is str for v in value):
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


def json_payload(message: Any) -> bytes:
    """``json.dumps(to_jsonable(message))`` (compact, no NaN) as bytes, or text that decodes
    to the same JSON value, faster.

    orjson writes the message itself when it holds only exact str / int / float / bool /
    None / list / tuple / dict values with str keys, and numpy arrays and scalars through
    `_numpy_json` (``tolist()`` / ``float()``: the values `to_jsonable` gives). Like
    `to_jsonable`, it writes NaN and inf as null. Anything else (a non-str dict key, an
    int beyond 64 bits, a subclass, a dataclass, a date, an unknown type) makes it raise,
    and the plain copy is written by `json` as before. Its floats are shortest
    round-trip texts (``1e-05`` may read ``0.00001``): the decoded values are the same."""
    try:
        return orjson.dumps(message, default=_numpy_json, option=_ORJSON_STRICT)
    except TypeError:  # orjson.JSONEncodeError is a TypeError
        pass
    return json.dumps(to_jsonable(message), separators=(",", ":"), allow_nan=False).encode()


# Subclasses of str / int / dict / list, dataclasses and dates go to `_numpy_json` (which
# refuses them) rather than being written by orjson's own rules.
_ORJSON_STRICT = (orjson.OPT_PASSTHROUGH_SUBCLASS | orjson.OPT_PASSTHROUGH_DATACLASS
                  | orjson.OPT_PASSTHROUGH_DATETIME)


def _numpy_json(value: Any) -> Any:
    """What orjson does not write itself, as `to_jsonable` converts it: numpy arrays of
    bools, ints and floats as lists, numpy scalars as Python numbers (floats of every
    width as the Python float of their value; orjson's own numpy option would write a
    float32 by its float32 digits)."""
    kind = type(value)
    if kind is np.ndarray and value.dtype.kind in "biuf":
        return value.tolist()
    if kind is np.float64 or isinstance(value, np.floating):
        return float(value)
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    raise TypeError(f"{kind.__name__} is left to to_jsonable")


def plain_payload(message: Any) -> bytes:
    """``json.dumps(message, allow_nan=False)`` (compact) of a plain JSON value, or text
    decoding to the same value: orjson, unless its text has a null (which a NaN or inf
    would give), then `json`, which raises on NaN / inf as before."""
    try:
        payload = orjson.dumps(message, option=orjson.OPT_PASSTHROUGH_SUBCLASS)
    except TypeError:
        payload = b"null"
    if b"null" not in payload:
        return payload
    return json.dumps(message, separators=(",", ":"), allow_nan=False).encode()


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


_PLAIN_CELLS = frozenset((float, int, str, type(None)))
# numpy's scalars whose Python number (.item()) format_cell writes as it writes them
_NUMPY_NUMBERS = frozenset((np.float64, np.float32, np.float16, np.int64, np.int32, np.int16,
                            np.int8, np.uint64, np.uint32, np.uint16, np.uint8))
_QUOTED = re.compile(rb'"[^"]*"')  # the str cells in orjson's text (no escapes: no '\"')
_DIGIT = re.compile(rb"[0-9]")
# orjson writes a float with the digits of repr (both shortest round-trip), in repr's
# layout but for exponents (repr: |x| < 1e-4 or >= 1e16): one-digit negative exponents
# unpadded (e-7 for e-07; e-1 .. e-5 never occur), positive ones unsigned (e16 for e+16),
# and [1e-5, 1e-4) as plain decimals (0.0000152 for 1.52e-05).
# With no digit in a str cell, these match numbers only (and both start with a literal:
# the regex engine skips to it).
_PAD_EXPONENT = re.compile(rb"e-(?=[0-9][,\]])")  # -> e-0
_SIGN_EXPONENT = re.compile(rb"e(?=[0-9])")  # -> e+
_TINY_DECIMAL = re.compile(rb"0\.0000[0-9]+")


def _tiny_repr(match: re.Match) -> bytes:
    """A plain decimal in [1e-5, 1e-4) in repr's layout (``0.0000152`` -> ``1.52e-05``),
    when it is a whole cell (not the tail of ``10.00001``)."""
    before = match.string[match.start() - 1]
    if before not in b"[,-":
        return match[0]
    digits = match[0][6:]
    return digits[:1] + (b"." + digits[1:] if len(digits) > 1 else b"") + b"e-05"


def _cells_text(cells: list, nones: int) -> bytes | None:
    """orjson's text of a list of cells (or of rows of cells) with its numbers in repr's
    layout, or None when a cell would come out otherwise than `format_cell` writes it:
    an int beyond 64 bits, a str with a character JSON escapes or a digit (the exponent
    rewrite looks at digits), a null that is not one of the `nones` Nones (a NaN or inf)."""
    try:
        text = orjson.dumps(cells)
    except TypeError:  # an int beyond 64 bits
        return None
    if (b"\\" in text or text.count(b"null") != nones
            or (b'"' in text and _DIGIT.search(b"".join(_QUOTED.findall(text))))):
        return None
    text = _SIGN_EXPONENT.sub(b"e+", _PAD_EXPONENT.sub(b"e-0", text))
    if b"0.0000" in text:
        text = _TINY_DECIMAL.sub(_tiny_repr, text)
    return text


def format_line(row: dict[str, Any], columns: list[str], values: list | None = None) -> str | None:
    """``",".join(format_row(row, columns))`` when that is the text of the row as
    csv.writer writes it (no cell needs quoting), else None (the caller then formats
    the cells one by one).

    The common row (exact floats, ints, strs and Nones) is written by orjson as a JSON
    array and turned into the CSV line: its floats are shortest round-trip texts, the
    digits of repr, put in repr's layout where they differ (the exponents); ints are
    their digits; Nones (null) become blank cells and strs lose their quotes. A row that
    this would write otherwise than `format_cell` is left to the cell-by-cell path: a
    bool (numpy numbers are written as their Python numbers), a NaN or inf (null too, but blank / "inf" in the CSV), a str
    with a character JSON escapes, a digit (the exponent rewrite looks at digits), a
    comma (csv.writer quotes it) or the text "null"."""
    if values is None:  # (the caller's: the row's values when its keys are `columns`)
        values = list(map(row.get, columns))
    if len(values) < 2:
        return None
    if not _PLAIN_CELLS.issuperset(map(type, values)):  # numpy numbers: as Python's
        values = [v.item() if type(v) in _NUMPY_NUMBERS else v for v in values]
        if not _PLAIN_CELLS.issuperset(map(type, values)):
            return None
    text = _cells_text(values, values.count(None))
    if text is None:
        return None
    line = (b"," + text[1:-1]).replace(b",null", b",")[1:].replace(b'"', b"").decode()
    if line.count(",") != len(values) - 1:
        return None
    return line


def format_lines(rows: list[list]) -> str | None:
    """The CSV text (lines ending in newlines) of rows of cells that are all exact floats,
    ints, strs or Nones, the same number in each (at least two): what `format_line`
    writes of each, from one orjson text of them all; or None when one of them needs
    the cell-by-cell path (as `format_line` decides)."""
    text = _cells_text(rows, sum(row.count(None) for row in rows))
    if text is None:
        return None
    text = text.replace(b",null", b",").replace(b"[null", b"[").replace(b'"', b"")
    lines = text[2:-2].split(b"],[")
    commas = len(rows[0]) - 1
    if len(lines) != len(rows) or any(line.count(b",") != commas for line in lines):
        return None
    lines.append(b"")
    return b"\n".join(lines).decode()


_MESSAGE_HEAD = struct.Struct("<BQHIQQ")  # opcode, record length, channel, sequence, 2 times
_OPCODE_MESSAGE = int(Opcode.MESSAGE)
_INDEX_HEAD = struct.Struct("<BQHI")  # opcode, record length, channel, records' length
_MESSAGE_FIELDS = 2 + 4 + 8 + 8  # the message record's bytes before its data


class McapWriter:
    """A chunked, zstd-compressed MCAP writer for many small messages.

    It writes the same bytes as ``mcap.writer.Writer(stream)`` with its defaults
    (1 MiB chunks, zstd, every index, schemas / channels / statistics / summary
    offsets repeated in the summary, CRCs of the chunks and the summary), and uses
    the mcap package's record classes for every record but the messages. A message
    costs one struct.pack and a bytearray append rather than a record object and
    six writes: at 9 messages per control tick that is most of the writer's time.
    With `background` a full chunk is compressed and written on a thread while the
    next one fills (the same bytes); `finish` waits for it. The stream is the writer's
    until `finish` returns.
    """

    def __init__(self, stream: BinaryIO, chunk_size: int = 1024 * 1024,
                 background: bool = False):
        self._stream = stream
        self._chunk_size = chunk_size
        # background: chunks are compressed and written by a thread of the writer's own
        # (zstd lets go of the GIL), one at a time and in order, while the next one fills
        self._pool = ThreadPoolExecutor(1, "mcap-chunks") if background else None
        self._pending: Future | None = None
        self._chunk = bytearray()  # the records of the open chunk, uncompressed
        self._chunk_messages = 0
        self._chunk_start = self._chunk_end = 0  # log times of the open chunk's messages
        self._chunk_index: dict[int, list[int]] = {}  # channel -> [time, offset, time, ...]
        self._chunk_indexes: list[ChunkIndex] = []
        self._schemas: dict[int, Schema] = {}
        self._channels: dict[int, Channel] = {}
        self._counts: dict[int, int] = {}  # messages per channel, in first-message order
        self._messages = 0
        self._start = self._end = 0  # first and last log time of the file

    def start(self, profile: str = "", library: str = "") -> None:
        self._stream.write(MCAP0_MAGIC)
        self._write_records(Header(profile, library))

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        schema = Schema(id=len(self._schemas) + 1, data=data, encoding=encoding, name=name)
        self._schemas[schema.id] = schema
        self._chunk += _record_bytes(schema)
        self._maybe_finish_chunk()
        return schema.id

    def register_channel(self, topic: str, message_encoding: str, schema_id: int) -> int:
        channel = Channel(id=len(self._channels) + 1, topic=topic,
                          message_encoding=message_encoding, metadata={}, schema_id=schema_id)
        self._channels[channel.id] = channel
        self._chunk += _record_bytes(channel)
        self._maybe_finish_chunk()
        return channel.id

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int,
                    sequence: int = 0) -> None:
        self.add_messages(log_time, publish_time, sequence, ((channel_id, data),))

    def add_messages(self, log_time: int, publish_time: int, sequence: int,
                     messages) -> None:
        """`add_message` of each (channel id, data) in `messages`, in order, all with the
        same times and sequence (one control tick's): the bytes of one call each."""
        counts = self._counts
        pack, size = _MESSAGE_HEAD.pack, self._chunk_size
        for channel_id, data in messages:
            chunk = self._chunk  # (a new chunk, and index, after _finish_chunk)
            index = self._chunk_index.get(channel_id)
            if index is None:
                index = self._chunk_index[channel_id] = []
            index += (log_time, len(chunk))  # flat: time, offset, time, offset ...
            chunk += pack(_OPCODE_MESSAGE, _MESSAGE_FIELDS + len(data), channel_id, sequence,
                          log_time, publish_time)
            chunk += data
            if self._chunk_messages:
                if log_time < self._chunk_start:
                    self._chunk_start = log_time
                elif log_time > self._chunk_end:
                    self._chunk_end = log_time
            else:
                self._chunk_start = self._chunk_end = log_time
            self._chunk_messages += 1
            if self._messages:
                if log_time < self._start:
                    self._start = log_time
                elif log_time > self._end:
                    self._end = log_time
            else:
                self._start = self._end = log_time
            self._messages += 1
            counts[channel_id] = counts.get(channel_id, 0) + 1
            if len(chunk) > size:
                self._finish_chunk()

    def finish(self) -> None:
        """The last chunk, the data end, the summary section and the footer."""
        try:
            self._finish_chunk()
            self._wait()
        finally:
            if self._pool is not None:
                self._pool.shutdown(wait=True)
                self._pool = None
        self._write_records(DataEnd(0))
        summary_start = self._stream.tell()
        summary = RecordBuilder()
        offsets = []
        groups = (
            (Opcode.SCHEMA, self._schemas.values()),
            (Opcode.CHANNEL, self._channels.values()),
            (Opcode.STATISTICS, [self._statistics()]),
            (Opcode.CHUNK_INDEX, self._chunk_indexes),
            (Opcode.ATTACHMENT_INDEX, []),
            (Opcode.METADATA_INDEX, []),
        )
        for opcode, records in groups:
            group_start = summary.count
            for record in records:
                record.write(summary)
            offsets.append(SummaryOffset(opcode, summary_start + group_start,
                                         summary.count - group_start))
        offset_start = summary_start + summary.count
        for offset in offsets:
            offset.write(summary)
        data = summary.end()
        crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 8 + 8 + 4,
                                     summary_start if data else 0, offset_start),
                         zlib.crc32(data))
        self._stream.write(data)
        self._write_records(Footer(summary_start if data else 0, offset_start, crc))
        self._stream.write(MCAP0_MAGIC)

    def _statistics(self) -> Statistics:
        return Statistics(
            attachment_count=0, channel_count=len(self._channels),
            channel_message_counts=self._counts, chunk_count=len(self._chunk_indexes),
            message_count=self._messages, message_end_time=self._end,
            message_start_time=self._start, metadata_count=0,
            schema_count=len(self._schemas),
        )

    def _maybe_finish_chunk(self) -> None:
        if len(self._chunk) > self._chunk_size:
            self._finish_chunk()

    def _finish_chunk(self) -> None:
        """Compress the open chunk and write it with its message indexes (none without
        messages: schemas and channels then stay for the next chunk, as mcap's Writer does);
        with `background`, on the writer's thread (in order), while the next one fills."""
        if not self._chunk_messages:
            return
        job = (bytes(self._chunk), self._chunk_start, self._chunk_end, self._chunk_index)
        self._chunk = bytearray()
        self._chunk_messages = 0
        self._chunk_index = {}
        if self._pool is None:
            self._write_chunk(*job)
        else:
            if self._pending is not None:
                self._pending.result()  # one chunk in flight at a time (and its errors here)
            self._pending = self._pool.submit(self._write_chunk, *job)

    def _wait(self) -> None:
        """Every chunk handed to the writer's thread written (its error raised here)."""
        if self._pending is not None:
            pending, self._pending = self._pending, None
            pending.result()

    def _write_chunk(self, data: bytes, start: int, end: int,
                     chunk_index: dict[int, list[int]]) -> None:
        compressed = zstandard.compress(data)
        chunk = Chunk(compression="zstd", data=compressed, message_start_time=start,
                      message_end_time=end, uncompressed_crc=zlib.crc32(data),
                      uncompressed_size=len(data))
        chunk_offset = self._stream.tell()
        chunk_bytes = _record_bytes(chunk)
        self._stream.write(chunk_bytes)
        index_start = self._stream.tell()
        parts = []  # MessageIndex records, as their write method lays them out
        offsets = {}
        length = 0
        for channel_id, entries in chunk_index.items():
            offsets[channel_id] = index_start + length
            n = 8 * len(entries)  # bytes of the (time, offset) pairs
            parts.append(_INDEX_HEAD.pack(Opcode.MESSAGE_INDEX, 2 + 4 + n, channel_id, n))
            parts.append(struct.pack("<%dQ" % len(entries), *entries))
            length += _INDEX_HEAD.size + n
        index_bytes = b"".join(parts)
        self._stream.write(index_bytes)
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=start, message_end_time=end, chunk_start_offset=chunk_offset,
            chunk_length=len(chunk_bytes), message_index_offsets=offsets,
            message_index_length=len(index_bytes), compression="zstd",
            compressed_size=len(compressed), uncompressed_size=len(data),
        ))

    def _write_records(self, *records) -> None:
        for record in records:
            self._stream.write(_record_bytes(record))


def _record_bytes(record) -> bytes:
    """One mcap record, serialised by its own write method."""
    builder = RecordBuilder()
    record.write(builder)
    return builder.end()


class RunRecorder:
    """Context manager writing ``timeseries.csv`` and ``run.mcap`` into `run_dir`.

    The CSV columns are those of the first row, in its order; a later row may
    leave columns out (blank cells) but may not add any. Topics get a channel
    the first time they appear. Both files are finished on close, also when
    the ``with`` block raises. Rows of plain cells are written 64 at a time (one
    orjson text for the block); the files are complete once the recorder is closed.
    """

    def __init__(self, run_dir: str | Path, csv_buffer: int = 1 << 20):
        self.run_dir = Path(run_dir)
        self.csv_path = self.run_dir / CSV_NAME
        self.mcap_path = self.run_dir / MCAP_NAME
        self._csv_buffer = csv_buffer
        self._rows: list[list] = []  # plain rows' cells not yet written (`_flush_rows`)
        self._block = 64
        self._columns: list[str] | None = None
        self._column_set: frozenset[str] = frozenset()
        self._channels: dict[str, int] = {}
        self._plain: set[str] = set()
        self._ticks = 0
        self._csv_file = None
        self._csv = None
        self._mcap_file = None
        self._mcap: McapWriter | None = None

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
        self._mcap = McapWriter(self._mcap_file, background=True)
        self._mcap.start(profile="", library="pidexp")
        return self

    def __enter__(self) -> "RunRecorder":
        return self.open()

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close()

    def log_tick(
        self, t: float, row: dict[str, Any], messages: dict[str, dict] | None = None
    ) -> None:
        """Append one CSV row and one MCAP message per topic at simulated time `t` [s].

        A message is a dict (written as JSON) or, on a channel registered with
        `add_channel`, its JSON payload already encoded (bytes)."""
        if self._csv is None or self._mcap is None:
            raise RuntimeError("RunRecorder is not open; use it as a context manager")
        self._write_row(row)
        log_time = time_ns(t)
        out = []
        for topic, message in (messages or {}).items():
            channel_id = self._channels.get(topic)
            if type(message) is bytes:  # already the JSON payload (a channel of add_channel)
                payload = message
            elif topic in self._plain:
                payload = plain_payload(message)
            elif channel_id is not None:
                payload = json_payload(message)
            else:  # a topic's first message: its schema is inferred from the plain copy
                data = to_jsonable(message)
                if out:  # its schema and channel records follow the messages before it
                    self._mcap.add_messages(log_time, log_time, self._ticks, out)
                    out = []
                channel_id = self._channel(topic, data)
                payload = json.dumps(data, separators=(",", ":"), allow_nan=False).encode()
            out.append((channel_id, payload))
        self._mcap.add_messages(log_time, log_time, self._ticks, out)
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
        """Write the CSV rows held back, finish the MCAP (summary, index) and flush the
        CSV; safe to call twice."""
        try:
            if self._csv_file is not None:
                self._flush_rows()
        finally:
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
        same = list(row) == self._columns  # the common row: the first row's keys, in order
        if not same and not row.keys() <= self._column_set:
            extra = [k for k in row if k not in self._column_set]
            raise KeyError(
                f"tick {self._ticks} has columns {extra} not in the first row; "
                "the CSV columns are fixed by the first row"
            )
        values = list(row.values()) if same else list(map(row.get, self._columns))
        if len(values) > 1 and _PLAIN_CELLS.issuperset(map(type, values)):
            self._rows.append(values)  # written a block at a time, by `_flush_rows`
            if len(self._rows) >= self._block:
                self._flush_rows()
            return
        self._flush_rows()
        self._write_values(values)

    def _flush_rows(self) -> None:
        """Write the rows held back (in order): one orjson text for them all, or row by row."""
        rows, self._rows = self._rows, []
        if not rows:
            return
        text = format_lines(rows)
        if text is not None:
            self._csv_file.write(text)
            return
        for values in rows:
            self._write_values(values)

    def _write_values(self, values: list) -> None:
        """One row's line: `format_line`, or `format_cell` of each cell (quoted as
        csv.writer quotes them)."""
        line = format_line({}, self._columns, values)
        if line is None:
            cell = _CELL.get
            cells = [(cell(type(v)) or format_cell)(v) for v in values]
            line = ",".join(cells)
            if not (line.count(",") == len(cells) - 1 > 0
                    and '"' not in line and "\n" not in line and "\r" not in line):
                self._csv.writerow(cells)
                return
        self._csv_file.write(line + "\n")  # what csv.writer writes when nothing is quoted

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
