"""The run's data path with real clients: the columns in memory, the CSV pyarrow wrote,
the MCAP foxglove-sdk wrote, read back by mcap's reader (CRCs validated), decoded by
each channel's declared schema and by foxglove-sdk's own descriptors, converted by
Rerun; a SIGKILLed run's files read back to their last block; reruns agree."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import foxglove.messages as fm
import jsonschema
import numpy as np
import pandas as pd
import pytest
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.reader import make_reader

from _processes import alive, children
from pidexp.analysis.metrics import TIMING_KEYS, compute_metrics, without_timing
from pidexp.config import load_config, load_config_dict, select_variant, with_duration
from pidexp.log.columns import BLOCK_TICKS
from pidexp.log.mcapread import mcap_summary, read_cut_mcap, read_mcap
from pidexp.orchestration.runner import run_variant
from pidexp.scenarios import scenario_metrics

ROOT = Path(__file__).resolve().parents[1]
WELL_KNOWN = {"/tf": fm.FrameTransforms, "/joint_states": fm.JointStates,
              "/scene/robot": fm.SceneUpdate, "/scene/forces": fm.SceneUpdate}


def _push_cfg(seconds: float = 1.3):
    cfg = select_variant(load_config(ROOT / "configs" / "fig04_push.yaml"), "with_fx")
    return with_duration(cfg, seconds)


def _walk_cfg():
    return load_config_dict({"scenario": "walk", "duration": 1.8}, "walk")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("log")
    return {name: (cfg, run_variant(cfg, out / name))
            for name, cfg in (("push", _push_cfg()), ("walk", _walk_cfg()))}


def _protobuf_class(schema_data: bytes, name: str):
    """The message class of `name` built from a FileDescriptorSet."""
    pool = descriptor_pool.DescriptorPool()
    for file in descriptor_pb2.FileDescriptorSet.FromString(schema_data).file:
        pool.Add(file)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(name))


@pytest.mark.parametrize("name", ["push", "walk"])
def test_mcap_reads_back_and_every_message_decodes_by_its_schema(runs, name):
    _, result = runs[name]
    path = result.run_dir / "run.mcap"
    decoded = 0
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        classes = {}
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            if channel.message_encoding == "json":
                assert schema.encoding == "jsonschema"
                jsonschema.validate(json.loads(message.data), json.loads(schema.data))
                assert b"null" not in message.data  # absent values are left out
            else:
                assert (schema.encoding, channel.message_encoding) == ("protobuf", "protobuf")
                own = WELL_KNOWN[channel.topic].get_schema()  # foxglove-sdk's descriptors
                assert (schema.name, schema.data) == (own.name, own.data)
                if channel.topic not in classes:
                    classes[channel.topic] = _protobuf_class(own.data, own.name)
                parsed = classes[channel.topic].FromString(message.data)
                assert parsed.SerializeToString() == message.data
            decoded += 1
    assert decoded == summary.statistics.message_count
    assert [a.name for a in summary.attachment_indexes] == ["robot.urdf"]
    assert [m.name for m in summary.metadata_indexes] == ["pidexp"]


def _lichtblick_type_ok(schema: dict) -> None:
    """The JSON-schema forms Lichtblick's channel parser takes (`parseJsonSchema`):
    objects with properties, each of one type (boolean, string, number, integer,
    object, array of one of these) -- never a list of types or a missing type."""
    assert schema["type"] == "object" and isinstance(schema["properties"], dict)
    for field in schema["properties"].values():
        kind = field["type"]
        assert isinstance(kind, str) and kind in ("boolean", "string", "number", "integer",
                                                  "object", "array"), field
        if kind == "object":
            _lichtblick_type_ok(field)
        elif kind == "array":
            item = field["items"]
            assert item["type"] in ("boolean", "string", "number", "integer", "object")
            if item["type"] == "object":
                _lichtblick_type_ok(item)


def test_pidexp_channels_declare_single_typed_schemas(runs):
    with open(runs["walk"][1].run_dir / "run.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    json_schemas = {s.name: json.loads(s.data) for s in summary.schemas.values()
                    if s.encoding == "jsonschema"}
    assert set(json_schemas) == {"pidexp.Tick", "std_msgs/String"}
    for schema in json_schemas.values():
        _lichtblick_type_ok(schema)
    tick = json_schemas["pidexp.Tick"]["properties"]
    assert all(field["type"] != "object" for field in tick.values())  # one flat message
    assert tick["cone_LF"]["type"] == "number" and tick["grf_RH"]["type"] == "array"
    assert "gait_phase" in tick  # the walk's own columns
    assert {"tau_joints", "fext_hat", "contact_force_LF", "qp_status"} <= set(tick)


def test_csv_decodes_to_the_columns_in_memory_and_metrics_agree(runs):
    for name, (cfg, result) in runs.items():
        memory = result.frame
        disk = pd.read_csv(result.run_dir / "timeseries.csv")
        assert list(disk.columns) == list(memory.columns)
        assert len(disk) == len(memory) == result.metrics["ticks"]
        for column in memory.columns:
            a, b = memory[column], disk[column]
            if not (pd.api.types.is_numeric_dtype(a) and pd.api.types.is_numeric_dtype(b)):
                text = lambda c: [x if isinstance(x, str) else "" for x in c]  # noqa: E731
                assert text(a) == text(b), (name, column)
            else:
                x, y = a.to_numpy(float), b.to_numpy(float)
                same = (x == y) | (np.isnan(x) & np.isnan(y))
                assert same.all(), (name, column)
        again = compute_metrics(disk, cfg, extra=scenario_metrics(cfg.scenario))
        stored = json.loads((result.run_dir / "metrics.json").read_text())
        keep = [k for k in again if k not in TIMING_KEYS]
        assert {k: stored[k] for k in keep} == without_timing(again), name


def test_rerun_gives_the_same_csv_and_decoded_messages_apart_from_timings(runs, tmp_path):
    """The rerun inline (``log.writer: inline``, the run's thread writes) against the first
    run's writer process: the same CSV text and the same decoded MCAP messages."""
    cfg, first = runs["push"]
    assert cfg.log.writer == "process"
    inline = with_duration(select_variant(load_config(
        ROOT / "configs" / "fig04_push.yaml", ["log.writer=inline"]), "with_fx"), cfg.duration)
    second = run_variant(inline, tmp_path / "again")
    assert first.status == second.status == "complete"
    assert first.loop["writer_cpu_us"] > 0 and second.loop["writer_cpu_us"] is None
    text = lambda r: pd.read_csv(r.run_dir / "timeseries.csv", dtype=str,  # noqa: E731
                                 keep_default_na=False)
    a, b = text(first), text(second)
    timing = [c for c in a.columns if c.endswith("_us")]
    assert list(a.columns) == list(b.columns) and len(a) == len(b) == first.metrics["ticks"]
    pd.testing.assert_frame_equal(a.drop(columns=timing), b.drop(columns=timing))
    ma, mb = read_mcap(first.run_dir / "run.mcap"), read_mcap(second.run_dir / "run.mcap")
    assert ma.keys() == mb.keys()
    for topic in ma:
        if topic == "/tick":  # its *_us signals are wall-clock times
            strip = lambda m: {k: v for k, v in m.items() if not k.endswith("_us")}  # noqa: E731
            assert [(t, strip(m)) for t, m in ma[topic]] == [(t, strip(m)) for t, m in mb[topic]]
        else:
            assert ma[topic] == mb[topic], topic


def test_a_killed_run_reads_back_to_its_last_block(tmp_path):
    """SIGKILL mid-run: the CSV's complete lines and the MCAP's complete chunks stand,
    and they hold the first blocks of the run exactly as an unkilled run writes them."""
    config = tmp_path / "long.yaml"
    config.write_text("duration: 30.0\n")
    out = tmp_path / "killed"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "pidexp.cli", "run", str(config),
                             "--out", str(out)], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    csv = out / "default" / "timeseries.csv"
    deadline = time.monotonic() + 240
    try:
        while time.monotonic() < deadline:
            if csv.is_file() and csv.read_text().count("\n") > 2 * BLOCK_TICKS + 1:
                break
            time.sleep(0.2)
        else:
            pytest.fail("the run wrote no two blocks in time")
    finally:
        writers = children(proc.pid)  # the run's writer process (log.writer: process)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert len(writers) == 1
    # the writer reads EOF, finishes the block it holds, writes nothing more and exits
    deadline = time.monotonic() + 30
    while any(alive(pid) for pid in writers):
        assert time.monotonic() < deadline, f"writer {writers} still running"
        time.sleep(0.05)
    text = csv.read_text()
    complete = text[: text.rfind("\n") + 1]  # a line cut by the kill is not a row
    rows = pd.read_csv(pd.io.common.StringIO(complete))
    assert complete == text  # the writer's CSV ends at a block
    assert len(rows) >= 2 * BLOCK_TICKS and not (out / "default" / "metrics.json").exists()
    mcap = out / "default" / "run.mcap"
    assert not mcap.read_bytes().endswith(MCAP_MAGIC)  # no summary or footer written
    ticks = read_cut_mcap(mcap)["/tick"]
    assert len(ticks) % BLOCK_TICKS == 0 and len(ticks) >= BLOCK_TICKS
    assert len(ticks) == len(rows)  # the block in the writer's hands went to both files
    whole = run_variant(load_config_dict({"duration": len(ticks) * 0.0025 + 0.01}, "long"),
                        tmp_path / "whole")
    reference = pd.read_csv(whole.run_dir / "timeseries.csv")
    timing = [c for c in rows.columns if c.endswith("_us")]
    n = min(len(rows), len(reference))
    pd.testing.assert_frame_equal(rows.iloc[:n].drop(columns=timing),
                                  reference.iloc[:n].drop(columns=timing))
    decoded = [json.loads(data) for _, data in ticks]
    assert [m["t"] for m in decoded] == reference["t"].tolist()[: len(decoded)]
    read = read_mcap(mcap)  # the documented reader, up to the cut (it raised mcap's error)
    assert [m for _, m in read["/tick"]] == decoded
    assert {len(read[t]) for t in ("/tf", "/joint_states")} == {len(ticks) // 4}


MCAP_MAGIC = b"\x89MCAP0\r\n"  # an MCAP file's first and last bytes




@pytest.mark.skipif(shutil.which("rerun") is None, reason="rerun-sdk's CLI is not installed")
def test_rerun_imports_the_transforms_and_the_scene(runs, tmp_path):
    """Rerun's MCAP importer (`rerun mcap convert`) decodes /tf as transforms and the
    scene channels as Foxglove SceneUpdates."""
    rrd = tmp_path / "run.rrd"
    subprocess.run(["rerun", "mcap", "convert", str(runs["push"][1].run_dir / "run.mcap"),
                    "-o", str(rrd)], check=True, capture_output=True, timeout=300)
    printed = subprocess.run(["rerun", "rrd", "print", str(rrd)], check=True,
                             capture_output=True, text=True, timeout=300).stdout
    lines = printed.splitlines()
    assert any(" - /tf - " in x and "Transform3D:translation" in x for x in lines)
    assert any(" - /scene/forces - " in x and "foxglove.SceneUpdate" in x for x in lines)
    assert any(" - /scene/robot - " in x and "foxglove.SceneUpdate" in x for x in lines)


def test_the_frame_tree_composes_to_mujocos_body_poses():
    """/tf's kinematic tree: each body's pose in its parent's frame, from qpos, composed
    with its parent's world pose, is MuJoCo's world pose of the body (mj_kinematics)."""
    import mujoco

    from pidexp.log.foxglove import KinematicTree
    from pidexp.orchestration.runner import Simulation

    sim = Simulation(_push_cfg(0.1))
    model, data = sim.world.model, sim.world.data
    rng = np.random.default_rng(0)
    data.qpos[7:] += rng.uniform(-0.5, 0.5, model.nq - 7)  # a bent configuration
    mujoco.mj_kinematics(model, data)
    positions, quats = KinematicTree(model).poses(data.qpos[None])
    for k, body in enumerate(range(1, model.nbody)):
        parent = model.body_parentid[body]
        position = data.xpos[parent] + data.xmat[parent].reshape(3, 3) @ positions[0, k]
        quat = np.empty(4)
        mujoco.mju_mulQuat(quat, data.xquat[parent], quats[0, k])
        assert np.allclose(position, data.xpos[body], atol=1e-12)
        assert abs(abs(quat @ data.xquat[body]) - 1) < 1e-12


def _resolve(message: dict, path: str):
    """A Foxglove message path's value (``.a.b[2]``) in a decoded message."""
    value = message
    for part in path.strip(".").split("."):
        name, _, index = part.partition("[")
        value = value[name]
        if index:
            value = value[int(index.rstrip("]"))]
    return value


def test_the_shipped_foxglove_layout_plots_what_a_run_logs(runs):
    """Every plot path and topic of foxglove/pidexp_layout.json exists in a push run."""
    layout = json.loads((ROOT / "foxglove" / "pidexp_layout.json").read_text())
    messages = read_mcap(runs["push"][1].run_dir / "run.mcap")
    pushed = {"/tick": next(m for t, m in messages["/tick"] if t >= 1.2e9)}
    paths = [p["value"] for panel in layout["configById"].values() for p in panel.get("paths", [])]
    assert len(paths) >= 10
    for path in paths:
        topic, _, field = path.partition(".")
        assert isinstance(_resolve(pushed[topic], field), float), path
    scene = layout["configById"]["3D!robot"]
    assert scene["layers"]["urdf"]["topic"] in messages
    assert set(scene["topics"]) <= set(messages)


NODE_PACKAGES = ("@mcap/core@2", "@mcap/nodejs@1", "@mcap/support@1", "protobufjs@7")


@pytest.fixture(scope="module")
def node_modules() -> Path:
    """npm packages for the channel-parser test, installed once into a cache folder
    (PIDEXP_NODE_CACHE, default ~/.cache/pidexp-node); skipped without node / npm or
    without the npm registry."""
    if shutil.which("node") is None or shutil.which("npm") is None:
        pytest.skip("node or npm is not installed")
    cache = Path(os.environ.get("PIDEXP_NODE_CACHE", Path.home() / ".cache" / "pidexp-node"))
    modules = cache / "node_modules"
    wanted = [p.rsplit("@", 1)[0] for p in NODE_PACKAGES]
    if not all((modules / name).is_dir() for name in wanted):
        cache.mkdir(parents=True, exist_ok=True)
        done = subprocess.run(["npm", "install", "--no-audit", "--no-fund", "--prefix",
                               str(cache), *NODE_PACKAGES], capture_output=True, text=True,
                              timeout=600)
        if done.returncode != 0:
            pytest.skip(f"npm could not install {', '.join(NODE_PACKAGES)}: "
                        f"{done.stderr.strip().splitlines()[-1:]}")
    return modules


@pytest.mark.parametrize("name", ["push", "walk"])
def test_foxglove_channel_parser_takes_every_channel(runs, node_modules, name):
    """Lichtblick's channel parser (`@lichtblick/mcap-support`'s parseChannel) is not
    published on npm; tests/node/parse_channels.js does its steps for pidexp's two
    encodings with the libraries it uses (protobufjs's Root.fromDescriptor for protobuf,
    JSON.parse for JSON; @mcap/core reads the file, CRCs checked) on every message.
    The JSON schemas' forms are those its parseJsonSchema takes
    (test_pidexp_channels_declare_single_typed_schemas)."""
    path = runs[name][1].run_dir / "run.mcap"
    done = subprocess.run(["node", str(ROOT / "tests" / "node" / "parse_channels.js"),
                           str(path)], capture_output=True, text=True, timeout=600,
                          env={**os.environ, "NODE_PATH": str(node_modules)})
    assert done.returncode == 0, done.stderr
    counts = json.loads(done.stdout)
    expected = {c.topic: c.message_count for c in mcap_summary(path).channels.values()}
    assert counts == expected


def test_a_value_beyond_float32_is_absent_from_its_message_not_a_null():
    """A diverging run's values can exceed float32 (the viewer's precision): such a field is
    left out of that tick's message, as NaN and inf are, never written as null or inf."""
    import warnings

    import orjson

    from pidexp.log.messages import Field, MessageLayout

    layout = MessageLayout("pidexp.Test", "test", [
        Field("x", "number", slice(0, 1)), Field("v", "array", slice(1, 3)),
        Field("t", "number", slice(3, 4), exact=True)])
    values = np.array([[1.5, 2.0, 3.0, 1e39], [1e39, 2.0, -1e39, 0.25]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow warning either
        messages = layout.messages(values)
    assert [sorted(m) for m in messages] == [["t", "v", "x"], ["t"]]
    assert messages[0]["t"] == 1e39 and messages[1]["t"] == 0.25  # float64 fields keep it
    assert b"null" not in orjson.dumps(messages, option=orjson.OPT_SERIALIZE_NUMPY)


def test_a_foot_without_a_value_leaves_the_other_feet_in_the_message():
    """A per-foot signal is one key per foot (`<name>_<foot>`): the swing foot's NaN row
    leaves only that foot's key out; a per-foot flag reads as booleans."""
    import orjson

    from pidexp.control.interface import Signal
    from pidexp.log.columns import flag
    from pidexp.log.messages import MessageLayout, signal_fields

    force = Signal("contact_force", (4, 3), "N", "predicted contact force")
    stance = flag("stance", "stance foot", (4,))
    layout = MessageLayout("pidexp.Test", "test", signal_fields(force, 0)
                           + signal_fields(stance, 12))
    values = np.arange(16, dtype=float)[None].repeat(2, axis=0)
    values[1, 3:6] = np.nan  # RF in the air on the second tick
    values[1, 12:16] = [1, 0, 1, 1]
    first, second = layout.messages(values)
    assert sorted(first) == sorted(f"{k}_{leg}" for k in ("contact_force", "stance")
                                   for leg in ("LF", "RF", "LH", "RH"))
    assert set(first) - set(second) == {"contact_force_RF"}
    assert second["contact_force_LH"].tolist() == [6.0, 7.0, 8.0]
    assert (second["stance_LF"], second["stance_RF"]) == (True, False)
    assert b"null" not in orjson.dumps(second, option=orjson.OPT_SERIALIZE_NUMPY)
    schema = layout.schema()["properties"]
    assert schema["contact_force_RF"]["type"] == "array"
    assert schema["stance_RF"]["type"] == "boolean"


def test_a_run_leaves_the_cyclic_collector_as_it_found_it(tmp_path):
    """RunFiles pauses Python's cyclic collector while a run's files are open: on again
    after a run, and after a run whose files cannot be opened."""
    import gc

    from pidexp.log.recorder import RunFiles
    from pidexp.orchestration.runner import Simulation

    assert gc.isenabled()
    result = run_variant(_push_cfg(0.05), tmp_path / "short")
    assert result.status == "complete" and gc.isenabled()
    blocked = tmp_path / "file"
    blocked.write_text("not a folder")
    with pytest.raises(OSError):
        with RunFiles(Simulation(_push_cfg(0.05)), blocked / "run", ()):
            pass
    assert gc.isenabled()
