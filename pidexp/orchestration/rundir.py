"""Re-read a finished experiment's folder: its config, variant folders and metrics;
re-draw its figure (`pidexp plot`) or re-judge it (`pidexp check`) without simulating."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from pidexp.analysis import verdict
from pidexp.analysis.metrics import load_metrics
from pidexp.config import (
    ExperimentConfig,
    load_config,
    load_config_dict,
    shared_runs,
    variant_configs,
)
from pidexp.errors import ExperimentError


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
        shared = shared_runs(variant_configs(cfg))  # variants that are one run share its folder
        missing = sorted({shared[n] for n in shared} - set(found))
        if missing:
            raise ExperimentError(f"{run_dir}: variant folders missing: {', '.join(missing)}")
        return cfg, {n: found[shared[n]] for n in shared}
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
    from pidexp import figures  # lazy: `pidexp check` needs no matplotlib nor MuJoCo (start-up)

    cfg, variant_dirs = load_run_dir(run_dir)
    for d in variant_dirs.values():
        if not (d / "timeseries.csv").is_file():
            raise ExperimentError(f"{d / 'timeseries.csv'}: missing (the run did not finish)")
    try:
        result = verdict.evaluate(cfg, read_metrics(variant_dirs))
    except ExperimentError:
        result = None
    return Path(figures.plot_experiment(Path(run_dir), cfg, variant_dirs, verdict=result))


def check_run_dir(run_dir: str | Path) -> tuple[Any, Path]:
    """Re-evaluate the expectations from metrics.json; rewrites verdict.json."""
    cfg, variant_dirs = load_run_dir(run_dir)
    result = verdict.evaluate(cfg, read_metrics(variant_dirs))
    return result, Path(verdict.write_verdict(Path(run_dir) / "verdict.json", result))
