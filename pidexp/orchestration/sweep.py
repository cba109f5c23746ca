"""`pidexp sweep`: the Cartesian product of a grid of dotted config keys, run in parallel.

Folder layout::

    <out>/config.yaml              the study config as run (its sweep block included)
    <out>/<point>/config.yaml      the experiment config of one grid point (variants included)
    <out>/<point>/<variant>/...    one run (pidexp.orchestration.runner.run_variant)
    <out>/<point>/verdict.json     the point's expectations
    <out>/sweep.csv                a row per run, rewritten atomically after each finished run
    <out>/<name>.png               the study's plot (pidexp.figures.sweep)

A point's folder name is built from its overrides (``key-value`` joined by ``__``), so the
same grid always lands in the same folders: a sweep started again skips every run whose
metrics.json says ``complete`` and is a run of the same resolved config by the same code
(`pidexp.orchestration.resume`), and retries runs that ``failed`` only when asked to.
Before the first run starts, the results of every run to do (metrics.json, its point's
verdict.json) and the study's plot are removed. A folder that holds a point the study does
not have (or a variant folder its point does not have), from another grid or config, is
refused before anything is written (`outdir.check_sweep_points`): it would mix two studies.

A plan of more than `MAX_RUNS` runs is refused unless ``--max-runs`` allows it; its size is
known (and shown) before any run's config is built.
"""

from __future__ import annotations

import hashlib
import itertools
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NamedTuple, Optional

from pidexp.analysis import regions
from pidexp.analysis.metrics import load_metrics
from pidexp.config import (
    ExperimentConfig,
    apply_overrides,
    dump_config,
    load_config,
    load_config_dict,
    quick,
    restrict_variants,
    run_identity,
    variant_configs,
    with_duration,
)

from pidexp.errors import ConfigError, ExperimentError, RunInterrupted
from pidexp.figures.sweep import plot_sweep
from pidexp.io import write_csv_atomic, write_text_atomic
from pidexp.orchestration import runner
from pidexp.orchestration.executor import (
    BACKENDS,
    NOT_STARTED,
    POLL_S,
    execute_run,
    open_executor,
    run_metrics,
)
from pidexp.orchestration.grid import (
    check_key,
    grid_values,
    parse_grid,
    point_name,
    value_text,
)
from pidexp.orchestration.interrupt import catch_stop_signals
from pidexp.orchestration.lock import lock_output
from pidexp.orchestration.memory import check_memory
from pidexp.orchestration.outdir import (check_output_folder, check_sweep_folder,
                                         check_sweep_points)
from pidexp.orchestration.resume import previous_state
from pidexp.orchestration.sweep_rows import names_text, sweep_rows

SWEEP_CSV = "sweep.csv"
MAX_RUNS = 2000  # runs of one plan without --max-runs (the shipped studies have < 200)

Progress = Callable[[int, int, int], None]
"""``progress(done, failed, total)`` after every finished run (runs still to do only)."""


class SweepRun(NamedTuple):
    point: str  # folder name of the grid point
    variant: str
    cfg: ExperimentConfig  # fully resolved config of the run
    run_dir: Path
    # the index in `SweepPlan.runs` of the run this one is (a variant of the same point that
    # differs only in keys that mean nothing for its controller): not run, no row of its own
    same_as: Optional[int] = None
    peak: int = 0  # its estimated peak memory [bytes] (`pidexp.orchestration.memory`)


class SweepPlan(NamedTuple):
    cfg: ExperimentConfig  # the study config (sweep block with the --grid keys merged in)
    source: str
    out_dir: Path
    grid: dict[str, list]  # dotted key -> values, in order
    points: dict[str, tuple[tuple[str, Any], ...]]  # point -> ((key, value), ...)
    point_configs: dict[str, ExperimentConfig]
    runs: list[SweepRun]
    base: dict[str, Any]  # the resolved study config (no sweep block) each point overrides
    # what the reader should know before the runs (`runner.check_runnable`: a walk that
    # plans less than its command): note -> the runs ("point/variant") it is about
    notes: dict[str, tuple[str, ...]] = {}
    grid_given: tuple[str, ...] = ()  # the keys --grid gave (the study's own grid otherwise)


class SweepResult(NamedTuple):
    rows: list[dict[str, Any]]
    csv: Path
    plot: Optional[Path]
    ran: int  # runs simulated by this call
    skipped: int  # runs already complete (or failed, without --retry-failed)


