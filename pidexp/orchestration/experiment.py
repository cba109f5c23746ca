"""Run an experiment: every variant, then its figure and verdict (re-reading a finished
experiment's folder is `pidexp.orchestration.rundir`).

Folder layout (docs/INTERFACES.md)::

    <exp_dir>/config.yaml          the experiment config as run (variants included)
    <exp_dir>/<variant>/...        written by pidexp.orchestration.runner.run_variant
    <exp_dir>/<name>.png           pidexp.figures.panels.plot_experiment
    <exp_dir>/verdict.json         pidexp.analysis.verdict.write_verdict

A folder never mixes runs of two configs: before the first run starts, every result
the rerun makes stale is removed (the verdict, the figure, the metrics.json of every
variant about to run, and every file of every other variant whose folder is not a run
of the new config, `pidexp.orchestration.identity`, `rundir.clear_run_folder`, or of a
variant it no longer has). With
``--variant`` the other variants that are still results of the new config are kept, and
stay part of the experiment. A folder holding another experiment is refused before
anything runs (`outdir.check_experiment_folder`). Variants
that differ only in keys that mean nothing for their controller are one run, in the
folder of the first of them (`variant_folders`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any, NamedTuple, Optional

from pidexp import figures
from pidexp.analysis import verdict
from pidexp.analysis.region_files import regions_for
from pidexp.config import (
    ExperimentConfig,
    dump_config,
    load_config,
        quick,
    restrict_variants,
    shared_runs,
    variant_configs,
    with_duration,
)
from pidexp.config.variants import beyond_horizon, dropped_pushes
from pidexp.analysis.metrics import load_metrics
from pidexp.errors import ExperimentError, RunInterrupted
from pidexp.io import write_text_atomic
from pidexp.orchestration import runner
from pidexp.orchestration.identity import stale_reason
from pidexp.orchestration.interrupt import catch_stop_signals
from pidexp.orchestration.lock import lock_output
from pidexp.orchestration.memory import check_memory
from pidexp.orchestration.outdir import check_experiment_folder, check_output_folder
from pidexp.orchestration.rundir import clear_run_folder, read_metrics

Progress = Callable[[float], None]
ProgressFactory = Callable[[str, float], Optional[Progress]]
"""``factory(label, total_sim_seconds)`` returns the ``progress(t_sim)`` callback of one run."""


class ExperimentPaths(NamedTuple):
    exp_dir: Path
    variant_dirs: dict[str, Path]
    figure: Path
    verdict: Path


class ExperimentPlan(NamedTuple):
    cfg: ExperimentConfig  # every variant, with --set / --duration / --quick applied
    exp_dir: Path
    only: Optional[tuple[str, ...]] = None  # --variant: the variants to run (None: all)
    notes: tuple[str, ...] = ()  # what the reader should know before it runs (a shortened horizon)


def horizon_notes(full: ExperimentConfig, run: ExperimentConfig) -> tuple[str, ...]:
    """A note when `run` (with --duration / --quick, and --variant: only the claims it
    judges) is shorter than the config `full`: its claims are judged on that horizon, but
    not those about an event beyond it (`beyond_horizon`: their ``after``, the pushes
    beyond it, listed or random, never start) nor those about the whole run."""
    if run.duration >= full.duration:
        return ()
    unjudged = sum(e.after is not None and beyond_horizon(e.after, run.duration)
                   for e in run.expect)
    names = list(variant_configs(run))
    dropped = {n: len(s) for n, s in dropped_pushes(full, run.duration).items()
               if n in names and s}  # the variants that lose pushes
    note = (f"{full.name}: runs {run.duration:g} s of its {full.duration:g} s; its claims are "
            "judged on this horizon")
    if unjudged:
        note += f", {unjudged} of {len(run.expect)} about events beyond it are not judged"
    snapshots = len(full.render.times) - len(run.render.times) if run.render.enabled else 0
    if snapshots:
        note += (f"; {snapshots} snapshot{'s' * (snapshots > 1)} (render.times) after "
                 f"{run.duration:g} s not taken")
    counts = sorted(set(dropped.values()))
    if counts:
        text = (f"{counts[0]}" if len(counts) == 1 else
                ", ".join(f"{n} ({v})" for v, n in dropped.items()))
        note += (f"; {text} push{'es' if counts[-1] > 1 else ''} starting at or after "
                 f"{run.duration:g} s dropped")
    return (note,)


def tick_notes(cfg: ExperimentConfig) -> tuple[str, ...]:
    """A note when a run's duration is not a whole number of control periods: it runs the
    nearest number of ticks (`runner.Simulation`; metrics.json: ``ticks``, ``t_end``)."""
    notes = []
    for dt, duration in dict.fromkeys((v.control.dt, v.duration)
                                      for v in variant_configs(cfg).values()):
        periods = duration / dt
        if abs(periods - round(periods)) > 1e-6 * periods:
            notes.append(f"{cfg.name}: duration {duration:g} s is {periods:.6g} control periods "
                         f"(control.dt = {dt:g} s): it runs {round(periods)} ticks "
                         f"({round(periods) * dt:g} s)")
    return tuple(notes)


def plan_experiments(
    config_paths: Iterable[str | Path],
    out: Optional[Path] = None,
    overrides: Sequence[str] = (),
    variant: Optional[str] = None,
    duration: Optional[float] = None,
    short: bool = False,
    workers: int = 1,
) -> list[ExperimentPlan]:
    """Load and check every config and output folder before anything is simulated or
    written.

    Runs whose estimated peak memory, `workers` at a time, exceeds the available memory
    are refused (`pidexp.orchestration.memory.check_memory`). Returns one plan per
    config: ``exp_dir`` is ``out`` when given (one config only), else ``results/<name>``
    relative to the working directory
    (``results/baselines/<kind>/<name>`` for a baseline controller: the paper's results
    stay where they are).
    """
    config_paths = list(config_paths)
    if out is not None and len(config_paths) != 1:
        raise ExperimentError(f"--out takes exactly one CONFIG, got {len(config_paths)}")
    plans = []
    for path in config_paths:
        full = cfg = load_config(path, overrides, check_kinds=True)
        if cfg.sweep.slices:
            raise ExperimentError(f"{path}: a claim map: use pidexp sweep {path}")
        only = None
        if variant is not None:
            restrict_variants(cfg, [variant])  # an unknown name: the error lists the names
            only = (variant,) if cfg.variants else None
        if short:
            cfg = quick(cfg)
        elif duration is not None:
            cfg = with_duration(cfg, duration)
        judged = restrict_variants(cfg, only) if only else cfg  # the claims --variant keeps
        plans.append(ExperimentPlan(cfg, out if out is not None else default_folder(cfg), only,
                                    horizon_notes(full, judged) + tick_notes(judged)))
    peaks: list[int] = []  # every run's estimated peak memory [bytes]
    for i, (path, plan) in enumerate(zip(config_paths, plans)):
        notes: dict[str, list[str]] = {}  # note -> the runs it is about (each note once)
        for name, variant_cfg in variant_configs(plan.cfg, str(path)).items():
            if plan.only is not None and name not in plan.only:
                continue
            try:
                said, peak = runner.check_runnable(variant_cfg)
            except ExperimentError as exc:
                where = f"variants.{name}." if plan.cfg.variants else ""
                raise ExperimentError(f"{path}: {where}{exc}") from None
            peaks.append(peak)
            run = f"{plan.cfg.name}/{name}" if plan.cfg.variants else plan.cfg.name
            for note in said:  # e.g. the walk plans less
                notes.setdefault(note, []).append(run)
        plans[i] = plan._replace(notes=plan.notes + tuple(
            f"{', '.join(runs)}: {note}" for note, runs in notes.items()))
    check_memory(peaks, workers)
    dirs = [str(plan.exp_dir.resolve()) for plan in plans]
    for plan in plans:
        if dirs.count(str(plan.exp_dir.resolve())) > 1:
            raise ExperimentError(
                f"two configs write to {plan.exp_dir} (experiment name '{plan.cfg.name}')"
            )
        check_output_folder(plan.exp_dir)
        check_experiment_folder(plan.exp_dir, plan.cfg.name)
    return plans


def default_folder(cfg: ExperimentConfig) -> Path:
    """``results/<name>``, or ``results/baselines/<kind>/<name>`` for a baseline."""
    kind = cfg.controller.kind
    return Path("results") / cfg.name if kind == "hierarchical" else (
        Path("results") / "baselines" / kind / cfg.name)


def variant_folders(out_dir: Path, configs: dict[str, ExperimentConfig]) -> dict[str, Path]:
    """The run folder of each variant: its own, or that of the variant whose run it shares
    (`pidexp.config.shared_runs`: they differ only in keys that mean nothing for the kind)."""
    shared = shared_runs(configs)
    return {name: Path(out_dir) / shared[name] for name in configs}


def run_experiment(
    cfg: ExperimentConfig,
    out_dir: str | Path,
    progress_factory: Optional[ProgressFactory] = None,
    only: Optional[Sequence[str]] = None,
) -> tuple[Any, ExperimentPaths]:
    """Simulate the variants of cfg (`only` these, if given) into ``out_dir/<variant>``,
    then plot and judge.

    Returns the Verdict of ``pidexp.analysis.verdict.evaluate`` and the paths written.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with lock_output(out_dir), catch_stop_signals() as stop:
        cfg, run_now = start_experiment(cfg, out_dir, only)
        configs = variant_configs(cfg, cfg.name)
        folders = variant_folders(out_dir, configs)
        variant_dirs = {n: d for n, d in folders.items() if d.name not in run_now}
        for name in run_now:
            progress = None
            if progress_factory is not None:
                progress = progress_factory(f"{cfg.name}/{name}", configs[name].duration)
            variant_dirs.update({n: d for n, d in folders.items() if d.name == name})
            runner.run_variant(configs[name], folders[name], progress=progress)
            if stop.requested:
                break
        if stop.requested:
            verdict_path = judge(cfg, out_dir, variant_dirs)[1]
            raise RunInterrupted(
                f"{out_dir}: interrupted by {stop.name}; "
                f"{stopped_runs(variant_dirs, run_now)}; verdict {verdict_path}",
                stop.signum,
            )
        return finish_experiment(cfg, out_dir, {n: folders[n] for n in configs})


