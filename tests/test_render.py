"""Rendering (pidexp.tools.render), the Foxglove scene in run.mcap (pidexp.log.foxglove) and
`pidexp inspect`.

Rendering needs OpenGL (EGL with Mesa here); where none is available the
rendering tests skip, and only when the error says so.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from google.protobuf.timestamp_pb2 import Timestamp
from mcap.reader import make_reader
from PIL import Image
from typer.testing import CliRunner

from pidexp.log import foxglove

from pidexp import figures
from pidexp.cli import app
from pidexp.config import load_config, select_variant
from pidexp.errors import RenderUnavailable
from pidexp.log.mcapread import mcap_summary, read_mcap
from pidexp.model.robot import FEET
from pidexp.orchestration.runner import Simulation, run_variant

CONFIG = "configs/fig04_push.yaml"
W, H = 192, 144
SHORT = ["duration=1.2", "ci.duration=1.2"]  # the push starts at 1.0 s


def _cfg(*overrides: str):
    return select_variant(load_config(CONFIG, [*SHORT, *overrides]), "with_fx")


def _skip_without_gl(exc: RenderUnavailable) -> None:
    if "no OpenGL" in str(exc):
        pytest.skip(f"no OpenGL on this machine: {exc}")
    raise exc


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    """A short push run with a snapshot during the push and a GIF."""
    cfg = _cfg("render.enabled=true", "render.times=[1.1]", f"render.width={W}",
               f"render.height={H}", "render.video=gif", "render.fps=10")
    out = tmp_path_factory.mktemp("rendered") / "with_fx"
    try:
        from pidexp.tools.render import require_gl

        require_gl(cfg.render)
    except RenderUnavailable as exc:
        _skip_without_gl(exc)
    run_variant(cfg, out)
    return cfg, out


@pytest.fixture(scope="module")
def plain(tmp_path_factory):
    """The same run without rendering."""
    out = tmp_path_factory.mktemp("plain") / "with_fx"
    run_variant(_cfg(), out)
    return out


def test_snapshot_has_the_size_asked_for_and_shows_the_robot(rendered):
    cfg, out = rendered
    assert sorted(p.name for p in out.glob("snapshot_*.png")) == ["snapshot_1.10.png"]
    image = np.asarray(Image.open(out / "snapshot_1.10.png").convert("RGB"))
    assert image.shape[1] == W and image.shape[0] > H  # the scene, then the caption band
    scene = image[:H]
    assert scene.std() > 10  # not a blank frame


def test_robot_pixels_are_where_the_camera_looks(rendered):
    """Rendered with and without the robot's geoms: the centre changes, the corners do not."""
    from pidexp.tools.render import RunRenderer

    cfg, _ = rendered
    sim = Simulation(cfg)
    for _ in range(4):
        t, ref, _, contacts, _ = sim.tick()
    renderer = RunRenderer(sim, rendered[1])
    try:
        with_robot = renderer.render(t, ref, contacts).astype(int)
        robot = renderer.model.geom_bodyid > 0
        renderer.model.geom_rgba[robot, 3] = 0.0
        renderer.draw_overlays = lambda *args: None
        without = renderer.render(t, ref, contacts).astype(int)
    finally:
        renderer.close()
    assert with_robot.shape == (H, W, 3)
    changed = np.abs(with_robot - without).sum(axis=2) > 30
    centre = changed[H // 4: 3 * H // 4, W // 4: 3 * W // 4]
    assert centre.mean() > 0.25, centre.mean()
    border = np.concatenate([changed[:8].ravel(), changed[-8:].ravel()])
    assert border.mean() < 0.05


def test_gif_has_a_frame_per_tenth_of_a_second(rendered):
    cfg, out = rendered
    with Image.open(out / "run.gif") as gif:
        assert gif.size == (W, H)
        assert gif.n_frames == pytest.approx(cfg.duration * cfg.render.fps, abs=1)


def test_figure_gets_the_snapshot_beside_the_plots(rendered, plain, tmp_path):
    cfg, out = rendered
    base = load_config(CONFIG, SHORT)
    wide = figures.plot_experiment(tmp_path / "a", base, {"with_fx": out})
    narrow = figures.plot_experiment(tmp_path / "b", base, {"with_fx": plain})
    assert Image.open(wide).width > Image.open(narrow).width * 1.2


def test_a_run_without_render_opens_no_renderer(tmp_path):
    code = (
        "import sys\n"
        "from pidexp.config import load_config, select_variant, with_duration\n"
        "from pidexp.orchestration.runner import run_variant\n"
        f"cfg = select_variant(with_duration(load_config({CONFIG!r}), 0.05), 'with_fx')\n"
        f"run_variant(cfg, {str(tmp_path / 'run')!r})\n"
        "assert 'pidexp.tools.render' not in sys.modules, 'pidexp.tools.render was imported'\n"
        "assert not any(m.startswith('mujoco.egl') or m == 'OpenGL' for m in sys.modules)\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)
    assert not list((tmp_path / "run").glob("snapshot_*.png"))


def test_no_opengl_is_one_line_naming_the_fix_before_the_run(monkeypatch, tmp_path):
    from pidexp.tools import render

    class NoGL:
        def __init__(self, *args):
            raise OSError("libEGL.so.1: cannot open shared object file")

    monkeypatch.setattr(render, "_gl_context_class", lambda: ("egl", NoGL))
    result = CliRunner().invoke(app, ["run", CONFIG, "--quick", "--render", "--out",
                                      str(tmp_path / "out")])
    assert result.exit_code == 2
    message = result.output.strip()
    assert "\n" not in message and "no OpenGL" in message
    assert "MUJOCO_GL=egl" in message and "libosmesa6" in message
    assert not (tmp_path / "out").exists()


def test_mp4_without_ffmpeg_names_the_fix(monkeypatch):
    from pidexp.tools.render import require_gl

    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)
    with pytest.raises(RenderUnavailable, match="imageio-ffmpeg"):
        require_gl(_cfg("render.video=mp4").render)


def test_mcap_has_foxglove_channels_with_their_schema_names(plain):
    summary = mcap_summary(plain / "run.mcap")
    expected = {"/tf": "foxglove.FrameTransforms", "/joint_states": "foxglove.JointStates",
                "/scene/robot": "foxglove.SceneUpdate", "/scene/forces": "foxglove.SceneUpdate"}
    for topic, name in expected.items():
        channel = summary.channels[topic]
        assert (channel.schema_name, channel.schema_encoding, channel.message_encoding) == (
            name, "protobuf", "protobuf")
    assert summary.channels["/tick"].schema_name == "pidexp.Tick"  # the time series stay
    assert "robot.urdf" in summary.attachments


def test_foxglove_messages_decode_and_match_the_state(plain):
    messages = read_mcap(plain / "run.mcap")
    ticks = dict(messages["/tick"])
    sim = Simulation(_cfg())
    model = sim.world.model
    bodies = {model.body(i).name for i in range(1, model.nbody)}
    for t_ns, tf in messages["/tf"][::29]:
        frames = {x["child_frame_id"]: x for x in tf["transforms"]}
        assert set(frames) == bodies
        for name, x in frames.items():  # the kinematic tree: each body from its parent
            parent = model.body_parentid[model.body(name).id]
            assert x["parent_frame_id"] == ("world" if parent == 0 else model.body(parent).name)
        base = frames["base"]
        stamp = Timestamp()
        stamp.FromJsonString(base["timestamp"])  # protobuf's JSON form of a Timestamp
        assert (stamp.seconds, stamp.nanos) == (t_ns // 10**9, t_ns % 10**9)
        q = ticks[t_ns]["q"]
        position = [base["translation"][a] for a in "xyz"]
        rotation = [base["rotation"][a] for a in "xyzw"]
        assert np.allclose(position, q[:3], atol=1e-6)
        assert abs(abs(np.dot(rotation, q[3:7])) - 1) < 1e-6  # same unit quaternion
    for t_ns, joints in messages["/joint_states"][::29]:
        names = [j["name"] for j in joints["joints"]]
        assert names == list(sim.robot.joint_names)
        angles = [j["position"] for j in joints["joints"]]
        assert np.allclose(angles, ticks[t_ns]["q"][7:], atol=1e-6)
    robot = messages["/scene/robot"]
    assert [t for t, _ in robot] == [0, 1_000_000_000]
    entities = {e["id"]: e for e in robot[0][1]["entities"]}
    assert entities["robot/base"]["frame_id"] == "base" and entities["robot/base"]["frame_locked"]
    assert sum(len(e["cubes"]) + len(e["cylinders"]) + len(e["spheres"])
               for e in entities.values()) == model.ngeom
    forces = messages["/scene/forces"]
    assert len(forces) == pytest.approx(len(messages["/tick"]) / 16, abs=1)  # 25 Hz
    during_push = [m for t, m in forces if 1.01e9 <= t < 1.2e9]
    for message in during_push[:3]:
        (scene,) = message["entities"]
        assert len(scene["cylinders"]) == len(FEET)  # a cone per stance foot
        assert len(scene["arrows"]) == len(FEET) + 1  # contact forces and the push
        push = scene["arrows"][-1]
        assert push["shaft_length"] + push["head_length"] == pytest.approx(
            foxglove.PUSH_SCALE * np.hypot(45.0, 45.0))


def test_inspect_prints_the_channels(plain):
    result = CliRunner().invoke(app, ["inspect", str(plain / "run.mcap")])
    assert result.exit_code == 0, result.output
    for topic, schema in (("/tf", "foxglove.FrameTransforms"),
                          ("/scene/forces", "foxglove.SceneUpdate"),
                          ("/tick", "pidexp.Tick")):
        line = next(x for x in result.output.splitlines() if x.startswith(topic + " "))
        assert schema in line
    assert "transforms[13]" in result.output and "400.0" in result.output  # /tick: every tick
    as_json = json.loads(CliRunner().invoke(app, ["inspect", str(plain / "run.mcap"),
                                                  "--json"]).output)
    channels = {c["topic"]: c for c in as_json["channels"]}
    assert channels["/tf"]["messages"] == pytest.approx(channels["/tick"]["messages"] / 4, abs=1)
    missing = CliRunner().invoke(app, ["inspect", str(plain / "nothing.mcap")])
    assert missing.exit_code == 2 and "no such file" in missing.output


def test_inspect_reads_a_cut_mcap_up_to_its_cut(plain, tmp_path):
    whole = (plain / "run.mcap").read_bytes()
    (tmp_path / "cut.mcap").write_bytes(whole[: len(whole) * 3 // 5])  # as a SIGKILL leaves it
    cut = CliRunner().invoke(app, ["inspect", str(tmp_path / "cut.mcap"), "--json"])
    assert cut.exit_code == 0, cut.output
    report = json.loads(cut.output)
    full = json.loads(CliRunner().invoke(app, ["inspect", str(plain / "run.mcap"),
                                               "--json"]).output)
    assert report["unfinished"] is True and full["unfinished"] is False
    ticks = {c["topic"]: c["messages"] for c in report["channels"]}["/tick"]
    assert 0 < ticks < {c["topic"]: c["messages"] for c in full["channels"]}["/tick"]
    text = CliRunner().invoke(app, ["inspect", str(tmp_path / "cut.mcap")]).output
    assert "unfinished" in text.splitlines()[0]
    (tmp_path / "junk.mcap").write_bytes(b"not an mcap" * 10)
    junk = CliRunner().invoke(app, ["inspect", str(tmp_path / "junk.mcap")])
    assert junk.exit_code == 2 and "not an MCAP file" in junk.output
    with open(plain / "run.mcap", "rb") as f:  # killed before its first chunk was whole:
        first = make_reader(f).get_summary().chunk_indexes[0].chunk_start_offset
    (tmp_path / "early.mcap").write_bytes(whole[: first + 100])  # header, no channel yet
    early = json.loads(CliRunner().invoke(app, ["inspect", str(tmp_path / "early.mcap"),
                                                "--json"]).output)
    assert early["unfinished"] is True and early["message_count"] == 0
    for size in (20, 6):  # cut inside its header; shorter than the magic bytes
        (tmp_path / "head.mcap").write_bytes(whole[:size])
        head = CliRunner().invoke(app, ["inspect", str(tmp_path / "head.mcap")])
        assert head.exit_code == 2 and "not an MCAP file" in head.output, head.output


def test_inspect_lists_every_declared_tick_key_and_the_messages_holding_it(plain):
    """/tick's keys vary per tick (an absent value is a key left out): inspect lists the
    schema's properties, each with how many messages hold it, counted here again from the
    messages as the mcap library decodes them and from the schema record itself."""
    path = plain / "run.mcap"
    out = CliRunner().invoke(app, ["inspect", str(path), "--json"])
    assert out.exit_code == 0, out.output
    tick = next(c for c in json.loads(out.output)["channels"] if c["topic"] == "/tick")
    with open(path, "rb") as f:
        schemas = make_reader(f).get_summary().schemas.values()
    (schema,) = [s for s in schemas if s.name == "pidexp.Tick"]
    declared = list(json.loads(schema.data)["properties"])
    messages = [m for _, m in read_mcap(path)["/tick"]]
    counts = {p["name"]: p["messages"] for p in tick["properties"]}
    assert list(counts) == declared
    assert counts == {k: sum(k in m for m in messages) for k in declared}
    assert tick["undeclared"] == {}
    assert counts["t"] == len(messages) == tick["messages"]
    some = [k for k, n in counts.items() if 0 < n < len(messages)]
    none = [k for k, n in counts.items() if n == 0]
    assert "qp_primal_residual" in some  # the QP solves only while the push acts
    assert "swing_des" in none  # four feet stand throughout: never a swing reference
    assert not set(some) <= set(messages[0])  # the first message holds none of these
    text = CliRunner().invoke(app, ["inspect", str(path)]).output
    (line,) = [x for x in text.splitlines() if x.startswith("/tick (pidexp.Tick): ")]
    assert (f"{len(declared)} declared: {len(declared) - len(some) - len(none)} in every "
            f"message, {len(some)} in some, {len(none)} in none") in line
    listed = text.split("in some (messages holding it): ", 1)[1]
    assert f"qp_primal_residual {counts['qp_primal_residual']}" in listed
    assert "swing_des" in text.split("in none (declared, never logged): ", 1)[1]
