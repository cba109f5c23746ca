"""Expectations of an experiment checked against its variants' metrics.

Each expectation ``metric op value`` (or ``metric op <other variant's metric>``)
gets one outcome:

- ``holds``: the comparison is true;
- ``fails``: it is false;
- ``not_reproduced``: it is false and the config marks it as a known failure
  (counts as OK: the paper's claim is documented as not reproduced here);
- ``unexpected_pass``: it is true although marked as a known failure (NOT OK,
  like a strict xfail: the known-failure note is stale);
- ``missing``: the metric is absent / null, or the variant did not complete;
- ``not_judged``: the claim is about an event (its ``after`` [s], a push's start) at or
  after the end of the run's horizon (`pidexp.config.variants.beyond_horizon`), or about
  the whole run (``whole_run``) and the run was shortened: too short to judge it (neither a hold nor a
  failure; the label says the run was too short).

A measured value within round-off of its threshold is AT it (`pidexp.analysis.threshold`).

The claims are the paper's controller's. A variant run by a baseline controller
(`controller.kind` other than ``hierarchical``) is judged by the same expectations, but
only as ``holds`` / ``fails`` / ``missing`` (a known failure of the paper's controller
says nothing about a baseline), and the verdict's label names the controller
(``wbqp: holds``), never ``reproduced``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from pidexp.analysis.metrics import clean, load_metrics
from pidexp.analysis.threshold import OPS, compare, lookup, usable
from pidexp.config.variants import beyond_horizon
from pidexp.io import write_json_atomic

__all__ = ["ExpectationResult", "Verdict", "evaluate", "load_metrics", "lookup", "write_verdict"]

OK_OUTCOMES = frozenset({"holds", "not_reproduced"})
NOT_JUDGED = "not_judged"
DEFAULT_VARIANT = "default"
PAPER = "hierarchical"  # the controller.kind whose claims the expectations are


@dataclass(frozen=True)
class ExpectationResult:
    """One expectation and what was measured."""

    metric: str
    variant: str
    op: str
    measured: Any  # the variant's metric value (None when missing)
    target: Any  # `value`, or the `other` variant's metric value
    other: str | None
    outcome: str
    description: str = ""
    known_failure: str | None = None
    reason: str | None = None  # why the outcome is `missing` or `not_judged`
    # measured within round-off of target (`ROUND_OFF_REL`) by an order comparison
    at_threshold: bool = False

    @property
    def ok(self) -> bool:
        return self.outcome in OK_OUTCOMES

    def line(self) -> str:
        """One human-readable line, e.g. ``HOLDS  with_fx: cone_max_measured = 0.63 < 1.0``."""
        tag = self.outcome.replace("_", " ").upper()
        head = f"{tag:<16}{self.variant}: {self.metric}"
        if self.outcome == "missing":
            text = f"{head} {self.op} {self._target_text()} — missing: {self.reason}"
        elif self.outcome == NOT_JUDGED:
            text = f"{head} {self.op} {self._target_text()} — not judged: {self.reason}"
        else:
            text = f"{head} = {_fmt(self.measured)} {self.op} {self._target_text()}"
            if self.at_threshold and self.measured != self.target:  # an exact value: no note
                text += f" (at the threshold within round-off: {self.measured!r})"
        if self.description:
            text += f"  ({self.description})"
        if self.known_failure:
            text += f"  [known failure: {self.known_failure}]"
        return text

    def _target_text(self) -> str:
        if self.other is None:
            return _fmt(self.target)
        return f"{self.other} {_fmt(self.target)}" if self.target is not None else self.other

    def to_dict(self) -> dict[str, Any]:
        return {**asdict(self), "ok": self.ok}


@dataclass(frozen=True)
class Verdict:
    """All expectations of one experiment; `ok` when each holds or is a known failure."""

    experiment: str
    items: tuple[ExpectationResult, ...]
    baselines: tuple[str, ...] = ()  # the baseline controllers that ran (none: the paper's)
    interrupted: tuple[str, ...] = ()  # ``variant: reason`` of each run a stop signal ended

    @property
    def ok(self) -> bool:
        """Every judged claim holds or is a known failure (a claim not judged because the
        run was too short is no failure; `label` says so)."""
        return all(item.ok or item.outcome == NOT_JUDGED for item in self.items)

    @property
    def exit_code(self) -> int:
        return 0 if self.ok else 1

    @property
    def label(self) -> str:
        """``reproduced`` | ``not reproduced`` (ok, with known failures) | ``failed``;
        ``no expectations`` when the config states none; ``run too short: k of n claims
        not judged`` when nothing judged failed but some claims are about events after
        the horizon. Run by a baseline: ``<kind>: holds`` | ``<kind>: fails`` |
        ``<kind>: missing`` (with the same ``run too short`` ending). A run a stop signal
        ended: ``interrupted (<variant>: <reason>)`` (its claims are missing: not ok)."""
        if not self.items:
            return "no expectations"
        if self.interrupted and not self.ok:
            return f"interrupted ({'; '.join(self.interrupted)})"
        unjudged = sum(item.outcome == NOT_JUDGED for item in self.items)
        short = f"run too short: {unjudged} of {len(self.items)} claims not judged"
        if self.baselines:
            outcomes = {item.outcome for item in self.items}
            word = "missing" if "missing" in outcomes else "fails" if not self.ok else (
                short if unjudged else "holds")
            return f"{', '.join(self.baselines)}: {word}"
        if not self.ok:
            return "failed"
        if unjudged:
            return short
        if any(item.outcome == "not_reproduced" for item in self.items):
            return "not reproduced"
        return "reproduced"

    def variant_outcome(self, variant: str) -> str | None:
        """Short outcome of one variant's expectations (for figure titles); None without any."""
        items = [item for item in self.items if item.variant == variant]
        for outcome in ("missing", "fails", "unexpected_pass"):
            if any(item.outcome == outcome for item in items):
                return outcome.replace("_", " ")
        unjudged = sum(item.outcome == NOT_JUDGED for item in items)
        if unjudged:
            held = len(items) - unjudged
            return (f"{held} held, {unjudged} not judged (run too short)" if held else
                    "not judged (run too short)")
        known = [item.known_failure for item in items if item.outcome == "not_reproduced"]
        if known:
            return f"not reproduced: {known[0]}"
        return "holds" if items else None

    def claim_columns(self) -> dict[str, Any]:
        """How a study's row records the claims: their number, and which (1-based, in the
        config's order) are false here (``fails`` or ``not_reproduced``), could not be
        judged (``missing``, or ``not_judged``: beyond the horizon) or are known failures
        that hold (``unexpected_pass``: the claim holds, the verdict is ``failed``)."""
        def which(*outcomes: str) -> str:
            return " ".join(str(i) for i, item in enumerate(self.items, 1) if item.outcome in outcomes)

        return {"claims": len(self.items), "claims_failed": which("fails", "not_reproduced"),
                "claims_missing": which("missing", NOT_JUDGED),
                "claims_unexpected_pass": which("unexpected_pass")}

    def summary_lines(self) -> list[str]:
        return [item.line() for item in self.items] + [f"{self.experiment}: {self.label}"]

    def to_dict(self) -> dict[str, Any]:
        return {
            "experiment": self.experiment,
            "controller": ", ".join(self.baselines) or PAPER,
            "label": self.label,
            "ok": self.ok,
            "exit_code": self.exit_code,
            "items": [item.to_dict() for item in self.items],
        }


