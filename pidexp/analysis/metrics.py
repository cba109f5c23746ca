"""Scalar results of one run, computed from its ``timeseries.csv``.

Friction-cone usage (measured in MuJoCo and predicted by the contact QP),
foot slip, falls, task tracking, contact-force prediction error, external
force estimation error, QP failures and timing. Every value is a plain
float / int / bool, ``None`` when the run has no ticks it applies to, or a
dict of those keyed by foot.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pidexp.analysis.threshold import ROUND_OFF_REL
from pidexp.io import write_json_atomic
from pidexp.scenarios import ScenarioMetric

FEET = ("LF", "RF", "LH", "RH")  # = pidexp.model.robot.FEET; not imported to keep this module light
QP_OK = frozenset({"solved", "skipped", "off"})
TRACKED_NORMS = ("fext_hat_norm", "gravity_norm", "f_motion_norm", "gravity_comp")
METRICS_NAME = "metrics.json"
FALL_HEIGHT = 0.25  # [m] torso height above the ground under it that counts as a fall
FALL_TILT_DEG = 45.0  # [deg] torso roll or pitch (from the start's) that counts as a fall
TIMING_KEYS = ("wall_s", "realtime_factor", "loop_realtime_factor", "tick_us_median",
               "qp_us_median")
"""Wall-clock metrics: they differ between reruns of one config; leave them out to compare."""
TIMING_COLUMN_SUFFIX = "_us"  # timeseries.csv columns ending in this are wall-clock timings


def without_timing(metrics: dict[str, Any]) -> dict[str, Any]:
    """`metrics` without TIMING_KEYS: what two runs of one config must agree on exactly."""
    return {k: v for k, v in metrics.items() if k not in TIMING_KEYS}


def column(df: pd.DataFrame, name: str) -> np.ndarray:
    """Column `name` as floats (blank / text -> NaN); all NaN when the column is absent."""
    return (pd.to_numeric(df[name], errors="coerce").to_numpy(dtype=float) if name in df
            else np.full(len(df), np.nan))


def vector(df: pd.DataFrame, prefix: str) -> np.ndarray:
    """Columns ``<prefix>_x/_y/_z`` stacked, (n, 3)."""
    return np.stack([column(df, f"{prefix}_{a}") for a in "xyz"], axis=1)


def flag(df: pd.DataFrame, name: str) -> np.ndarray:
    """0/1 column as bools; blank or absent -> False."""
    return np.nan_to_num(column(df, name), nan=0.0) > 0.5


def finite_max(values: np.ndarray) -> float | None:
    values = values[np.isfinite(values)]
    return float(values.max()) if values.size else None


def finite_min(values: np.ndarray) -> float | None:
    values = values[np.isfinite(values)]
    return float(values.min()) if values.size else None


def finite_p99(values: np.ndarray) -> float | None:
    values = values[np.isfinite(values)]
    return float(np.percentile(values, 99)) if values.size else None


def finite_median(values: np.ndarray) -> float | None:
    values = values[np.isfinite(values)]
    return float(np.median(values)) if values.size else None


def finite_rms(values: np.ndarray) -> float | None:
    values = values[np.isfinite(values)]
    return float(np.sqrt(np.mean(values**2))) if values.size else None


def push_mask(df: pd.DataFrame) -> np.ndarray:
    """Ticks with a non-zero applied external force, (n,) bool."""
    return np.nan_to_num(np.linalg.norm(vector(df, "fext"), axis=1)) > 0.0


def stance_mask(df: pd.DataFrame, foot: str) -> np.ndarray:
    """Ticks where the controller treats `foot` as a stance foot."""
    return flag(df, f"stance_{foot}")


def loaded_mask(df: pd.DataFrame, foot: str) -> np.ndarray:
    """Ticks where `foot` is a stance foot and MuJoCo reports its contact."""
    return stance_mask(df, foot) & flag(df, f"contact_{foot}")


def swing_mask(df: pd.DataFrame) -> np.ndarray:
    """Ticks with a swing leg (non-blank ``swing_leg``)."""
    leg = df["swing_leg"] if "swing_leg" in df else pd.Series([None] * len(df), dtype=object)
    return (leg.notna() & leg.astype(str).str.strip().ne("")).to_numpy()


def runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Maximal runs of True in `mask` as half-open index ranges [start, stop)."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)))


def slide_steps(df: pd.DataFrame, foot: str) -> np.ndarray:
    """(ticks, 3) [m] how far the material point at `foot`'s contact slid in each tick:
    ``slidevel_<foot>`` [m/s] times the tick's period (0 where not logged)."""
    dt = np.diff(column(df, "t"), prepend=np.nan)
    dt[0] = dt[1] if len(dt) > 1 else 0.0
    step = vector(df, f"slidevel_{foot}") * dt[:, None]
    return np.where(np.isfinite(step), step, 0.0)


