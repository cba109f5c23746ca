"""The loop's fast recording paths write what the generic ones would.

- `McapWriter` writes the same bytes as ``mcap.writer.Writer`` (defaults, zstd), across
  chunk boundaries and with channels registered between messages;
- `format_row` gives `format_cell` of each cell, and `format_line` (orjson's text of the
  row, rewritten where it differs) the text of those cells, or None; `to_jsonable`'s
  type dispatch gives the generic conversion; `json_payload` (orjson) and `plain_payload`
  decode to the JSON of the plain copy, type for type and bit for bit;
- a pre-encoded ``/tf`` payload of `FoxgloveScene` decodes to the JSON of its dict.
"""

import io
import json
import random

import numpy as np
import pytest
from mcap.writer import CompressionType, Writer

from pidexp.log.record import (
    McapWriter, _to_jsonable, format_cell, format_line, format_row, to_jsonable,
)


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


@pytest.mark.parametrize("background", [False, True])
@pytest.mark.parametrize("chunk_size", [1024 * 1024, 4096, 100])
def test_mcap_writer_writes_the_bytes_of_mcaps_writer(chunk_size, background):
    """Also with the chunks compressed and written on the writer's thread."""
    plan = _plan(chunk_size, 600)
    ours, theirs = io.BytesIO(), io.BytesIO()
    _write(McapWriter(ours, chunk_size=chunk_size, background=background), plan)
    _write(Writer(theirs, chunk_size=chunk_size, compression=CompressionType.ZSTD), plan)
    assert ours.getvalue() == theirs.getvalue()


@pytest.mark.parametrize("chunk_size", [1024 * 1024, 4096, 100])
def test_mcap_writer_add_messages_writes_those_of_add_message(chunk_size):
    """One add_messages call per run of messages with the same times and sequence (a
    tick's): the bytes of one add_message call each, and so mcap's Writer's (chunks
    written on the writer's thread, as the recorder has them)."""
    plan = _plan(chunk_size + 1, 600)
    ours, theirs = io.BytesIO(), io.BytesIO()
    writer = McapWriter(ours, chunk_size=chunk_size, background=True)
    writer.start(profile="", library="pidexp")
    batch, key = [], None
    for step in plan:
        if step[0] == "message" and (step[2], step[4]) == key:
            batch.append((step[1], step[3]))
            continue
        if batch:
            writer.add_messages(key[0], key[0], key[1], batch)
            batch, key = [], None
        if step[0] == "schema":
            writer.register_schema(name=step[1], encoding="jsonschema", data=step[2])
        elif step[0] == "channel":
            writer.register_channel(topic=step[1], message_encoding="json", schema_id=step[2])
        else:
            batch, key = [(step[1], step[3])], (step[2], step[4])
    if batch:
        writer.add_messages(key[0], key[0], key[1], batch)
    writer.finish()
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
    from pidexp.log.foxglove import FoxgloveScene
    from pidexp.orchestration.runner import Simulation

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
        assert same_json(json.loads(encoded), json.loads(plain))


def test_csv_rows_are_what_csv_writer_writes(tmp_path):
    import csv

    from pidexp.log.record import RunRecorder

    rows = [{"t": 0.0, "a": "plain", "b": None}, {"t": 0.1, "a": "x,y", "b": 1.5},
            {"t": 0.2, "a": 'say "hi"', "b": float("nan")}, {"t": 0.3, "a": "two\nlines"},
            {"t": 0.4, "a": "cr\r", "b": True}, {"t": 0.5, "a": "", "b": ""}]
    specials = list(rows)
    for i in range(300):  # plain rows held back in blocks, the odd one written between
        rows.append({"t": 0.6 + i, "a": "s", "b": 1e-5 * i} if i % 97 else specials[i % 6])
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


def same_json(a, b) -> bool:
    """Equal decoded JSON values, type for type (1 is not 1.0 nor True) and float bits
    (-0.0 is not 0.0)."""
    if type(a) is not type(b):
        return False
    if type(a) is dict:
        return list(a) == list(b) and all(same_json(a[k], b[k]) for k in a)
    if type(a) is list:
        return len(a) == len(b) and all(same_json(x, y) for x, y in zip(a, b))
    if type(a) is float:
        return a.hex() == b.hex()
    return a == b


TRICKY = [float("nan"), float("inf"), -float("inf"), -0.0, 0.0, 1e-300, 5e-324, 1e-5,
          1.5e-5, 9.999999999999999e-05, 1e-4, 1e15, 1e16, 1.7976931348623157e308, 0.1,
          1 / 3, -2.5e-7, 3, -7, 0, 2**63 - 1, 2**64, True, False, None, "", "LF", "é",
          'q"x', "a\\b", "tab\t", np.float64(1e-5), np.float64("nan"), np.float64(-0.0),
          np.float32(0.1), np.float32("inf"), np.float16(0.1), np.int64(-4), np.int32(7),
          np.uint8(200), np.bool_(False), np.array([1e-300, -0.0, np.nan, np.inf]),
          np.array([[1.0, 2.5e-6], [np.nan, 3.0]]), np.arange(6.0).reshape(2, 3)[:, 1],
          np.array([0.1], dtype=np.float32), np.array([1, 2], dtype=np.int64),
          np.array([True, False]), (1.0, None, "x"), [np.float64(2.0), [np.nan]]]


@pytest.mark.parametrize("value", [*VALUES, *TRICKY, {"t": TRICKY}, {True: 1.0}, {None: [1]},
                                   {"a": [{False: 2}]}, {"a": ({"b": np.float32(1.5)},)},
                                   {"s": {1, 2}}, {1.5: 2}, {"a": {"b": {3: np.nan}}}],
                         ids=range(len(VALUES) + len(TRICKY) + 8))
