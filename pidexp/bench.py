"""Benchmarks behind `pidexp bench`: control tick, loop real-time factor, runs per minute,
placo's whole-body dynamics QP as a peer, and scaling (stance feet / tasks, sweep workers).

Numbers only; nothing here asserts a time. Keys of `run_bench`'s result are
documented in benchmarks/README.md, with the placo peer (`pidexp.bench_placo`) and the
contact QP's solver table (`pidexp.bench_qp`); `pidexp.bench_format` prints it.
"""

from __future__ import annotations

import math
import os
import platform
import tempfile
import time
from pathlib import Path

import numpy as np

from pidexp.bench_placo import (
    PLACO_HINT, PLACO_STANCES, _placo_summary, check_placo_python, placo_case, run_placo,
)
from pidexp.bench_qp import QPData, bench_qp, qp_of
from pidexp.config import load_config_dict
from pidexp.control.controller import HierarchicalController
from pidexp.control.dynamics import TermsComputer
from pidexp.control.fast import tick as kernel
from pidexp.control.fast.controller import FastHierarchicalController, _Singular
from pidexp.control.interface import References
from pidexp.control.registry import build_controller, controller_settings
from pidexp.control.tasks import TaskReference
from pidexp.model.robot import FEET
from pidexp.orchestration.runner import Simulation, run_variant
from pidexp.tools.bench_loop import WARMUP_S, bench_data_path, first_use, loaded_state, warm_up

PARTS = {  # bench key -> the controller's timing signals summed
    "dynamics": ("dynamics_us",),
    "tasks": ("tasks_us",),
    "estimate": ("estimate_us",),
    "qp_build": ("qp_build_us",),
    "qp_solve": ("qp_solve_us",),
}  # "other": the rest of the tick (contact-force prediction eta, R, tau_map; the output)

# The tick states: a settled stance of each scenario, reached by the fast loop.
STANCES = {
    "four_feet": ({"duration": 1.0}, 0.5),
    "three_feet_swing": (
        {"duration": 2.0, "stance": {"swing_leg": "LF", "swing_start": 0.5, "swing_time": 1.0}},
        0.9,
    ),
    "push": (
        {"duration": 2.0,
         "disturbances": [{"start": 0.2, "duration": 1.0, "force": [45.0, 45.0, 0.0]}]},
        0.6,
    ),
}
WALK = {"scenario": "walk", "duration": 3.0}  # the static walk on flat ground: a step and more
LOOPS = {
    "standing_2s": {"duration": 2.0},
    "raised_foot_2s": {
        "duration": 2.0, "stance": {"swing_leg": "LF", "swing_start": 0.5, "swing_time": 1.0},
    },
    "walking_3s": WALK,
}


def _experiment(run: dict, name: str | None = None) -> dict:
    """Runs per minute of one `bench_loop` run, with its real-time factors and split."""
    out = {"experiment": name.format(run["simulated_s"])} if name else {}
    out.update(wall_s=run["wall_s"], runs_per_minute=60.0 / run["wall_s"],
               **{k: run[k] for k in ("realtime_factor", "loop_realtime_factor", "loop_wall_s",
                                      "loop_us", "simulated_s", "status")})
    return out


PATH_CLASSES = (("reference", HierarchicalController), ("fast", FastHierarchicalController))


def _stats(samples: list[float]) -> dict:
    a = np.asarray(samples)
    return {"median_us": float(np.median(a)), "p90_us": float(np.percentile(a, 90))}


def settled_state(
    data: dict, t_state: float
) -> tuple[Simulation, np.ndarray, np.ndarray, References]:
    """The scenario `data` run by the fast loop to t_state: the simulation, q, v and the
    references of the tick at t_state."""
    sim = Simulation(load_config_dict(data, "bench"))
    while sim.world.time < t_state - 1e-9:
        sim.tick()
    q, v = sim.world.state()
    return sim, q, v, sim.scenario.references(sim.world.time, q, v)


