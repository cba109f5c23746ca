"""Benchmarks behind `pidexp bench`: control tick, loop real-time factor, runs per minute,
placo's whole-body dynamics QP as a peer, and scaling (stance feet / tasks, sweep workers).

Numbers only; nothing here asserts a time. Keys of `run_bench`'s result are
documented in README.md, section "Benchmarks"; the placo peer in benchmarks/README.md.
"""

from __future__ import annotations

import json
import os
import platform
import re
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from pidexp.config import load_config_dict
from pidexp.control import kernel
from pidexp.control.controller import HierarchicalController, References
from pidexp.control.dynamics import TermsComputer
from pidexp.control.fast import FastHierarchicalController, _Singular
from pidexp.control.tasks import TaskReference
from pidexp.model.robot import FEET, _parse_foot_geometry, _urdf_text
from pidexp.orchestration.runner import Simulation, controller_settings, run_variant
from pidexp.tools.bench_loop import bench_data_path, format_data_path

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
        for key, names in PARTS.items():
            parts[key].append(sum(result.timing_us[n] for n in names))
        timed = sum(result.timing_us[n] for names in PARTS.values() for n in names)
        parts["other"].append(result.timing_us["tick_us"] - timed)
    return {
        **_stats(total),
        "qp_status": result.qp_status,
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


def bench_tick(data: dict, t_state: float, ticks: int) -> dict:
    """Per-tick time of the reference and the fast controller at one settled state."""
    sim, q, v, refs = settled_state(data, t_state)
    out = {"stance_feet": len(refs.stance), "swing_task": refs.swing_leg is not None}
    for name, cls in PATH_CLASSES:
        out[name] = time_path(sim, cls, q, v, refs, ticks)
    out["fast"]["kernel_us"] = kernel_breakdown(sim, q, v, refs, ticks)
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


# ----------------------------------------------------------------------------- placo peer

PEER_SCRIPT = Path(__file__).resolve().parent.parent / "benchmarks" / "placo_peer.py"
PLACO_ENV = "PIDEXP_PLACO_PYTHON"
PLACO_HINT = (f"placo peer skipped: give --placo-python PY or set {PLACO_ENV} "
              "(a venv with placo, see benchmarks/README.md)")


def placo_urdf_text() -> str:
    """pidexp's URDF text (base inertia repaired) for placo: visuals stripped (no meshes
    to load) and a massless `<leg>_FOOT_CENTRE` link at each foot-sphere centre, the
    frames pidexp's controller uses (fixed joints: the same 18 dofs and inertias)."""
    text = _urdf_text()
    centre = " ".join(f"{c:.17g}" for c in _parse_foot_geometry(text).centre)
    text = re.sub(r"<visual>.*?</visual>", "", text, flags=re.S)
    links = "".join(
        f'  <link name="{leg}_FOOT_CENTRE"/>\n'
        f'  <joint name="{leg}_FOOT_CENTRE_fixed" type="fixed">'
        f'<parent link="{leg}_FOOT"/><child link="{leg}_FOOT_CENTRE"/>'
        f'<origin xyz="{centre}" rpy="0 0 0"/></joint>\n'
        for leg in FEET
    )
    head, sep, tail = text.rpartition("</robot>")
    return head + links + sep + tail


def placo_case(sim: Simulation, q: np.ndarray, v: np.ndarray, refs: References) -> dict:
    """One case of the peer's problem file: the state and the stance of `refs`."""
    r = sim.robot.foot_radius
    terms = TermsComputer(sim.robot).compute(q, v, refs.normals, refs.gravity_scale)
    centre = {leg: terms.foot_pos[leg] + r * np.asarray(refs.normals[leg], float) for leg in FEET}
    case = {
        "q": q.tolist(),
        "v": v.tolist(),
        "contacts": [f"{leg}_FOOT_CENTRE" for leg in refs.stance],
        "torso": {"frame": "base", "pos": np.asarray(refs.torso.pos[0], float).tolist(),
                  "R": np.asarray(refs.torso.pos[1], float).tolist()},
        "swing": None,
        "frames_world": {f"{leg}_FOOT_CENTRE": centre[leg].tolist() for leg in FEET},
        "mass": sim.robot.total_mass,
    }
    if refs.swing_leg is not None and refs.swing is not None:
        leg = refs.swing_leg
        target = np.asarray(refs.swing.pos, float) + r * np.asarray(refs.normals[leg], float)
        case["swing"] = {"frame": f"{leg}_FOOT_CENTRE", "pos": target.tolist()}
    return case


def run_placo(python: str, cases: dict, ticks: int, mu: float, dt: float,
              timeout: float = 600.0) -> dict:
    """Run benchmarks/placo_peer.py with `python` on `cases`; its JSON, or {"error": ...}."""
    if not PEER_SCRIPT.is_file():
        return {"error": f"{PEER_SCRIPT} not found (it is in a source checkout of pidexp)"}
    with tempfile.TemporaryDirectory() as tmp:
        urdf = Path(tmp) / "anymal_pidexp.urdf"
        urdf.write_text(placo_urdf_text())
        problem = Path(tmp) / "problem.json"
        problem.write_text(json.dumps(
            {"urdf": str(urdf), "ticks": ticks, "mu": mu, "dt": dt, "cases": cases}
        ))
        try:
            proc = subprocess.run([python, str(PEER_SCRIPT), str(problem)], capture_output=True,
                                  text=True, timeout=timeout, env=_peer_env())
        except (OSError, subprocess.TimeoutExpired) as exc:
            return {"error": f"{python}: {' '.join(str(exc).split())}"}
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or ["(no output)"])[-1]
        return {"error": f"{python} {PEER_SCRIPT.name} exited {proc.returncode}: {last}"}
    try:
        return json.loads(proc.stdout.strip().splitlines()[-1])
    except (json.JSONDecodeError, IndexError):
        return {"error": f"{PEER_SCRIPT.name} printed no JSON object"}