def stance_slide(df: pd.DataFrame, foot: str) -> np.ndarray:
    """[m] per tick, how far `foot` has slid since the start of its stance phase (the norm
    of the integrated sliding velocity); NaN outside stance."""
    step = slide_steps(df, foot)
    out = np.full(len(df), np.nan)
    for start, stop in runs(stance_mask(df, foot)):
        out[start:stop] = np.linalg.norm(np.cumsum(step[start:stop], axis=0), axis=1)
    return out


def phase_slips(df: pd.DataFrame, foot: str) -> list[float]:
    """[m] the largest slide of `foot` within each of its stance phases, in order."""
    slide = stance_slide(df, foot)
    return [float(slide[start:stop].max()) for start, stop in runs(stance_mask(df, foot))]


def compute_slip(df: pd.DataFrame, foot: str) -> float | None:
    """Largest sliding distance [m] of `foot` within one of its stance phases.

    With `slidevel_<foot>_x/y/z` columns (tangential velocity of the material
    point at the contact [m/s]), the slide is the integral of that velocity from
    the phase's start (`stance_slide`), so a foot sphere that rolls without sliding
    has none. Without them, the contact point's horizontal displacement from where
    the phase began (which counts rolling as slip). None without stance.
    """
    if f"slidevel_{foot}_x" in df.columns:
        return max(phase_slips(df, foot), default=None)
    track = vector(df, f"foot_{foot}")[:, :2]
    worst = None
    for start, stop in runs(stance_mask(df, foot)):
        phase = track[start:stop]
        phase = phase[np.isfinite(phase).all(axis=1)]
        if len(phase):
            slip = float(np.linalg.norm(phase - phase[0], axis=1).max())
            worst = slip if worst is None else max(worst, slip)
    return worst


def cone_metrics(df: pd.DataFrame) -> dict[str, Any]:
    """Friction-cone usage |f_t| / (mu f_n) of stance feet: measured over ticks with
    MuJoCo contact, predicted over the controller's stance ticks; blanks ignored."""
    out: dict[str, Any] = {}
    push = push_mask(df)
    kinds = (("measured", "cone", loaded_mask), ("pred", "cone_pred", stance_mask))
    for kind, prefix, mask in kinds:
        per_foot = {f: column(df, f"{prefix}_{f}")[mask(df, f)] for f in FEET}
        pushed = [column(df, f"{prefix}_{f}")[mask(df, f) & push] for f in FEET]
        pooled = np.concatenate(list(per_foot.values()))
        out[f"cone_max_{kind}"] = finite_max(pooled)
        out[f"cone_p99_{kind}"] = finite_p99(pooled)
        out[f"cone_max_{kind}_push"] = finite_max(np.concatenate(pushed))
        out[f"cone_max_{kind}_foot"] = {f: finite_max(v) for f, v in per_foot.items()}
        out[f"cone_p99_{kind}_foot"] = {f: finite_p99(v) for f, v in per_foot.items()}
        if kind == "measured":  # a sliding contact is at its cone's edge, 1 to round-off
            finite = pooled[np.isfinite(pooled)]
            for key, beyond in (("over", finite > 1.0 + ROUND_OFF_REL),
                                ("edge", finite >= 1.0 - ROUND_OFF_REL)):
                out[f"cone_{key}_fraction"] = float(np.mean(beyond)) if finite.size else None
    return out


def fall_metrics(
    df: pd.DataFrame, fall_height: float, fall_tilt_deg: float, terrain: Any = None
) -> dict[str, Any]:
    """Fall, as the run loop ends a run (`pidexp.orchestration.runner.Simulation.fallen`):
    the base lower than `fall_height` [m] above the ground under it, or its roll or pitch more than
    `fall_tilt_deg` [deg] from the first tick's. `terrain` (a `pidexp.sim.terrain.Terrain`)
    gives the ground under the base; without it, the plane of the feet at the first tick."""
    z0 = column(df, "base_z")[:1]
    feet_z0 = np.array([column(df, f"foot_{f}_z")[0] if len(df) else np.nan for f in FEET])
    ground0 = float(np.nanmean(feet_z0)) if np.isfinite(feet_z0).any() else 0.0
    if terrain is not None:
        xs, ys = column(df, "base_x"), column(df, "base_y")
        ground = terrain.heights(xs, ys)
    else:
        ground = np.full(len(df), ground0)
    height = column(df, "base_z") - ground
    roll, pitch = column(df, "base_roll"), column(df, "base_pitch")
    if len(df):
        roll, pitch = roll - roll[0], pitch - pitch[0]
    tilt = np.degrees(np.maximum(np.abs(roll), np.abs(pitch)))
    too_low = np.nan_to_num(height, nan=np.inf) < fall_height
    fallen = too_low | (np.nan_to_num(tilt) > fall_tilt_deg)
    first = np.flatnonzero(fallen)
    return {
        "fall": bool(first.size),
        "fall_time": float(column(df, "t")[first[0]]) if first.size else None,
        "ground_z0": ground0,
        "base_height0": float(z0[0] - ground[0]) if z0.size and np.isfinite(z0[0]) else None,
        "base_height_min": finite_min(height),
        "tilt_max_deg": finite_max(tilt),
    }