def test_json_payload_is_the_json_of_the_plain_copy(value):
    """orjson's text may differ (``1e16`` for ``1e+16``); its decoded value may not."""
    from pidexp.log.record import json_payload

    try:
        expected = json.dumps(to_jsonable(value), separators=(",", ":"), allow_nan=False)
    except (TypeError, ValueError) as exc:
        with pytest.raises(type(exc)):
            json_payload(value)
        return
    assert same_json(json.loads(json_payload(value)), json.loads(expected))


PLAIN = [{"a": [1.0, -0.0, 1e-7, 1e22, 3, True, None, "x"]}, [{"b": {"c": [0.5]}}], "s", 1,
         {"a": np.float64(0.25)}, {"a": [float("nan")]}, {"a": float("inf")}, {"a": {1, 2}},
         {"null": "null"}]


@pytest.mark.parametrize("value", PLAIN, ids=range(len(PLAIN)))
def test_plain_payload_is_jsons_and_refuses_nan_as_it(value):
    from pidexp.log.record import plain_payload

    try:
        expected = json.dumps(value, separators=(",", ":"), allow_nan=False)
    except (TypeError, ValueError) as exc:
        with pytest.raises(type(exc)):
            plain_payload(value)
        return
    assert same_json(json.loads(plain_payload(value)), json.loads(expected))


ROW_CELLS = [*CELLS, *[v for v in TRICKY if not isinstance(v, (np.ndarray, tuple, list))],
             "stand", "solved", "null", "nullable", "x,y", "1e5", "e-7", "10.00001", "a\nb",
             "cr\r", 1.52e-05, -1.52e-05, 0.000101, 10.00001, 123456789.125, 2.5e-7, -3.0e+20]


def test_format_line_is_the_text_of_format_row_or_none():
    """On rows of tricky cells (one at a time and mixed at random, with finite floats
    of every magnitude around them): orjson's line is the cells' text, or None."""
    import random

    rng = random.Random(0)
    taken = 0
    rows = [{"a": 0.5, "b": v} for v in ROW_CELLS] + [{"b": v, "a": 1e-5} for v in ROW_CELLS]
    for _ in range(3000):
        n = rng.choice((2, 3, 20, 120))
        row = {}
        for i in range(n):
            r = rng.random()
            if r < 0.1:
                v = rng.choice(ROW_CELLS)
            elif r < 0.2:
                v = None
            else:
                v = rng.choice((-1, 1)) * rng.random() * 10.0 ** rng.randint(-12, 22)
            row[f"c{i}"] = v
        rows.append(row)
    for row in rows:
        columns = [*row, "absent"] if rng.random() < 0.2 else list(row)
        line = format_line(row, columns)
        if line is not None:
            taken += 1
            assert line == ",".join(format_row(row, columns))
    assert taken > len(rows) / 3  # the finite rows took the fast path


def test_format_lines_is_format_line_of_each_row_or_none():
    """Blocks of rows (orjson's text of them all): the lines of format_row, or None."""
    import random

    from pidexp.log.record import format_lines

    rng = random.Random(1)
    plain = [v for v in ROW_CELLS if type(v) in (float, int, str, type(None))]
    taken = 0
    for _ in range(400):
        n, count = rng.choice((2, 5, 120)), rng.choice((1, 2, 64))
        special = rng.random() < 0.3
        rows = [[rng.choice(plain) if special and rng.random() < 0.05 else
                 (None if rng.random() < 0.1 else
                  rng.choice((-1, 1)) * rng.random() * 10.0 ** rng.randint(-12, 22))
                 for _ in range(n)] for _ in range(count)]
        text = format_lines(rows)
        columns = [f"c{i}" for i in range(n)]
        expected = "".join(",".join(format_row(dict(zip(columns, row)), columns)) + "\n"
                           for row in rows)
        if text is None:
            assert special
            continue
        taken += 1
        assert text == expected
    assert taken > 250


def test_format_line_takes_numpy_scalars_and_refuses_what_it_cannot_write():
    row = {"a": np.float64(1e-5), "b": np.int64(3), "c": np.float32(0.1), "d": "x"}
    assert format_line(row, list(row)) == ",".join(format_row(row, list(row)))
    for bad in (float("nan"), float("inf"), True, np.bool_(True), "x,y", 'q"', "null", 2**64,
                "a1"):
        row = {"a": 1.0, "b": bad}
        assert format_line(row, list(row)) is None, bad
    assert format_line({"a": 1.0}, ["a"]) is None  # one column: csv.writer quotes a blank


def test_run_result_reports_the_loop_and_its_split(tmp_path):
    """RunResult.loop: the tick loop's wall time and its parts per tick (numbers only)."""
    import math

    import pandas as pd

    from pidexp.config import load_config_dict
    from pidexp.orchestration.runner import run_variant

    result = run_variant(load_config_dict({"duration": 0.05}, "loop"), tmp_path)
    loop = result.loop
    assert set(loop) == {"ticks", "simulated_s", "loop_wall_s", "loop_realtime_factor",
                         "physics_us", "controller_us", "logging_us", "other_us"}
    assert loop["ticks"] == len(pd.read_csv(tmp_path / "timeseries.csv")) == 20
    assert loop["simulated_s"] == 20 * 0.0025
    assert all(math.isfinite(v) for v in loop.values())
    assert "loop_wall_s" not in result.metrics
    assert result.metrics["loop_realtime_factor"] == loop["loop_realtime_factor"]
    on_disk = json.loads((tmp_path / "metrics.json").read_text())
    assert on_disk["loop_realtime_factor"] == loop["loop_realtime_factor"]
