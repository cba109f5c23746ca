"""Which runs of a sweep are done: a sweep started again skips a run only when its folder
holds a result of the same resolved config and of the same code (`identity.stale_reason`,
`identity.other_code`: the digest of pidexp's sources in its metrics.json's identity).

A run of other code, or one that records no code digest (written before pidexp recorded
one), runs again: its files are removed before the first run starts, as a stale run's are,
so that sweep.csv never holds the numbers of two code versions. The plan line says how
many (`other_code_text`).
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from pidexp.analysis.metrics import load_metrics
from pidexp.config import ExperimentConfig
from pidexp.orchestration.identity import code_identity, code_label, other_code, stale_reason

RESULTS = ("complete", "failed")  # what a resume may keep (failed: without --retry-failed)
OTHER_CODE = "other code"


def previous_state(run_dir: Path, cfg: ExperimentConfig) -> str:
    """What run_dir holds of the run of `cfg` (resolved): ``complete`` / ``failed`` /
    ``interrupted`` / ``missing`` / ``stale`` (other config) / `OTHER_CODE` (a result of
    the same config made by other code)."""
    metrics = load_metrics(run_dir)
    status = metrics.get("status")
    if status not in (*RESULTS, "interrupted"):
        return "missing"
    if stale_reason(run_dir, cfg, metrics) is not None:
        return "stale"
    return OTHER_CODE if status in RESULTS and other_code(metrics) is not None else status


def other_code_text(run_dirs: Iterable[Path], shown: int = 2) -> str:
    """``; 3 runs of other code run again (made by <code>; ...; this is <code>)`` for the
    run folders (a plan's runs) whose metrics.json is a result (complete or failed) of
    other code, else ``""``. Read from metrics.json only (the config check is the run's,
    later), so that the plan line costs no config loads."""
    made: dict[str, int] = {}
    for run_dir in run_dirs:
        metrics = load_metrics(run_dir)
        if metrics.get("status") in RESULTS:
            label = other_code(metrics)
            if label is not None:
                made[label] = made.get(label, 0) + 1
    count = sum(made.values())
    if not count:
        return ""
    labels = "; ".join(list(made)[:shown]) + (f"; {len(made) - shown} more" if len(made) > shown
                                             else "")
    return (f"; {count} run{'s' * (count != 1)} of other code run{'s' * (count == 1)} again "
            f"(made by {labels}; this is {code_label(code_identity())})")