# ----------------------------------------------------------------------------- planning


def plan_sweep(
    config_path: str | Path,
    grid_items: Sequence[str] = (),
    out: Optional[Path] = None,
    variant: Optional[str] = None,
    short: bool = False,
    overrides: Sequence[str] = (),
    duration: Optional[float] = None,
    max_runs: int = MAX_RUNS,
) -> SweepPlan:
    """Load the study, expand its grid and validate every run before anything is written.

    The grid is the config's ``sweep.grid`` with the ``--grid`` keys added (a key in
    both takes the ``--grid`` values); a claim map's points are its slices'
    (`pidexp.analysis.regions.map_points`). `overrides` (``--set``) and `duration`
    (``--duration``) change the study as they change a config for `pidexp run`. A plan of
    more than `max_runs` runs is refused before it is expanded (`describe_plan` says its
    size). Raises ConfigError / ExperimentError (one line).
    """
    source = str(config_path)
    if short and duration is not None:
        raise ConfigError("--quick and --duration exclude each other")
    cfg = load_config(config_path, overrides, check_kinds=True)
    extra = parse_grid(grid_items)
    data = cfg.model_dump(mode="json")
    grid = {k: grid_values(v) for k, v in cfg.sweep.grid.items()}
    for key, values in extra.items():
        check_key(key, values, data)
        grid[key] = values
        data["sweep"]["grid"][key] = values
    for key, values in grid.items():
        check_key(key, values, data)
    cfg = load_config_dict(data, source)
    base = cfg
    if variant is not None:
        base = restrict_variants(base, [variant])
    if short:
        base = quick(base)
    elif duration is not None:
        base = with_duration(base, duration)
    base_data = base.model_dump(mode="json")
    base_data["sweep"] = {}  # a run's config does not depend on the rest of the grid
    out_dir = Path(out) if out is not None else Path("results") / "ablations" / cfg.name
    check_output_folder(out_dir)
    check_sweep_folder(out_dir, cfg.name)
    if cfg.sweep.slices and extra:
        raise ConfigError(f"--grid: {source} is a claim map: its axes are its sweep.slices")
    if not (grid or cfg.sweep.slices):
        raise ConfigError(f"{source}: no sweep grid (sweep.grid, sweep.slices or --grid): "
                          f"nothing to sweep; a figure runs with pidexp run {source}")
    map_points = regions.map_points(cfg.sweep) if cfg.sweep.slices else None
    n_points = len(map_points) if map_points is not None else math.prod(map(len, grid.values()))
    n_variants = len(base.variants) or 1
    if n_points * n_variants > max_runs:
        size = _size(n_points * n_variants, n_points, n_variants)
        raise ConfigError(f"{source}: {size}: more than --max-runs {max_runs}; give "
                          "--max-runs N to run a plan this large")

    plan = SweepPlan(cfg, source, out_dir, grid, {}, {}, [], base_data, grid_given=tuple(extra))
    if map_points is not None:
        plan = add_points(plan, map_specs(cfg, map_points))
        return _checked_points(plan, regions.refinement_candidates(cfg.sweep))
    specs: list[PointSpec] = []
    for combo in itertools.product(*grid.values()):
        overrides = tuple(zip(grid, combo))
        name = point_name(overrides)
        if name in {spec.name for spec in specs}:
            name = f"{name}_{hashlib.sha1(repr(overrides).encode()).hexdigest()[:10]}"
        specs.append(PointSpec(name, overrides, [f"{k}={value_text(v)}" for k, v in overrides]))
    return _checked_points(add_points(plan, specs), [])


def _checked_points(plan: SweepPlan, refined: Sequence[regions.MapPoint]) -> SweepPlan:
    """The plan, once its folder holds no run of another study (`check_sweep_points`): its
    points, a claim map's possible refinement points (`refined`), each with the study's
    variants (those --variant leaves out stay results of the study, as for `pidexp run`)."""
    variants = {*variant_configs(plan.cfg, plan.source), *(r.variant for r in plan.runs)}
    allowed = dict.fromkeys([*plan.points, *map(regions.point_folder, refined)], variants)
    check_sweep_points(plan.out_dir, allowed, plan.cfg.model_dump(mode="json")["sweep"])
    return plan


class PointSpec(NamedTuple):
    name: str  # folder name
    columns: tuple[tuple[str, Any], ...]  # what its sweep.csv rows record (grid keys, values)
    overrides: list[str]  # ``--set`` texts applied to the study's base config


