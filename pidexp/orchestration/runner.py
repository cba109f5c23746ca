"""Simulate one resolved config: the control loop, its log, its metrics.

Every `control.dt` the controller reads MuJoCo's state (converted once, in
`pidexp.model.state`), computes joint torques, and MuJoCo holds them for
control.dt / sim.dt physics steps. Each tick is one CSV row and one MCAP
message per topic; metrics.json is written last, atomically, so a run folder
with metrics.json is complete.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from functools import lru_cache
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pandas as pd

from pidexp.config import ExperimentConfig, dump_config
from pidexp.control.contact_qp import contact_frame, cone_usages
from pidexp.control.fast.terms import TermsComputer
from pidexp.control.interface import ControlOutput, References
from pidexp.control.outputs import TIMING
from pidexp.control.registry import build_controller
from pidexp.errors import ExperimentError, SimulationDiverged
from pidexp.log.foxglove import FoxgloveScene
from pidexp.io import write_text_atomic
from pidexp.orchestration.failure import RunFailure, describe
from pidexp.orchestration.identity import IDENTITY_KEY, run_identity
from pidexp.orchestration.interrupt import catch_stop_signals
from pidexp.analysis.metrics import FALL_HEIGHT, FALL_TILT_DEG, compute_metrics, write_metrics
from pidexp.log.record import RunRecorder
from pidexp.model.robot import FEET, PinocchioRobot, load_pinocchio
from pidexp.scenarios import get_scenario, scenario_metrics
from pidexp.sim.mjwarnings import mujoco_messages
from pidexp.sim.pushes import all_disturbances
from pidexp.sim.terrain import Terrain
from pidexp.sim.world import FootContact, Push, World
from pidexp.model.state import rpy_of_quat_xyzw

# [m/s or rad/s] a generalised velocity beyond this is numerical divergence. Legs that
# whip past the actuators' 15 rad/s are physics (a robot losing its footing), not divergence:
# they end as falls.
MAX_SPEED = 1000.0


class RunResult(NamedTuple):
    run_dir: Path
    metrics: dict
    status: str  # complete | failed | interrupted
    wall_s: float
    loop: dict | None = None  # the tick loop's own wall time and its split (`LoopTiming.summary`)


class LoopTiming:
    """Wall time of the tick loop and of its parts, accumulated tick by tick
    (`time.perf_counter` deltas; a few calls per tick).

    - controller: the scenario's references and the controller's step;
    - physics: MuJoCo's steps (torques held, pushes applied);
    - logging: the measured foot contacts, the CSV row and MCAP messages, the Foxglove
      scene and the recorder's writes;
    - other: the rest of the loop (state conversions, fall and divergence checks,
      progress, rendering).
    """

    def __init__(self) -> None:
        self.controller = self.physics = self.logging = 0.0
        self.loop = 0.0
        self.ticks = 0

    def summary(self, control_dt: float) -> dict:
        n = max(self.ticks, 1)
        parts = {"physics": self.physics, "controller": self.controller,
                 "logging": self.logging}
        other = self.loop - sum(parts.values())
        simulated = self.ticks * control_dt
        return {
            "ticks": self.ticks,
            "simulated_s": simulated,
            "loop_wall_s": self.loop,
            "loop_realtime_factor": simulated / self.loop if self.loop > 0 else None,
            **{f"{k}_us": 1e6 * v / n for k, v in parts.items()},
            "other_us": 1e6 * other / n,
        }


@lru_cache(maxsize=1)
def robot_model() -> PinocchioRobot:
    return load_pinocchio()


def pushes_of(cfg: ExperimentConfig) -> list[Push]:
    return [
        Push(
            start=d.start,
            duration=d.duration,
            force=np.asarray(d.force, dtype=float),
            torque=np.asarray(d.torque, dtype=float),
            body=d.body,
            offset=np.asarray(d.offset, dtype=float),
        )
        for d in all_disturbances(cfg)
    ]


class Simulation:
    """World, scenario and controller of one config, stepped tick by tick."""

    def __init__(self, cfg: ExperimentConfig):
        scenario = get_scenario(cfg.scenario)
        self.cfg = cfg
        self.robot = robot_model()
        self.terrain = Terrain.from_config(cfg.terrain)
        self.world = World(self.robot, self.terrain, cfg.sim)
        bodies = self.world.body_names
        for i, push in enumerate(all_disturbances(cfg)):
            if push.body not in bodies:
                key = f"disturbances.{i}.body" if i < len(cfg.disturbances) else "random_pushes"
                raise ExperimentError(
                    f"{key}: {push.body!r}: must be a robot body: {', '.join(bodies)}"
                )
        self.scenario = scenario(cfg, self.robot, self.terrain)
        self.controller = build_controller(cfg, self.robot)
        self.kinematics = TermsComputer(self.robot)  # the logged feet and base, from the state
        self.pushes = pushes_of(cfg)
        self.push_bodies = sorted({push.body for push in self.pushes})
        self.push_columns = {body: _names(f"fext_body_{body}") for body in self.push_bodies}
        self.tau_columns = tuple(f"tau_{name}" for name in self.robot.joint_names)
        self.joint_names = list(self.robot.joint_names)
        self.substeps = int(round(cfg.control.dt / cfg.sim.dt))
        self.ticks = int(round(cfg.duration / cfg.control.dt))
        self._frames: dict[bytes, np.ndarray] = {}
        self._frame_stacks: dict[bytes, np.ndarray] = {}  # the feet's normals -> frames
        self._q0_rpy = rpy_of_quat_xyzw(self.scenario.q0[3:7])  # the fall check's reference
        self.timing = LoopTiming()
        self.world.reset(*self.scenario.initial_state())

    def tick(self) -> tuple[float, References, ControlOutput, dict[str, FootContact], np.ndarray]:
        """One control tick: control at t, then physics to t + control.dt."""
        clock, timing = time.perf_counter, self.timing
        t = self.world.time
        q, v = self.world.state()
        self.state_at_tick = (q, v)  # the state this tick's control was computed at
        self.qpos_at_tick = self.world.data.qpos.copy()  # the same, as MuJoCo's qpos
        t0 = clock()
        ref = self.scenario.references(t, q, v)
        out = self.controller.step(q, v, ref, t)
        t1 = clock()
        wrench = self.world.applied_wrench(self.pushes, t)
        self.world.step(out.tau_joints, self.substeps, self.pushes)
        t2 = clock()
        self.check_state()
        t3 = clock()
        contacts = self.world.foot_contacts()
        timing.controller += t1 - t0
        timing.physics += t2 - t1
        timing.logging += clock() - t3
        return t, ref, out, contacts, wrench

    def contact_frame(self, normal: np.ndarray) -> np.ndarray:
        """The contact frame of a terrain normal, built once per normal."""
        key = normal.tobytes()
        frame = self._frames.get(key)
        if frame is None:
            frame = self._frames[key] = contact_frame(normal)
        return frame

    def check_state(self) -> None:
        """Raise SimulationDiverged when the state is non-finite or faster than MAX_SPEED."""
        qn, vn = self.world.peek_state()
        speeds = vn.tolist()
        total = sum(qn.tolist()) + sum(speeds)  # finite when every value is (or it overflowed)
        if total - total == 0.0 and max(map(abs, speeds)) <= MAX_SPEED:  # the common case
            return
        speed = np.abs(vn)
        at = f"simulation diverged at t = {self.world.time:.4f} s"
        if not (np.all(np.isfinite(qn)) and np.all(np.isfinite(vn))):
            raise SimulationDiverged(f"{at}: non-finite state")
        i = int(np.argmax(speed))
        if abs(vn[i]) > MAX_SPEED:
            raise SimulationDiverged(f"{at}: |v[{i}]| = {abs(vn[i]):.3g} > {MAX_SPEED:g}")

    def fallen(self) -> bool:
        q, _ = self.world.peek_state()
        ground = self.terrain.height(q[0], q[1])
        roll, pitch, _ = rpy_of_quat_xyzw(q[3:7]) - self._q0_rpy
        tilt = math.degrees(max(abs(roll), abs(pitch)))
        return q[2] - ground < FALL_HEIGHT or tilt > FALL_TILT_DEG


_XYZ = ("_x", "_y", "_z")


def _names(prefix: str) -> tuple[str, str, str]:
    """``<prefix>_x``, ``_y``, ``_z``."""
    return tuple(prefix + a for a in _XYZ)


def _leg_column_names(leg: str) -> list[str]:
    """The CSV columns of one foot, in the row's order."""
    return [f"stance_{leg}", f"contact_{leg}", *_names(f"foot_{leg}"), *_names(f"grf_{leg}"),
            *_names(f"grf_pred_{leg}"), *_names(f"slidevel_{leg}"), f"cone_{leg}",
            f"cone_pred_{leg}"]


