"""Derived configs: one variant, a subset of variants, another duration, the CI horizon."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from pidexp.config.loading import load_config_dict, variant_configs
from pidexp.config.parsing import _show
from pidexp.config.schema import ExperimentConfig
from pidexp.errors import ConfigError, ExperimentError
from pidexp.sim.pushes import all_disturbances


def select_variant(cfg: ExperimentConfig, name: str) -> ExperimentConfig:
    """The resolved config of one variant; ExperimentError lists the available ones."""
    configs = variant_configs(cfg)
    if name not in configs:
        raise ExperimentError(
            f"{cfg.name}: no variant '{name}' (available: {', '.join(configs)})"
        )
    return configs[name]


def beyond_horizon(at: float, horizon: float) -> bool:
    """Whether an event at `at` [s] lies beyond a run of `horizon` [s]: at or after its end
    (a push starting on the run's last instant never acts). The one rule for the pushes a
    shorter run drops, the claims it does not judge and the notes that count them."""
    return at >= horizon


def with_duration(cfg: ExperimentConfig, duration: float) -> ExperimentConfig:
    """The config with a new duration [s]; pushes starting beyond it are dropped.

    Variants' own ``duration`` overrides are removed and their ``disturbances``
    overrides filtered the same way, so every variant runs the new horizon (seeded
    ``random_pushes`` stay as they are: those beyond the horizon never start). A claim
    about a variant that loses pushes (listed or random) is a claim about them: unless it
    states its own ``after``, it gets the start of the first push beyond the horizon of
    its variant (or the `other` variant it compares with), so a shorter horizon leaves it
    not judged (`pidexp.analysis.verdict`) instead of judging a push that did not happen.
    A ``whole_run`` claim gets ``after`` = the config's own duration when the new one is
    shorter: it is judged at full length only.
    """
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0):
        raise ConfigError(f"duration: {_show(duration)}: must be a finite number > 0")

    def keep(pushes: Any) -> Any:
        if not isinstance(pushes, list):
            return pushes
        return [p for p in pushes
                if not (isinstance(p, dict) and beyond_horizon(p.get("start", 0), duration))]

    beyond = dropped_pushes(cfg, duration)
    data = cfg.model_dump(mode="json")
    for claim in data["expect"]:
        if claim.get("after") is not None:
            continue
        if claim.get("whole_run"):
            claim["after"] = cfg.duration if duration < cfg.duration else None
            continue
        names = [claim["variant"]] if claim["variant"] else list(beyond)
        names += [claim["other"]] if claim["other"] else []
        starts = [start for name in names for start in beyond.get(name, ())]
        claim["after"] = min(starts) if starts else None
    data["duration"] = duration
    data["disturbances"] = keep(data["disturbances"])
    data["render"]["times"] = kept_times(cfg.render.times, duration)  # snapshots beyond it
    for overrides in data["variants"].values():
        overrides.pop("duration", None)
        if "disturbances" in overrides:
            overrides["disturbances"] = keep(overrides["disturbances"])
        render = overrides.get("render")
        if isinstance(render, dict) and isinstance(render.get("times"), list):
            render["times"] = kept_times(render["times"], duration)
    return load_config_dict(data, f"{cfg.name} (duration {duration})")


def kept_times(times: Sequence[Any], horizon: float) -> list[Any]:
    """The snapshot times [s] a run of `horizon` reaches (the others are dropped, and said:
    `pidexp.orchestration.experiment.horizon_notes`)."""
    return [t for t in times if not (isinstance(t, (int, float)) and t > horizon * (1 + 1e-9))]


def dropped_pushes(cfg: ExperimentConfig, horizon: float) -> dict[str, list[float]]:
    """Per variant, the starts [s] of its pushes (listed and random) beyond `horizon`."""
    return {name: sorted(p.start for p in all_disturbances(variant)
                         if beyond_horizon(p.start, horizon))
            for name, variant in variant_configs(cfg).items()}


def quick(cfg: ExperimentConfig) -> ExperimentConfig:
    """The config at the short CI horizon ``ci.duration`` (see :func:`with_duration`)."""
    return with_duration(cfg, cfg.ci.duration)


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
