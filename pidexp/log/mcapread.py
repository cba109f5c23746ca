"""Reading a run's MCAP back: decoded messages, the summary, a cut-off file's records.

Messages are decoded by their channel's declared schema: JSON channels by `json`,
protobuf channels by the classes mcap-protobuf-support builds from the schema's
FileDescriptorSet (then as dicts, field names as declared). CRCs are validated.
"""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass, field
from pathlib import Path
from collections.abc import Iterator
from typing import Any

from google.protobuf.json_format import MessageToDict
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from mcap_protobuf.decoder import DecoderFactory


def _as_dict(message: Any) -> dict:
    if isinstance(message, dict):
        return message
    return MessageToDict(message, preserving_proto_field_name=True,
                         always_print_fields_with_no_presence=True)


class _JsonDecoders:
    """mcap's decoder-factory protocol for JSON channels."""

    def decoder_for(self, message_encoding: str, schema: Schema | None):
        if message_encoding == "json":
            return lambda data: json.loads(data)
        return None


def read_mcap(path: str | Path) -> dict[str, list[tuple[int, dict]]]:
    """Every message of an MCAP file, decoded: topic -> [(log_time [ns], dict), ...] in
    log-time order (every channel listed). CRCs are validated. A file without its footer
    (a killed run's) is read up to its last complete record (`cut_records`); mcap's
    reader ends in an error there (it seeks the summary from the footer)."""
    if not _finished(path):
        return _read_cut_decoded(path)
    out: dict[str, list[tuple[int, dict]]] = {}
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True,
                             decoder_factories=[_JsonDecoders(), DecoderFactory()])
        summary = reader.get_summary()
        if summary is not None:
            for channel in summary.channels.values():
                out.setdefault(channel.topic, [])
        for _, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            out.setdefault(channel.topic, []).append((message.log_time, _as_dict(decoded)))
    return out


MAGIC = b"\x89MCAP0\r\n"  # an MCAP file's first and last bytes


def _finished(path: str | Path) -> bool:
    """The file ends with the magic after its footer (a writer that closed it)."""
    with open(path, "rb") as f:
        if f.seek(0, 2) < 2 * len(MAGIC):
            return False
        f.seek(-len(MAGIC), 2)
        return f.read() == MAGIC


def _read_cut_decoded(path: str | Path) -> dict[str, list[tuple[int, dict]]]:
    """`read_mcap` of a file that may end mid-record: its records up to the cut, decoded
    by the same decoders."""
    factories = (_JsonDecoders(), DecoderFactory())
    schemas: dict[int, Schema] = {}
    channels: dict[int, tuple[str, Any]] = {}  # id -> (topic, decoder)
    out: dict[str, list[tuple[int, dict]]] = {}
    for record in cut_records(path):
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            schema = schemas.get(record.schema_id)
            decoder = next(d for d in (f.decoder_for(record.message_encoding, schema)
                                       for f in factories) if d is not None)
            channels[record.id] = (record.topic, decoder)
            out.setdefault(record.topic, [])
        elif isinstance(record, Message):
            topic, decoder = channels[record.channel_id]
            out[topic].append((record.log_time, _as_dict(decoder(record.data))))
    for messages in out.values():
        messages.sort(key=lambda m: m[0])  # log-time order, as the summary's index gives
    return out


def cut_records(path: str | Path) -> Iterator[Any]:
    """The records of an MCAP file that may end mid-record (a killed run): every record up
    to the last complete one, CRCs validated, then the stream ends quietly."""
    with open(path, "rb") as f:
        try:
            yield from StreamReader(f, validate_crcs=True).records
        except (McapError, EOFError, ValueError, struct.error):  # the cut: the records before
            # it stand (struct.error: a file cut inside its header)
            return


def read_cut_mcap(path: str | Path) -> dict[str, list[tuple[int, bytes]]]:
    """The messages of an MCAP file that may end mid-record (`cut_records`);
    topic -> [(log_time, raw data)]."""
    channels: dict[int, Channel] = {}
    out: dict[str, list[tuple[int, bytes]]] = {}
    for record in cut_records(path):
        if isinstance(record, Channel):
            channels[record.id] = record
            out.setdefault(record.topic, [])
        elif isinstance(record, Message):
            out[channels[record.channel_id].topic].append((record.log_time, record.data))
    return out


@dataclass(frozen=True)
class ChannelSummary:
    topic: str
    schema_name: str
    schema_encoding: str
    message_encoding: str
    message_count: int


@dataclass(frozen=True)
class McapSummary:
    channels: dict[str, ChannelSummary] = field(default_factory=dict)
    message_count: int = 0
    start_ns: int = 0
    end_ns: int = 0
    attachments: tuple[str, ...] = ()
    metadata: tuple[str, ...] = ()

    @property
    def duration(self) -> float:
        """[s] between the first and the last message."""
        return (self.end_ns - self.start_ns) * 1e-9

    def to_dict(self) -> dict:
        return {
            "channels": {t: {"schema": c.schema_name, "schema_encoding": c.schema_encoding,
                             "encoding": c.message_encoding, "messages": c.message_count}
                         for t, c in self.channels.items()},
            "message_count": self.message_count,
            "start_ns": self.start_ns,
            "end_ns": self.end_ns,
            "attachments": list(self.attachments),
            "metadata": list(self.metadata),
        }


def mcap_summary(path: str | Path) -> McapSummary:
    """Channels, message counts per topic, time range, attachments and metadata names of
    an MCAP file, from its summary section."""
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    if summary is None or summary.statistics is None:
        raise ValueError(f"{path}: MCAP has no summary section (was the writer closed?)")
    stats = summary.statistics
    channels = {}
    for cid, channel in sorted(summary.channels.items()):
        schema = summary.schemas.get(channel.schema_id)
        channels[channel.topic] = ChannelSummary(
            topic=channel.topic,
            schema_name=schema.name if schema is not None else "",
            schema_encoding=schema.encoding if schema is not None else "",
            message_encoding=channel.message_encoding,
            message_count=stats.channel_message_counts.get(cid, 0),
        )
    return McapSummary(channels, stats.message_count, stats.message_start_time,
                       stats.message_end_time,
                       tuple(a.name for a in summary.attachment_indexes),
                       tuple(m.name for m in summary.metadata_indexes))
