"""Offscreen rendering of a run: PNG snapshots and an optional GIF / MP4, with overlays.

Imported only when a config asks for rendering (``render.enabled``, ``pidexp run
--render``): a run without it never loads this module or opens an OpenGL context.
The robot is drawn from its primitive collision geoms (the URDF's meshes are
stripped) in a copy of the simulated model with colours, a checker floor and no
shadows (they cost most of a frame on a software renderer). Overlays are user
geoms added to the scene after ``mjv_updateScene``:

- measured contact force at each stance foot (cyan arrow, `FORCE_SCALE`),
- the friction cone at each stance foot (true mu), green at zero usage to red at the edge,
- the applied pushes (magenta arrow ending at the point of action, `PUSH_SCALE`),
- torso and swing-foot positions, actual (blue sphere) and desired (red sphere).

OpenGL: ``MUJOCO_GL`` picks the back end, ``egl`` when unset (headless, works with
Mesa's software renderer); `require_gl` raises `RenderUnavailable` with the fix.
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path

import mujoco
import numpy as np

from pidexp.errors import RenderUnavailable
from pidexp.log.overlays import foot_overlays, push_arrows, usage_color
from pidexp.model.robot import FEET, mujoco_robot_spec

FORCE_SCALE = 0.003  # [m/N] contact-force arrows
PUSH_SCALE = 0.006  # [m/N] push arrows
CONE_HEIGHT = 0.14  # [m] drawn height of a friction cone
CONE_EDGES = 12  # generators (and rim segments x2) of a drawn cone
MAX_GEOM = 3000

ROBOT_RGBA = {
    "base": (0.86, 0.42, 0.20, 0.45),  # translucent, so the torso spheres inside show
    "HIP": (0.35, 0.35, 0.38, 1.0),
    "THIGH": (0.27, 0.27, 0.30, 1.0),
    "SHANK": (0.35, 0.35, 0.38, 1.0),
    "ADAPTER": (0.50, 0.50, 0.53, 0.35),  # translucent: the contact-force arrows run along it
    "FOOT": (0.08, 0.08, 0.08, 1.0),
}
GRF_RGBA = (0.0, 0.80, 1.0, 1.0)
PUSH_RGBA = (0.90, 0.05, 0.85, 1.0)
ACTUAL_RGBA = (0.12, 0.47, 0.71, 1.0)
DESIRED_RGBA = (0.84, 0.15, 0.16, 1.0)

LEGEND = ("arrows: contact force (cyan, {f:g} mm/N), push (magenta, {p:g} mm/N); "
          "cones: friction mu = {mu:g}, usage green 0 -> red 1; "
          "spheres: torso / swing foot actual (blue), desired (red)")

opened = 0  # renderers created in this process (tests check that plain runs open none)


def _gl_context_class():
    """MuJoCo's GLContext for ``MUJOCO_GL`` (egl when unset)."""
    backend = os.environ.get("MUJOCO_GL", "").strip().lower() or "egl"
    if backend == "egl":
        os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
        from mujoco.egl import GLContext
    elif backend == "osmesa":
        os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
        from mujoco.osmesa import GLContext
    elif backend in ("glfw", "glx"):
        from mujoco.glfw import GLContext
    else:
        raise RenderUnavailable(f"MUJOCO_GL={backend!r}: must be egl, osmesa or glfw")
    return backend, GLContext


def _no_gl(backend: str, exc: BaseException) -> RenderUnavailable:
    reason = " ".join(str(exc).split()) or type(exc).__name__
    return RenderUnavailable(
        f"render: no OpenGL for offscreen rendering (MUJOCO_GL={backend}: {reason}); "
        "fix: install EGL (apt-get install libegl1 libgl1-mesa-dri) and set MUJOCO_GL=egl, "
        "or install OSMesa (apt-get install libosmesa6) and set MUJOCO_GL=osmesa, "
        "or run without --render"
    )


def open_gl(width: int, height: int):
    """A current offscreen GL context of at least `width` x `height`; RenderUnavailable if none."""
    backend, GLContext = None, None
    try:
        backend, GLContext = _gl_context_class()
        context = GLContext(width, height)
        context.make_current()
    except RenderUnavailable:
        raise
    except Exception as exc:  # ImportError, OSError, RuntimeError of the GL libraries
        raise _no_gl(backend or "egl", exc) from None
    return context


