"""What an MCAP file holds, without Foxglove: channels, schemas, counts, time range, fields.

`inspect_mcap` reads the file once: the summary section for the channels and counts
(`pidexp.log.mcapread.mcap_summary`), then every message for its size and time, decoding
each protobuf channel's first message to describe its fields. A JSON channel whose
schema declares its properties (`/tick`: a value absent in a tick is a key left out of
that message) is described by its schema: every declared property and how many messages
hold it (every message decoded), so a key that appears in some ticks only, or never, is
listed too. A file without its summary (a run killed mid-write) is read record by record
up to its cut, CRCs validated, and the report says it is unfinished.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from google.protobuf.json_format import MessageToDict
import orjson
from mcap.reader import make_reader
from mcap.records import Channel, Header, Message, Schema
from mcap_protobuf.decoder import DecoderFactory

from pidexp.errors import ExperimentError
from pidexp.log.mcapread import cut_records, mcap_summary


@dataclass
class PropertyCount:
    """A property declared by a channel's JSON schema and the messages that hold it."""

    name: str
    type: str  # the schema's type: number, boolean, string, array
    messages: int = 0
    length: int | None = None  # an array's length in the first message holding it


@dataclass
class ChannelReport:
    topic: str
    schema: str
    encoding: str
    messages: int
    start_ns: int = 0
    end_ns: int = 0
    bytes: int = 0
    fields: str = ""  # the first message's layout (a declared schema: its counts), one line
    properties: list[PropertyCount] | None = None  # a JSON schema's declared properties
    undeclared: dict[str, int] = field(default_factory=dict)  # keys the schema lacks: count
    undecodable: int = 0  # messages of a declared schema that are no JSON object

    def count_keys(self, data: bytes) -> None:
        """Count which declared properties one JSON message holds."""
        try:
            message = orjson.loads(data)
        except orjson.JSONDecodeError:
            message = None
        if not isinstance(message, dict):
            self.undecodable += 1
            return
        declared = {p.name: p for p in self.properties or ()}
        for key, value in message.items():
            prop = declared.get(key)
            if prop is None:
                self.undeclared[key] = self.undeclared.get(key, 0) + 1
                continue
            prop.messages += 1
            if prop.length is None and isinstance(value, list):
                prop.length = len(value)

    def property_summary(self) -> str:
        """``99 declared: 80 in every message, 15 in some, 4 in none``."""
        props = self.properties or []
        every = sum(p.messages == self.messages for p in props)
        none = sum(p.messages == 0 for p in props)
        text = (f"{len(props)} declared: {every} in every message, "
                f"{len(props) - every - none} in some, {none} in none")
        return text + (f", {len(self.undeclared)} undeclared" if self.undeclared else "")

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


def declared_properties(schema: Schema | None) -> list[PropertyCount] | None:
    """The properties of a JSON schema record (pidexp's channels declare theirs), or None."""
    if schema is None or schema.encoding != "jsonschema":
        return None
    try:
        props = json.loads(schema.data).get("properties")
    except (ValueError, AttributeError):
        return None
    if not isinstance(props, dict):
        return None
    return [PropertyCount(name, str(p.get("type", "?")) if isinstance(p, dict) else "?")
            for name, p in props.items()]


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
        what = ("is a folder, not an MCAP file (a run folder holds run.mcap)" if path.is_dir()
                else "not a regular file" if path.exists() else "no such file")
        raise ExperimentError(f"{path}: {what}")
    if path.stat().st_size == 0:
        raise ExperimentError(f"{path}: empty, not an MCAP file")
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
            if report.properties is not None:
                report.count_keys(message.data)
            report.start_ns = min(report.start_ns, message.log_time)
            report.end_ns = max(report.end_ns, message.log_time)
            report.bytes += len(message.data)
    for report in reports.values():
        if report.properties is not None:
            report.fields = report.property_summary()
    return McapReport(str(path), path.stat().st_size, summary.message_count, summary.start_ns,
                      summary.end_ns, list(reports.values()))


def _inspect_cut(path: Path) -> McapReport | None:
    """The report of an MCAP file read record by record up to its cut (no summary: the
    writer was killed); None when not even its header reads (a header and no channel:
    the writer stopped before its first chunk was written whole)."""
    header = False
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    reports: dict[str, ChannelReport] = {}
    protobuf = DecoderFactory()
    for record in cut_records(path):
        header = header or isinstance(record, Header)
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
            if report.properties is not None:
                report.count_keys(record.data)
            report.messages += 1
            report.start_ns = min(report.start_ns, record.log_time)
            report.end_ns = max(report.end_ns, record.log_time)
            report.bytes += len(record.data)
    if not header:
        return None
    for report in reports.values():
        if report.properties is not None:
            report.fields = report.property_summary()
    timed = [r for r in reports.values() if r.messages]
    return McapReport(str(path), path.stat().st_size, sum(r.messages for r in timed),
                      min((r.start_ns for r in timed), default=0),
                      max((r.end_ns for r in timed), default=0), list(reports.values()),
                      unfinished=True)


def _fields(report: ChannelReport, data: bytes, schema, protobuf: DecoderFactory) -> str:
    """The first message's layout, decoded by its channel's schema; a JSON schema that
    declares its properties: those (`report.properties`, counted message by message)."""
    report.properties = declared_properties(schema)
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
    for c in report.channels:
        if c.properties is not None:
            lines += property_lines(c)
    return "\n".join(lines)


def property_lines(c: ChannelReport) -> list[str]:
    """A declared channel's properties: those in every message, in some (with how many
    hold each), in none, and keys its messages hold that the schema does not declare."""
    def name(p: PropertyCount) -> str:
        return p.name + (f"[{p.length}]" if p.length is not None else "")

    props = c.properties or []
    groups = [
        (f"in every message ({c.messages})", [name(p) for p in props if p.messages == c.messages]),
        ("in some (messages holding it)", [f"{name(p)} {p.messages}" for p in props
                                           if 0 < p.messages < c.messages]),
        ("in none (declared, never logged)", [p.name for p in props if p.messages == 0]),
        ("undeclared (messages holding it)", [f"{k} {n}" for k, n in c.undeclared.items()]),
    ]
    lines = [f"{c.topic} ({c.schema}): {c.property_summary()}"
             + (f"; {c.undecodable} messages not a JSON object" if c.undecodable else "")]
    for label, names in groups:
        if names:
            lines += _packed(f"  {label}: ", names)
    return lines


def _packed(first: str, items: list[str], width: int = 100) -> list[str]:
    """``first`` then the items, comma-separated, in lines of about `width` characters;
    an item is never split."""
    lines, line = [], first
    for i, item in enumerate(items):
        text = item + ("," if i < len(items) - 1 else "")
        if len(line) + len(text) + 1 > width and line.strip():
            lines.append(line.rstrip())
            line = "    "
        line += text + " "
    return lines + [line.rstrip()]
