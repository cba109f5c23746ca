"""Derived configs: one variant, a subset of variants, another duration, the CI horizon."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from pidexp.config.loading import load_config_dict, variant_configs
from pidexp.config.parsing import _show
from pidexp.config.schema import ExperimentConfig
from pidexp.errors import ConfigError, ExperimentError


def select_variant(cfg: ExperimentConfig, name: str) -> ExperimentConfig:
    """The resolved config of one variant; ExperimentError lists the available ones."""
    configs = variant_configs(cfg)
    if name not in configs:
        raise ExperimentError(
            f"{cfg.name}: no variant '{name}' (available: {', '.join(configs)})"
        )
    return configs[name]


def with_duration(cfg: ExperimentConfig, duration: float) -> ExperimentConfig:
    """The config with a new duration [s]; pushes starting at or after it are dropped.

    Variants' own ``duration`` overrides are removed and their ``disturbances``
    overrides filtered the same way, so every variant runs the new horizon. A claim
    about a variant that loses pushes is a claim about them: unless it states its own
    ``after``, it gets the start of the first push dropped from its variant (or the
    `other` variant it compares with), so a shorter horizon leaves it not judged
    (`pidexp.analysis.verdict`) instead of judging a push that did not happen.
    """
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0):
        raise ConfigError(f"duration: {_show(duration)}: must be a finite number > 0")

    def keep(pushes: Any) -> Any:
        if not isinstance(pushes, list):
            return pushes
        return [p for p in pushes if not (isinstance(p, dict) and p.get("start", 0) >= duration)]

    data = cfg.model_dump(mode="json")
    for claim in data["expect"]:
        if claim.get("after") is None:
            names = [claim["variant"]] + ([claim["other"]] if claim["other"] else [])
            dropped = [p.get("start", 0) for name in names for p in _pushes_of(data, name)
                       if p.get("start", 0) >= duration]
            claim["after"] = min(dropped) if dropped else None
    data["duration"] = duration
    data["disturbances"] = keep(data["disturbances"])
    for overrides in data["variants"].values():
        overrides.pop("duration", None)
        if "disturbances" in overrides:
            overrides["disturbances"] = keep(overrides["disturbances"])
    return load_config_dict(data, f"{cfg.name} (duration {duration})")


def _pushes_of(data: dict[str, Any], variant: str | None) -> list:
    """The pushes a variant runs (its own ``disturbances`` override, else the config's)."""
    changes = data["variants"].get(variant) if variant is not None else None
    pushes = changes.get("disturbances") if isinstance(changes, dict) else None
    pushes = data["disturbances"] if pushes is None else pushes
    return [p for p in pushes if isinstance(p, dict)] if isinstance(pushes, list) else []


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
