"""The loop's fast recording paths write what the generic ones would.

- `McapWriter` writes the same bytes as ``mcap.writer.Writer`` (defaults, zstd), across
  chunk boundaries and with channels registered between messages;
- `format_row` gives `format_cell` of each cell; `to_jsonable`'s type dispatch gives the
  generic conversion;
- a pre-encoded ``/tf`` payload of `FoxgloveScene` is the JSON of its dict.
"""

import io
import json
import random

import numpy as np
import pytest
from mcap.writer import CompressionType, Writer

from pidexp.record import McapWriter, _to_jsonable, format_cell, format_row, to_jsonable


def _write(writer, plan) -> None:
    writer.start(profile="", library="pidexp")
    for step in plan:
        if step[0] == "schema":
            writer.register_schema(name=step[1], encoding="jsonschema", data=step[2])
        elif step[0] == "channel":
            writer.register_channel(topic=step[1], message_encoding="json", schema_id=step[2])
        else:
            _, channel, log_time, data, sequence = step
            writer.add_message(channel, log_time=log_time, data=data, publish_time=log_time,
                               sequence=sequence)
    writer.finish()


def _plan(seed: int, messages: int) -> list[tuple]:
    rng = random.Random(seed)
    plan = [("schema", "pidexp.a", b'{"type":"object"}'), ("channel", "/a", 1)]
    channels = 1
    for i in range(messages):
        if i in (7, 300):  # a channel (and its schema) appearing later in the run
            plan.append(("schema", f"pidexp.s{i}", json.dumps({"title": i}).encode()))
            channels += 1
            plan.append(("channel", f"/t{i}", channels))
        channel = rng.randint(1, channels)
        log_time = 2_500_000 * (i // 3) + rng.choice((0, 0, 1000))  # repeats and small jumps
        size = rng.choice((20, 300, 3000))
        data = json.dumps([rng.random() for _ in range(size // 20)]).encode()
        plan.append(("message", channel, log_time, data, i // 3))
    return plan


@pytest.mark.parametrize("chunk_size", [1024 * 1024, 4096, 100])
def test_mcap_writer_writes_the_bytes_of_mcaps_writer(chunk_size):
    plan = _plan(chunk_size, 600)
    ours, theirs = io.BytesIO(), io.BytesIO()
    _write(McapWriter(ours, chunk_size=chunk_size), plan)
    _write(Writer(theirs, chunk_size=chunk_size, compression=CompressionType.ZSTD), plan)
    assert ours.getvalue() == theirs.getvalue()


def test_mcap_writer_without_messages_matches_too():
    plan = [("schema", "pidexp.a", b"{}"), ("channel", "/a", 1)]
    ours, theirs = io.BytesIO(), io.BytesIO()
    _write(McapWriter(ours), plan)
    _write(Writer(theirs), plan)
    assert ours.getvalue() == theirs.getvalue()


CELLS = [0.1, -0.0, 0.0, float("nan"), float("inf"), -float("inf"), np.float64(1e-5),
         np.float64("nan"), 1e16, 1.2345678901234567e-300, 3, -7, True, False, None, "LF",
         "a,b", np.int64(4), np.bool_(True), np.float32(0.5), np.float32("nan")]


def test_format_row_is_format_cell_of_each_cell():
    row = {f"c{i}": v for i, v in enumerate(CELLS)}
    columns = [*row, "absent"]
    assert format_row(row, columns) == [format_cell(v) for v in CELLS] + [""]


VALUES = [*CELLS, [0.5, 1.5], [0.5, float("nan")], [np.float64(1.0), None], (1.0, "x"),
          np.array([1.0, np.nan, np.inf]), np.arange(3), np.array([True, False]),
          np.array(["a"]), {"a": {"b": np.zeros(2)}, 3: [None]}, {"x": (np.float64(2.0),)}]


@pytest.mark.parametrize("value", VALUES, ids=range(len(VALUES)))
def test_to_jsonable_dispatch_is_the_generic_conversion(value):
    fast, generic = to_jsonable(value), _to_jsonable(value)
    assert json.dumps(fast) == json.dumps(generic)
    assert type(fast) is type(generic) or isinstance(value, (dict, np.ndarray))


def test_tf_payload_is_the_json_of_the_transforms():
    from pidexp.config import load_config_dict
    from pidexp.foxglove import FoxgloveScene
    from pidexp.runner import Simulation

    sim = Simulation(load_config_dict({"duration": 0.05}, "tf"))
    scene = FoxgloveScene(sim)
    data = scene.data
    for tick in range(sim.ticks):
        t, ref, _, contacts, _ = sim.tick()
        encoded = scene.messages(t, ref, contacts, encoded=True)["/tf"]
        if tick == 5:  # signed zeros and a value that moves by less than the rounding
            data.xpos[1] = (-0.0, 1e-7, -1e-7)
            data.xquat[2] = (1.0, -0.0, 0.0, -4e-6)
            encoded = scene._tf_payload(t)
        plain = json.dumps(scene.transforms(t), separators=(",", ":"), allow_nan=False)
        assert encoded == plain.encode()


def test_csv_rows_are_what_csv_writer_writes(tmp_path):
    import csv

    from pidexp.record import RunRecorder

    rows = [{"t": 0.0, "a": "plain", "b": None}, {"t": 0.1, "a": "x,y", "b": 1.5},
            {"t": 0.2, "a": 'say "hi"', "b": float("nan")}, {"t": 0.3, "a": "two\nlines"},
            {"t": 0.4, "a": "cr\r", "b": True}, {"t": 0.5, "a": "", "b": ""}]
    with RunRecorder(tmp_path / "run") as rec:
        for row in rows:
            rec.log_tick(row["t"], row, {})
    expected = tmp_path / "expected.csv"
    with open(expected, "w", newline="") as f:
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(["t", "a", "b"])
        for row in rows:
            writer.writerow([format_cell(row.get(c)) for c in ("t", "a", "b")])
    assert (tmp_path / "run" / "timeseries.csv").read_bytes() == expected.read_bytes()
    with RunRecorder(tmp_path / "one") as rec:  # one column: a blank cell is quoted
        rec.log_tick(0.0, {"a": None}, {})
    assert (tmp_path / "one" / "timeseries.csv").read_text() == 'a\n""\n'


@pytest.mark.parametrize("value", [*VALUES, {True: 1.0}, {None: [1]}, {"a": [{False: 2}]},
                                   {"a": ({"b": np.float32(1.5)},)}, {"s": {1, 2}}],
                         ids=range(len(VALUES) + 5))
def test_json_payload_is_the_json_of_the_plain_copy(value):
    from pidexp.record import json_payload

    try:
        expected = json.dumps(to_jsonable(value), separators=(",", ":"), allow_nan=False)
    except (TypeError, ValueError) as exc:
        with pytest.raises(type(exc)):
            json_payload(value)
        return
    assert json_payload(value) == expected.encode()
