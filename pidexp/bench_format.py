"""`pidexp bench`'s plain-text table of `run_bench`'s result."""

from __future__ import annotations

import math

from pidexp.bench import LOOP_PARTS, PARTS
from pidexp.bench_qp import format_bench_qp
from pidexp.tools.bench_loop import first_use_line, format_data_path, warmup_text

NOISE = "~0 (noise)"  # a difference of timings below zero: within the timers' noise
NOISE_US = 5.0  # [us] below zero by more than this a difference is printed as it is: a part
# timed twice, not the timers' noise


def _us(x: float, width: int) -> str:
    """A timing [us] in `width` characters: ``in tasks`` when not timed apart (NaN), ``~0
    (noise)`` when it is a difference (the tick less its parts, a stage) less than
    `NOISE_US` below zero; further below, the number itself."""
    if not math.isfinite(x):
        return f"{'in tasks':>{width}s}"
    return f"{NOISE:>{width}s}" if -NOISE_US < x < 0 else f"{x:{width}.1f}"


def _loop_line(name: str, path: str, r: dict) -> str:
    split = " ".join(_us(r['loop_us'][k], 10) for k in LOOP_PARTS)
    return (f"  {name:18s} {path:9s} {r['loop_realtime_factor']:6.2f}x {r['realtime_factor']:6.2f}x"
            f"  {split}  ({r['simulated_s']:g} s, {r['status']})")


def format_bench(result: dict) -> str:
    """A plain-text table of `run_bench`'s result."""
    m = result["machine"]
    load = f", load average {m['load_average_1m']:.2f} at start" if "load_average_1m" in m else ""
    lines = [f"machine: {m['processor']}, {m['cpus']} cpus, python {m['python']}{load}",
             f"control tick [us] ({result['ticks']} ticks after an untimed one; other: the tick "
             f"less its timed parts, {NOISE} within {NOISE_US:g} us below zero)"]
    header = f"  {'stance':18s} {'path':9s} {'median':>8s} {'p90':>8s}  " + " ".join(
        f"{k:>9s}" for k in PARTS) + f" {'other':>10s}  qp"
    lines.append(header)
    for name, stance in result["tick"].items():
        for path in ("reference", "fast"):
            r = stance[path]
            parts = " ".join(_us(r['parts'][k]['median_us'], 9) for k in PARTS)  # NaN: in tasks
            parts += " " + _us(r["parts"]["other"]["median_us"], 10)
            lines.append(f"  {name:18s} {path:9s} {r['median_us']:8.1f} {r['p90_us']:8.1f}  "
                         f"{parts}  {r['qp_status']}")
            if "kernel_us" in r:
                stages = ", ".join(  # a difference of medians: below the noise it can be < 0
                    f"{k} {x:.1f}" if x >= 0 else f"{k} ~0 ({x:.1f}, noise)"
                    for k, x in r["kernel_us"].items())
                lines.append(f"  {'':18s} {'':9s} stages: {stages}")
        for kind, r in stance.get("baselines", {}).items():  # pidexp.control.baselines
            parts = " ".join(f"{r['parts'][k]['median_us']:9.1f}" if k in r["parts"]
                             else f"{'–':>9s}" for k in PARTS)
            parts += " " + (_us(r["parts"]["other"]["median_us"], 10) if "other" in r["parts"]
                            else f"{'–':>10s}")
            lines.append(f"  {name:18s} {kind:9s} {r['median_us']:8.1f} {r['p90_us']:8.1f}  "
                         f"{parts}  {r['qp_status']}")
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
    if "qp" in result:
        lines += format_bench_qp(result["qp"])
    if "loop" in result:
        rows = [r for paths in result["loop"].values() for r in paths.values()]
        lines.append("loop with logging: real-time factor (simulated / wall) of the tick loop "
                     "and of the run (setup, loop, metrics); the loop per tick [us]; each row "
                     f"after an untimed {warmup_text(rows)}-s run of the same case and path "
                     "(steady state: first-use loading and compilation excluded)")
        lines.append(f"  {'run':18s} {'path':9s} {'loop':>7s} {'run':>7s}  "
                     + " ".join(f"{k:>10s}" for k in LOOP_PARTS))
        for name, paths in result["loop"].items():
            for path, r in paths.items():
                lines.append(_loop_line(name, path, r))
        lines.append(first_use_line({f"{n} {p}": r for n, paths in result["loop"].items()
                                     for p, r in paths.items()}))
        lines += format_data_path(result["data_path"])
        rpm = result["runs_per_minute"]
        for r in (rpm, rpm["walking"]):
            lines.append(f"runs per minute: {r['runs_per_minute']:.1f} ({r['experiment']})")
    return "\n".join(lines)