def _peer_env() -> dict:
    """The environment without this interpreter's module path (the peer has its own
    pinocchio)."""
    return {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}


LOOP_PARTS = ("physics", "controller", "logging", "other")  # runner.LoopTiming's split


def bench_loop(data: dict, fast: bool, duration: float | None = None) -> dict:
    """Real-time factors of a full run with logging (CSV + MCAP) and metrics: of the tick
    loop alone (physics, controller, logging; `RunResult.loop`) and of the whole
    `run_variant` (setup, loop, metrics), and the loop's split per tick [µs]."""
    if duration is not None:
        data = {**data, "duration": duration}
    cfg = load_config_dict(data, "bench_loop", [f"controller.fast={str(fast).lower()}"])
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
    }


def run_bench(
    ticks: int = 500,
    loops: bool = True,
    loop_duration: float | None = None,
    placo_python: str | None = None,
    scaling: bool = True,
    sweep_runs: int = 6,
    sweep_duration: float = 1.0,
) -> dict:
    """Everything `pidexp bench` prints, as one JSON-able dict.

    placo_python: the python of a venv with placo (None: skipped, with a note).
    """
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
    if loops:
        result["loop"] = {
            name: {
                "reference": bench_loop(data, False, loop_duration),
                "fast": bench_loop(data, True, loop_duration),
            }
            for name, data in LOOPS.items()
        }
        result["data_path"] = bench_data_path(loop_duration)  # issue 15's loop numbers
        run = result["loop"]["standing_2s"]["fast"]  # the loops' fast runs, not run again
        result["runs_per_minute"] = {
            "experiment": f"standing {run['simulated_s']:g} s, fast path, one worker",
            **_experiment(run),
            "walking": _experiment(result["loop"]["walking_3s"]["fast"],
                                   "walking {:g} s on flat ground, fast path, one worker"),
        }
    return result


PLACO_STANCES = ("four_feet", "three_feet_swing")


def _placo_summary(python: str, peer: dict) -> dict:
    """The peer's versions and, per case, the check that its problem is the one claimed."""
    if "error" in peer:
        return {"python": python, "error": peer["error"]}
    return {
        "python": python,
        "placo_version": peer["placo_version"],
        "pinocchio_version": peer["pinocchio_version"],
        "ticks": peer["ticks"],
        "cases": {
            name: {k: r[k] for k in ("median_us", "p90_us", "parts", "success", "contacts",
                                     "swing_task", "weight_carried", "newton_residual_N",
                                     "contact_force_N", "weight_N", "frame_error_m", "mass_kg",
                                     "tau_base_max_abs")}
            for name, r in peer["cases"].items()
        },
    }