_HEAD = ("t", *_names("base"), "base_roll", "base_pitch", "base_yaw", *_names("torso_des"),
         "swing_leg", *_names("swing"), *_names("swing_des"))
_LEGS = tuple(c for leg in FEET for c in _leg_column_names(leg))
_FEXT, _FEXT_HAT, _FEXT_HAT_SWING = _names("fext"), _names("fext_hat"), _names("fext_hat_swing")
_NORMS = ("tau_base_norm", "gravity_comp", "f_motion_norm", "fext_hat_norm", "gravity_norm")
_NONE3 = (None, None, None)


def _floats(x) -> list:
    """A vector's values as Python floats (what the CSV and JSON write of numpy's)."""
    return x.tolist() if type(x) is np.ndarray else [_scalar(v) for v in x]


def _scalar(v):
    """A numpy scalar as the Python number of its value; anything else as it is."""
    return v.item() if isinstance(v, np.generic) else v


def tick_record(
    sim: Simulation, t: float, ref: References, out: ControlOutput,
    contacts: dict[str, FootContact], wrench: np.ndarray,
) -> tuple[dict, dict]:
    """The CSV row and MCAP messages of one tick (columns in docs/INTERFACES.md).

    The robot's feet and base come from the state this tick's control was computed at
    (`TermsComputer.contact_kinematics`), the controller's quantities from its output's
    signals. Each vector is turned into Python floats once, for both the row and the
    messages (the JSON of a list of floats is that of the array)."""
    q, v = sim.state_at_tick
    foot_pos, foot_vel, base_pos, base_rot = sim.kinematics.contact_kinematics(q, v, ref.normals)
    base_rpy = _rpy(base_rot).tolist()
    torso_des = _floats(ref.torso.pos[0])
    swing_leg = ref.swing_leg
    swing_pos = foot_pos[FEET.index(swing_leg)].tolist() if swing_leg else _NONE3
    swing_des = _floats(ref.swing.pos) if ref.swing is not None else [None] * 3
    head = [t, *base_pos.tolist(), *base_rpy, *torso_des, swing_leg or "",
            *swing_pos, *swing_des]
    legs, contact_msg = _leg_columns(sim, ref, out, contacts, foot_pos, foot_vel)
    row = dict(zip(_HEAD, head))
    row.update(zip(_LEGS, legs))
    wrench_list = wrench.tolist()
    row.update(zip(_FEXT, wrench_list))
    for body, columns in sim.push_columns.items():
        force = sum((p.force for p in sim.pushes if p.body == body and p.active(t)), np.zeros(3))
        row.update(zip(columns, force.tolist()))
    signal = _signals(out)
    fext_hat_array = signal("fext_hat")
    fext_hat = fext_hat_array.tolist()
    row.update(zip(_FEXT_HAT, fext_hat))
    tau = out.tau_joints.tolist()
    row.update(zip(sim.tau_columns, tau))
    tau_base_norm = _norm(signal("tau")[:6])
    row.update(zip(_NORMS, (tau_base_norm, _scalar(ref.gravity_scale), _norm(signal("F_2")),
                            _norm(fext_hat_array), signal("gravity_norm").item())))
    swinging = swing_leg is not None
    fext_hat_swing = signal("fext_hat_swing").tolist() if swinging else None
    row.update(zip(_FEXT_HAT_SWING, fext_hat_swing if swinging else _NONE3))
    scenario_columns = getattr(sim.scenario, "tick_columns", None)
    if scenario_columns is not None:  # e.g. the walk's gait phase and touch-downs
        row.update({k: _scalar(v) for k, v in scenario_columns().items()})
    timing = {name: signal(name).item() for name in TIMING}
    status = out.label("qp_status") if "qp_status" in out.layout else "off"
    row["qp_status"] = status
    for name in _QP_RESIDUALS:  # blank where no solver ran this tick
        value = signal(name).item()
        row[name] = value if value == value else None
    row["qp_us"] = timing["qp_build_us"] + timing["qp_solve_us"]
    row["tick_us"] = timing["tick_us"]
    rows = [FEET.index(leg) for leg in ref.stance]
    messages = {
        "/state": {"t": t, "q": q.tolist(), "v": v.tolist(), "base_rpy": base_rpy},
        "/reference": {
            "torso_pos": torso_des, "swing_leg": swing_leg or "",
            "swing_pos": swing_des, "stance": list(ref.stance),
            "gravity_comp": ref.gravity_scale,
        },
        "/torque": {
            "joints": sim.joint_names, "tau": tau,
            "tau_u": signal("tau_u").tolist(), "tau_c": signal("tau_c").tolist(),
            "tau_base_norm": tau_base_norm,
        },
        "/contact": contact_msg,
        "/estimate": {"fext_hat": fext_hat, "fext_hat_swing": fext_hat_swing,
                      "F_2": signal("F_2").tolist(),
                      "F_1": signal("F_1").tolist() if swinging else None},
        "/disturbance": {"wrench": wrench_list},
        "/qp": {"status": status, "F_c": signal("F_c")[rows].ravel().tolist(),
                "slack": signal("slack")[rows].tolist(),
                "eta": signal("eta")[rows].ravel().tolist(), "timing_us": timing},
    }
    return row, messages


