"""``run.mcap``: the run's channels, written by foxglove-sdk's MCAP writer.

- ``/tick`` (JSON, schema ``pidexp.Tick``): every tick, one flat message laid out from
  the declared signals (`pidexp.log.messages`: the state, feet, references,
  disturbances, the scenario's columns and the controller's signals), written a block
  at a time;
- ``/tf``, ``/joint_states``, ``/scene/robot``, ``/scene/forces``: Foxglove's
  well-known protobuf schemas (`pidexp.log.foxglove`), at their configured rates;
- ``/robot_description`` (the URDF the viewer draws, once) and the same URDF as the
  attachment ``robot.urdf``; the run's identity as the metadata record ``pidexp``.

The writer finishes its chunk and flushes the file after every block, so a run killed
mid-way leaves an MCAP that reads back to its last block.
"""

from __future__ import annotations

import json
from contextlib import contextmanager
from pathlib import Path

import foxglove
import numpy as np
import orjson
from foxglove.mcap import MCAPCompression, MCAPWriteOptions

from pidexp.log.messages import Field, MessageLayout, foot_key, signal_fields
from pidexp.log.runlog import Derived, RunLog
from pidexp.model.robot import FEET

MCAP_NAME = "run.mcap"
TOPIC_TICK = "/tick"
TOPIC_DESCRIPTION = "/robot_description"
URDF_ATTACHMENT = "robot.urdf"


def time_ns(t: float) -> int:
    """Simulated time [s] -> MCAP log time [ns]."""
    return int(round(t * 1e9))


def _derived_columns(width: int) -> dict[str, slice]:
    """Where the derived columns sit after a row's `width` raw columns."""
    return {"base_rpy": slice(width, width + 3), "slidevel": slice(width + 3, width + 15),
            "cone_pred": slice(width + 15, width + 19),
            "torso_error": slice(width + 19, width + 22)}


def block_values(rows: np.ndarray, derived: Derived) -> np.ndarray:
    """A block's raw rows with its derived columns appended (what the fields read)."""
    n = len(rows)
    return np.hstack([rows, derived.base_rpy, derived.slidevel.reshape(n, -1),
                      derived.cone_pred, derived.torso_error])


def tick_layout(log: RunLog, scenario_keys, text_keys) -> MessageLayout:
    """``pidexp.Tick``: one flat message per tick: the state, each foot's contact, the
    references, disturbances, the scenario's columns and every signal the controller
    declares (per-foot values as ``<name>_<foot>``; keys as the CSV's columns where
    they match: ``grf_LF`` is ``grf_LF_x/y/z``)."""
    slot = log.log.slot
    extra = _derived_columns(log.log.width)

    def one(group: str, name: str, k: int, width: int = 1) -> slice:
        start = slot(group, name).columns.start
        return slice(start + k * width, start + (k + 1) * width)

    def meaning(group: str, name: str) -> tuple[str, str]:
        s = slot(group, name).signal
        return s.unit, s.meaning

    fields = [Field("t", "number", slot("state", "t").columns, *meaning("state", "t"),
                    exact=True)]
    fields += [Field(name, "array", slot("state", name).columns, *meaning("state", name))
               for name in ("q", "v")]
    fields.append(Field("base_rpy", "array", extra["base_rpy"], "rad",
                        "base roll, pitch, yaw (pinocchio's rpy of the base rotation)"))
    fields.append(Field("torso_error", "array", extra["torso_error"], "m",
                        "base position minus the torso position reference"))
    for k, leg in enumerate(FEET):
        key = lambda name: foot_key(name, leg)  # noqa: E731
        slide = extra["slidevel"].start + 3 * k
        fields += [
            Field(key("stance"), "boolean", one("reference", "stance", k),
                  *meaning("reference", "stance")),
            Field(key("contact"), "boolean", one("contact", "in_contact", k),
                  *meaning("contact", "in_contact")),
            Field(key("foot"), "array", one("feet", "pos", k, 3), *meaning("feet", "pos")),
            Field(key("slidevel"), "array", slice(slide, slide + 3), "m/s",
                  "sliding velocity J v - (J v . n) n of the contact point"),
            Field(key("grf"), "array", one("contact", "grf", k, 3), *meaning("contact", "grf")),
            Field(key("cone"), "number", one("contact", "cone", k),
                  *meaning("contact", "cone")),
            Field(key("cone_pred"), "number",
                  slice(extra["cone_pred"].start + k, extra["cone_pred"].start + k + 1), "",
                  "friction-cone usage of the controller's predicted contact force"),
            Field(key("normal"), "array", one("reference", "normal", k, 3),
                  *meaning("reference", "normal")),
        ]
    for name, key in (("torso_pos", "torso_des"), ("swing_leg", "swing_leg"),
                      ("swing_pos", "swing_des"), ("gravity_comp", "gravity_comp")):
        s = slot("reference", name).signal
        (f,) = signal_fields(s, slot("reference", name).columns.start, key)
        fields.append(f._replace(omit="none") if s.labels else f)
    for (group, name), sl in log.log.slots.items():
        if group == "disturbance":
            fields += signal_fields(sl.signal, sl.columns.start)
    for i, key in enumerate(text_keys):
        fields.append(Field(key, "text", slice(i, i + 1), "", "the scenario's tick column"))
    for key in scenario_keys:
        if key not in text_keys:
            sl = slot("scenario", key)
            fields.append(Field(key, "number", sl.columns, "", sl.signal.meaning))
    for s in log.controller_signals:
        fields += signal_fields(s, slot("controller", s.name).columns.start)
    return MessageLayout("pidexp.Tick", "one control tick of a pidexp run: state, feet, "
                         "references, disturbances, the scenario's columns, the "
                         "controller's declared signals", fields)


