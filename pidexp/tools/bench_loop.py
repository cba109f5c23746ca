"""The run loop's own numbers for `pidexp bench`: logging per tick, the loop against
physics + controller alone, the loop's physics against bare MuJoCo, MCAP size.

For each case (standing, a raised foot, the walk), in alternating rounds:

- the full loop (`run_variant`: references, controller, physics, the tick log with its
  CSV and MCAP block writes, metrics): its split per tick (`RunResult.loop`), with the
  writer process (``log.writer: process``, the default: the loop thread's logging is the
  tick's row and each block's hand-off; the writer's own CPU time per tick beside it,
  spent on another core) and the same run inline (``inline``: the loop's thread writes);
- the same ticks with nothing but references, controller and physics (`bare_loop`),
  recording MuJoCo's state before each tick's steps; the conversion of MuJoCo's state
  into pinocchio's after the steps (`World.peek_state`, which the controller's next
  tick reads) is timed there as in the loop (the loop's "other": its divergence check
  converts it). It used to be left to the untimed fall check: 15-25 µs per tick of
  the loop's "other" had no counterpart in "alone" (measured 15:30 by CPU time,
  load 1.6-1.8: standing 207 -> 222 µs, walking 360 -> 385);
- bare ``mj_step(model, data, nstep)`` from each of those states (qpos, qvel, ctrl and
  the solver's warm start), i.e. the physics alone on the same states.

Before a case's (or a loop row's) first timed run, `warm_up` runs it once untimed for
`WARMUP_S` (a 256-tick block written and the files closed): a process's first run pays
one-off costs (loading numba's cached code, or compiling it after a change; the log's
libraries' first use) that are not the loop's steady state. They used to count as the
first row's logging (3212 µs per tick against 155-190 for the others, measured by the
lead on main 8098345). `first_use` says what a timed run still imported or loaded
(modules, pidexp's compiled functions): nothing, when the warm-up did its job.
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

import mujoco

from pidexp.config import load_config_dict, with_duration
from pidexp.orchestration.runner import Simulation, run_variant

WARMUP_S = 0.7  # [s] simulated by the untimed warm-up run: one 256-tick block (0.64 s) and more

CASES = {
    "standing": {"duration": 2.0},
    "raised_foot": {"duration": 2.0,
                    "stance": {"swing_leg": "LF", "swing_start": 0.5, "swing_time": 1.0}},
    "walking": {"scenario": "walk", "duration": 3.0},
}


def loaded_state() -> tuple[frozenset[str], dict[str, int]]:
    """The modules imported, and the overloads loaded of each of pidexp's compiled
    functions (numba dispatchers, found by their ``overloads`` and ``py_func``)."""
    compiled = {}
    for name, module in list(sys.modules.items()):
        if name.startswith("pidexp") and module is not None:
            for attr, obj in list(vars(module).items()):
                if hasattr(obj, "py_func") and isinstance(getattr(obj, "overloads", None), dict):
                    compiled[f"{name}.{attr}"] = len(obj.overloads)
    return frozenset(sys.modules), compiled


def first_use(before: tuple[frozenset[str], dict[str, int]]) -> dict[str, list[str]]:
    """What was imported or compiled / loaded from numba's cache since `before`."""
    modules, compiled = loaded_state()
    return {"modules": sorted(modules - before[0]),
            "compiled": sorted(k for k, n in compiled.items() if n > before[1].get(k, 0))}


def warm_up(cfg) -> None:
    """Run `cfg` once for `WARMUP_S`, untimed, with its logs, and the bare loop: first-use
    costs (compiled code loaded, libraries' first calls) are paid before anything is timed."""
    short = with_duration(cfg, min(WARMUP_S, cfg.duration))
    with tempfile.TemporaryDirectory() as tmp:
        run_variant(short, Path(tmp))
    bare_loop(short)


