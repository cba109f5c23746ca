"""``--set dotted.key=value`` overrides, applied to a config mapping before validation."""

from __future__ import annotations

import copy
import difflib
import typing
from collections.abc import Iterable
from typing import Any

from pydantic import TypeAdapter

from pidexp.config.parsing import (
    _dotted,
    _is_model,
    _schema_at,
    _show,
    _unknown_key,
    parse_yaml,
)
from pidexp.errors import ConfigError


def _parse_override(item: str) -> tuple[list[str], Any]:
    key, sep, text = item.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ConfigError(f"--set {item!r}: expected dotted.key=value")
    parts = key.split(".")
    if any(p == "" for p in parts):
        raise ConfigError(f"--set {item!r}: empty part in key {key!r}")
    return parts, parse_yaml(text, f"--set {key}")


def check_distinct_keys(overrides: Iterable[str]) -> None:
    """Refuse two ``--set`` of one key, or of a key and a key inside it (``controller=...``
    and ``controller.mu=...``): which one counts would depend on their order."""
    seen: dict[tuple[str, ...], str] = {}
    for item in overrides:
        parts = tuple(_parse_override(item)[0])
        for other, earlier in seen.items():
            if other == parts:
                raise ConfigError(f"--set {'.'.join(parts)}: given twice ({earlier}, {item})")
            short, long = sorted((other, parts), key=len)
            if long[:len(short)] == short:
                raise ConfigError(f"--set {'.'.join(long)}: inside --set {'.'.join(short)}, "
                                  f"which is also given ({earlier}, {item}): give one of them")
        seen[parts] = item


def check_variant_names(data: Any, overrides: Iterable[str]) -> None:
    """Refuse a ``--set variants.<name>...`` of a variant the config (`data`, the file's
    mapping) does not have: `apply_overrides` would add it, and a misspelt name would run
    as a new variant beside the one meant. A new variant is given in the YAML, or with
    the whole mapping (``--set variants={...}``)."""
    variants = data.get("variants") if isinstance(data, dict) else None
    names = [str(n) for n in variants] if isinstance(variants, dict) else []
    for item in overrides:
        parts = _parse_override(item)[0]
        if len(parts) < 2 or parts[0] != "variants" or parts[1] in names:
            continue
        close = difflib.get_close_matches(parts[1], names, n=1)
        raise ConfigError(
            f"--set {item}: variants.{parts[1]}: not a variant of the config (its variants: "
            f"{', '.join(names) or 'none'}{f'; did you mean {close[0]!r}?' if close else ''}); "
            "a new variant is given in the YAML or by --set variants={...}")


def apply_overrides(data: dict, overrides: Iterable[str]) -> dict:
    """Apply ``dotted.key=value`` overrides (values parsed as YAML) to a copy of data.

    Integer parts index lists (``disturbances.0.force=[0,80,0]``; the index one past
    the end appends an item); ``variants.<name>.<key>`` sets a key of a variant.
    A key that is not in the schema is a :class:`ConfigError`.
    """
    data = copy.deepcopy(data)
    for item in overrides:
        parts, value = _parse_override(item)
        if parts[0] == "variant":  # a resolved variant's own name (`variant_configs`)
            raise ConfigError(f"--set {item}: variant: set for each of the config's variants; "
                              "run one of them with --variant NAME")
        node: Any = data
        for i, part in enumerate(parts):
            here = ".".join(parts[:i]) or "<top level>"
            last = i == len(parts) - 1
            if isinstance(node, list):
                if not part.isdigit() or int(part) > len(node):
                    raise ConfigError(
                        f"--set {item}: {here} is a list of {len(node)}: "
                        f"'{part}' must be an index 0..{len(node)} ({len(node)} appends an item)"
                    )
                index = int(part)
                if index == len(node):
                    node.append({})
                if last:
                    node[index] = value
                else:
                    node = node[index]
                continue
            if not isinstance(node, dict):
                raise ConfigError(f"--set {item}: {here} is {_show(node)}, not a mapping")
            schema = _schema_at(parts[:i])
            in_variant_names = i == 1 and parts[0] == "variants"
            if _is_model(schema) and part not in schema.model_fields:
                key = _dotted(parts[: i + 1])
                raise ConfigError(f"--set {item}: {key}: {_unknown_key(part, schema)}")
            if not _is_model(schema) and not in_variant_names:
                raise ConfigError(f"--set {item}: {here} has no key '{part}'")
            if last:
                node[part] = value
                continue
            if node.get(part) is None:
                node[part] = _missing_container(data, parts[: i + 1])
            node = node[part]
    return data


def _missing_container(data: dict, path: list[str]) -> Any:
    """What an override writes into a missing key: lists start from their default.

    Inside ``variants.<name>`` the base config's list is the default.
    """
    schema = _schema_at(path)
    if typing.get_origin(schema) not in (list, tuple):
        return {}
    if path[0] == "variants" and len(path) > 2:
        try:
            return copy.deepcopy(_get(data, path[2:]))
        except (KeyError, IndexError, TypeError, ValueError):
            path = path[2:]
    parent = _schema_at(path[:-1])
    if _is_model(parent):
        field = parent.model_fields[path[-1]]
        if not field.is_required():
            default = field.get_default(call_default_factory=True)
            return TypeAdapter(field.annotation).dump_python(default, mode="json")
    return []


def _get(node: Any, path: list[str]) -> Any:
    for part in path:
        node = node[int(part)] if isinstance(node, list) else node[part]
    return node