def time_path(sim: Simulation, cls: type, q: np.ndarray, v: np.ndarray, refs: References,
              ticks: int) -> dict:
    """Median / p90 of `ticks` control ticks of one controller class at a fixed state."""
    controller = cls(sim.robot, controller_settings(sim.cfg))
    result = controller.step(q, v, refs)  # warm-up: allocations, the QP's first setup
    total, parts = [], {k: [] for k in (*PARTS, "other")}
    for _ in range(ticks):
        t0 = time.perf_counter()
        result = controller.step(q, v, refs)
        total.append((time.perf_counter() - t0) * 1e6)
        timing = {name: result.signal(name).item() for names in PARTS.values() for name in names}
        for key, names in PARTS.items():
            parts[key].append(sum(timing[n] for n in names))
        timed = [x for x in timing.values() if math.isfinite(x)]  # NaN: timed within tasks
        parts["other"].append(result.signal("tick_us").item() - sum(timed))
    return {
        **_stats(total),
        "qp_status": result.label("qp_status"),
        "parts": {k: _stats(x) for k, x in parts.items()},
    }


def kernel_breakdown(sim: Simulation, q: np.ndarray, v: np.ndarray, refs: References,
                     ticks: int) -> dict:
    """Median µs of each stage of the fast path's compiled tick (`kernel.STAGES`), from the
    cumulative cost of the tick stopped after it: `call` is everything before the compiled
    work (pinocchio, the plan, the call), `prediction_output` includes handing the results
    to Python. The QP is not in it."""
    controller = FastHierarchicalController(sim.robot, controller_settings(sim.cfg))
    controller.step(q, v, refs)
    samples: dict[str, list[float]] = {name: [] for name in kernel.STAGES}
    block = 50  # ticks of one stage in a row (its caches warm), the stages in turn
    for _ in range(max(1, ticks // block)):  # so that the machine's drift hits all alike
        for name, stop in kernel.STAGES.items():
            controller.kernel_stop = stop
            for _ in range(min(block, ticks)):
                t0 = time.perf_counter()
                try:
                    controller._step(q, v, refs)
                except _Singular:  # stopped early: the kernel returns "not ok"
                    pass
                samples[name].append((time.perf_counter() - t0) * 1e6)
    cumulative = {name: float(np.median(x)) for name, x in samples.items()}
    names = list(cumulative)
    return {n: cumulative[n] - (cumulative[names[i - 1]] if i else 0.0)
            for i, n in enumerate(names)}


BASELINES = ("wbqp", "joint_pd")  # controller.kind of the baselines timed beside the paper's


def time_baseline(sim: Simulation, kind: str, q: np.ndarray, v: np.ndarray, refs: References,
                  ticks: int) -> dict:
    """Median / p90 of `ticks` ticks of the baseline `kind` (pidexp.control.baselines) at
    a fixed state, with the parts of `PARTS` its timing signals declare."""
    cfg = load_config_dict(sim.cfg.model_dump(mode="json"), "bench", [f"controller.kind={kind}"])
    controller = build_controller(cfg, sim.robot)
    result = controller.step(q, v, refs, 0.0)  # warm-up
    declared = {k: names for k, names in PARTS.items() if all(n in result.layout for n in names)}
    total, parts = [], {k: [] for k in declared}
    for _ in range(ticks):
        t0 = time.perf_counter()
        result = controller.step(q, v, refs, 0.0)
        total.append((time.perf_counter() - t0) * 1e6)
        for key, names in declared.items():
            parts[key].append(sum(result.signal(n).item() for n in names))
    status = result.label("qp_status") if "qp_status" in result.layout else "no QP"
    return {**_stats(total), "qp_status": status, "parts": {k: _stats(x) for k, x in parts.items()}}


def bench_tick(data: dict, t_state: float, ticks: int) -> dict:
    """Per-tick time of the reference and the fast controller at one settled state, and of
    the baselines at the same state."""
    sim, q, v, refs = settled_state(data, t_state)
    out = {"stance_feet": len(refs.stance), "swing_task": refs.swing_leg is not None}
    for name, cls in PATH_CLASSES:
        out[name] = time_path(sim, cls, q, v, refs, ticks)
    out["fast"]["kernel_us"] = kernel_breakdown(sim, q, v, refs, ticks)
    out["baselines"] = {kind: time_baseline(sim, kind, q, v, refs, ticks) for kind in BASELINES}
    return out


# ----------------------------------------------------------------------------- scaling

# Tick scaling: stance sets at the settled four-feet state (the torso task always; a
# swing-foot task for LF held where it is). Two feet need not be stable: one fixed state.
SCALING_STATE = STANCES["four_feet"]
SCALING_CASES = {
    "4_feet": (FEET, None),
    "3_feet": (("RF", "LH", "RH"), None),
    "3_feet_swing": (("RF", "LH", "RH"), "LF"),
    "2_feet": (("RF", "LH"), None),
    "2_feet_swing": (("RF", "LH"), "LF"),
}
ZERO3 = np.zeros(3)


def scaling_refs(
    sim: Simulation, q: np.ndarray, v: np.ndarray, refs: References
) -> dict[str, References]:
    """`SCALING_CASES` as References built from the settled state's own."""
    terms = TermsComputer(sim.robot).compute(q, v, refs.normals, refs.gravity_scale)
    out = {}
    for name, (stance, swing_leg) in SCALING_CASES.items():
        swing = None
        if swing_leg is not None:
            swing = TaskReference(pos=terms.foot_pos[swing_leg].copy(), vel=ZERO3, acc=ZERO3)
        out[name] = refs._replace(stance=stance, swing_leg=swing_leg, swing=swing)
    return out


def scaling_qp(sim: Simulation, q: np.ndarray, v: np.ndarray, ref: References) -> QPData:
    """The contact QP the fast controller fills at (q, v) for `ref` (a QP-active case)."""
    controller = FastHierarchicalController(sim.robot, controller_settings(sim.cfg))
    controller.step(q, v, ref)
    return qp_of(controller, ref)


def bench_scaling_tick(ticks: int) -> tuple[dict, Simulation, np.ndarray, np.ndarray, dict]:
    """Tick time of both paths for each of `SCALING_CASES` (and what the placo peer needs)."""
    sim, q, v, refs = settled_state(*SCALING_STATE)
    cases = scaling_refs(sim, q, v, refs)
    out = {}
    for name, ref in cases.items():
        out[name] = {
            "stance_feet": len(ref.stance),
            "swing_task": ref.swing_leg is not None,
            "tasks": 1 + (ref.swing_leg is not None),
        }
        for path, cls in PATH_CLASSES:
            r = time_path(sim, cls, q, v, ref, ticks)
            out[name][path] = r
    return out, sim, q, v, cases


SWEEP_STUDY = """name: bench_sweep
description: "pidexp bench: sweep scaling with workers"
duration: {duration}
sweep:
  grid:
    controller.mu: [{values}]
"""


def bench_sweep(runs: int, duration: float, workers: tuple[int, ...] = (1, 2)) -> dict:
    """Wall time of one small sweep (`runs` standing runs, grid controller.mu) per worker count.

    The whole `run_sweep`: process pool start, the runs, sweep.csv, verdicts and the plot.
    """
    from pidexp.orchestration.sweep import plan_sweep, run_sweep

    values = ", ".join(f"{0.5 + 0.02 * i:.2f}" for i in range(runs))
    out: dict = {"runs": runs, "simulated_s": duration, "workers": {}}
    with tempfile.TemporaryDirectory() as tmp:
        study = Path(tmp) / "bench_sweep.yaml"
        study.write_text(SWEEP_STUDY.format(duration=duration, values=values))
        for n in workers:
            plan = plan_sweep(study, out=Path(tmp) / f"workers_{n}")
            t0 = time.perf_counter()
            result = run_sweep(plan, workers=n)
            wall = time.perf_counter() - t0
            statuses = sorted({row["status"] for row in result.rows})
            out["workers"][str(n)] = {
                "wall_s": wall,
                "runs_per_minute": 60.0 * len(result.rows) / wall,
                "run_wall_s_sum": float(sum(row["wall_s"] or 0.0 for row in result.rows)),
                "statuses": statuses,
                "load_average_1m": os.getloadavg()[0],  # at the end: other work competing
            }
    first = out["workers"][str(workers[0])]["wall_s"]
    for n in workers:
        out["workers"][str(n)]["speedup"] = first / out["workers"][str(n)]["wall_s"]
    return out


LOOP_PARTS = ("physics", "controller", "logging", "other")  # runner.LoopTiming's split


def bench_loop(data: dict, fast: bool, duration: float | None = None, warm: bool = True
               ) -> dict:
    """Real-time factors of a full run with logging (CSV + MCAP) and metrics: of the tick
    loop alone (physics, controller, logging; `RunResult.loop`) and of the whole
    `run_variant` (setup, loop, metrics), and the loop's split per tick [µs]; after an
    untimed run of the same config (`warm`), and what the timed run still loaded."""
    if duration is not None:
        data = {**data, "duration": duration}
    cfg = load_config_dict(data, "bench_loop", [f"controller.fast={str(fast).lower()}"])
    if warm:  # untimed: a process's first run loads or compiles code (not steady state)
        warm_up(cfg)
    before = loaded_state()
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        result = run_variant(cfg, Path(tmp))
        wall = time.perf_counter() - t0
    loop = result.loop
    simulated = loop["simulated_s"]  # the ticks run (a fall ends a run early)
    return {
        "fast": fast,
        "simulated_s": simulated,
        "wall_s": wall,
        "realtime_factor": simulated / wall,
        "loop_wall_s": loop["loop_wall_s"],
        "loop_realtime_factor": loop["loop_realtime_factor"],
        "loop_us": {k: loop[f"{k}_us"] for k in LOOP_PARTS},
        "status": result.status,
        "ticks": loop["ticks"],
        "warmup_s": min(WARMUP_S, cfg.duration) if warm else 0.0,
        "first_use_while_timed": first_use(before),
    }


def run_bench(
    ticks: int = 500,
    loops: bool = True,
    loop_duration: float | None = None,
    placo_python: str | None = None,
    scaling: bool = True,
    sweep_runs: int = 6,
    sweep_duration: float = 1.0,
    qp: bool = True,
) -> dict:
    """Everything `pidexp bench` prints, as one JSON-able dict.

    placo_python: the python of a venv with placo (None: skipped, with a note);
    qp: the contact-QP table (`pidexp.bench_qp`) of the controller's own QPs.
    """
    if placo_python:
        check_placo_python(placo_python)
    result: dict = {
        "machine": {
            "platform": platform.platform(),
            "processor": platform.processor() or platform.machine(),
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "load_average_1m": os.getloadavg()[0],  # other work on the machine at the start
        },
        "ticks": ticks,
        "tick": {name: bench_tick(data, t, ticks) for name, (data, t) in STANCES.items()},
    }
    for name, stance in result["tick"].items():
        stance["speedup"] = stance["reference"]["median_us"] / stance["fast"]["median_us"]
    placo_cases = {}
    if placo_python:  # the peer's cases: the tick stances it can pose (no external force)
        for name in PLACO_STANCES:
            sim, q, v, refs = settled_state(*STANCES[name])
            placo_cases[name] = placo_case(sim, q, v, refs)
    if scaling:
        table, sim, q, v, cases = bench_scaling_tick(ticks)
        result["scaling"] = {
            "tick": table,
            "sweep": bench_sweep(sweep_runs, sweep_duration),
        }
        if placo_python:
            placo_cases.update({f"scaling_{n}": placo_case(sim, q, v, r) for n, r in cases.items()})
        if qp:
            extra = {"3_feet_swing (one state)": [scaling_qp(sim, q, v, cases["3_feet_swing"])]
                     * min(ticks, 200)}
    if placo_python:
        cfg = load_config_dict({}, "bench")
        peer = run_placo(placo_python, placo_cases, ticks, cfg.controller.mu, cfg.control.dt)
        result["placo"] = _placo_summary(placo_python, peer)
        for name, r in peer.get("cases", {}).items():
            stats = {k: r[k] for k in ("median_us", "p90_us", "success")}
            if name.startswith("scaling_"):
                result["scaling"]["tick"][name[len("scaling_"):]]["placo"] = stats
            else:
                result["tick"][name]["placo"] = stats
    else:
        result["placo"] = {"skipped": PLACO_HINT}
    if qp:
        result["qp"] = bench_qp(min(ticks, 200), extra=extra if scaling else None)
    if loops:
        result["loop"] = {
            name: {
                "reference": bench_loop(data, False, loop_duration),
                "fast": bench_loop(data, True, loop_duration),
            }
            for name, data in LOOPS.items()
        }
        result["data_path"] = bench_data_path(loop_duration)  # loop, logging, alone, mj_step
        run = result["loop"]["standing_2s"]["fast"]  # the loops' fast runs, not run again
        result["runs_per_minute"] = {
            "experiment": f"standing {run['simulated_s']:g} s, fast path, one worker",
            **_experiment(run),
            "walking": _experiment(result["loop"]["walking_3s"]["fast"],
                                   "walking {:g} s on flat ground, fast path, one worker"),
        }
    return result
