"""Re-read a finished experiment's folder: its config, variant folders and metrics;
re-draw its figure (`pidexp plot`) or re-judge it (`pidexp check`) without simulating.

Every variant's metrics are checked against the experiment's config
(`pidexp.orchestration.identity`): a stale variant folder is never taken for a result.
"""

from __future__ import annotations

import contextlib
import json
from pathlib import Path
from typing import Any, NamedTuple

from pidexp.analysis import verdict
from pidexp.analysis.region_files import regions_for
from pidexp.analysis.metrics import load_metrics
from pidexp.config import (
    ExperimentConfig,
    load_config,
    load_config_dict,
    shared_runs,
    variant_configs,
)
from pidexp.errors import ExperimentError
from pidexp.orchestration.identity import IDENTITY_KEY, code_label, stale_reason

STALE = "stale"  # the status given to the metrics of a stale variant folder
RUN_PICTURES = ("snapshot_*.png", "run.gif", "run.mp4")
"""The pictures a rendered run writes into its folder (`pidexp.tools.render`)."""
RUN_FILES = ("metrics.json", "timeseries.csv", "run.mcap", "config.yaml", *RUN_PICTURES)
"""What a run writes into its folder (`pidexp.orchestration.runner.run_variant`)."""


class RunDirCheck(NamedTuple):
    verdict: Any  # pidexp.analysis.verdict.Verdict
    verdict_path: Path
    metrics: dict[str, dict]  # variant -> metrics.json (a stale one: status "stale", why)
    notes: list[str]  # what the reader should know (variants made by different code)


