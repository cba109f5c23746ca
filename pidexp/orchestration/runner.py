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
from pidexp.control.fast.terms import TermsComputer
from pidexp.control.interface import ControlOutput, References
from pidexp.control.registry import build_controller
from pidexp.errors import ExperimentError, FilesCut, SimulationDiverged
from pidexp.io import write_text_atomic
from pidexp.orchestration.failure import RunFailure, describe
from pidexp.orchestration.identity import IDENTITY_KEY, run_identity
from pidexp.orchestration.interrupt import catch_stop_signals
from pidexp.orchestration.rundir import RUN_PICTURES
from pidexp.analysis.metrics import FALL_HEIGHT, FALL_TILT_DEG, compute_metrics, write_metrics
from pidexp.log.recorder import RunFiles
from pidexp.orchestration.memory import peak_bytes
from pidexp.model.robot import FEET, PinocchioRobot, load_pinocchio
from pidexp.scenarios import get_scenario, scenario_metrics
from pidexp.sim.mjwarnings import mujoco_messages
from pidexp.sim.pushes import SWING, all_disturbances, swing_pushes
from pidexp.sim.terrain import Terrain
from pidexp.sim.world import FootContacts, Push, World
from pidexp.model.state import roll_pitch_of_quat_xyzw

# [m/s or rad/s] a generalised velocity beyond this is numerical divergence. Legs that
# whip past the actuators' 15 rad/s are physics (a robot losing its footing), not divergence:
# they end as falls.
MAX_SPEED = 1000.0
# [s] of simulated time between a run's progress reports (the bar shows hundredths; a
# report per tick cost rich's update, ~2 us of the loop's thread, 400 times a second)
PROGRESS_PERIOD = 0.01


class RunResult(NamedTuple):
    run_dir: Path
    metrics: dict
    status: str  # complete | failed | interrupted
    wall_s: float
    loop: dict | None = None  # the tick loop's own wall time and its split (`LoopTiming.summary`)
    frame: pd.DataFrame | None = None  # the run's timeseries.csv columns, from memory