def _leg_columns(
    sim: Simulation, ref: References, out: ControlOutput, contacts: dict[str, FootContact],
    foot_pos: np.ndarray, vel: np.ndarray,
) -> tuple[list, dict[str, dict]]:
    """Each foot's CSV cells (in `_LEGS` order) and the feet's ``/contact`` message.

    The feet's arithmetic is done for the four at once, by the numpy operations of the
    foot-by-foot form (a stack of matrix-vector products is the products one by one):
    the sliding velocity J v - (J v . n) n of each contact point (vel, (4, 3)) and, for
    each stance foot, the friction-cone usage of its predicted force as
    `contact_qp.cone_usages` computes it."""
    normals = ref.normals
    n = np.array([normals[leg] for leg in FEET])
    slide = (vel - (vel[:, None, :] @ n[:, :, None])[:, :, 0] * n).tolist()
    stance = ref.stance
    pred = _signals(out)("contact_force")  # (4, 3), NaN off stance
    cone_pred = dict.fromkeys(FEET)
    if stance:
        rows = [FEET.index(leg) for leg in stance]
        usage = _cone_usages(sim, list(pred[rows]), [normals[leg] for leg in stance],
                             sim.cfg.controller.mu)
        cone_pred.update(zip(stance, usage))
    pred_lists = pred.tolist()
    positions = foot_pos.tolist()
    cells: list = []
    contact_msg = {}
    for k, leg in enumerate(FEET):
        measured = contacts[leg]
        in_stance = leg in stance
        in_contact = measured.in_contact
        force = measured.force.tolist()
        pred_xyz = pred_lists[k] if in_stance else [None] * 3
        cone = measured.cone_usage if in_contact else None
        cells += (int(in_stance), int(in_contact), *positions[k], *force,
                  *pred_xyz, *slide[k], cone, cone_pred[leg])
        contact_msg[leg] = {
            "stance": in_stance, "in_contact": in_contact, "force": force,
            "force_pred": pred_xyz, "cone": cone, "cone_pred": cone_pred[leg],
        }
    return cells, contact_msg


