"""What an MCAP file holds, without Foxglove: channels, schemas, counts, time range, fields.

`inspect_mcap` reads the file once: the summary section for the channels and counts
(`pidexp.log.mcapread.mcap_summary`), then every message for its size and time, decoding
only each channel's first message to describe its fields. A file without its summary (a
run killed mid-write) is read record by record up to its cut, CRCs validated, and the
report says it is unfinished.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from google.protobuf.json_format import MessageToDict
from mcap.reader import make_reader
from mcap.records import Channel, Message, Schema
from mcap_protobuf.decoder import DecoderFactory

from pidexp.errors import ExperimentError
from pidexp.log.mcapread import cut_records, mcap_summary


@dataclass
class ChannelReport:
    topic: str
    schema: str
    encoding: str
    messages: int
    start_ns: int = 0
    end_ns: int = 0
    bytes: int = 0
    fields: str = ""  # the first message's layout, one line

    @property
    def rate_hz(self) -> float | None:
        span = (self.end_ns - self.start_ns) * 1e-9
        return (self.messages - 1) / span if self.messages > 1 and span > 0 else None


@dataclass
class McapReport:
    path: str
    size: int
    message_count: int
    start_ns: int
    end_ns: int
    channels: list[ChannelReport] = field(default_factory=list)
    unfinished: bool = False  # no summary section: the records up to the file's cut

    def to_dict(self) -> dict:
        out = asdict(self)
        for channel, report in zip(out["channels"], self.channels):
            channel["rate_hz"] = report.rate_hz
        return out


def describe(value: Any, depth: int = 0) -> str:
    """A one-line layout of a decoded JSON message: ``t, q[19], contact{LF{...}, ...}``."""
    if isinstance(value, dict):
        if depth >= 1:
            return "{" + ", ".join(list(value)[:4]) + (", ..." if len(value) > 4 else "") + "}"
        return ", ".join(f"{k}{_suffix(v, depth)}" for k, v in value.items())
    return type(value).__name__


def _suffix(value: Any, depth: int) -> str:
    if isinstance(value, list):
        return f"[{len(value)}]"
    if isinstance(value, dict):
        return describe(value, depth + 1)
    return ""


def describe_foxglove(schema: str, message: dict) -> str:
    """Frames of a FrameTransforms, primitives per kind of a SceneUpdate."""
    if schema == "foxglove.JointStates":
        joints = message.get("joints", [])
        names = ", ".join(j["name"] for j in joints[:3]) + (", ..." if len(joints) > 3 else "")
        return f"joints[{len(joints)}]: {names}"
    if schema == "foxglove.FrameTransforms":
        frames = [f"{t['parent_frame_id']}->{t['child_frame_id']}" for t in message["transforms"]]
        shown = ", ".join(frames[:3]) + (", ..." if len(frames) > 3 else "")
        return f"transforms[{len(frames)}]: {shown}"
    entities = message.get("entities", [])
    kinds: dict[str, int] = {}
    for entity in entities:
        for kind in ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts",
                     "models"):
            if entity.get(kind):
                kinds[kind] = kinds.get(kind, 0) + len(entity[kind])
    ids = ", ".join(e["id"] for e in entities[:3]) + (", ..." if len(entities) > 3 else "")
    prims = ", ".join(f"{n} {k}" for k, n in kinds.items()) or "no primitives"
    return f"entities[{len(entities)}] ({ids}): {prims}"


def inspect_mcap(path: str | Path) -> McapReport:
    """Channels (schema, encoding, messages, time range, bytes) and each one's field layout."""
    path = Path(path)
    if not path.is_file():
        raise ExperimentError(f"{path}: no such file")
    try:
        summary = mcap_summary(path)
    except Exception as exc:  # not an MCAP, or an unfinished one
        cut = _inspect_cut(path)
        if cut is None:
            raise ExperimentError(f"{path}: not an MCAP file: {' '.join(str(exc).split())}"
                                  ) from None
        return cut
    reports = {t: ChannelReport(t, c.schema_name, c.message_encoding, c.message_count)
               for t, c in summary.channels.items()}
    protobuf = DecoderFactory()
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(log_time_order=False):
            report = reports[channel.topic]
            if not report.fields:
                report.start_ns = report.end_ns = message.log_time
                report.fields = _fields(report, message.data, schema, protobuf)
            report.start_ns = min(report.start_ns, message.log_time)
            report.end_ns = max(report.end_ns, message.log_time)
            report.bytes += len(message.data)
    return McapReport(str(path), path.stat().st_size, summary.message_count, summary.start_ns,
                      summary.end_ns, list(reports.values()))


