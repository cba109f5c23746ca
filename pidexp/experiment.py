"""Run an experiment (every variant, then its figure and verdict) and re-read run folders.

Folder layout (docs/INTERFACES.md)::

    <exp_dir>/config.yaml          the experiment config as run (variants included)
    <exp_dir>/<variant>/...        written by pidexp.runner.run_variant
    <exp_dir>/<name>.png           pidexp.plots.plot_experiment
    <exp_dir>/verdict.json         pidexp.verdict.write_verdict
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any, NamedTuple, Optional

from pidexp.config import (
    ExperimentConfig,
    dump_config,
    load_config,
    load_config_dict,
    quick,
    select_variant,
    variant_configs,
    with_duration,
)
from pidexp.errors import ExperimentError, RunInterrupted
from pidexp.interrupt import catch_stop_signals
from pidexp.lock import lock_output

Progress = Callable[[float], None]
ProgressFactory = Callable[[str, float], Optional[Progress]]
"""``factory(label, total_sim_seconds)`` returns the ``progress(t_sim)`` callback of one run."""


class ExperimentPaths(NamedTuple):
    exp_dir: Path
    variant_dirs: dict[str, Path]
    figure: Path
    verdict: Path


def restrict_variants(cfg: ExperimentConfig, names: Sequence[str]) -> ExperimentConfig:
    """The config with only the named variants, and only expectations about them.

    Raises:
        ExperimentError: a name is not a variant of cfg (the message lists them).
    """
    for name in names:
        select_variant(cfg, name)
    if not cfg.variants:
        return cfg
    data = cfg.model_dump(mode="json")
    data["variants"] = {n: data["variants"][n] for n in cfg.variants if n in names}
    data["expect"] = [
        e
        for e in data["expect"]
        if e["variant"] in names and (e["other"] is None or e["other"] in names)
    ]
    return load_config_dict(data, cfg.name)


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
    (one config only), else ``results/<name>`` relative to the working directory.
    """
    config_paths = list(config_paths)
    if out is not None and len(config_paths) != 1:
        raise ExperimentError(f"--out takes exactly one CONFIG, got {len(config_paths)}")
    plans = []
    for path in config_paths:
        cfg = load_config(path, overrides)
        if variant is not None:
            cfg = restrict_variants(cfg, [variant])
        if short:
            cfg = quick(cfg)
        elif duration is not None:
            cfg = with_duration(cfg, duration)
        plans.append((cfg, out if out is not None else Path("results") / cfg.name))
    from pidexp import runner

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


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def run_experiment(
    cfg: ExperimentConfig, out_dir: str | Path, progress_factory: Optional[ProgressFactory] = None
) -> tuple[Any, ExperimentPaths]:
    """Simulate every variant of cfg into ``out_dir/<variant>``, then plot and judge.

    Returns the Verdict of ``pidexp.verdict.evaluate`` and the paths written.
    """
    from pidexp import plots, runner, verdict

    out_dir = Path(out_dir)
    configs = variant_configs(cfg, cfg.name)
    out_dir.mkdir(parents=True, exist_ok=True)
    with lock_output(out_dir), catch_stop_signals() as stop:
        (out_dir / "verdict.json").unlink(missing_ok=True)
        _write_atomic(out_dir / "config.yaml", dump_config(cfg))
        variant_dirs: dict[str, Path] = {}
        for name, variant_cfg in configs.items():
            progress = None
            if progress_factory is not None:
                progress = progress_factory(f"{cfg.name}/{name}", variant_cfg.duration)
            variant_dirs[name] = out_dir / name
            runner.run_variant(variant_cfg, variant_dirs[name], progress=progress)
            if stop.requested:
                break
        result = verdict.evaluate(cfg, read_metrics(variant_dirs))
        verdict_path = verdict.write_verdict(out_dir / "verdict.json", result)
        if stop.requested:
            raise RunInterrupted(
                f"{out_dir}: interrupted by {stop.name}; runs marked interrupted, "
                f"verdict {verdict_path}",
                stop.signum,
            )
        figure = plots.plot_experiment(out_dir, cfg, variant_dirs, verdict=result)
    return result, ExperimentPaths(out_dir, variant_dirs, Path(figure), Path(verdict_path))


def load_run_dir(run_dir: str | Path) -> tuple[ExperimentConfig, dict[str, Path]]:
    """The experiment config and its variant folders (subfolders with config.yaml).

    The config is ``run_dir/config.yaml`` when present; otherwise it is rebuilt from
    the first variant's config, with one empty variant per folder.
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ExperimentError(f"{run_dir}: no such run folder")
    found = {d.name: d for d in sorted(run_dir.iterdir()) if (d / "config.yaml").is_file()}
    if not found:
        raise ExperimentError(f"{run_dir}: no variant folders (subfolders with config.yaml)")
    if (run_dir / "config.yaml").is_file():
        cfg = load_config(run_dir / "config.yaml")
        names = list(variant_configs(cfg))
        missing = [n for n in names if n not in found]
        if missing:
            raise ExperimentError(f"{run_dir}: variant folders missing: {', '.join(missing)}")
        return cfg, {n: found[n] for n in names}
    data = load_config(next(iter(found.values())) / "config.yaml").model_dump(mode="json")
    data["variant"] = None
    data["variants"] = {} if list(found) == ["default"] else {n: {} for n in found}
    return load_config_dict(data, str(run_dir)), found


def read_metrics(variant_dirs: dict[str, Path]) -> dict[str, dict]:
    """metrics.json of every variant folder."""
    metrics = {}
    for name, d in variant_dirs.items():
        path = d / "metrics.json"
        try:
            metrics[name] = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ExperimentError(f"{path}: missing (the run did not finish)") from None
        except (OSError, ValueError) as exc:
            raise ExperimentError(f"{path}: unreadable: {exc}") from None
    return metrics


def unfinished_runs(variant_dirs: dict[str, Path]) -> dict[str, str]:
    """Variant -> ``"<status>: <reason>"`` for every run whose metrics.json is not complete."""
    from pidexp.metrics import load_metrics

    out = {}
    for name, d in variant_dirs.items():
        m = load_metrics(d)
        if m.get("status") != "complete":
            out[name] = f"{m.get('status') or 'no status'}: {m.get('reason') or 'no reason given'}"
    return out


def plot_run_dir(run_dir: str | Path) -> Path:
    """Re-draw an experiment's figure from its CSVs, without simulating.

    Panel titles carry the verdict when every variant has its metrics.json.
    """
    from pidexp import plots, verdict

    cfg, variant_dirs = load_run_dir(run_dir)
    for d in variant_dirs.values():
        if not (d / "timeseries.csv").is_file():
            raise ExperimentError(f"{d / 'timeseries.csv'}: missing (the run did not finish)")
    try:
        result = verdict.evaluate(cfg, read_metrics(variant_dirs))
    except ExperimentError:
        result = None
    return Path(plots.plot_experiment(Path(run_dir), cfg, variant_dirs, verdict=result))


def check_run_dir(run_dir: str | Path) -> tuple[Any, Path]:
    """Re-evaluate the expectations from metrics.json; rewrites verdict.json."""
    from pidexp import verdict

    cfg, variant_dirs = load_run_dir(run_dir)
    result = verdict.evaluate(cfg, read_metrics(variant_dirs))
    return result, Path(verdict.write_verdict(Path(run_dir) / "verdict.json", result))
