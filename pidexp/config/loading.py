"""Load experiment configs (a YAML file or a mapping), resolve their variants, dump them."""

from __future__ import annotations

import copy
import os
import stat
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, Optional

import yaml

from pidexp.config.kinds import check_kind_keys
from pidexp.config.overrides import apply_overrides, check_distinct_keys, check_variant_names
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
    overrides = list(overrides)
    data = apply_overrides(data, overrides)
    if "name" not in data and _NAME.match(Path(source).stem):
        data["name"] = Path(source).stem
    try:
        cfg = _validate(data, source)
    except ConfigError as exc:
        raise _blame_override(exc, source, overrides) from None
    _resolve_variants(cfg, source)
    return cfg


def _blame_override(exc: ConfigError, source: str, overrides: list[str]) -> ConfigError:
    """The error of a value that a ``--set`` gave, named by that ``--set`` (the file did
    not hold it); any other error as it was."""
    text, head = str(exc), f"{source}: "
    if not text.startswith(head):
        return exc
    rest = text[len(head):]
    for item in overrides:  # each key at most once (`check_distinct_keys`)
        key = item.partition("=")[0].strip()
        if rest.startswith((f"{key}:", f"{key}.")):
            return ConfigError(f"--set {item}: {rest}")
    return exc


def load_config(path: str | Path, overrides: Iterable[str] = (), check_kinds: bool = False
                ) -> ExperimentConfig:
    """Read, override and validate one experiment YAML file (and the file it `extends`).
    `check_kinds` (the commands that start runs from a user's file): refuse controller keys
    that mean nothing for a kind the file or the overrides name (`pidexp.config.kinds`)."""
    path = Path(path)
    data = _read_extended(path, ())
    overrides = list(overrides)
    check_distinct_keys(overrides)
    check_variant_names(data, overrides)
    if check_kinds:
        check_kind_keys(data, overrides, str(path))
    return load_config_dict(data, str(path), overrides)


def extended_path(path: str | Path) -> Optional[Path]:
    """The file a config file `extends` (resolved), or None when it extends none."""
    data = _read_yaml(Path(path))
    ref = data.get("extends") if isinstance(data, dict) else None
    return (Path(path).parent / ref).resolve() if isinstance(ref, str) and ref else None


def _read_yaml(path: Path) -> Any:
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
    return parse_yaml(text, str(path))


def _read_extended(path: Path, seen: tuple[Path, ...]) -> Any:
    """A file's YAML; with ``extends: <file>`` (relative to it), that file's config with
    this one's keys merged in: mappings key by key, other values (lists included) replace
    the base's, and ``null`` removes a key of the base (its default applies). The base's
    ``name`` and ``description`` are not inherited."""
    data = _read_yaml(path)
    if not isinstance(data, dict) or "extends" not in data:
        return data
    data = dict(data)
    ref = data.pop("extends")
    if not isinstance(ref, str) or not ref:
        raise ConfigError(f"{path}: extends: {ref!r}: must be the path of a config file")
    base_path = (path.parent / ref).resolve()
    if base_path in seen or base_path == path.resolve():
        raise ConfigError(f"{path}: extends: {ref}: a cycle of extends")
    base = _read_extended(base_path, (*seen, path.resolve()))
    if not isinstance(base, dict):
        raise ConfigError(f"{path}: extends: {ref}: not a mapping of config keys")
    for key in ("name", "description"):
        base.pop(key, None)
    return _extend(base, data)


def _extend(base: dict, data: Mapping) -> dict:
    merged = dict(base)
    for key, value in data.items():
        if value is None:
            merged.pop(key, None)
        elif isinstance(value, Mapping) and isinstance(merged.get(key), dict):
            merged[key] = _extend(merged[key], value)
        else:
            merged[key] = copy.deepcopy(value)
    return merged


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