class LoopTiming:
    """Wall time of the tick loop and of its parts, accumulated tick by tick
    (`time.perf_counter` deltas; a few calls per tick).

    - controller: the scenario's references and the controller's step;
    - physics: MuJoCo's steps (torques held, pushes applied);
    - logging: the measured foot contacts, the applied wrench, the tick's row in the tick
      log, the Foxglove scenes and the block writes of the CSV and MCAP;
    - other: the rest of the loop (state conversions, fall and divergence checks,
      progress, rendering);
    - writer_cpu: the writer process's CPU time (user + system, its threads), on
      another core than the loop's (None inline);
    - writer_wait: after the loop and the metrics, the wait for the writer's word that
      both files are finished (0 inline).
    """

    def __init__(self) -> None:
        self.controller = self.physics = self.logging = 0.0
        self.loop = 0.0
        self.ticks = 0
        self.writer_cpu: float | None = None
        self.writer_wait = 0.0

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
            "writer_cpu_us": None if self.writer_cpu is None else 1e6 * self.writer_cpu / n,
            "writer_wait_us": 1e6 * self.writer_wait / n,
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
            rise=d.rise,
            fall=d.fall,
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
            if push.body not in bodies and push.body != SWING:
                key = f"disturbances.{i}.body" if i < len(cfg.disturbances) else "random_pushes"
                raise ExperimentError(
                    f"{key}: {push.body!r}: must be a robot body or {SWING!r} (the swing "
                    f"leg's shank): {', '.join(bodies)}"
                )
        self.scenario = scenario(cfg, self.robot, self.terrain)
        self.controller = build_controller(cfg, self.robot)
        self.kinematics = TermsComputer(self.robot)  # the logged feet, from the state
        pushes = pushes_of(cfg)
        # pushes on `swing` act on the swing leg's shank: one copy per leg, the one of the
        # leg swinging at a tick among `self.pushes` then (`tick`); every copy's body is
        # known from the start (logging columns, drawing)
        self._fixed_pushes = [p for p in pushes if p.body != SWING]
        feet = {leg: self.robot.model.frames[self.robot.foot_frames[leg]].placement.translation
                for leg in FEET}  # the foot-sphere centre in the shank's (KFE's) frame
        self._swing_pushes = swing_pushes(pushes, feet) if len(self._fixed_pushes) < len(
            pushes) else {}
        self.pushes = self._fixed_pushes + [p for ps in self._swing_pushes.values() for p in ps]
        self.push_bodies = sorted({push.body for push in self.pushes})
        self.joint_names = list(self.robot.joint_names)
        self.substeps = int(round(cfg.control.dt / cfg.sim.dt))
        self.ticks = int(round(cfg.duration / cfg.control.dt))
        # the fall check's reference roll and pitch
        self._q0_tilt = roll_pitch_of_quat_xyzw(*self.scenario.q0[3:7].tolist())
        self._ground_top = self.terrain.top()  # the fall check's bound on the ground height
        self.timing = LoopTiming()
        self.fell = False  # the state after the last tick's steps has fallen (`check_state`)
        self.world.reset(*self.scenario.initial_state())

    def tick(self, contacts: bool = True
             ) -> tuple[float, References, ControlOutput, FootContacts | None, np.ndarray]:
        """One control tick: control at t, then physics to t + control.dt; MuJoCo's foot
        contacts after the steps (None unless `contacts`: the run's log reads them
        itself) and the wrench applied at t."""
        clock, timing = time.perf_counter, self.timing
        t = self.world.time
        q, v = self.world.state()
        self.state_at_tick = (q, v)  # the state this tick's control was computed at
        t0 = clock()
        ref = self.scenario.references(t, q, v)
        out = self.controller.step(q, v, ref, t)
        if self._swing_pushes:  # the pushes acting this tick: the swing leg's among them
            self.pushes = self.pushes_during(ref.swing_leg)
        t1 = clock()
        self.world.step(out.tau_joints, self.substeps, self.pushes)
        t2 = clock()
        self.fell = self.check_state()
        t3 = clock()
        contacts = self.world.foot_contacts() if contacts else None
        wrench = self.world.applied_wrench(self.pushes, t)
        timing.controller += t1 - t0
        timing.physics += t2 - t1
        timing.logging += clock() - t3
        return t, ref, out, contacts, wrench

    def pushes_during(self, swing_leg: str | None) -> list[Push]:
        """The pushes that can act in a tick with this swing leg: the fixed ones and the
        swing leg's copies of those on `swing` (`tick` sets them as `self.pushes`)."""
        if not self._swing_pushes:
            return self.pushes
        return self._fixed_pushes + self._swing_pushes.get(swing_leg, [])

    def check_state(self) -> bool:
        """Raise SimulationDiverged when the state is non-finite or faster than MAX_SPEED;
        else whether the robot has fallen (`fallen`), from the same read of the state (the
        loop's check after a tick's steps: `fell` is then that of the next tick's state)."""
        qn, vn = self.world.peek_state()
        positions, speeds = qn.tolist(), vn.tolist()
        total = sum(positions) + sum(speeds)  # finite when every value is (or it overflowed)
        if total - total == 0.0 and max(map(abs, speeds)) <= MAX_SPEED:  # the common case
            return self._fallen(positions[:7])
        speed = np.abs(vn)
        at = f"simulation diverged at t = {self.world.time:.4f} s"
        if not (np.all(np.isfinite(qn)) and np.all(np.isfinite(vn))):
            raise SimulationDiverged(f"{at}: non-finite state")
        i = int(np.argmax(speed))
        if abs(vn[i]) > MAX_SPEED:
            raise SimulationDiverged(f"{at}: |v[{i}]| = {abs(vn[i]):.3g} > {MAX_SPEED:g}")
        return self._fallen(positions[:7])  # (finite values whose sum overflowed)

    def fallen(self) -> bool:
        """Whether the base has tilted more than FALL_TILT_DEG from its initial roll and
        pitch or come within FALL_HEIGHT of the ground under it."""
        q, _ = self.world.peek_state()
        return self._fallen(q[:7].tolist())

    def _fallen(self, base: list[float]) -> bool:
        """`fallen` of the base's position and quaternion (x y z w) [m, -]."""
        x, y, z, *quat = base
        roll, pitch = roll_pitch_of_quat_xyzw(*quat)
        roll0, pitch0 = self._q0_tilt
        tilt = math.degrees(max(abs(roll - roll0), abs(pitch - pitch0)))
        if tilt > FALL_TILT_DEG:
            return True
        if z - self._ground_top >= FALL_HEIGHT:  # high above the highest ground: z - h is too
            return False
        return z - self.terrain.height(x, y) < FALL_HEIGHT


class Runnable(NamedTuple):
    """What `check_runnable` learns from building a run's simulation."""

    notes: tuple[str, ...]  # for the reader before the run (the scenario's ``plan_notes()``)
    peak: int  # the run's estimated peak memory [bytes] (`memory.peak_bytes`)


