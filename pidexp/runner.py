"""Simulate one resolved config: the control loop, its log, its metrics.

Every `control.dt` the controller reads MuJoCo's state (converted once, in
`pidexp.state`), computes joint torques, and MuJoCo holds them for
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

from experiments import SCENARIOS
from experiments.random_pushes import all_disturbances
from pidexp.config import ExperimentConfig, dump_config
from pidexp.control.contact_qp import ConeSpec, contact_frame, cone_usage
from pidexp.control.controller import (
    ControllerSettings,
    ControlOutput,
    References,
)
from pidexp.control.dynamics import ModelErrors, perturbed_model
from pidexp.control.fast import make_controller
from pidexp.control.tasks import ImpedanceTask
from pidexp.errors import ExperimentError, SimulationDiverged
from pidexp.foxglove import FoxgloveScene
from pidexp.interrupt import catch_stop_signals
from pidexp.metrics import FALL_HEIGHT, FALL_TILT_DEG, compute_metrics, write_metrics
from pidexp.record import RunRecorder
from pidexp.robot import FEET, PinocchioRobot, load_pinocchio
from pidexp.sim.terrain import Terrain
from pidexp.sim.world import FootContact, Push, World
from pidexp.state import rpy_of_quat_xyzw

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


def controller_settings(cfg: ExperimentConfig) -> ControllerSettings:
    c = cfg.controller
    return ControllerSettings(
        torso=ImpedanceTask("torso", c.torso.K(), c.torso.D()),
        swing=ImpedanceTask("swing", c.swing.K(), c.swing.D()),
        cone=ConeSpec(
            mu=c.mu,
            margin=c.friction_margin,
            inscribed=c.pyramid == "inscribed",
            min_normal=c.min_normal_force,
        ),
        dt=cfg.control.dt,
        epsilon=c.epsilon,
        tangential_weight=c.tangential_weight,
        slack_weight=c.slack_weight,
        use_fext_hat=c.use_fext_hat,
        constrained_space=c.constrained_space,
        consistent_nullspace=c.nullspace == "consistent",
        consistent_prediction=c.contact_prediction == "consistent",
        estimator_cutoff_hz=c.estimator.cutoff_hz,
        estimator_acceleration=c.estimator.use_acceleration,
        solver=c.solver,
    )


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
        if cfg.scenario not in SCENARIOS:
            raise ExperimentError(f"scenario: {cfg.scenario!r}: must be one of {sorted(SCENARIOS)}")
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
        self.scenario = SCENARIOS[cfg.scenario](cfg, self.robot, self.terrain)
        errors = ModelErrors(cfg.controller.model.mass_scale, tuple(cfg.controller.model.com_offset))
        model = None
        if errors != ModelErrors():
            model = perturbed_model(self.robot, errors)
        self.controller = make_controller(
            self.robot, controller_settings(cfg), model, fast=cfg.controller.fast
        )
        self.pushes = pushes_of(cfg)
        self.push_bodies = sorted({push.body for push in self.pushes})
        self.push_columns = {body: _names(f"fext_body_{body}") for body in self.push_bodies}
        self.tau_columns = tuple(f"tau_{name}" for name in self.robot.joint_names)
        self.substeps = int(round(cfg.control.dt / cfg.sim.dt))
        self.ticks = int(round(cfg.duration / cfg.control.dt))
        self._frames: dict[bytes, np.ndarray] = {}
        self._q0_rpy = rpy_of_quat_xyzw(self.scenario.q0[3:7])  # the fall check's reference
        self.timing = LoopTiming()
        self.world.reset(*self.scenario.initial_state())

    def tick(self) -> tuple[float, References, ControlOutput, dict[str, FootContact], np.ndarray]:
        """One control tick: control at t, then physics to t + control.dt."""
        clock, timing = time.perf_counter, self.timing
        t = self.world.time
        q, v = self.world.state()
        self.state_at_tick = (q, v)  # the state this tick's control was computed at
        t0 = clock()
        ref = self.scenario.references(t, q, v)
        out = self.controller.step(q, v, ref)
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
        qn, vn = self.world.state()
        speed = np.abs(vn)
        if speed.max() <= MAX_SPEED and np.isfinite(qn).all():  # the common case, one test
            return
        at = f"simulation diverged at t = {self.world.time:.4f} s"
        if not (np.all(np.isfinite(qn)) and np.all(np.isfinite(vn))):
            raise SimulationDiverged(f"{at}: non-finite state")
        i = int(np.argmax(speed))
        if abs(vn[i]) > MAX_SPEED:
            raise SimulationDiverged(f"{at}: |v[{i}]| = {abs(vn[i]):.3g} > {MAX_SPEED:g}")

    def fallen(self) -> bool:
        q, _ = self.world.state()
        ground = self.terrain.height(q[0], q[1])
        roll, pitch, _ = rpy_of_quat_xyzw(q[3:7]) - self._q0_rpy
        tilt = math.degrees(max(abs(roll), abs(pitch)))
        return q[2] - ground < FALL_HEIGHT or tilt > FALL_TILT_DEG


_XYZ = ("_x", "_y", "_z")


def _names(prefix: str) -> tuple[str, str, str]:
    """``<prefix>_x``, ``_y``, ``_z``."""
    return tuple(prefix + a for a in _XYZ)


class _LegColumns(NamedTuple):
    """CSV column names of one foot, built once rather than every tick."""

    stance: str
    contact: str
    foot: tuple[str, str, str]
    grf: tuple[str, str, str]
    grf_pred: tuple[str, str, str]
    slidevel: tuple[str, str, str]
    cone: str
    cone_pred: str


_LEG_COLUMNS = {
    leg: _LegColumns(f"stance_{leg}", f"contact_{leg}", _names(f"foot_{leg}"),
                     _names(f"grf_{leg}"), _names(f"grf_pred_{leg}"),
                     _names(f"slidevel_{leg}"), f"cone_{leg}", f"cone_pred_{leg}")
    for leg in FEET
}
_NONE3 = (None, None, None)
_BASE, _RPY = _names("base"), ("base_roll", "base_pitch", "base_yaw")
_TORSO_DES, _SWING, _SWING_DES = _names("torso_des"), _names("swing"), _names("swing_des")
_FEXT, _FEXT_HAT, _FEXT_HAT_SWING = _names("fext"), _names("fext_hat"), _names("fext_hat_swing")


def tick_record(
    sim: Simulation, t: float, ref: References, out: ControlOutput,
    contacts: dict[str, FootContact], wrench: np.ndarray,
) -> tuple[dict, dict]:
    """The CSV row and MCAP messages of one tick (columns in docs/INTERFACES.md)."""
    terms = out.terms
    base_rpy = _rpy(terms.base_rot)
    torso_des = ref.torso.pos[0]
    row: dict = {"t": t}
    row.update(zip(_BASE, terms.base_pos.tolist()))
    row.update(zip(_RPY, base_rpy.tolist()))
    row.update(zip(_TORSO_DES, torso_des))
    row["swing_leg"] = ref.swing_leg or ""
    swing_pos = terms.foot_pos[ref.swing_leg] if ref.swing_leg else [None] * 3
    swing_des = ref.swing.pos if ref.swing is not None else [None] * 3
    row.update(zip(_SWING, swing_pos))
    row.update(zip(_SWING_DES, swing_des))
    contact_msg = _leg_columns(sim, row, ref, out, contacts)
    row.update(zip(_FEXT, wrench.tolist()))
    for body, columns in sim.push_columns.items():
        force = sum((p.force for p in sim.pushes if p.body == body and p.active(t)), np.zeros(3))
        row.update(zip(columns, force))
    row.update(zip(_FEXT_HAT, out.fext_hat.tolist()))
    row.update(zip(sim.tau_columns, out.tau_joints.tolist()))
    tau_base_norm = _norm(out.tau[:6])
    row["tau_base_norm"] = tau_base_norm
    row["gravity_comp"] = ref.gravity_scale
    row["f_motion_norm"] = _norm(out.F_2)
    row["fext_hat_norm"] = _norm(out.fext_hat)
    row["gravity_norm"] = out.gravity_norm
    if out.fext_hat_swing is not None:
        row.update(zip(_FEXT_HAT_SWING, out.fext_hat_swing))
    else:
        row.update(zip(_FEXT_HAT_SWING, _NONE3))
    scenario_columns = getattr(sim.scenario, "tick_columns", None)
    if scenario_columns is not None:  # e.g. the walk's gait phase and touch-downs
        row.update(scenario_columns())
    row["qp_status"] = out.qp_status
    row["qp_us"] = out.timing_us["qp_build_us"] + out.timing_us["qp_solve_us"]
    row["tick_us"] = out.timing_us["tick_us"]
    q, v = sim.state_at_tick
    messages = {
        "/state": {"t": t, "q": q, "v": v, "base_rpy": base_rpy},
        "/reference": {
            "torso_pos": torso_des, "swing_leg": ref.swing_leg or "",
            "swing_pos": swing_des, "stance": list(ref.stance),
            "gravity_comp": ref.gravity_scale,
        },
        "/torque": {
            "joints": list(sim.robot.joint_names), "tau": out.tau_joints,
            "tau_u": out.tau_u, "tau_c": out.tau_c, "tau_base_norm": tau_base_norm,
        },
        "/contact": contact_msg,
        "/estimate": {"fext_hat": out.fext_hat, "fext_hat_swing": out.fext_hat_swing,
                      "F_2": out.F_2, "F_1": out.F_1},
        "/disturbance": {"wrench": wrench},
        "/qp": {"status": out.qp_status, "F_c": out.F_c, "slack": out.slack,
                "eta": out.eta, "timing_us": out.timing_us},
    }
    return row, messages


def _leg_columns(
    sim: Simulation, row: dict, ref: References, out: ControlOutput,
    contacts: dict[str, FootContact],
) -> dict[str, dict]:
    """Add each foot's columns to `row`; return the feet's ``/contact`` message."""
    terms = out.terms
    mu_ctrl = sim.cfg.controller.mu
    v_now = out.v
    contact_msg = {}
    for leg in FEET:
        names = _LEG_COLUMNS[leg]
        stance = leg in ref.stance
        measured = contacts[leg]
        pred = out.contact_force.get(leg)
        row[names.stance] = int(stance)
        row[names.contact] = int(measured.in_contact)
        row.update(zip(names.foot, terms.foot_pos[leg].tolist()))
        row.update(zip(names.grf, measured.force.tolist()))
        pred_xyz = pred if pred is not None else [None] * 3
        row.update(zip(names.grf_pred, pred.tolist() if pred is not None else _NONE3))
        n = ref.normals[leg]
        vel = terms.J_foot[leg] @ v_now
        row.update(zip(names.slidevel, (vel - (vel @ n) * n).tolist()))
        cone = measured.cone_usage if measured.in_contact else None
        row[names.cone] = cone
        cone_pred = None
        if pred is not None:
            usage = cone_usage(pred, sim.contact_frame(n), mu_ctrl)
            cone_pred = usage if math.isfinite(usage) else None
        row[names.cone_pred] = cone_pred
        contact_msg[leg] = {
            "stance": stance, "in_contact": measured.in_contact,
            "force": measured.force, "force_pred": pred_xyz, "cone": cone,
            "cone_pred": cone_pred,
        }
    return contact_msg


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
    knows (the scenario registry, the robot's bodies), before anything is written."""
    Simulation(cfg)
    if cfg.render.enabled:
        from pidexp.render import require_gl

        require_gl(cfg.render)