_QP_RESIDUALS = ("qp_primal_residual", "qp_dual_residual", "qp_duality_gap", "qp_iterations")
# The shapes of the signals the log reads, for a controller that does not declare one
_LOGGED = {**dict.fromkeys(_QP_RESIDUALS, ()),
           "tau": (18,), "tau_u": (18,), "tau_c": (18,), "F_1": (3,), "F_2": (6,),
           "fext_hat": (6,), "fext_hat_swing": (3,), "eta": (4, 3), "contact_force": (4, 3),
           "F_c": (4, 3), "slack": (4,), "gravity_norm": (), **dict.fromkeys(TIMING, ())}


def _signals(out: ControlOutput) -> Callable[[str], np.ndarray]:
    """`out.signal`, with NaN for a signal of `_LOGGED` its controller does not declare."""
    layout = out.layout

    def signal(name: str) -> np.ndarray:
        if name in layout:
            return layout.view(out.values, name)
        return np.full(_LOGGED[name], np.nan)

    return signal


def _cone_usages(sim: Simulation, forces: list, normals: list, mu: float) -> list:
    """`cone_usages` of each (force, sim.contact_frame(normal)), None where it is not
    finite."""
    key = b"".join([n.tobytes() for n in normals])
    frames = sim._frame_stacks.get(key)
    if frames is None:  # the stacked contact frames of these normals, built once
        if len(sim._frame_stacks) > 4096:  # (a terrain of ever new normals: start again)
            sim._frame_stacks.clear()
        frames = sim._frame_stacks[key] = np.array([sim.contact_frame(n) for n in normals])
    return [u if math.isfinite(u) else None for u in cone_usages(np.array(forces), frames, mu)]


