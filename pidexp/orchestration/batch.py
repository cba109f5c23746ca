"""Several experiments: one after the other (`run_in_turn`), or every run of all of them
on a process pool (`run_experiments`, `pidexp run --workers`), with what a stop leaves."""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any, Optional

from pidexp.analysis.metrics import load_metrics
from pidexp.config import (
    ExperimentConfig,
    dump_config,
    load_config_dict,
    parse_yaml,
    variant_configs,
)
from pidexp.errors import ExperimentError, RunInterrupted
from pidexp.orchestration.executor import NOT_STARTED, execute_run, open_executor, run_metrics
from pidexp.orchestration.experiment import (
    ExperimentPaths,
    ExperimentPlan,
    finish_experiment,
    judge,
    run_experiment,
    start_experiment,
    stopped_runs,
    variant_folders,
)
from pidexp.orchestration.interrupt import catch_stop_signals, leaving
from pidexp.orchestration.lock import lock_output


def run_in_turn(
    plans: Sequence[ExperimentPlan],
    bars: Optional[Callable[[], contextlib.AbstractContextManager]] = None,
) -> Iterator[tuple[Any, ExperimentPaths]]:
    """`run_experiment` for each plan in turn (`bars()`: a context that yields its progress
    factory), yielding what each returns. A stop ends the experiment running (its
    RunInterrupted, completed with the experiments that finished before it and those never
    started); one between two experiments starts no other. A stop that ends it at once
    (a second Ctrl-C) says what each experiment started holds (`left_in`)."""
    with catch_stop_signals() as stop:
        for i, plan in enumerate(plans):
            def others() -> str:
                done = [f"{p.cfg.name} ({p.exp_dir})" for p in plans[:i]]
                later = [p.cfg.name for p in plans[i + 1:]]
                return ((f"; finished before: {', '.join(done)}" if done else "")
                        + (f"; not started: {', '.join(later)}" if later else ""))
            try:
                if stop.requested:
                    raise RunInterrupted(f"interrupted by {stop.name} before {plan.cfg.name} "
                                         "started (nothing of it written)", stop.signum)
                with leaving(lambda: "; ".join(left_in(p) for p in plans[:i + 1]) + others()):
                    with bars() if bars is not None else contextlib.nullcontext() as factory:
                        result = run_experiment(plan.cfg, plan.exp_dir, factory, plan.only)
            except RunInterrupted as exc:
                raise RunInterrupted(f"{exc}{others()}", exc.signum) from None
            yield result


def left_in(plan: ExperimentPlan) -> str:
    """What the runs of a started experiment hold, from their metrics.json: ``<exp_dir>:
    complete: a; interrupted: b; not started: c; no metrics.json (not a result): d``."""
    configs = variant_configs(plan.cfg, plan.cfg.name)
    folders = variant_folders(plan.exp_dir, configs)
    by_status: dict[str, list[str]] = {}
    for name in dict.fromkeys(d.name for n, d in folders.items()
                              if plan.only is None or n in plan.only):
        status = load_metrics(plan.exp_dir / name).get("status", "missing")
        if status == "missing" and not (plan.exp_dir / name).is_dir():
            status = "not started"
        by_status.setdefault(status, []).append(name)
    missing = by_status.pop("missing", [])
    parts = [f"{status}: {', '.join(names)}" for status, names in by_status.items()]
    parts += [f"no metrics.json (not a result): {', '.join(missing)}"] if missing else []
    return f"{plan.exp_dir}: {'; '.join(parts)}"


def _finish_in_worker(config_text: str, out_dir: str, variants: list[str]) -> tuple[Any, Any]:
    """`finish_experiment` in a pool worker, from the config's YAML text."""
    cfg = load_config_dict(parse_yaml(config_text, out_dir), out_dir)
    folders = variant_folders(Path(out_dir), variant_configs(cfg, out_dir))
    return finish_experiment(cfg, Path(out_dir), {name: folders[name] for name in variants})


