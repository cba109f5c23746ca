"""Data -> a validated config, and every validation problem as one line
``<file>: <dotted.key>: <bad value>: <what is allowed>`` (a `pidexp.errors.ConfigError`).

YAML text itself is read by `pidexp.config.yamltext` (re-exported here as `parse_yaml`)."""

from __future__ import annotations

import difflib
import re
import types
import typing
from collections.abc import Iterable, Mapping, Sequence
from typing import Annotated, Any

from pydantic import BaseModel, ValidationError

from pidexp.config.schema import ExperimentConfig
from pidexp.config.yamltext import one_line as _one_line
from pidexp.config.yamltext import parse_yaml  # noqa: F401 (re-exported)
from pidexp.errors import ConfigError
from pidexp.fields import _Problem

_PLAIN_KEY = re.compile(r"[A-Za-z0-9_-]+\Z")


# ----------------------------------------------------------------------------- errors


def _unwrap(tp: Any) -> Any:
    """The model / container type behind Annotated and Optional annotations."""
    while True:
        origin = typing.get_origin(tp)
        if origin is Annotated:
            tp = typing.get_args(tp)[0]
        elif origin in (typing.Union, types.UnionType):
            args = [a for a in typing.get_args(tp) if a is not type(None)]
            tp = args[0]
        else:
            return tp


def _is_model(tp: Any) -> bool:
    return isinstance(tp, type) and issubclass(tp, BaseModel)


def _schema_at(path: Iterable[Any]) -> Any:
    """Schema type at a data path; ``variants.<name>`` continues at the root."""
    tp: Any = ExperimentConfig
    parts = list(path)
    if len(parts) >= 2 and parts[0] == "variants":
        parts = parts[2:]
    for part in parts:
        tp = _unwrap(tp)
        if _is_model(tp):
            tp = tp.model_fields[part].annotation
        elif typing.get_origin(tp) in (list, tuple):
            tp = typing.get_args(tp)[0]
        elif typing.get_origin(tp) is dict:
            tp = typing.get_args(tp)[1]
        else:
            return None
    return _unwrap(tp)


def _dotted(parts: Iterable[Any]) -> str:
    """A key path for messages; odd keys (spaces, line breaks, ...) are quoted."""
    return ".".join(str(p) if _PLAIN_KEY.match(str(p)) else repr(str(p)) for p in parts)


def _unknown_key(key: Any, model: Any) -> str:
    fields = sorted(model.model_fields) if _is_model(model) else []
    close = difflib.get_close_matches(str(key), fields, n=1)
    hint = f"did you mean '{close[0]}'?" if close else "allowed: " + ", ".join(fields)
    return f"unknown key {str(key)!r} ({hint})"


_ALLOWED = {
    "greater_than": "must be > {gt}",
    "greater_than_equal": "must be >= {ge}",
    "less_than": "must be < {lt}",
    "less_than_equal": "must be <= {le}",
    "literal_error": "must be one of {expected}",
    "finite_number": "must be a finite number",
    "float_type": "must be a number",
    "int_type": "must be an integer",
    "bool_type": "must be true or false",
    "string_type": "must be a string",
    "string_too_short": "must not be empty",
    "list_type": "must be a list",
    "tuple_type": "must be a list",
    "dict_type": "must be a mapping",
    "model_type": "must be a mapping",
    "model_attributes_type": "must be a mapping",
    "too_short": "must have at least {min_length} items",
    "too_long": "must have at most {max_length} items",
    "union_tag_invalid": "must take one of these forms: {expected_tags}",
}


def _show(value: Any) -> str:
    return _one_line(repr(value), 60)


def _places(loc: Sequence[Any]) -> tuple:
    """The keys and indices of a pydantic error location, without its own tags
    (``[key]``, ``<...>`` validator names)."""
    return tuple(p for p in loc if p != "[key]" and not str(p).startswith("<"))


def _format(source: str, err: Mapping[str, Any], prefix: tuple = ()) -> str:
    loc = _places(err["loc"])
    kind, ctx = err["type"], err.get("ctx") or {}
    exc = ctx.get("error")
    if isinstance(exc, _Problem):
        parts = exc.path if isinstance(exc.path, tuple) else tuple(exc.path.split("."))
        path = _dotted(prefix + loc + parts)
        return f"{source}: {path}: {_show(exc.value)}: {exc.allowed}"
    if kind == "extra_forbidden":  # the last place is the user's key, whatever its text
        key, parent = err["loc"][-1], _places(err["loc"][:-1])
        return f"{source}: {_dotted(prefix + parent + (key,))}: {_unknown_key(key, _schema_at(parent))}"
    path = _dotted(prefix + loc) or "<top level>"
    if kind == "missing":
        return f"{source}: {path}: missing: required key"
    if kind == "value_error":
        allowed = str(exc) if exc is not None else err["msg"]
    elif kind in _ALLOWED:
        try:
            allowed = _ALLOWED[kind].format(**ctx)
        except (KeyError, IndexError):
            allowed = err["msg"]
    else:
        allowed = err["msg"][:1].lower() + err["msg"][1:]
    return f"{source}: {path}: {_show(err.get('input'))}: {allowed}"


def _validate(data: Any, source: str, prefix: tuple = ()) -> ExperimentConfig:
    try:
        return ExperimentConfig.model_validate(data)
    except ValidationError as exc:
        errors = exc.errors()
        more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
        raise ConfigError(_format(source, errors[0], prefix) + more) from None