def start_experiment(
    cfg: ExperimentConfig, out_dir: Path, only: Optional[Sequence[str]] = None
) -> tuple[ExperimentConfig, list[str]]:
    """Remove what the rerun makes stale (module docstring), write the experiment's
    config.yaml; the experiment as its folder now holds it and the variants to run."""
    (out_dir / "verdict.json").unlink(missing_ok=True)
    (out_dir / f"{cfg.name}.png").unlink(missing_ok=True)
    configs = variant_configs(cfg, cfg.name)
    shared = shared_runs(configs)  # a variant that is another's run: not run, no folder
    wanted = {shared[name] for name in configs if only is None or name in only}
    run_now = [name for name in configs if name in wanted]
    kept = []
    for name, variant_cfg in configs.items():
        if shared[name] != name:
            continue
        run_dir = out_dir / name
        metrics_path = run_dir / "metrics.json"
        if name not in run_now:
            if metrics_path.is_file() and stale_reason(
                    run_dir, variant_cfg, load_metrics(run_dir)) is None:
                kept.append(name)
            elif run_dir.is_dir():
                clear_run_folder(run_dir)  # a stale run left out of the experiment
            continue
        metrics_path.unlink(missing_ok=True)
    for folder in out_dir.iterdir():  # a variant the config no longer has (or shares a run)
        if folder.is_dir() and folder.name[:1] != "." and folder.name not in shared.values():
            clear_run_folder(folder)
    if only is not None and cfg.variants:
        cfg = restrict_variants(cfg, [name for name in configs
                                      if shared[name] in run_now + kept])
    write_text_atomic(out_dir / "config.yaml", dump_config(cfg))
    return cfg, run_now