def require_gl(render_cfg) -> None:
    """Check before a run that rendering can work: an OpenGL context opens, MP4 has ffmpeg."""
    if render_cfg.video == "mp4":
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise RenderUnavailable(
                "render.video: 'mp4': needs imageio-ffmpeg (pip install imageio-ffmpeg); "
                "or use render.video=gif"
            ) from None
    context = open_gl(16, 16)
    context.free()


def render_spec(sim) -> mujoco.MjSpec:
    """The simulated robot and terrain with colours, a checker floor, a light and a sky."""
    cfg = sim.cfg
    spec = mujoco_robot_spec(friction=cfg.sim.friction)
    for leg in FEET:
        spec.body(f"{leg}_FOOT").geoms[0].name = f"{leg}_foot"
    sim.terrain.add_to_spec(spec, friction=cfg.sim.friction)
    spec.compiler.discardvisual = False  # keep the textures and materials added here
    spec.visual.global_.offwidth = max(cfg.render.width, 640)
    spec.visual.global_.offheight = max(cfg.render.height, 480)
    spec.visual.headlight.ambient = np.array([0.5, 0.5, 0.5])
    spec.visual.headlight.diffuse = np.array([0.5, 0.5, 0.5])
    spec.visual.quality.shadowsize = 0
    spec.add_texture(name="sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
                     builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
                     rgb1=np.array([0.75, 0.85, 0.95]), rgb2=np.array([1.0, 1.0, 1.0]),
                     width=64, height=64)
    spec.add_texture(name="grid", type=mujoco.mjtTexture.mjTEXTURE_2D,
                     builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
                     rgb1=np.array([0.92, 0.92, 0.90]), rgb2=np.array([0.80, 0.80, 0.78]),
                     width=256, height=256)
    grid = spec.add_material(name="grid", texrepeat=np.array([10.0, 10.0]), texuniform=True)
    textures = [""] * len(grid.textures)
    textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "grid"
    grid.textures = textures
    light = spec.worldbody.add_light(pos=np.array([1.0, -1.0, 4.0]),
                                     dir=np.array([-0.2, 0.3, -1.0]), castshadow=False)
    light.type = mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
    light.diffuse = np.array([0.5, 0.5, 0.5])
    for geom in spec.worldbody.geoms:
        if geom.type == mujoco.mjtGeom.mjGEOM_PLANE:
            geom.size = np.array([8.0, 8.0, 0.05])
            geom.material = "grid"
        else:
            geom.rgba = np.array([0.62, 0.58, 0.50, 1.0])
    for body in spec.bodies:
        if body.name == "world":
            continue
        part = "base" if body.name == "base" else body.name.split("_")[-1]
        for geom in body.geoms:
            geom.rgba = np.array(ROBOT_RGBA.get(part, ROBOT_RGBA["HIP"]))
    return spec


def _rgba(values) -> np.ndarray:
    return np.asarray(values, dtype=np.float32)


def usage_rgba(usage: float) -> np.ndarray:
    """The cone's colour for a usage (`pidexp.log.overlays.usage_color`), nearly opaque."""
    return _rgba((*usage_color(usage), 0.9))


