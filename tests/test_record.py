"""RunRecorder writes a readable MCAP and CSV; read_mcap / mcap_summary read them back."""

import json

import numpy as np
import pandas as pd
import pytest
from mcap.reader import make_reader

from pidexp.log.record import RunRecorder, mcap_summary, read_mcap

TOPICS = ["/state", "/reference", "/torque", "/contact", "/estimate", "/qp", "/disturbance"]
DT = 0.0025


def tick(i: int):
    t = i * DT
    row = {
        "t": t,
        "base_z": 0.45 + 1e-3 * np.sin(i),
        "swing_leg": "LF" if i % 2 else None,
        "stance_LF": i % 2 == 0,
        "cone_LF": float("nan") if i % 2 else 0.1 * i,
        "qp_status": "solved",
    }
    messages = {
        "/state": {"q": np.arange(3) * 0.1 * i, "base_z": row["base_z"]},
        "/reference": {"torso_des": [0.0, 0.0, 0.45]},
        "/torque": {"tau": np.full(12, 0.5 * i)},
        "/contact": {"stance": {"LF": bool(i % 2 == 0)}, "cone": {"LF": row["cone_LF"]}},
        "/estimate": {"fext_hat": np.zeros(3)},
        "/qp": {"status": "solved", "iterations": np.int64(i)},
        "/disturbance": {"force": [0.0, 80.0 if i > 2 else 0.0, 0.0]},
    }
    return t, row, messages


def record(run_dir, n=5):
    with RunRecorder(run_dir) as rec:
        for i in range(n):
            rec.log_tick(*tick(i))
    return rec


def test_mcap_channels_schemas_and_counts(tmp_path):
    record(tmp_path, n=5)
    with open(tmp_path / "run.mcap", "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        channels = {c.topic: c for c in summary.channels.values()}
        assert sorted(channels) == sorted(TOPICS)
        for topic, channel in channels.items():
            schema = summary.schemas[channel.schema_id]
            assert schema.name == "pidexp." + topic[1:]
            assert schema.encoding == "jsonschema"
            assert json.loads(schema.data)["type"] == "object"
            assert channel.message_encoding == "json"
        counts = summary.statistics.channel_message_counts
        assert all(counts[c.id] == 5 for c in channels.values())


def test_read_mcap_values_and_times(tmp_path):
    record(tmp_path, n=5)
    messages = read_mcap(tmp_path / "run.mcap")
    assert sorted(messages) == sorted(TOPICS)
    assert all(len(m) == 5 for m in messages.values())
    for i, (t_ns, msg) in enumerate(messages["/torque"]):
        assert t_ns == round(i * DT * 1e9)
        assert msg["tau"] == [0.5 * i] * 12
    _, state = messages["/state"][3]
    assert state["base_z"] == tick(3)[1]["base_z"]
    assert state["q"] == pytest.approx([0.0, 0.3, 0.6])
    assert messages["/contact"][1][1]["cone"]["LF"] is None  # NaN -> null
    assert messages["/qp"][4][1]["iterations"] == 4


def test_mcap_summary(tmp_path):
    record(tmp_path, n=4)
    s = mcap_summary(tmp_path / "run.mcap")
    assert set(s.channels) == set(TOPICS)
    assert {c.message_count for c in s.channels.values()} == {4}
    assert s.message_count == 4 * len(TOPICS)
    assert (s.start_ns, s.end_ns) == (0, round(3 * DT * 1e9))
    assert s.channels["/qp"].schema_name == "pidexp.qp"
    assert s.to_dict()["channels"]["/state"]["messages"] == 4


def test_csv_columns_values_blanks(tmp_path):
    record(tmp_path, n=5)
    text = (tmp_path / "timeseries.csv").read_text()
    lines = text.splitlines()
    assert lines[0] == "t,base_z,swing_leg,stance_LF,cone_LF,qp_status"
    assert lines[2].split(",")[2:5] == ["LF", "0", ""]
    df = pd.read_csv(tmp_path / "timeseries.csv")
    assert len(df) == 5
    assert df["base_z"].tolist() == [tick(i)[1]["base_z"] for i in range(5)]  # repr: exact
    assert df["cone_LF"].isna().tolist() == [False, True, False, True, False]
    assert df["swing_leg"].isna().sum() == 3


def test_rerun_is_byte_identical(tmp_path):
    record(tmp_path / "a")
    record(tmp_path / "b")
    for name in ("timeseries.csv", "run.mcap"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()


def test_later_row_may_omit_but_not_add_columns(tmp_path):
    with RunRecorder(tmp_path) as rec:
        rec.log_tick(0.0, {"t": 0.0, "a": 1.0}, {})
        rec.log_tick(DT, {"t": DT}, {})
        with pytest.raises(KeyError, match="b"):
            rec.log_tick(2 * DT, {"t": 2 * DT, "b": 1.0}, {})
    assert (tmp_path / "timeseries.csv").read_text() == f"t,a\n0.0,1.0\n{DT!r},\n"


def test_close_on_exception_leaves_readable_files(tmp_path):
    with pytest.raises(RuntimeError, match="diverged"):
        with RunRecorder(tmp_path) as rec:
            for i in range(3):
                rec.log_tick(*tick(i))
            raise RuntimeError("diverged")
    messages = read_mcap(tmp_path / "run.mcap")
    assert all(len(m) == 3 for m in messages.values())
    assert mcap_summary(tmp_path / "run.mcap").message_count == 3 * len(TOPICS)
    assert len(pd.read_csv(tmp_path / "timeseries.csv")) == 3


def test_log_tick_requires_open(tmp_path):
    with pytest.raises(RuntimeError, match="not open"):
        RunRecorder(tmp_path).log_tick(0.0, {"t": 0.0}, {})