def tracking_metrics(df: pd.DataFrame) -> dict[str, Any]:
    """Torso position error [m] and swing-foot error [m] against their references."""
    err = vector(df, "base") - vector(df, "torso_des")  # (n, 3)
    dev = np.linalg.norm(err, axis=1)
    swinging = swing_mask(df)
    swing_dev = np.linalg.norm(vector(df, "swing") - vector(df, "swing_des"), axis=1)[swinging]
    push = push_mask(df)
    axis = {a: finite_max(np.abs(err[:, i])) for i, a in enumerate("xyz")}
    ratio = axis["y"] / axis["x"] if axis["x"] and axis["y"] is not None else None
    return {
        "torso_dev_max": finite_max(dev),
        "torso_dev_rms": finite_rms(dev),
        "torso_dev_max_axis": axis,
        "torso_dev_ratio_yx": ratio,
        "torso_dev_max_push": finite_max(dev[push]),
        "swing_dev_max": finite_max(swing_dev),
        "swing_dev_max_push": finite_max(np.linalg.norm(
            vector(df, "swing") - vector(df, "swing_des"), axis=1)[swinging & push]),
        "swing_min_height": finite_min(column(df, "swing_z")[swinging]),
        "swing_scrape_ticks": swing_scrape_ticks(df),
    }


SCRAPE_CLEARANCE = 0.01  # [m] target this far from its lift-off point: the foot must be free


def swing_scrape_ticks(df: pd.DataFrame) -> int | None:
    """Ticks where MuJoCo reports contact at the swing foot while its target is more than
    SCRAPE_CLEARANCE from where the lift began (a raised foot touching the ground);
    None without a swing leg."""
    swinging = swing_mask(df)
    if not swinging.any():
        return None
    des = vector(df, "swing_des")
    legs = df["swing_leg"].astype(str).to_numpy()
    count = 0
    for start, stop in runs(swinging):
        leg = legs[start]
        away = np.linalg.norm(des[start:stop] - des[start], axis=1) > SCRAPE_CLEARANCE
        count += int((flag(df, f"contact_{leg}")[start:stop] & away).sum())
    return count


def force_metrics(df: pd.DataFrame) -> dict[str, Any]:
    """Contact-force prediction error [N] and external-force estimation error [N]."""
    error = {f: np.linalg.norm(vector(df, f"grf_pred_{f}") - vector(df, f"grf_{f}"), axis=1)
             for f in FEET}
    pooled = np.concatenate([error[f][loaded_mask(df, f)] for f in FEET])
    push = push_mask(df)
    fext_err = np.linalg.norm(vector(df, "fext_hat") - vector(df, "fext"), axis=1)[push]
    return {
        "grf_pred_error_max": finite_max(pooled),
        "grf_pred_error_rms": finite_rms(pooled),
        "fext_hat_error_rms": finite_rms(fext_err),
        "fext_hat_error_max": finite_max(fext_err),
        "push_ticks": int(push.sum()),
    }


def estimate_metrics(df: pd.DataFrame) -> dict[str, Any]:
    """Fig. 8: estimate vs applied force [N] per target, over the ticks its pushes act:
    the torso estimate F-hat_x against the pushes on ``base`` (``fext_body_base_*``), the
    swing-foot estimate against the pushes on the swing leg's shank; the relative error
    is rms |estimate - applied| / rms |applied|. None without such pushes."""
    out: dict[str, Any] = {}
    legs = df["swing_leg"].astype(str).str.strip() if "swing_leg" in df else ()
    leg = next((x for x in legs if x in FEET), None)
    pairs = {"torso": ("fext_hat", "fext_body_base"),
             "swing": ("fext_hat_swing", f"fext_body_{leg}_SHANK" if leg else None)}
    for name, (estimate, applied) in pairs.items():
        out[f"fext_hat_error_rms_{name}"] = out[f"fext_hat_rel_error_{name}"] = None
        if applied is None or f"{applied}_x" not in df:
            continue
        force = vector(df, applied)
        acting = np.nan_to_num(np.linalg.norm(force, axis=1)) > 0
        if not acting.any():
            continue
        err = np.linalg.norm(vector(df, estimate) - force, axis=1)[acting]
        rms = finite_rms(err)
        size = finite_rms(np.linalg.norm(force, axis=1)[acting])
        out[f"fext_hat_error_rms_{name}"] = rms
        out[f"fext_hat_rel_error_{name}"] = rms / size if rms is not None and size else None
    return out