def _orthonormal(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    t1 = np.cross(n, a)
    t1 /= np.linalg.norm(t1)
    return t1, np.cross(n, t1)


class Overlay:
    """Appends user geoms to an MjvScene."""

    def __init__(self, scene: mujoco.MjvScene):
        self.scene = scene

    def _next(self):
        if self.scene.ngeom >= self.scene.maxgeom:
            return None
        geom = self.scene.geoms[self.scene.ngeom]
        self.scene.ngeom += 1
        return geom

    def connector(self, kind, width: float, a: np.ndarray, b: np.ndarray, rgba) -> None:
        geom = self._next()
        if geom is None or np.linalg.norm(b - a) < 1e-6:
            if geom is not None:
                self.scene.ngeom -= 1
            return
        mujoco.mjv_initGeom(geom, kind, np.zeros(3), np.zeros(3), np.eye(3).flatten(),
                            _rgba(rgba))
        mujoco.mjv_connector(geom, kind, width, np.asarray(a, float), np.asarray(b, float))
        if kind == mujoco.mjtGeom.mjGEOM_ARROW:
            geom.size[2] *= 2.0  # MuJoCo 4.0 draws a connector arrow at half of |b - a|

    def arrow(self, tail: np.ndarray, tip: np.ndarray, rgba, width: float = 0.012) -> None:
        self.connector(mujoco.mjtGeom.mjGEOM_ARROW, width, tail, tip, rgba)

    def sphere(self, pos: np.ndarray, radius: float, rgba) -> None:
        geom = self._next()
        if geom is None:
            return
        mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_SPHERE, np.array([radius, 0, 0]),
                            np.asarray(pos, float), np.eye(3).flatten(), _rgba(rgba))

    def cone(self, apex: np.ndarray, normal: np.ndarray, mu: float, rgba,
             height: float = CONE_HEIGHT) -> None:
        """Wire-frame friction cone: apex at the contact point, axis along the normal."""
        t1, t2 = _orthonormal(normal)
        radius = mu * height
        angles = np.linspace(0.0, 2 * math.pi, 2 * CONE_EDGES + 1)
        rim = [apex + height * normal + radius * (math.cos(a) * t1 + math.sin(a) * t2)
               for a in angles]
        cap = mujoco.mjtGeom.mjGEOM_CAPSULE
        for i in range(0, 2 * CONE_EDGES, 2):
            self.connector(cap, 0.0025, apex, rim[i], rgba)
        for a, b in zip(rim[:-1], rim[1:]):
            self.connector(cap, 0.003, a, b, rgba)


