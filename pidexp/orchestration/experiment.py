"""Run an experiment: every variant, then its figure and verdict (re-reading a finished
experiment's folder is `pidexp.orchestration.rundir`).

Folder layout (docs/INTERFACES.md)::

    <exp_dir>/config.yaml          the experiment config as run (variants included)
    <exp_dir>/<variant>/...        written by pidexp.orchestration.runner.run_variant
    <exp_dir>/<name>.png           pidexp.figures.panels.plot_experiment
    <exp_dir>/verdict.json         pidexp.analysis.verdict.write_verdict
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any, NamedTuple, Optional

from pidexp import figures
from pidexp.analysis import verdict
from pidexp.config import (
    ExperimentConfig,
    dump_config,
    load_config,
    load_config_dict,
    parse_yaml,
    quick,
    restrict_variants,
    shared_runs,
    variant_configs,
    with_duration,
)
from pidexp.errors import ExperimentError, RunInterrupted
from pidexp.io import write_text_atomic
from pidexp.orchestration import runner
from pidexp.orchestration.executor import execute_run, open_executor, run_metrics
from pidexp.orchestration.interrupt import catch_stop_signals
from pidexp.orchestration.lock import lock_output
from pidexp.orchestration.rundir import read_metrics

Progress = Callable[[float], None]
ProgressFactory = Callable[[str, float], Optional[Progress]]
"""``factory(label, total_sim_seconds)`` returns the ``progress(t_sim)`` callback of one run."""


class ExperimentPaths(NamedTuple):
    exp_dir: Path
    variant_dirs: dict[str, Path]
    figure: Path
    verdict: Path


def plan_experiments(
    config_paths: Iterable[str | Path],
    out: Optional[Path] = None,
    overrides: Sequence[str] = (),
    variant: Optional[str] = None,
    duration: Optional[float] = None,
    short: bool = False,
) -> list[tuple[ExperimentConfig, Path]]:
    """Load and check every config before anything is simulated or written.

    Returns one ``(config, exp_dir)`` per config: ``exp_dir`` is ``out`` when given
    (one config only), else ``results/<name>`` relative to the working directory
    (``results/baselines/<kind>/<name>`` for a baseline controller: the paper's results
    stay where they are).
    """
    config_paths = list(config_paths)
    if out is not None and len(config_paths) != 1:
        raise ExperimentError(f"--out takes exactly one CONFIG, got {len(config_paths)}")
    plans = []
    for path in config_paths:
        cfg = load_config(path, overrides, check_kinds=True)
        if variant is not None:
            cfg = restrict_variants(cfg, [variant])
        if short:
            cfg = quick(cfg)
        elif duration is not None:
            cfg = with_duration(cfg, duration)
        plans.append((cfg, out if out is not None else default_folder(cfg)))
    for path, (cfg, _) in zip(config_paths, plans):
        for name, variant_cfg in variant_configs(cfg, str(path)).items():
            try:
                runner.check_runnable(variant_cfg)
            except ExperimentError as exc:
                where = f"variants.{name}." if cfg.variants else ""
                raise ExperimentError(f"{path}: {where}{exc}") from None
    dirs = [str(d.resolve()) for _, d in plans]
    for cfg, d in plans:
        if dirs.count(str(d.resolve())) > 1:
            raise ExperimentError(f"two configs write to {d} (experiment name '{cfg.name}')")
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
    cfg: ExperimentConfig, out_dir: str | Path, progress_factory: Optional[ProgressFactory] = None
) -> tuple[Any, ExperimentPaths]:
    """Simulate every variant of cfg into ``out_dir/<variant>``, then plot and judge.

    Returns the Verdict of ``pidexp.analysis.verdict.evaluate`` and the paths written.
    """
    out_dir = Path(out_dir)
    configs = variant_configs(cfg, cfg.name)
    out_dir.mkdir(parents=True, exist_ok=True)
    with lock_output(out_dir), catch_stop_signals() as stop:
        _start_experiment(cfg, out_dir)
        variant_dirs = variant_folders(out_dir, configs)
        for name, variant_cfg in configs.items():
            if variant_dirs[name].name != name:  # the same run as an earlier variant
                continue
            progress = None
            if progress_factory is not None:
                progress = progress_factory(f"{cfg.name}/{name}", variant_cfg.duration)
            runner.run_variant(variant_cfg, variant_dirs[name], progress=progress)
            if stop.requested:
                variant_dirs = {n: d for n, d in variant_dirs.items() if (d / "config.yaml").exists()}
                break
        if stop.requested:
            verdict_path = _judge(cfg, out_dir, variant_dirs)[1]
            raise RunInterrupted(
                f"{out_dir}: interrupted by {stop.name}; runs marked interrupted, "
                f"verdict {verdict_path}",
                stop.signum,
            )
        return finish_experiment(cfg, out_dir, variant_dirs)


def _start_experiment(cfg: ExperimentConfig, out_dir: Path) -> None:
    (out_dir / "verdict.json").unlink(missing_ok=True)
    write_text_atomic(out_dir / "config.yaml", dump_config(cfg))


def _judge(cfg: ExperimentConfig, out_dir: Path, variant_dirs: dict[str, Path]) -> tuple[Any, Path]:
    result = verdict.evaluate(cfg, read_metrics(variant_dirs))
    return result, Path(verdict.write_verdict(out_dir / "verdict.json", result))


def finish_experiment(
    cfg: ExperimentConfig, out_dir: Path, variant_dirs: dict[str, Path]
) -> tuple[Any, ExperimentPaths]:
    """The verdict and the figure of an experiment whose variants have run."""
    result, verdict_path = _judge(cfg, out_dir, variant_dirs)
    figure = figures.plot_experiment(out_dir, cfg, variant_dirs, verdict=result)
    return result, ExperimentPaths(out_dir, variant_dirs, Path(figure), verdict_path)


def _finish_in_worker(config_text: str, out_dir: str, variants: list[str]) -> tuple[Any, Any]:
    """`finish_experiment` in a pool worker, from the config's YAML text."""
    cfg = load_config_dict(parse_yaml(config_text, out_dir), out_dir)
    folders = variant_folders(Path(out_dir), variant_configs(cfg, out_dir))
    dirs = {name: folders[name] for name in variants}
    return finish_experiment(cfg, Path(out_dir), dirs)