def bare_loop(cfg) -> tuple[float, list[tuple]]:
    """Wall time [s] per tick of references + controller + physics (the state's
    conversion after the steps included), and MuJoCo's state before each tick's physics
    steps."""
    sim = Simulation(cfg)
    world, data = sim.world, sim.world.data
    states = []
    clock = time.perf_counter
    total = 0.0
    for _ in range(sim.ticks):
        t0 = clock()
        t = world.time
        q, v = world.state()
        ref = sim.scenario.references(t, q, v)
        out = sim.controller.step(q, v, ref, t)
        t1 = clock()
        before = (data.qpos.copy(), data.qvel.copy(), data.qacc_warmstart.copy(), world.time)
        t2 = clock()
        world.step(out.tau_joints, sim.substeps, sim.pushes)
        world.peek_state()  # the state converted after the steps, timed as in the loop
        total += (t1 - t0) + (clock() - t2)
        qpos, qvel, warm, t = before
        states.append((qpos, qvel, data.ctrl.copy(), warm, t))  # ctrl: what the step held
        if sim.fallen():
            break
    return total / max(len(states), 1), states


def bare_physics(cfg, states: list[tuple], substeps: int) -> float:
    """Mean wall time [s] of ``mj_step(nstep=substeps)`` from each recorded state
    (pushes are not applied: the cases have none)."""
    sim = Simulation(cfg)
    model, data = sim.world.model, sim.world.data
    total = 0.0
    for qpos, qvel, ctrl, warm, t in states:
        data.qpos[:], data.qvel[:], data.ctrl[:] = qpos, qvel, ctrl
        data.qacc_warmstart[:] = warm
        data.time = t  # as in the run: the world's step count over its rate
        t0 = time.perf_counter()
        mujoco.mj_step(model, data, nstep=substeps)
        total += time.perf_counter() - t0
    return total / max(len(states), 1)


def bench_case(data: dict, rounds: int = 3, duration: float | None = None) -> dict:
    """One case's medians over `rounds` alternating rounds [µs per tick]."""
    if duration is not None:
        data = {**data, "duration": duration}
    cfg = load_config_dict(data, "bench_loop")
    warm_up(cfg)
    before = loaded_state()
    inline_cfg = load_config_dict(data, "bench_loop", ["log.writer=inline"])
    with tempfile.TemporaryDirectory() as tmp:  # (the inline writers' first use)
        run_variant(with_duration(inline_cfg, min(WARMUP_S, cfg.duration)), Path(tmp))
    full, inline, bare, physics, mcap = [], [], [], [], []
    for k in range(rounds):
        for c in ((cfg, inline_cfg) if k % 2 == 0 else (inline_cfg, cfg)):
            with tempfile.TemporaryDirectory() as tmp:
                result = run_variant(c, Path(tmp))
                if c is cfg:
                    mcap.append((Path(tmp) / "run.mcap").stat().st_size)
            (full if c is cfg else inline).append(result.loop)
        per_tick, states = bare_loop(cfg)
        bare.append(1e6 * per_tick)
        physics.append(1e6 * bare_physics(cfg, states, int(round(cfg.control.dt / cfg.sim.dt))))
    med = lambda xs: statistics.median(xs)  # noqa: E731
    loop_us = med([1e6 * r["loop_wall_s"] / r["ticks"] for r in full])
    parts = {k: med([r[f"{k}_us"] for r in full])
             for k in ("physics", "controller", "logging", "other")}
    alone, mj = med(bare), med(physics)
    inline_loop_us = med([1e6 * r["loop_wall_s"] / r["ticks"] for r in inline])
    simulated = full[0]["simulated_s"]
    return {
        "simulated_s": simulated,
        "writer": cfg.log.writer,
        "loop_us": loop_us, **{f"{k}_us": v for k, v in parts.items()},
        "writer_cpu_us": med([r["writer_cpu_us"] for r in full]),
        "writer_wait_us": med([r["writer_wait_us"] for r in full]),
        "inline_loop_us": inline_loop_us,
        "inline_logging_us": med([r["logging_us"] for r in inline]),
        "physics_controller_alone_us": alone,
        "bare_mj_step_us": mj,
        "loop_over_alone": loop_us / alone,
        "physics_over_bare": parts["physics"] / mj,
        "loop_realtime_factor": cfg.control.dt * 1e6 / loop_us,
        "inline_loop_realtime_factor": cfg.control.dt * 1e6 / inline_loop_us,
        "alone_realtime_factor": cfg.control.dt * 1e6 / alone,
        "mcap_mb_per_s": med(mcap) / 1e6 / simulated,
        "rounds": rounds,
        "warmup_s": min(WARMUP_S, cfg.duration),
        "first_use_while_timed": first_use(before),
    }