class RunRenderer:
    """Snapshots at ``render.times`` and video frames at ``render.fps`` while a run steps.

    `after_tick` is called by the runner after each control tick with what the tick
    recorded; the world's state then is the one at ``t + control.dt``.
    """

    def __init__(self, sim, out_dir: Path):
        global opened
        self.sim = sim
        self.cfg = sim.cfg.render
        self.out_dir = Path(out_dir)
        self.context = open_gl(self.cfg.width, self.cfg.height)
        opened += 1
        self.model = render_spec(sim).compile()
        self.data = mujoco.MjData(self.model)
        self.con = mujoco.MjrContext(self.model, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self.con)
        self.scene = mujoco.MjvScene(self.model, maxgeom=MAX_GEOM)
        self.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        self.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        self.option = mujoco.MjvOption()
        self.perturb = mujoco.MjvPerturb()
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.rect = mujoco.MjrRect(0, 0, self.cfg.width, self.cfg.height)
        self.pending = sorted(set(self.cfg.times))
        self.frame_dt = 1.0 / self.cfg.fps if self.cfg.video != "none" else None
        self.next_frame = 0.0
        self.frames: list = []
        self.snapshots: list[Path] = []
        self.frame_seconds: list[float] = []
        if self.model.nq != sim.world.model.nq:
            raise RuntimeError("render model and simulated model differ in nq")
        self.foot_geom = {
            leg: mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, f"{leg}_foot")
            for leg in FEET
        }
        self.push_body = {p.body: mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, p.body)
                          for p in sim.pushes}
        self.mu = sim.cfg.sim.friction
        self.legend = LEGEND.format(f=FORCE_SCALE * 1e3, p=PUSH_SCALE * 1e3, mu=self.mu)

    def after_tick(self, t, ref, contacts, wrench=None) -> None:
        now = self.sim.world.time
        due = []
        while self.pending and self.pending[0] <= now + 1e-9:
            due.append(self.pending.pop(0))
        want_frame = self.frame_dt is not None and now + 1e-9 >= self.next_frame
        if not due and not want_frame:
            return
        image = self.render(t, ref, contacts)
        for t_snap in due:
            path = self.out_dir / f"snapshot_{t_snap:.2f}.png"
            self.save_png(image, path, f"t = {now:.2f} s")
            self.snapshots.append(path)
        if want_frame:
            self.frames.append(image)
            while self.next_frame <= now + 1e-9:
                self.next_frame += self.frame_dt

    def render(self, t, ref, contacts) -> np.ndarray:
        """(height, width, 3) uint8 image of the world's current state with the overlays."""
        start = time.perf_counter()
        world = self.sim.world
        self.data.qpos[:] = world.data.qpos
        self.data.qvel[:] = world.data.qvel
        mujoco.mj_kinematics(self.model, self.data)
        base = self.data.xpos[mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, "base")]
        cam = self.cfg.camera
        self.camera.lookat[:] = base + np.asarray(cam.lookat)
        self.camera.distance = cam.distance
        self.camera.azimuth = cam.azimuth
        self.camera.elevation = cam.elevation
        mujoco.mjv_updateScene(self.model, self.data, self.option, self.perturb, self.camera,
                               mujoco.mjtCatBit.mjCAT_ALL, self.scene)
        self.draw_overlays(t, ref, contacts, base)
        mujoco.mjr_render(self.rect, self.scene, self.con)
        rgb = np.empty((self.cfg.height, self.cfg.width, 3), dtype=np.uint8)
        mujoco.mjr_readPixels(rgb, None, self.rect, self.con)
        self.frame_seconds.append(time.perf_counter() - start)
        return np.flipud(rgb).copy()

    def draw_overlays(self, t, ref, contacts, base: np.ndarray) -> None:
        draw = Overlay(self.scene)
        swing_target = ref.swing.pos if ref.swing is not None else None
        for foot in foot_overlays(self.sim, self.data, self.foot_geom, ref.stance,
                                  ref.swing_leg, swing_target, contacts):
            if foot.stance:
                draw.cone(foot.point, foot.normal, self.mu, usage_rgba(foot.usage))
                if foot.force is not None:
                    draw.arrow(foot.point, foot.point + FORCE_SCALE * foot.force, GRF_RGBA,
                               width=0.02)
            if foot.swing:  # a translucent shell around the foot, the target inside
                draw.sphere(foot.centre, 0.042, (*ACTUAL_RGBA[:3], 0.45))
                if foot.target is not None:
                    draw.sphere(foot.target, 0.018, DESIRED_RGBA)
        draw.sphere(base, 0.03, ACTUAL_RGBA)
        draw.sphere(np.asarray(ref.torso.pos[0], float), 0.03, DESIRED_RGBA)
        for at, force in push_arrows(self.sim, self.data, t, self.push_body):
            draw.arrow(at - PUSH_SCALE * force, at, PUSH_RGBA, width=0.02)

    def save_png(self, image: np.ndarray, path: Path, stamp: str) -> None:
        from PIL import Image

        picture = annotate(Image.fromarray(image), f"{stamp}   {self.legend}")
        picture = picture.quantize(colors=256, method=Image.Quantize.MEDIANCUT,
                                   dither=Image.Dither.NONE)  # a palette PNG: half the bytes
        picture.save(path, optimize=True)

    def close(self) -> dict:
        """Write the video (if any), free the GL context; returns counts and timing."""
        video = None
        if self.frames:
            video = self.write_video()
        self.frames = []
        try:
            self.con.free()
        finally:
            self.context.free()
        per_frame = float(np.median(self.frame_seconds)) if self.frame_seconds else None
        return {"snapshots": [p.name for p in self.snapshots], "video": video,
                "frames": len(self.frame_seconds), "frame_s_median": per_frame}

    def write_video(self) -> str:
        from PIL import Image

        if self.cfg.video == "gif":
            path = self.out_dir / "run.gif"
            images = [Image.fromarray(f).quantize(colors=128, method=Image.Quantize.MEDIANCUT)
                      for f in self.frames]
            images[0].save(path, save_all=True, append_images=images[1:], loop=0,
                           duration=int(round(1000 / self.cfg.fps)), optimize=False)
            return path.name
        import imageio_ffmpeg

        path = self.out_dir / "run.mp4"
        h, w = self.frames[0].shape[:2]
        writer = imageio_ffmpeg.write_frames(str(path), (w, h), fps=self.cfg.fps,
                                             macro_block_size=1)
        writer.send(None)
        for frame in self.frames:
            writer.send(np.ascontiguousarray(frame))
        writer.close()
        return path.name


def annotate(image, text: str):
    """`image` with a white caption band at the bottom, the text wrapped to its width."""
    import textwrap

    from PIL import Image, ImageDraw, ImageFont

    size = max(12, image.width // 40)
    try:
        font = ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1
        font = ImageFont.load_default()
    chars = max(20, int(image.width / (0.5 * size)))
    lines = textwrap.wrap(text, chars)
    band = (size + 4) * len(lines) + 6
    out = Image.new("RGB", (image.width, image.height + band), "white")
    out.paste(image, (0, 0))
    pen = ImageDraw.Draw(out)
    for i, line in enumerate(lines):
        pen.text((6, image.height + 3 + i * (size + 4)), line, fill="black", font=font)
    return out