def _variant_problem(name: str, metrics: dict[str, Any] | None) -> str | None:
    """Why a variant's metrics cannot be used, or None."""
    if metrics is None:
        return f"variant {name} has no metrics (not run)"
    status = metrics.get("status")
    if status != "complete":
        reason = metrics.get("reason")
        return f"variant {name} {status or 'has no status'}" + (f": {reason}" if reason else "")
    return None


def _resolve_variant(variant: str | None, metrics_by_variant: dict[str, dict]) -> str:
    if variant is not None:
        return variant
    if len(metrics_by_variant) == 1:
        return next(iter(metrics_by_variant))
    return DEFAULT_VARIANT


def variant_kinds(cfg: Any) -> dict[str, str]:
    """variant -> its controller.kind (the config's, or its variant's own)."""
    base = getattr(getattr(cfg, "controller", None), "kind", PAPER)
    variants = getattr(cfg, "variants", None) or {}
    out = {} if variants else {DEFAULT_VARIANT: base}
    for name, changes in variants.items():
        section = changes.get("controller") if isinstance(changes, dict) else None
        out[name] = section.get("kind", base) if isinstance(section, dict) else base
    return out


def evaluate_one(expect: Any, metrics_by_variant: dict[str, dict], baseline: bool = False,
                 horizon: float | None = None) -> ExpectationResult:
    """Outcome of one expectation (attributes as in ``cfg.expect[i]``); `baseline`: its
    variant ran a baseline controller (no known failures apply); `horizon` [s]: the
    simulated time its runs were given (a claim whose ``after`` lies beyond it is not
    judged, unless a run it reads did not complete: then it is missing)."""
    if expect.op not in OPS:
        raise ValueError(
            f"expectation on {expect.metric}: unknown op {expect.op!r}, use one of {list(OPS)}"
        )
    variant = _resolve_variant(expect.variant, metrics_by_variant)
    other = getattr(expect, "other", None)
    known = None if baseline else getattr(expect, "known_failure", None)
    common = dict(metric=expect.metric, variant=variant, op=expect.op, other=other,
                  description=getattr(expect, "description", "") or "", known_failure=known)

    problem = _variant_problem(variant, metrics_by_variant.get(variant))
    unfinished = problem or (other and _variant_problem(other, metrics_by_variant.get(other)))
    after = getattr(expect, "after", None)  # a run that did not complete: missing, not short
    if not unfinished and after is not None and horizon is not None and beyond_horizon(
            after, horizon):
        reason = horizon_reason(horizon, after, getattr(expect, "whole_run", False))
        return ExpectationResult(measured=None, target=getattr(expect, "value", None),
                                 outcome=NOT_JUDGED, reason=reason, **common)
    measured = None if problem else lookup(metrics_by_variant[variant], expect.metric)
    if problem is None and not usable(measured):
        problem = f"{variant} has no value for {expect.metric}"
    target = getattr(expect, "value", None)
    if other is not None:
        other_problem = _variant_problem(other, metrics_by_variant.get(other))
        target = None if other_problem else lookup(metrics_by_variant[other], expect.metric)
        if problem is None and other_problem is None and not usable(target):
            other_problem = f"{other} has no value for {expect.metric}"
        problem = problem or other_problem
    if problem:
        return ExpectationResult(measured=measured, target=target, outcome="missing",
                                 reason=problem, **common)

    holds, at = compare(measured, expect.op, target)
    if known:
        outcome = "unexpected_pass" if holds else "not_reproduced"
    else:
        outcome = "holds" if holds else "fails"
    return ExpectationResult(measured=measured, target=target, outcome=outcome,
                             at_threshold=at and expect.op != "==", **common)


