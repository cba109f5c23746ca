"""When a study's run "holds": the rule a study declares (`sweep.holds`), used for
sweep.csv's `holds` column, the study's plot and the report's count.

- ``standing`` (the default, the standing studies' rule): the run completes, the robot
  does not fall and no stance foot slides `HOLD_SLIP` (3 mm) or more.
- ``claims``: the run completes, the robot does not fall and every claim of the study
  (its `expect:`) holds at the run's grid point: none fails or is left unjudged. For a
  study whose claims are not the standing one (a walk over blocks slides more than 3 mm
  by design; its claims bound how many stance phases slide more than 1 cm).
"""

from __future__ import annotations

from typing import Any, Optional

HOLD_SLIP = 0.003  # [m] the standing rule's bound on slip_max
RULES = ("standing", "claims")
RULE_TEXT = {"standing": "no fall, slip < 3 mm",
             "claims": "no fall and every claim of the study holds"}


def run_holds(rule: str, metrics: dict[str, Any], claims: dict[str, Any]) -> Optional[bool]:
    """Whether one run holds by `rule`; None when it has not completed (or, by
    ``claims``, its point is not judged yet). `claims`: the point's
    `Verdict.claim_columns()` (`claims_failed`, `claims_missing`: 1-based numbers)."""
    if metrics.get("status") != "complete":
        return None
    standing = bool(metrics.get("completed") and not metrics.get("fall"))
    if rule == "standing":
        return standing and (metrics.get("slip_max") or 0.0) < HOLD_SLIP
    if claims.get("claims") is None:
        return None
    return standing and not claims.get("claims_failed") and not claims.get("claims_missing")


def failed_claim_metrics(row: dict[str, Any], expect) -> set[str]:
    """The metrics of the claims a sweep.csv row's point fails or leaves unjudged."""
    numbers = f"{row.get('claims_failed') or ''} {row.get('claims_missing') or ''}".split()
    return {expect[int(n) - 1].metric for n in numbers if 0 < int(n) <= len(expect)}