def _loop_line(name: str, path: str, r: dict) -> str:
    split = " ".join(f"{r['loop_us'][k]:10.1f}" for k in LOOP_PARTS)
    return (f"  {name:18s} {path:9s} {r['loop_realtime_factor']:6.2f}x {r['realtime_factor']:6.2f}x"
            f"  {split}  ({r['simulated_s']:g} s, {r['status']})")


def format_bench(result: dict) -> str:
    """A plain-text table of `run_bench`'s result."""
    m = result["machine"]
    load = f", load average {m['load_average_1m']:.2f} at start" if "load_average_1m" in m else ""
    lines = [f"machine: {m['processor']}, {m['cpus']} cpus, python {m['python']}{load}",
             f"control tick [us] ({result['ticks']} ticks)"]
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
            if "kernel_us" in r:
                stages = ", ".join(f"{k} {x:.1f}" for k, x in r["kernel_us"].items())
                lines.append(f"  {'':18s} {'':9s} stages: {stages}")
        if "placo" in stance:
            r = stance["placo"]
            lines.append(f"  {name:18s} {'placo':9s} {r['median_us']:8.1f} {r['p90_us']:8.1f}  "
                         f"(whole-body dynamics QP, solved: {r['success']})")
        lines.append(f"  {'':18s} speedup {stance['speedup']:.1f}x")
    placo = result.get("placo", {})
    if "skipped" in placo:
        lines.append(placo["skipped"])
    elif "error" in placo:
        lines.append(f"placo peer failed: {placo['error']}")
    else:
        lines.append(f"placo {placo['placo_version']} (pinocchio {placo['pinocchio_version']}), "
                     f"{placo['python']}: contact forces vs weight, Newton residual")
        for name, r in placo["cases"].items():
            lines.append(f"  {name:26s} {r['weight_carried']:6.3f} of {r['weight_N']:.1f} N, "
                         f"residual {r['newton_residual_N']:.1e} N, {r['contacts']} contacts, "
                         f"frames within {r['frame_error_m']:.1e} m")
    if "scaling" in result:
        tick = result["scaling"]["tick"]
        with_placo = any("placo" in r for r in tick.values())
        lines.append("scaling: tick [us] median (p90) vs stance feet and tasks, "
                     "settled four-feet state")
        lines.append(f"  {'case':14s} {'feet':>4s} {'tasks':>5s} {'reference':>18s} {'fast':>18s}"
                     + (f" {'placo':>18s}" if with_placo else "") + "  fast qp_solve")
        for name, r in tick.items():
            cells = [f"{r[p]['median_us']:8.1f} ({r[p]['p90_us']:7.1f})"
                     for p in ("reference", "fast", "placo") if p in r]
            lines.append(f"  {name:14s} {r['stance_feet']:4d} {r['tasks']:5d} "
                         + " ".join(f"{c:>18s}" for c in cells)
                         + f"  {r['fast']['parts']['qp_solve']['median_us']:8.1f}")
        sweep = result["scaling"]["sweep"]
        lines.append(f"scaling: sweep of {sweep['runs']} runs x {sweep['simulated_s']:g} s "
                     "simulated")
        for n, r in sweep["workers"].items():
            lines.append(f"  workers {n}: {r['wall_s']:6.2f} s wall, {r['runs_per_minute']:5.1f} "
                         f"runs/min, speedup {r['speedup']:.2f}x ({', '.join(r['statuses'])}; "
                         f"runs {r['run_wall_s_sum']:.2f} s summed, "
                         f"load {r['load_average_1m']:.2f})")
    if "loop" in result:
        lines.append("loop with logging: real-time factor (simulated / wall) of the tick loop "
                     "and of the run (setup, loop, metrics); the loop per tick [us]")
        lines.append(f"  {'run':18s} {'path':9s} {'loop':>7s} {'run':>7s}  "
                     + " ".join(f"{k:>10s}" for k in LOOP_PARTS))
        for name, paths in result["loop"].items():
            for path, r in paths.items():
                lines.append(_loop_line(name, path, r))
        lines += format_data_path(result["data_path"])
        rpm = result["runs_per_minute"]
        for r in (rpm, rpm["walking"]):
            lines.append(f"runs per minute: {r['runs_per_minute']:.1f} ({r['experiment']})")
    return "\n".join(lines)