def bench_data_path(duration: float | None = None, rounds: int = 4) -> dict:
    return {name: bench_case(data, rounds, duration) for name, data in CASES.items()}


def warmup_text(rows) -> str:
    """The warm-up runs' lengths [s] of timed rows (`WARMUP_S`, or a shorter run's own)."""
    return "/".join(f"{w:g}" for w in sorted({r.get("warmup_s", WARMUP_S) for r in rows}))


def format_data_path(result: dict) -> list[str]:
    lines = ["data path per tick [us] (medians of alternating rounds, after an untimed "
             f"{warmup_text(result.values())}-s run of each case: steady state, first-use "
             "costs excluded): the full loop and its logging; physics + controller alone "
             "on the same ticks; bare mj_step on the same states",
             "  logging: the loop thread's (the tick's row, each block's hand-off to the "
             "writer process, the last one with the files' close asked for); writer: that "
             "process's CPU time, on another core (moved, not removed: no gain for a sweep "
             "with as many workers as cores); wait: after the metrics, for the writer's "
             "word that the files are finished; inline: the same run with "
             "log.writer=inline, the loop thread writing the files (rounds side by side)",
             f"  {'case':12s} {'loop':>7s} {'logging':>8s} {'writer':>7s} {'wait':>5s} "
             f"{'physics':>8s} "
             f"{'ctrl':>7s} {'alone':>7s} {'mj_step':>8s} {'loop/alone':>10s} "
             f"{'phys/mj':>8s} {'RTF loop':>9s} {'RTF alone':>9s} {'MCAP MB/s':>9s} "
             f"{'inline: loop':>12s} {'logging':>8s} {'RTF':>6s}"]
    for name, r in result.items():
        writer = r.get("writer_cpu_us")
        lines.append(
            f"  {name:12s} {r['loop_us']:7.1f} {r['logging_us']:8.1f} "
            f"{'-' if writer is None else f'{writer:.1f}':>7s} {r['writer_wait_us']:5.1f} "
            f"{r['physics_us']:8.1f} "
            f"{r['controller_us']:7.1f} {r['physics_controller_alone_us']:7.1f} "
            f"{r['bare_mj_step_us']:8.1f} {r['loop_over_alone']:9.2f}x "
            f"{r['physics_over_bare']:7.2f}x {r['loop_realtime_factor']:8.2f}x "
            f"{r['alone_realtime_factor']:8.2f}x {r['mcap_mb_per_s']:9.3f} "
            f"{r['inline_loop_us']:12.1f} {r['inline_logging_us']:8.1f} "
            f"{r['inline_loop_realtime_factor']:5.2f}x")
    lines.append("  targets: logging (the loop thread's) <= 60 us, loop/alone <= 1.4x, "
                 "phys/mj <= 1.2x, MCAP <= 0.5 MB per simulated second")
    return lines + [first_use_line(result)]


def first_use_line(rows: dict[str, dict]) -> str:
    """Whether a timed run imported a module or loaded compiled code (not steady state)."""
    late = {name: r["first_use_while_timed"] for name, r in rows.items()
            if any(r.get("first_use_while_timed", {}).values())}
    if not late:
        return "  while timed: no module imported, no compiled code loaded (steady state)"
    return "  NOT steady state: while timed " + "; ".join(
        f"{name} imported {len(u['modules'])} modules, loaded {', '.join(u['compiled']) or '-'}"
        for name, u in late.items())