def horizon_reason(horizon: float, after: float, whole_run: bool = False) -> str:
    """The reason of a claim not judged: ``beyond the horizon (its event at 3 s, the run
    ends at 2 s)``, or ``judged at full length only (24 s; the run ends at 3 s)``."""
    if whole_run:
        return f"judged at full length only ({after:g} s; the run ends at {horizon:g} s)"
    return f"beyond the horizon (its event at {after:g} s, the run ends at {horizon:g} s)"


def variant_horizon(cfg: Any, variant: str) -> float | None:
    """[s] the simulated time a variant's run is given: its own ``duration`` override, else
    the config's (None for an object without one)."""
    changes = (getattr(cfg, "variants", None) or {}).get(variant)
    if isinstance(changes, dict) and isinstance(changes.get("duration"), (int, float)):
        return float(changes["duration"])
    return getattr(cfg, "duration", None)


def evaluate(cfg: Any, metrics_by_variant: dict[str, dict]) -> Verdict:
    """Check every ``cfg.expect`` entry against `metrics_by_variant` (variant -> metrics.json);
    a claim whose ``after`` lies beyond its variants' horizon (`variant_horizon`, the
    shorter of the variant's and the other's) is not judged."""
    kinds = variant_kinds(cfg)
    base = getattr(getattr(cfg, "controller", None), "kind", PAPER)
    expects = getattr(cfg, "expect", None) or []

    def horizon(e: Any) -> float | None:
        names = [_resolve_variant(e.variant, metrics_by_variant)]
        names += [e.other] if getattr(e, "other", None) else []
        known = [h for h in (variant_horizon(cfg, n) for n in names) if h is not None]
        return min(known) if known else None

    items = tuple(
        evaluate_one(e, metrics_by_variant,
                     kinds.get(_resolve_variant(e.variant, metrics_by_variant), base) != PAPER,
                     horizon(e))
        for e in expects
    )
    baselines = tuple(sorted({k for k in kinds.values() if k != PAPER}))
    interrupted = tuple(f"{name}: {m.get('reason') or 'no reason given'}"
                        for name, m in metrics_by_variant.items()
                        if isinstance(m, dict) and m.get("status") == "interrupted")
    return Verdict(experiment=cfg.name, items=items, baselines=baselines, interrupted=interrupted)


def write_verdict(path: str | Path, verdict: Verdict, regions: Sequence[dict] = (),
                  horizon: float | None = None) -> Path:
    """Write verdict.json atomically; `regions`: the claim maps' region lines for this
    experiment (`pidexp.orchestration.claim_map.regions_for`), kept under ``regions``;
    `horizon` [s]: the simulated time the runs were judged on (``horizon_s``)."""
    payload = {**verdict.to_dict(), "summary": verdict.summary_lines()}
    if horizon is not None:
        payload["horizon_s"] = horizon
    if regions:
        payload["regions"] = list(regions)
    return write_json_atomic(path, clean(payload))


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        text = f"{value:.4g}"
        return text if any(c in text for c in ".ena") else text + ".0"  # 1.0, not 1
    return str(value)