def map_specs(cfg: ExperimentConfig, points: Sequence[regions.MapPoint]) -> list[PointSpec]:
    """The points of a claim map (`pidexp.analysis.regions`) as sweep points."""
    return [PointSpec(regions.point_folder(p), p.columns(), regions.point_overrides(cfg.sweep, p))
            for p in points]


def add_points(plan: SweepPlan, specs: Sequence[PointSpec]) -> SweepPlan:
    """The plan with these points (and their runs) added; points it has are kept as they are.
    Every new run is validated before anything is written."""
    points, point_configs, runs = dict(plan.points), dict(plan.point_configs), list(plan.runs)
    notes = dict(plan.notes)
    seen = {run_identity(r.cfg): (r.point, i) for i, r in enumerate(runs) if r.same_as is None}
    # a claim map's slices each need all their points (a point of two slices runs twice)
    share_points = not plan.cfg.sweep.slices
    for spec in specs:
        if spec.name in points:
            continue
        if not share_points:
            seen = {}
        label = ", ".join(f"{k}={value_text(v)}" for k, v in spec.columns) or "base"
        point_cfg = load_config_dict(apply_overrides(plan.base, spec.overrides),
                                     f"{plan.source} ({label})")
        new: list[SweepRun] = []
        for vname, vcfg in variant_configs(point_cfg, plan.source).items():
            # keys that mean nothing for the run's controller: a point that repeats runs
            # planned is left out, a variant that repeats its point's run shares it
            identity = run_identity(vcfg)
            if identity in seen:
                point, j = seen[identity]
                if point == spec.name:
                    new.append(SweepRun(spec.name, vname, vcfg, runs[j].run_dir
                                        if j < len(runs) else new[j - len(runs)].run_dir,
                                        same_as=j))
                continue
            seen[identity] = spec.name, len(runs) + len(new)
            try:
                said, peak = runner.check_runnable(vcfg)
            except ExperimentError as exc:
                raise ExperimentError(f"{plan.source} ({label}): {exc}") from None
            run = f"{spec.name}/{vname}" if plan.cfg.variants else spec.name
            notes.update((note, (*notes.get(note, ()), run)) for note in said)
            new.append(SweepRun(spec.name, vname, vcfg, plan.out_dir / spec.name / vname,
                                peak=peak))
        if new:
            points[spec.name], point_configs[spec.name] = spec.columns, point_cfg
            runs += new
    return plan._replace(points=points, point_configs=point_configs, runs=runs, notes=notes)


def _size(runs: int, points: int, variants: int) -> str:
    return (f"{runs} run{'s' * (runs != 1)} ({points} grid point{'s' * (points != 1)} x "
            f"{variants} variant{'s' * (variants != 1)})")