def run_variant(
    cfg: ExperimentConfig, out_dir: Path, progress: Callable[[float], None] | None = None
) -> RunResult:
    """Simulate `cfg` and write config.yaml, run.mcap, timeseries.csv, then metrics.json."""
    wall0 = time.perf_counter()
    out_dir = Path(out_dir)
    sim = Simulation(cfg)
    out_dir.mkdir(parents=True, exist_ok=True)
    metrics_path = out_dir / "metrics.json"
    if metrics_path.exists():
        metrics_path.unlink()
    (out_dir / "config.yaml").write_text(dump_config(cfg))
    for pattern in ("snapshot_*.png", "run.gif", "run.mp4"):  # a rerun's pictures are its own
        for old in out_dir.glob(pattern):
            old.unlink()
    renderer = None
    if cfg.render.enabled:  # pidexp.render (and OpenGL) only when asked for
        from pidexp.render import RunRenderer

        renderer = RunRenderer(sim, out_dir)
    status, reason, fail_time = "complete", None, None
    scene = FoxgloveScene(sim)
    clock, timing = time.perf_counter, sim.timing
    with catch_stop_signals() as stop, RunRecorder(out_dir) as recorder:
        scene.register(recorder)
        loop0 = clock()
        for _ in range(sim.ticks):
            if stop.requested:
                break
            fell = sim.fallen()  # on the state this tick's row logs, so metrics see the fall
            try:
                t, ref, out, contacts, wrench = sim.tick()
            except SimulationDiverged as exc:
                status, reason, fail_time = "failed", str(exc), sim.world.time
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
        renderer.close()
    if stop.requested and status == "complete":
        status, reason = "interrupted", f"{stop.name} at t = {sim.world.time:.4f} s"
    df = pd.read_csv(out_dir / "timeseries.csv") if recorder.ticks else pd.DataFrame()
    metrics = compute_metrics(df, cfg, fall_height=FALL_HEIGHT, fall_tilt_deg=FALL_TILT_DEG)
    metrics["qp_failures_controller"] = sim.controller.qp_failures
    if fail_time is not None:
        metrics["fail_time"] = fail_time
    wall = time.perf_counter() - wall0
    metrics["wall_s"] = wall
    metrics["realtime_factor"] = (len(df) * cfg.control.dt) / wall if wall > 0 else None
    write_metrics(metrics_path, metrics, status=status, reason=reason)
    return RunResult(run_dir=out_dir, metrics=metrics, status=status, wall_s=wall,
                     loop=timing.summary(cfg.control.dt))