def qp_metrics(df: pd.DataFrame) -> dict[str, Any]:
    """QP outcomes: failures are statuses other than solved / skipped / off."""
    status = df["qp_status"].dropna().astype(str) if "qp_status" in df else pd.Series([], dtype=str)
    counts = status.value_counts()
    return {
        "qp_failures": int(sum(n for s, n in counts.items() if s not in QP_OK)),
        "qp_status_counts": {str(s): int(n) for s, n in sorted(counts.items())},
    }


def effort_metrics(df: pd.DataFrame) -> dict[str, Any]:
    """Base-row torque residual [N, Nm], force-norm terms of Fig. 5 and timing [us]."""
    out: dict[str, Any] = {
        "tau_base_norm_max": finite_max(column(df, "tau_base_norm")),
        "tick_us_median": finite_median(column(df, "tick_us")),
        "qp_us_median": finite_median(column(df, "qp_us")),
    }
    for name in TRACKED_NORMS:
        values = column(df, name)
        out[f"{name}_max"] = finite_max(values)
        out[f"{name}_final"] = float(values[-1]) if len(values) else None
        out[f"{name}_initial"] = float(values[0]) if len(values) else None
    return out


def compute_metrics(
    df: pd.DataFrame, cfg: Any = None, fall_height: float = FALL_HEIGHT,
    fall_tilt_deg: float = FALL_TILT_DEG, extra: Sequence[ScenarioMetric] = (),
) -> dict[str, Any]:
    """All metrics of one run from its timeseries (see the module docstring).

    `cfg` (the run's resolved config, optional) adds ``duration_planned`` [s] and
    ``completed`` (the ticks reach ``cfg.duration`` to within 1.5 control periods).
    `extra`: the metrics the run's scenario declares (`pidexp.scenarios.scenario_metrics`).
    """
    t = column(df, "t")
    metrics: dict[str, Any] = {
        "ticks": int(len(df)),
        "duration": float(t[-1] - t[0]) if len(t) else 0.0,
        "t_end": float(t[-1]) if len(t) else None,
    }
    for part in (cone_metrics, tracking_metrics, force_metrics, estimate_metrics, qp_metrics,
                 effort_metrics):
        metrics.update(part(df))
    terrain = None
    if getattr(cfg, "terrain", None) is not None:
        from pidexp.sim.terrain import Terrain  # lazy: MuJoCo only for runs on terrain (start-up)

        terrain = Terrain.from_config(cfg.terrain)
    metrics.update(fall_metrics(df, fall_height, fall_tilt_deg, terrain))
    slip = {foot: compute_slip(df, foot) for foot in FEET}
    metrics["slip_foot"] = slip
    metrics["slip_max"] = max((s for s in slip.values() if s is not None), default=None)
    for scenario_metric in extra:  # the scenario's own (pidexp.scenarios), e.g. the walk's
        metrics.update(scenario_metric(df, cfg, metrics["fall"]))
    planned = getattr(cfg, "duration", None)
    if planned is not None:  # the last tick's row is logged at its start: it ends a period on
        period = cfg.control.dt if hasattr(cfg, "control") else float(np.median(np.diff(t)))
        metrics["duration_planned"] = float(planned)
        metrics["completed"] = bool(len(t)) and t[-1] + period >= planned - 0.5 * period
    return clean(metrics)


def clean(value: Any) -> Any:
    """JSON-safe copy: numpy scalars -> Python, NaN / inf -> None, recursively."""
    if isinstance(value, dict):
        return {str(k): clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [clean(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


def write_metrics(
    path: str | Path, metrics: dict[str, Any], status: str = "complete", reason: str | None = None
) -> Path:
    """Write metrics.json atomically, with the run's `status` ("complete" or why not) first."""
    payload = {"status": status, "reason": reason, **_without_status(metrics)}
    return write_json_atomic(path, clean(payload))


def _without_status(metrics: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in metrics.items() if k not in ("status", "reason")}


def load_metrics(run_dir: str | Path) -> dict[str, Any]:
    """metrics.json of a run folder; a missing or unreadable file gives a dict whose
    ``status`` says so (never raises), so a verdict can report the variant as missing."""
    path = Path(run_dir) / METRICS_NAME
    if not path.is_file():
        return {"status": "missing", "reason": f"no {METRICS_NAME} in {run_dir}"}
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        problem = None if isinstance(data, dict) else "not a JSON object"
    except (OSError, ValueError) as exc:  # ValueError: bad JSON, bad UTF-8
        problem = "bad JSON: " * isinstance(exc, json.JSONDecodeError) + " ".join(str(exc).split())
    return data if problem is None else {"status": "unreadable", "reason": f"{path}: {problem}"}