def check_runnable(cfg: ExperimentConfig) -> Runnable:
    """Raise ExperimentError ``<key>: <value>: <allowed>`` for what only the simulation
    knows (the scenario registry, the robot's bodies), before anything is written; any
    other error building the simulation is an ExperimentError too (one line). Returns the
    scenario's notes (the walk's plan) and the run's estimated peak memory."""
    try:
        with mujoco_messages():
            sim = Simulation(cfg)
    except ExperimentError:
        raise
    except Exception as exc:  # noqa: BLE001 (a config the simulation cannot be built from)
        raise ExperimentError(f"cannot build the simulation: {describe(exc)}") from None
    if cfg.render.enabled:
        from pidexp.tools.render import require_gl

        require_gl(cfg.render)
    return Runnable(tuple(getattr(sim.scenario, "plan_notes", tuple)()), peak_bytes(sim))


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
    for pattern in RUN_PICTURES:  # a rerun's pictures are its own
        for old in out_dir.glob(pattern):
            old.unlink()
    renderer = None
    if cfg.render.enabled:  # pidexp.tools.render (and OpenGL) only when asked for
        from pidexp.tools.render import RunRenderer

        renderer = RunRenderer(sim, out_dir)
    status, reason, fail_time = "complete", None, None
    clock, timing = time.perf_counter, sim.timing
    failure = RunFailure(lambda: sim.world.time)
    # (`stop` is bound by the `with` below before the files open)
    files = RunFiles(sim, out_dir, sim.controller.layout.signals, lambda: stop.requested)
    loop0, stopped = clock(), False
    next_progress = 0.0  # [s] simulated time of the next progress report
    try:
        with catch_stop_signals() as stop, failure, files:
            loop0 = clock()
            fell = sim.fallen()  # on the state this tick's row logs, so metrics see the fall
            for _ in range(sim.ticks):
                if stop.requested:
                    stopped = True  # a signal after the last tick leaves the run complete
                    break
                try:
                    t, ref, out, contacts, wrench = sim.tick(contacts=renderer is not None)
                except SimulationDiverged as exc:
                    fail_time = exc.time if exc.time is not None else sim.world.time
                    status, reason = "failed", str(exc)
                    break
                log0 = clock()
                files.record(t, ref, out.values, out.tau_joints, wrench)
                timing.logging += clock() - log0
                timing.ticks += 1
                if renderer is not None:
                    renderer.after_tick(t, ref, contacts)
                if progress is not None and t + 1e-9 >= next_progress:  # the bar's resolution
                    progress(t + cfg.control.dt)
                    next_progress = t + PROGRESS_PERIOD
                if fell:
                    break
                fell = sim.fell  # of the state after the steps (`check_state`): the next row's
            if progress is not None and timing.ticks:  # the bar at the last tick's end
                progress(t + cfg.control.dt)
            log0 = clock()
            files.flush()  # the last block
            timing.logging += clock() - log0
        # (leaving the block: the files' close asked for, not waited for; inline: done)
        timing.loop = clock() - loop0
        if renderer is not None:
            with failure:
                renderer.close()
        df, metrics = pd.DataFrame(), {}
        with failure:  # the run's columns, from memory (a failed run's too: its metrics
            if files.ticks:  # say what it simulated; a second error keeps the first reason)
                df = files.frame()
        with failure:
            metrics = compute_metrics(df, cfg, fall_height=FALL_HEIGHT, fall_tilt_deg=FALL_TILT_DEG,
                                      extra=scenario_metrics(cfg.scenario))
        with failure:  # the writer's word that both files are finished: only then complete
            wait0 = clock()
            files.close()
            timing.writer_wait = clock() - wait0
        timing.writer_cpu = files.writer_cpu_s
    finally:
        files.close()  # (an exception on the way: the writer reaped all the same)
    if isinstance(failure.error, FilesCut) and status == "complete":  # a stop cut them
        status = "interrupted"
        reason = f"{stop.name} at t = {sim.world.time:.4f} s; {describe(failure.error)}"
    elif failure.failed and status == "complete":
        status, reason, fail_time = "failed", failure.reason, failure.time
    if stopped and status == "complete":
        status, reason = "interrupted", f"{stop.name} at t = {sim.world.time:.4f} s"
    metrics.update(sim.controller.run_metrics())
    metrics.update(getattr(sim.scenario, "run_metrics", dict)())  # e.g. the walk's plan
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
    return RunResult(run_dir=out_dir, metrics=metrics, status=status, wall_s=wall, loop=loop,
                     frame=df)