def _json_schema(layout: MessageLayout) -> foxglove.Schema:
    return foxglove.Schema(name=layout.name, encoding="jsonschema",
                           data=json.dumps(layout.schema(), separators=(",", ":")).encode())


DESCRIPTION_SCHEMA = {"title": "std_msgs/String", "type": "object",
                      "properties": {"data": {"type": "string",
                                              "description": "the robot's URDF"}}}


@contextmanager
def _writing(path: Path):
    """foxglove-sdk reports a failed write (a full disk, a closed pipe) as a RuntimeError
    without the operating system's error number: name the file and keep its message."""
    try:
        yield
    except RuntimeError as exc:
        raise OSError(f"writing {path.name} failed: {exc}") from exc


class RunMcap:
    """The run's MCAP writer: pidexp's channels from blocks, the scene's from ticks."""

    def __init__(self, path: str | Path, urdf: str, metadata: dict[str, str]):
        self.path = Path(path)
        with _writing(self.path):
            self._open(urdf, metadata)

    def _open(self, urdf: str, metadata: dict[str, str]) -> None:
        path = self.path
        self.context = foxglove.Context()
        # zstd level 1: on a block of /tick messages about a third
        # faster than the writer's default level and no larger (measured on a walk)
        options = MCAPWriteOptions(compression=MCAPCompression.Zstd, compression_level=1,
                                   compression_threads=0, profile="")
        self._writer = foxglove.open_mcap(Path(path), allow_overwrite=True,
                                          context=self.context, writer_options=options)
        self._writer.write_metadata("pidexp", metadata)
        self._writer.attach(log_time=0, create_time=0, name=URDF_ATTACHMENT,
                            media_type="application/xml", data=urdf.encode())
        description = foxglove.Channel(
            TOPIC_DESCRIPTION, message_encoding="json", context=self.context,
            schema=foxglove.Schema(name="std_msgs/String", encoding="jsonschema",
                                   data=json.dumps(DESCRIPTION_SCHEMA).encode()))
        description.log(json.dumps({"data": urdf}).encode(), log_time=0)
        self._layouts: list[tuple[foxglove.Channel, MessageLayout]] = []

    def add_layout(self, topic: str, layout: MessageLayout) -> None:
        channel = foxglove.Channel(topic, message_encoding="json", context=self.context,
                                   schema=_json_schema(layout))
        self._layouts.append((channel, layout))

    def write_block(self, values: np.ndarray, times_ns: list[int], texts: list[list]) -> None:
        """Every tick's message of every layout, then the chunk finished and flushed."""
        with _writing(self.path):
            for channel, layout in self._layouts:
                # the SDK's native channel (`Channel.base`): its Python `log` checks the
                # message's type and encoding on each call, ~1/3 of the call's cost for
                # the bytes handed to it here (measured: 22 -> 8 µs per tick)
                log = channel.base.log
                for message, t in zip(layout.messages(values, texts), times_ns):
                    log(orjson.dumps(message, option=orjson.OPT_SERIALIZE_NUMPY), t)
            self._writer.flush()

    def close(self) -> None:
        if self._writer is not None:
            writer, self._writer = self._writer, None
            with _writing(self.path):
                writer.close()
