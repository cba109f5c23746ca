"""The rows of a sweep's sweep.csv: one per run, with its point's verdict once judged."""

from __future__ import annotations

from typing import Any

from pidexp.analysis import verdict as verdicts
from pidexp.analysis.holds import run_holds
from pidexp.orchestration.grid import value_text

KEY_METRICS = (
    "completed", "fall", "fall_time", "cone_max_measured", "cone_max_pred", "slip_max",
    "torso_dev_max", "fext_hat_error_rms",
)


def _row(plan: Any, run: Any, metrics: dict, verdict_label: str,
         claims: dict[str, Any]) -> dict[str, Any]:
    row: dict[str, Any] = {"point": run.point, "variant": run.variant}
    row.update((key, value_text(value)) for key, value in plan.points[run.point])
    status = metrics.get("status", "pending")
    row.update(status=status, verdict=verdict_label, **claims, wall_s=metrics.get("wall_s"))
    row["holds"] = run_holds(plan.cfg.sweep.holds, metrics, claims)  # the study's rule
    row.update((key, metrics.get(key)) for key in KEY_METRICS)
    plot = plan.cfg.sweep.plot  # the metrics the study claims or plots, beyond the key ones
    for key in [e.metric for e in plan.cfg.expect] + list(plot.metrics if plot else ()):
        row.setdefault(key, verdicts.lookup(metrics, key))  # dotted: touchdowns.early
    row["reason"] = metrics.get("reason")
    return row


def names_text(names: list[str], most: int = 5) -> str:
    """``a, b, c`` (at most `most` names, then how many more)."""
    more = len(names) - most
    return ", ".join(names[:most]) + (f" and {more} more" if more > 0 else "")


def sweep_rows(plan: Any, metrics: dict[int, dict],
               judged: dict[str, tuple[str, dict[str, Any]]],
               absent: str = "pending") -> list[dict[str, Any]]:
    """One row per run; a point whose runs all finished gets its verdict (and verdict.json),
    once: `judged` (point -> label, claim columns) keeps them between calls of one sweep.
    A run without metrics has the status `absent` (``pending``; after a stop, ``not
    started``, as the sweep's last line says)."""
    metrics = {**metrics, **{i: metrics[r.same_as] for i, r in enumerate(plan.runs)
                             if r.same_as is not None and r.same_as in metrics}}
    runs_of: dict[str, list[int]] = {}
    for i, r in enumerate(plan.runs):
        runs_of.setdefault(r.point, []).append(i)
    for name, point_cfg in plan.point_configs.items():
        indices = runs_of.get(name, [])
        if name not in judged and all(i in metrics for i in indices):
            by_variant = {plan.runs[i].variant: metrics[i] for i in indices}
            result = verdicts.evaluate(point_cfg, by_variant)
            verdicts.write_verdict(plan.out_dir / name / "verdict.json", result)
            judged[name] = result.label, result.claim_columns()
    pending = ("", {"claims": None, "claims_failed": None, "claims_missing": None,
                    "claims_unexpected_pass": None})
    return [_row(plan, run, metrics.get(i, {"status": absent}), *judged.get(run.point, pending))
            for i, run in enumerate(plan.runs) if run.same_as is None]