def run_experiments(
    plans: Sequence[ExperimentPlan],
    workers: int,
    echo: Callable[[str], None] = print,
) -> list[tuple[Any, ExperimentPaths]]:
    """`run_experiment` for every plan on `workers` processes.

    Every variant of every experiment is one job, longest simulated time first; an
    experiment's verdict and figure are one more job once its variants are done.
    `echo` gets one line per finished run. SIGINT / SIGTERM to the process group (Ctrl-C):
    the running jobs end their runs as interrupted, the waiting ones are dropped (one a
    worker had already taken is refused there, `not started`), then RunInterrupted. A
    signal to this process alone is not passed on (the workers would take a second one
    from the group as "stop now, no metrics"): the runs in progress finish, none starts.
    """
    with leaving(lambda: "; ".join(left_in(p) for p in plans)), contextlib.ExitStack() as stack:
        for plan in plans:
            Path(plan.exp_dir).mkdir(parents=True, exist_ok=True)
            stack.enter_context(lock_output(Path(plan.exp_dir)))
        stop = stack.enter_context(catch_stop_signals())
        jobs = []  # (simulated seconds, plan index, variant name, variant config)
        variant_dirs: list[dict[str, Path]] = []
        experiments: list[tuple[ExperimentConfig, Path]] = []  # as the folders now hold them
        run_now: list[list[str]] = []
        for i, plan in enumerate(plans):
            out_dir = Path(plan.exp_dir)
            cfg, names = start_experiment(plan.cfg, out_dir, plan.only)
            configs = variant_configs(cfg, cfg.name)
            experiments.append((cfg, out_dir))
            run_now.append(names)
            variant_dirs.append(variant_folders(out_dir, configs))
            jobs += [(configs[name].duration, i, name, configs[name]) for name in names]
        jobs.sort(key=lambda job: -job[0])
        waiting = [len(names) for names in run_now]
        results: list = [None] * len(plans)
        with open_executor("local", workers, None, [job[3] for job in jobs], stop) as pool:
            if pool is None:
                raise ExperimentError("run_experiments needs workers >= 2")
            futures = {}
            for _, i, name, c in jobs:
                if stop.requested:  # a stop while the pool started (numba's code loading)
                    break
                run_dir = str(variant_dirs[i][name])
                futures[pool.submit(execute_run, dump_config(c), run_dir)] = ("run", i, name)
            pending = set(futures)
            while pending:
                future = pool.first_done(list(pending), None)
                pending.discard(future)
                kind, i, name = futures[future]
                cfg, out_dir = experiments[i]
                if kind == "finish":
                    results[i] = future.result()
                    continue
                m = run_metrics(future)
                echo(f"{cfg.name}/{name}: {m.get('status', '?')}"
                     + (f" ({m['wall_s']:.1f} s)" if "wall_s" in m else "")
                     + (f" ({m['reason']})" if m.get("status") == NOT_STARTED else ""))
                if stop.requested:  # the waiting runs dropped; those running end, each echoed
                    pool.stop(stop.signum, list(pending))
                    pending = {f for f in pending if not f.cancelled()}
                    continue
                waiting[i] -= 1
                if waiting[i] == 0:
                    done = pool.submit(_finish_in_worker, dump_config(cfg), str(out_dir),
                                       list(variant_dirs[i]))
                    futures[done] = ("finish", i, None)
                    pending.add(done)
        left: list[str] = []
        unstarted: list[Path] = []  # nothing ran or was kept: no verdict, no folder
        for i, (cfg, out_dir) in enumerate(experiments if stop.requested else ()):
            if results[i] is None:
                done = {n: d for n, d in variant_dirs[i].items()  # kept, or run (now ended)
                        if n not in run_now[i] or (d / "metrics.json").is_file()}
                if done:
                    judge(cfg, out_dir, done)
                else:  # as in turn, where it never starts (a verdict said `failed`)
                    unstarted.append(out_dir)
                left.append(f"{cfg.name}: {stopped_runs(done, run_now[i])}")
    for out_dir in unstarted:  # its locks released; a folder holding more is kept
        (out_dir / "config.yaml").unlink(missing_ok=True)
        with contextlib.suppress(OSError):
            out_dir.rmdir()
    if stop.requested:
        raise RunInterrupted(
            f"interrupted by {stop.name}; {'; '.join(left) or 'every experiment finished'}"
            "; verdicts written", stop.signum,
        )
    return results