def run_experiments(
    plans: Sequence[tuple[ExperimentConfig, Path]],
    workers: int,
    echo: Callable[[str], None] = print,
) -> list[tuple[Any, ExperimentPaths]]:
    """`run_experiment` for every plan on `workers` processes.

    Every variant of every experiment is one job, longest simulated time first; an
    experiment's verdict and figure are one more job once its variants are done.
    `echo` gets one line per finished run. SIGINT / SIGTERM to the process group (Ctrl-C):
    the running jobs end their runs as interrupted, the waiting ones are dropped, then
    RunInterrupted. A signal to this process alone is not passed on (the workers would
    take a second one from the group as "stop now, no metrics"): their runs finish first.
    """
    with contextlib.ExitStack() as stack:
        for _, out_dir in plans:
            Path(out_dir).mkdir(parents=True, exist_ok=True)
            stack.enter_context(lock_output(Path(out_dir)))
        stop = stack.enter_context(catch_stop_signals())
        jobs = []  # (simulated seconds, plan index, variant name, variant config)
        variant_dirs: list[dict[str, Path]] = []
        for i, (cfg, out_dir) in enumerate(plans):
            _start_experiment(cfg, Path(out_dir))
            configs = variant_configs(cfg, cfg.name)
            variant_dirs.append(variant_folders(Path(out_dir), configs))
            jobs += [(c.duration, i, name, c) for name, c in configs.items()
                     if variant_dirs[i][name].name == name]
        jobs.sort(key=lambda job: -job[0])
        waiting = [len({d for d in dirs.values()}) for dirs in variant_dirs]
        results: list = [None] * len(plans)
        with open_executor("local", workers, None) as pool:
            if pool is None:
                raise ExperimentError("run_experiments needs workers >= 2")
            futures = {}
            for _, i, name, c in jobs:
                run_dir = str(variant_dirs[i][name])
                futures[pool.submit(execute_run, dump_config(c), run_dir)] = ("run", i, name)
            pending = set(futures)
            while pending:
                future = next(iter(pool.as_completed(list(pending))))
                pending.discard(future)
                kind, i, name = futures[future]
                cfg, out_dir = plans[i]
                if kind == "finish":
                    results[i] = future.result()
                    continue
                m = run_metrics(future)
                echo(f"{cfg.name}/{name}: {m.get('status', '?')}"
                     + (f" ({m['wall_s']:.1f} s)" if "wall_s" in m else ""))
                if stop.requested:
                    pool.cancel(list(pending))
                    break
                waiting[i] -= 1
                if waiting[i] == 0:
                    done = pool.submit(_finish_in_worker, dump_config(cfg), str(out_dir),
                                       list(variant_dirs[i]))
                    futures[done] = ("finish", i, None)
                    pending.add(done)
        if stop.requested:
            for i, (cfg, out_dir) in enumerate(plans):
                if results[i] is None:
                    _judge(cfg, Path(out_dir), variant_dirs[i])
            raise RunInterrupted(
                f"interrupted by {stop.name}; runs marked interrupted, verdicts written",
                stop.signum,
            )
    return results
