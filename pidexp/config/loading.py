"""Load experiment configs (a YAML file or a mapping), resolve their variants, dump them."""

from __future__ import annotations

import copy
import os
import stat
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import yaml

from pidexp.config.kinds import check_kind_keys
from pidexp.config.overrides import apply_overrides
from pidexp.config.parsing import _one_line, _validate, parse_yaml
from pidexp.config.schema import _NAME, ExperimentConfig
from pidexp.config.yamltext import MAX_CHARS
from pidexp.errors import ConfigError


def load_config_dict(data: Any, source: str, overrides: Iterable[str] = ()) -> ExperimentConfig:
    """Validate a config mapping (as read from YAML) after applying overrides.

    ``name`` defaults to the stem of source. Every variant is resolved once so that
    its errors are reported now, named ``variants.<name>.<key>``.
    """
    if data is None:
        raise ConfigError(f"{source}: empty config: expected a mapping of config keys")
    if not isinstance(data, dict):
        kind = type(data).__name__
        raise ConfigError(f"{source}: top level is {kind}: expected a mapping of config keys")
    data = apply_overrides(data, overrides)
    if "name" not in data and _NAME.match(Path(source).stem):
        data["name"] = Path(source).stem
    cfg = _validate(data, source)
    _resolve_variants(cfg, source)
    return cfg


def load_config(path: str | Path, overrides: Iterable[str] = (), check_kinds: bool = False
                ) -> ExperimentConfig:
    """Read, override and validate one experiment YAML file. `check_kinds` (the commands
    that start runs from a user's file): refuse controller keys that mean nothing for a
    kind the file or the overrides name (`pidexp.config.kinds`)."""
    path = Path(path)
    try:
        # O_NONBLOCK: opening a FIFO does not wait for a writer (regular files ignore it)
        with open(os.open(path, os.O_RDONLY | os.O_NONBLOCK), "rb") as f:
            if not stat.S_ISREG(os.fstat(f.fileno()).st_mode):
                raise ConfigError(f"{path}: not a regular file")
            data = f.read(MAX_CHARS + 1)
        if len(data) > MAX_CHARS:
            raise ConfigError(f"{path}: larger than a config may be ({MAX_CHARS} bytes)")
        text = data.decode("utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise ConfigError(f"{path}: is a folder, not a config file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read: {_one_line(exc)}") from None
    data = parse_yaml(text, str(path))
    overrides = list(overrides)
    if check_kinds:
        check_kind_keys(data, overrides, str(path))
    return load_config_dict(data, str(path), overrides)


def dump_config(cfg: ExperimentConfig) -> str:
    """Fully resolved YAML that :func:`load_config` reads back to an equal config."""
    return yaml.safe_dump(cfg.model_dump(mode="json"), sort_keys=False, allow_unicode=True)


def _deep_merge(base: dict, overrides: Mapping) -> dict:
    merged = dict(base)
    for key, value in overrides.items():
        if isinstance(value, Mapping) and isinstance(merged.get(key), dict):
            merged[key] = _deep_merge(merged[key], value)
        else:
            merged[key] = copy.deepcopy(value)
    return merged


def _resolve_variants(cfg: ExperimentConfig, source: str) -> dict[str, ExperimentConfig]:
    if not cfg.variants:
        return {"default": cfg}
    base = cfg.model_dump(mode="json")
    base["variants"] = {}
    resolved = {}
    for name, overrides in cfg.variants.items():
        data = _deep_merge(base, overrides)
        data["variant"] = name
        resolved[name] = _validate(data, source, prefix=("variants", name))
    return resolved


def variant_configs(cfg: ExperimentConfig, source: str = "<config>") -> dict[str, ExperimentConfig]:
    """One resolved config per variant (``variants == {}``, ``variant`` set to its name).

    A config without variants yields ``{"default": cfg}``.
    """
    return _resolve_variants(cfg, source)