def _norm(x: np.ndarray) -> float:
    """``float(np.linalg.norm(x))`` of a real vector by numpy's own arithmetic for it
    (sqrt of x.x over the raveled array), without its argument handling."""
    x = x.ravel(order="K")
    return math.sqrt(x.dot(x))


def _rpy(R: np.ndarray) -> np.ndarray:
    import pinocchio as pin

    return pin.rpy.matrixToRpy(R)


def check_runnable(cfg: ExperimentConfig) -> None:
    """Raise ExperimentError ``<key>: <value>: <allowed>`` for what only the simulation
    knows (the scenario registry, the robot's bodies), before anything is written; any
    other error building the simulation is an ExperimentError too (one line)."""
    try:
        with mujoco_messages():
            Simulation(cfg)
    except ExperimentError:
        raise
    except Exception as exc:  # noqa: BLE001 (a config the simulation cannot be built from)
        raise ExperimentError(f"cannot build the simulation: {describe(exc)}") from None
    if cfg.render.enabled:
        from pidexp.tools.render import require_gl

        require_gl(cfg.render)


def run_variant(
    cfg: ExperimentConfig, out_dir: Path, progress: Callable[[float], None] | None = None
) -> RunResult:
    """Simulate `cfg` and write config.yaml, run.mcap, timeseries.csv, then metrics.json.

    Any error inside the run makes it ``failed`` with the error as its reason; MuJoCo's
    warnings are counted in metrics.json (`pidexp.sim.mjwarnings`), its messages kept there
    (nothing is written outside out_dir)."""
    with mujoco_messages() as messages:
        return _run_variant(cfg, Path(out_dir), progress, messages)