def _inspect_cut(path: Path) -> McapReport | None:
    """The report of an MCAP file read record by record up to its cut (no summary: the
    writer was killed); None when not even its header and one channel read."""
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    reports: dict[str, ChannelReport] = {}
    protobuf = DecoderFactory()
    for record in cut_records(path):
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
            schema = schemas.get(record.schema_id)
            reports.setdefault(record.topic, ChannelReport(
                record.topic, schema.name if schema else "", record.message_encoding, 0))
        elif isinstance(record, Message):
            if record.channel_id not in channels:  # not a pidexp MCAP past here: stop
                break
            channel = channels[record.channel_id]
            report = reports[channel.topic]
            if not report.messages:
                report.start_ns = report.end_ns = record.log_time
                report.fields = _fields(report, record.data, schemas.get(channel.schema_id),
                                        protobuf)
            report.messages += 1
            report.start_ns = min(report.start_ns, record.log_time)
            report.end_ns = max(report.end_ns, record.log_time)
            report.bytes += len(record.data)
    if not reports:
        return None
    timed = [r for r in reports.values() if r.messages]
    return McapReport(str(path), path.stat().st_size, sum(r.messages for r in timed),
                      min((r.start_ns for r in timed), default=0),
                      max((r.end_ns for r in timed), default=0), list(reports.values()),
                      unfinished=True)


def _fields(report: ChannelReport, data: bytes, schema, protobuf: DecoderFactory) -> str:
    """The first message's layout, decoded by its channel's schema."""
    decoder = protobuf.decoder_for(report.encoding, schema)
    if decoder is not None:
        message = MessageToDict(decoder(data), preserving_proto_field_name=True)
    elif report.encoding == "json":
        try:
            message = json.loads(data)
        except ValueError:
            return "(undecodable JSON)"
    else:
        return f"({report.encoding} payload)"
    if report.schema.startswith("foxglove."):
        return describe_foxglove(report.schema, message)
    return describe(message)


def format_report(report: McapReport) -> str:
    """The report as a text table, one channel a line."""
    span = (report.end_ns - report.start_ns) * 1e-9
    lines = [
        f"{report.path}: {report.size / 1e6:.2f} MB, {report.message_count} messages in "
        f"{len(report.channels)} channels, t = {report.start_ns * 1e-9:.4f} .. "
        f"{report.end_ns * 1e-9:.4f} s ({span:.3f} s)"
        + (" -- unfinished (no summary: the writer stopped); its records up to the cut"
           if report.unfinished else ""),
    ]
    rows = [("topic", "schema", "enc", "messages", "rate [Hz]", "B/msg", "t [s]", "fields")]
    for c in report.channels:
        rate = f"{c.rate_hz:.1f}" if c.rate_hz is not None else "-"
        per = f"{c.bytes / c.messages:.0f}" if c.messages else "-"
        when = f"{c.start_ns * 1e-9:.3f}..{c.end_ns * 1e-9:.3f}"
        rows.append((c.topic, c.schema, c.encoding, str(c.messages), rate, per, when, c.fields))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]) - 1)]
    for r in rows:
        lines.append("  ".join(v.ljust(w) for v, w in zip(r, widths)) + "  " + r[-1])
    return "\n".join(lines)