def stopped_runs(variant_dirs: dict[str, Path], run_now: Sequence[str]) -> str:
    """What a stop signal left, from the runs' metrics.json: ``runs marked interrupted: a;
    not run: b`` (or that every run had finished)."""
    status = {name: load_metrics(variant_dirs[name]).get("status")
              for name in run_now if name in variant_dirs}
    interrupted = [name for name, s in status.items() if s == "interrupted"]
    not_run = [name for name in run_now if status.get(name) in (None, "missing")]
    parts = []
    if interrupted:
        parts.append(f"runs marked interrupted: {', '.join(interrupted)}")
    if not_run:
        parts.append(f"not run: {', '.join(not_run)}")
    return "; ".join(parts) or "every run had finished (figure not drawn)"


def judge(cfg: ExperimentConfig, out_dir: Path, variant_dirs: dict[str, Path]) -> tuple[Any, Path]:
    result = verdict.evaluate(cfg, read_metrics(variant_dirs))
    found = regions_for(out_dir.parent, cfg.name)  # the claim maps beside the figure's folder
    return result, Path(verdict.write_verdict(out_dir / "verdict.json", result, found,
                                              horizon=cfg.duration))


def finish_experiment(
    cfg: ExperimentConfig, out_dir: Path, variant_dirs: dict[str, Path]
) -> tuple[Any, ExperimentPaths]:
    """The verdict and the figure of an experiment whose variants have run."""
    result, verdict_path = judge(cfg, out_dir, variant_dirs)
    figure = figures.plot_experiment(out_dir, cfg, variant_dirs, verdict=result)
    return result, ExperimentPaths(out_dir, variant_dirs, Path(figure), verdict_path)
