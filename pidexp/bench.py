"""Benchmarks behind `pidexp bench`: control tick, loop real-time factor, runs per minute.

Numbers only; nothing here asserts a time. Keys of `run_bench`'s result are
documented in README.md, section "Benchmarks".
"""

from __future__ import annotations

import os
import platform
import tempfile
import time
from pathlib import Path

import numpy as np

from pidexp.config import load_config_dict
from pidexp.control.controller import HierarchicalController
from pidexp.control.fast import FastHierarchicalController
from pidexp.runner import Simulation, controller_settings, run_variant

PARTS = {  # bench key -> ControlOutput.timing_us keys summed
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
LOOPS = {
    "standing_2s": {"duration": 2.0},
    "raised_foot_2s": {
        "duration": 2.0, "stance": {"swing_leg": "LF", "swing_start": 0.5, "swing_time": 1.0},
    },
}


def _stats(samples: list[float]) -> dict:
    a = np.asarray(samples)
    return {"median_us": float(np.median(a)), "p90_us": float(np.percentile(a, 90))}


def bench_tick(data: dict, t_state: float, ticks: int) -> dict:
    """Per-tick time of the reference and the fast controller at one settled state."""
    sim = Simulation(load_config_dict(data, "bench"))
    while sim.world.time < t_state - 1e-9:
        sim.tick()
    q, v = sim.world.state()
    refs = sim.scenario.references(sim.world.time)
    settings = controller_settings(sim.cfg)
    out = {"stance_feet": len(refs.stance), "swing_task": refs.swing_leg is not None}
    for name, cls in (("reference", HierarchicalController), ("fast", FastHierarchicalController)):
        controller = cls(sim.robot, settings)
        controller.step(q, v, refs)  # warm-up: allocations, the QP's first setup
        total, parts = [], {k: [] for k in (*PARTS, "other")}
        for _ in range(ticks):
            t0 = time.perf_counter()
            result = controller.step(q, v, refs)
            total.append((time.perf_counter() - t0) * 1e6)
            for key, names in PARTS.items():
                parts[key].append(sum(result.timing_us[n] for n in names))
            timed = sum(result.timing_us[n] for names in PARTS.values() for n in names)
            parts["other"].append(result.timing_us["tick_us"] - timed)
        out[name] = {
            **_stats(total),
            "qp_status": result.qp_status,
            "parts": {k: _stats(x) for k, x in parts.items()},
        }
    return out


def bench_loop(data: dict, fast: bool, duration: float | None = None) -> dict:
    """Real-time factor of a full run with logging (CSV + MCAP) and metrics."""
    if duration is not None:
        data = {**data, "duration": duration}
    cfg = load_config_dict(data, "bench_loop", [f"controller.fast={str(fast).lower()}"])
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        result = run_variant(cfg, Path(tmp))
        wall = time.perf_counter() - t0
    ticks = int(round(cfg.duration / cfg.control.dt))
    return {
        "fast": fast,
        "simulated_s": cfg.duration,
        "wall_s": wall,
        "realtime_factor": cfg.duration / wall,
        "loop_realtime_factor": result.metrics.get("realtime_factor"),
        "status": result.status,
        "ticks": ticks,
    }


def run_bench(ticks: int = 500, loops: bool = True, loop_duration: float | None = None) -> dict:
    """Everything `pidexp bench` prints, as one JSON-able dict."""
    result: dict = {
        "machine": {
            "platform": platform.platform(),
            "processor": platform.processor() or platform.machine(),
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
        },
        "ticks": ticks,
        "tick": {name: bench_tick(data, t, ticks) for name, (data, t) in STANCES.items()},
    }
    for name, stance in result["tick"].items():
        stance["speedup"] = stance["reference"]["median_us"] / stance["fast"]["median_us"]
    if loops:
        result["loop"] = {
            name: {
                "reference": bench_loop(data, False, loop_duration),
                "fast": bench_loop(data, True, loop_duration),
            }
            for name, data in LOOPS.items()
        }
        short = LOOPS["standing_2s"] if loop_duration is None else {"duration": loop_duration}
        run = bench_loop({**short, "duration": short.get("duration", 2.0)}, True)
        result["runs_per_minute"] = {
            "experiment": f"standing {run['simulated_s']:g} s, fast path, one worker",
            "wall_s": run["wall_s"],
            "runs_per_minute": 60.0 / run["wall_s"],
        }
    return result


def format_bench(result: dict) -> str:
    """A plain-text table of `run_bench`'s result."""
    lines = [f"machine: {result['machine']['processor']}, {result['machine']['cpus']} cpus, "
             f"python {result['machine']['python']}", f"control tick [us] ({result['ticks']} ticks)"]
    header = f"  {'stance':18s} {'path':9s} {'median':>8s} {'p90':>8s}  " + " ".join(
        f"{k:>9s}" for k in (*PARTS, "other")
    ) + "  qp"
    lines.append(header)
    for name, stance in result["tick"].items():
        for path in ("reference", "fast"):
            r = stance[path]
            parts = " ".join(f"{r['parts'][k]['median_us']:9.1f}" for k in (*PARTS, "other"))
            lines.append(f"  {name:18s} {path:9s} {r['median_us']:8.1f} {r['p90_us']:8.1f}  "
                         f"{parts}  {r['qp_status']}")
        lines.append(f"  {'':18s} speedup {stance['speedup']:.1f}x")
    if "loop" in result:
        lines.append("loop with logging (real-time factor = simulated / wall)")
        for name, paths in result["loop"].items():
            for path, r in paths.items():
                lines.append(f"  {name:18s} {path:9s} {r['realtime_factor']:6.2f}x  "
                             f"({r['simulated_s']:g} s in {r['wall_s']:.2f} s, {r['status']})")
        rpm = result["runs_per_minute"]
        lines.append(f"runs per minute: {rpm['runs_per_minute']:.1f} ({rpm['experiment']})")
    return "\n".join(lines)