def load_run_dir(run_dir: str | Path) -> tuple[ExperimentConfig, dict[str, Path]]:
    """The experiment config and its variant folders (subfolders with config.yaml).

    The config is ``run_dir/config.yaml`` when present; otherwise it is rebuilt from
    the first variant's config, with one empty variant per folder.
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ExperimentError(f"{run_dir}: " + (
            "is a file, not a run folder" if run_dir.exists() else "no such run folder"))
    found = {d.name: d for d in sorted(run_dir.iterdir()) if (d / "config.yaml").is_file()}
    if (run_dir / "sweep.csv").is_file():  # its points are experiment folders, it is not one
        raise ExperimentError(f"{run_dir}: not an experiment folder (a sweep: sweep.csv; " + (
            f"its points are, e.g. {next(iter(found.values()))}: give one of them)" if found
            else "its points' folders are not here: pidexp report reads its sweep.csv)"))
    if not found:
        raise ExperimentError(f"{run_dir}: no variant folders (subfolders with config.yaml)")
    if (run_dir / "config.yaml").is_file():
        cfg = load_config(run_dir / "config.yaml")
        shared = shared_runs(variant_configs(cfg))  # variants that are one run share its folder
        not_run = _not_run(run_dir, sorted(set(shared.values())), found)
        if not_run is not None:
            raise not_run
        stray = [n for n in found if n not in shared.values()]  # copied in: not its runs
        if stray:
            raise ExperimentError(
                f"{run_dir}: holds run folders of no variant of {cfg.name}: "
                f"{', '.join(stray)} (its runs: {', '.join(sorted(set(shared.values())))}); "
                "remove them or rerun it")
        return cfg, {n: found[shared[n]] for n in shared}
    nested = [n for n, d in found.items() if (d / "verdict.json").is_file()]
    if nested:  # e.g. results/: it holds experiment folders, it is not one
        raise ExperimentError(f"{run_dir}: not an experiment folder (it holds the experiments "
                              f"{', '.join(nested[:3])}{', ...' if len(nested) > 3 else ''}: "
                              "give one of them)")
    data = load_config(next(iter(found.values())) / "config.yaml").model_dump(mode="json")
    data["variant"] = None
    data["variants"] = {} if list(found) == ["default"] else {n: {} for n in found}
    return load_config_dict(data, str(run_dir)), found


def _not_run(run_dir: Path, runs: list[str], found: dict[str, Path]) -> ExperimentError | None:
    """An experiment folder without some of its runs' folders, or one whose verdict.json
    says its run was interrupted and some of its runs have no metrics.json: what the run
    was (its verdict.json's label), what is there and what was not run."""
    try:
        data: Any = json.loads((run_dir / "verdict.json").read_text(encoding="utf-8"))
    except FileNotFoundError:
        data = None
    except (OSError, ValueError):
        data = "unreadable"
    label = data.get("label") if isinstance(data, dict) else None
    interrupted = isinstance(label, str) and label.startswith("interrupted")
    missing = [n for n in runs if n not in found
               or interrupted and not (found[n] / "metrics.json").is_file()]
    if not missing:
        return None
    ran = [f"{n} ({_run_status(found[n])})" for n in runs if n not in missing]
    if interrupted:
        head = "the run was interrupted (its verdict.json says so)"
    elif data is None:
        head = "the run did not finish (no verdict.json: killed, or still running)"
    else:
        head = (f"variant folders missing (verdict.json: "
                f"{label if isinstance(label, str) else 'unreadable'})")
    return ExperimentError(f"{run_dir}: {head}; there: {', '.join(ran) or 'no run'}; "
                           f"not run: {', '.join(missing)}; rerun it")


def _run_status(run_dir: Path) -> str:
    """``<status>: <reason>`` of a run folder's metrics.json (``complete`` alone)."""
    m = load_metrics(run_dir)
    if m.get("status") == "missing":
        return "no metrics.json: it did not finish"
    return str(m.get("status")) + (f": {m['reason']}" if m.get("reason") else "")


def clear_run_folder(run_dir: Path) -> None:
    """Remove a stale run's files (`RUN_FILES`), and its folder when nothing else is left
    in it: nothing of an earlier run stays beside the experiment's results."""
    for pattern in RUN_FILES:
        for path in run_dir.glob(pattern):
            path.unlink(missing_ok=True)
    with contextlib.suppress(OSError):
        run_dir.rmdir()


def read_metrics(variant_dirs: dict[str, Path]) -> dict[str, dict]:
    """metrics.json of every variant folder; ExperimentError (naming the file) when one is
    missing, unreadable or not a JSON object with a status."""
    metrics = {}
    for name, d in variant_dirs.items():
        path = d / "metrics.json"
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ExperimentError(f"{path}: missing (the run did not finish)") from None
        except (OSError, ValueError) as exc:
            raise ExperimentError(f"{path}: unreadable: {' '.join(str(exc).split())}") from None
        if not isinstance(data, dict) or not isinstance(data.get("status"), str):
            kind = type(data).__name__ if not isinstance(data, dict) else "an object without status"
            raise ExperimentError(f"{path}: not a run's metrics (a JSON {kind})")
        metrics[name] = data
    return metrics


def checked_metrics(cfg: ExperimentConfig, variant_dirs: dict[str, Path],
                    run_dir: Path) -> dict[str, dict]:
    """`read_metrics`, with each stale variant's replaced by ``{status: stale, reason}``.

    Without the experiment's config.yaml (a folder of variant folders) each folder is
    only checked against its own config.yaml."""
    metrics = read_metrics(variant_dirs)
    configs = variant_configs(cfg) if (run_dir / "config.yaml").is_file() else {}
    for name, m in metrics.items():
        why = stale_reason(variant_dirs[name], configs.get(name), m)
        if why is not None:
            metrics[name] = {"status": STALE, "reason": f"{variant_dirs[name]}: {why}; rerun it"}
    return metrics


def code_notes(metrics: dict[str, dict]) -> list[str]:
    """A note when the variants of one experiment were made by different code."""
    labels = {name: code_label(m.get(IDENTITY_KEY)) for name, m in metrics.items()
              if m.get("status") != STALE}
    if len(set(labels.values())) <= 1:
        return []
    return ["variants made by different code: "
            + "; ".join(f"{name}: {label}" for name, label in labels.items())]


def unfinished_runs(variant_dirs: dict[str, Path],
                    metrics: dict[str, dict] | None = None) -> dict[str, str]:
    """Variant -> ``"<status>: <reason>"`` for every run whose metrics are not complete
    (`metrics`: as read, e.g. by `checked_metrics`; default: each folder's metrics.json)."""
    out = {}
    for name, d in variant_dirs.items():
        m = metrics[name] if metrics is not None else load_metrics(d)
        if m.get("status") != "complete":
            out[name] = f"{m.get('status') or 'no status'}: {m.get('reason') or 'no reason given'}"
    return out


def plot_run_dir(run_dir: str | Path) -> Path:
    """Re-draw an experiment's figure from its CSVs, without simulating.

    Panel titles carry the verdict. Refused (ExperimentError), since the figure would not
    be a result: a stale variant folder (its CSV is not a run of this experiment), a run
    that did not finish (no metrics.json: killed), an interrupted run, and a timeseries
    with fewer or more rows than the run's ticks (cut or written over).
    """
    from pidexp import figures  # lazy: `pidexp check` needs no matplotlib nor MuJoCo (start-up)

    run_dir = Path(run_dir)
    cfg, variant_dirs = load_run_dir(run_dir)
    configs = variant_configs(cfg) if (run_dir / "config.yaml").is_file() else {}
    for name, d in variant_dirs.items():
        csv = d / "timeseries.csv"
        if not csv.is_file():
            raise ExperimentError(f"{csv}: missing (the run did not finish)")
        metrics = read_metrics({name: d})[name]  # missing: the run was killed before its end
        why = stale_reason(d, configs.get(name), metrics)
        if why is not None:
            raise ExperimentError(f"{d}: stale: {why}; rerun it")
        if metrics["status"] == "interrupted":
            raise ExperimentError(f"{d}: the run was interrupted "
                                  f"({metrics.get('reason') or 'no reason given'}); rerun it")
        rows, ticks = _data_rows(csv), metrics.get("ticks")
        if isinstance(ticks, int) and rows != ticks:
            raise ExperimentError(f"{csv}: {rows} rows, but the run logged {ticks} ticks "
                                  "(the file was cut or written over); rerun it")
    try:
        result = verdict.evaluate(cfg, checked_metrics(cfg, variant_dirs, run_dir))
    except ExperimentError:
        result = None
    try:
        return Path(figures.plot_experiment(run_dir, cfg, variant_dirs, verdict=result))
    except (KeyError, IndexError, TypeError, ValueError) as exc:  # columns of another kind
        raise ExperimentError(
            f"{run_dir}: cannot draw its figure from the timeseries: {type(exc).__name__}: "
            f"{' '.join(str(exc).split())[:160]}"
        ) from None


def _data_rows(csv: Path) -> int:
    """The data rows of a CSV with one header line: its line ends minus one (a cut last
    line without its end counts too), counted in blocks."""
    lines, last = 0, b"\n"
    with open(csv, "rb") as f:
        while block := f.read(1 << 20):
            lines += block.count(b"\n")
            last = block[-1:]
    return lines - 1 + (last != b"\n")


def check_run_dir(run_dir: str | Path) -> RunDirCheck:
    """Re-evaluate the expectations from metrics.json; rewrites verdict.json."""
    run_dir = Path(run_dir)
    cfg, variant_dirs = load_run_dir(run_dir)
    metrics = checked_metrics(cfg, variant_dirs, run_dir)
    result = verdict.evaluate(cfg, metrics)
    found = regions_for(run_dir.parent, cfg.name)  # the claim maps beside it
    path = Path(verdict.write_verdict(run_dir / "verdict.json", result, found,
                                      horizon=cfg.duration))
    return RunDirCheck(result, path, metrics, code_notes(metrics))