def describe_plan(plan: SweepPlan) -> str:
    """``<name>: 12 runs (6 grid points x 2 variants) into <folder>``; variants that are
    one run (`add_points`) count once, named once: ``(...; variants a and b are one run)``."""
    runs = sum(run.same_as is None for run in plan.runs)
    size = _size(runs, len(plan.points), len(plan.runs) // max(len(plan.points), 1))
    groups: dict[str, dict[str, None]] = {}  # variant -> those that are its run
    for run in (run for run in plan.runs if run.same_as is not None):  # (dict: in order, once)
        groups.setdefault(plan.runs[run.same_as].variant, {})[run.variant] = None
    shared = [f"variants {', '.join([first, *others][:-1])} and {[*others][-1]} are one run"
              for first, others in groups.items()]
    if shared:
        size = f"{size[:-1]}; {'; '.join(shared)})"
    return f"{plan.cfg.name}: {size} into {plan.out_dir}"


def plan_notes(plan: SweepPlan) -> list[str]:
    """Each distinct note of the plan's runs once, with the runs it is about:
    ``<name> <point>/<variant>, ...: <note>``."""
    return [f"{plan.cfg.name} {names_text(list(runs), 3)}: {note}"
            for note, runs in plan.notes.items()]


# ----------------------------------------------------------------------------- running


def run_sweep(
    plan: SweepPlan,
    workers: int = 1,
    backend: str = "local",
    scheduler: Optional[str] = None,
    retry_failed: bool = False,
    progress: Optional[Progress] = None,
) -> SweepResult:
    """Run every run of the plan not already done, then write sweep.csv, verdicts, the plot.

    Raises:
        RunInterrupted: SIGINT / SIGTERM; finished runs are in sweep.csv.
        ExperimentError: the output folder is locked, or the back end is unusable.
    """
    if backend not in BACKENDS:
        raise ExperimentError(f"--backend {backend!r}: must be one of {', '.join(BACKENDS)}")
    if backend != "dask" and scheduler:
        raise ExperimentError("--scheduler needs --backend dask")
    if backend == "local":  # (a Dask cluster's workers have their own memory)
        check_memory([r.peak for r in plan.runs if r.same_as is None], workers)
    out = plan.out_dir
    out.mkdir(parents=True, exist_ok=True)
    with lock_output(out), catch_stop_signals() as stop:
        write_text_atomic(out / "config.yaml", dump_config(plan.cfg))
        for name, point_cfg in plan.point_configs.items():
            (out / name).mkdir(exist_ok=True)
            write_text_atomic(out / name / "config.yaml", dump_config(point_cfg))
        metrics: dict[int, dict] = {}
        todo: list[int] = []
        for i, run in enumerate(plan.runs):
            if run.same_as is not None:  # its metrics are those of the run it is
                continue
            state = previous_state(run.run_dir, run.cfg)
            if state == "complete" or (state == "failed" and not retry_failed):
                metrics[i] = load_metrics(run.run_dir)
            else:
                todo.append(i)
        skipped = sum(run.same_as is None for run in plan.runs) - len(todo)
        csv_path = out / SWEEP_CSV
        (out / f"{plan.cfg.name}.png").unlink(missing_ok=True)
        for i in todo:  # before the first run starts: no stale result outlives a kill
            run = plan.runs[i]
            (run.run_dir / "metrics.json").unlink(missing_ok=True)
            (out / run.point / "verdict.json").unlink(missing_ok=True)

        judged: dict[str, tuple[str, dict[str, Any]]] = {}

        def flush(absent: str = "pending") -> list[dict[str, Any]]:
            rows = sweep_rows(plan, metrics, judged, absent)
            write_csv_atomic(csv_path, rows)
            return rows

        flush()
        done = failed = 0

        def finished(i: int, m: dict) -> None:
            nonlocal done, failed
            metrics[i] = m
            done += 1
            failed += m.get("status") != "complete"
            flush()
            if progress is not None:
                progress(done, failed, len(todo))

        # the pool first: it forks its workers before the progress bar starts its thread
        with open_executor(backend, workers, scheduler,
                           [plan.runs[i].cfg for i in todo], stop) as pool:
            if progress is not None:
                progress(0, 0, len(todo))
            if pool is None:
                for i in todo:
                    if stop.requested:
                        break
                    run = plan.runs[i]
                    finished(i, execute_run(dump_config(run.cfg), str(run.run_dir)))
            else:
                futures = {}
                for i in todo:
                    if stop.requested:  # a stop while the pool started
                        break
                    run = plan.runs[i]
                    futures[pool.submit(execute_run, dump_config(run.cfg), str(run.run_dir))] = i
                pending = set(futures)
                while pending:  # after a stop: no run starts, those running end interrupted
                    future = pool.first_done(pending, POLL_S)
                    if future is not None:
                        pending.discard(future)
                        m = run_metrics(future)
                        if m.get("status") != NOT_STARTED:
                            finished(futures[future], m)
                    if stop.requested:
                        pool.stop(stop.signum, list(pending))
                        pending = {f for f in pending if not f.cancelled()}
        rows = flush(NOT_STARTED if stop.requested else "pending")  # the end line's words
        if stop.requested:
            left = [f"{plan.runs[i].point}/{plan.runs[i].variant}" for i in todo
                    if i not in metrics]
            interrupted = [f"{plan.runs[i].point}/{plan.runs[i].variant}" for i in todo
                           if metrics.get(i, {}).get("status") == "interrupted"]
            raise RunInterrupted(
                f"{out}: interrupted by {stop.name} after {done - len(interrupted)} of "
                f"{len(todo)} runs"
                + (f"; runs marked interrupted: {names_text(interrupted)}" if interrupted else "")
                + (f"; not started: {names_text(left)}" if left else "")
                + f"; finished runs are in {csv_path}; start the sweep again to resume",
                stop.signum,
            )
        plot = None
        if plan.cfg.sweep.plot is not None or plan.grid or plan.cfg.sweep.slices:
            plot = plot_sweep(out / f"{plan.cfg.name}.png", plan, rows)
    return SweepResult(rows, csv_path, plot, done, skipped)