def _run_variant(
    cfg: ExperimentConfig, out_dir: Path, progress: Callable[[float], None] | None,
    mujoco_messages: list[str],
) -> RunResult:
    wall0 = time.perf_counter()
    sim = Simulation(cfg)
    out_dir.mkdir(parents=True, exist_ok=True)
    metrics_path = out_dir / "metrics.json"
    if metrics_path.exists():
        metrics_path.unlink()
    config_text = dump_config(cfg)
    write_text_atomic(out_dir / "config.yaml", config_text)
    for pattern in ("snapshot_*.png", "run.gif", "run.mp4"):  # a rerun's pictures are its own
        for old in out_dir.glob(pattern):
            old.unlink()
    renderer = None
    if cfg.render.enabled:  # pidexp.tools.render (and OpenGL) only when asked for
        from pidexp.tools.render import RunRenderer

        renderer = RunRenderer(sim, out_dir)
    status, reason, fail_time = "complete", None, None
    scene = FoxgloveScene(sim)
    clock, timing = time.perf_counter, sim.timing
    failure = RunFailure(lambda: sim.world.time)
    recorder, loop0, stopped = None, clock(), False
    with catch_stop_signals() as stop, failure, RunRecorder(out_dir) as recorder:
        scene.register(recorder)
        loop0 = clock()
        for _ in range(sim.ticks):
            if stop.requested:
                stopped = True  # a signal after the last tick leaves the run complete
                break
            fell = sim.fallen()  # on the state this tick's row logs, so metrics see the fall
            try:
                t, ref, out, contacts, wrench = sim.tick()
            except SimulationDiverged as exc:
                fail_time = exc.time if exc.time is not None else sim.world.time
                status, reason = "failed", str(exc)
                break
            log0 = clock()
            row, messages = tick_record(sim, t, ref, out, contacts, wrench)
            messages.update(scene.messages(t, ref, contacts, encoded=True))
            recorder.log_tick(t, row, messages)
            timing.logging += clock() - log0
            timing.ticks += 1
            if renderer is not None:
                renderer.after_tick(t, ref, contacts)
            if progress is not None:
                progress(t + cfg.control.dt)
            if fell:
                break
    timing.loop = clock() - loop0  # with the recorder's close: its last chunk and flush
    if renderer is not None:
        with failure:
            renderer.close()
    df, metrics = pd.DataFrame(), {}
    with failure:  # logs that cannot be read back fail the run (a full disk, ...)
        if recorder is not None and recorder.ticks and not failure.failed:
            df = pd.read_csv(out_dir / "timeseries.csv")
    with failure:
        metrics = compute_metrics(df, cfg, fall_height=FALL_HEIGHT, fall_tilt_deg=FALL_TILT_DEG,
                                  extra=scenario_metrics(cfg.scenario))
    if failure.failed and status == "complete":
        status, reason, fail_time = "failed", failure.reason, failure.time
    if stopped and status == "complete":
        status, reason = "interrupted", f"{stop.name} at t = {sim.world.time:.4f} s"
    metrics.update(sim.controller.run_metrics())
    metrics["mujoco_warnings"] = sim.world.warnings.summary()
    metrics["mujoco_messages"] = list(mujoco_messages)
    metrics[IDENTITY_KEY] = run_identity(config_text)
    if fail_time is not None:
        metrics["fail_time"] = fail_time
    wall = time.perf_counter() - wall0
    metrics["wall_s"] = wall
    metrics["realtime_factor"] = (len(df) * cfg.control.dt) / wall if wall > 0 else None
    loop = timing.summary(cfg.control.dt)
    metrics["loop_realtime_factor"] = loop["loop_realtime_factor"]
    write_metrics(metrics_path, metrics, status=status, reason=reason)
    return RunResult(run_dir=out_dir, metrics=metrics, status=status, wall_s=wall, loop=loop)
