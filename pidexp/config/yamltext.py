"""YAML text -> plain data, within limits that keep a small hostile input from hanging pidexp.

Safe YAML (libyaml's parser where PyYAML has it), YAML 1.2 floats (``1e-10`` is a
number), merge keys (``<<: *common``), no duplicate keys (checked in linear time), and
limits checked before anything large is built:

- `MAX_CHARS`: the text of one config file or one ``--set`` / ``--grid`` value;
- `MAX_DEPTH`: nesting of lists and mappings (scanned from the parser's events, which
  need no recursion, before the recursive composer runs);
- `MAX_NODES` values and `MAX_DEPTH` levels once every alias is expanded (aliases make
  shared objects, so a 480-byte "billion laughs" is small in memory, but anything that
  walks it, a copy, an error message, validation, walks every expansion). Within the
  limits the data is returned as a tree: an alias is a copy of its anchor.

Every problem is one `ConfigError` line naming the source.
"""

from __future__ import annotations

import re
from typing import Any

import yaml

from pidexp.errors import ConfigError

MAX_CHARS = 256 * 1024  # the shipped configs are a few kB; libyaml reads 256 kB in < 1 s
MAX_DEPTH = 32  # the deepest shipped key (a variant's 6 x 6 gain matrix) is at depth 6
MAX_NODES = 100_000  # values after alias expansion (a config, a sweep grid: a few thousand)

_Base = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_MERGE = "tag:yaml.org,2002:merge"
_OPEN = (yaml.SequenceStartEvent, yaml.MappingStartEvent)
_CLOSE = (yaml.SequenceEndEvent, yaml.MappingEndEvent)


class _Loader(_Base):
    """Safe YAML with YAML 1.2 floats, merge keys and no duplicate keys."""

    def construct_mapping(self, node, deep=False):
        seen: set = set()
        for key_node, _ in node.value:
            if key_node.tag == _MERGE:
                continue
            key = self.construct_object(key_node, deep=True)
            try:
                repeated = key in seen
                seen.add(key)
            except TypeError:  # unhashable: the base class refuses it with its own message
                continue
            if repeated:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r}", key_node.start_mark
                )
        return super().construct_mapping(node, deep=deep)  # merges `<<` keys (flatten_mapping)


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+$"),
    list("-+0123456789."),
)


def parse_yaml(text: str, source: str) -> Any:
    """YAML text -> data (safe, within the limits above); ConfigError naming `source`."""
    if len(text) > MAX_CHARS:
        raise ConfigError(
            f"{source}: {len(text)} characters: more than a config may have ({MAX_CHARS})"
        )
    try:
        _check_depth(text, source)
        data = yaml.load(text, Loader=_Loader)  # noqa: S506 (a SafeLoader subclass)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1})" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise ConfigError(f"{source}: not valid YAML{where}: {one_line(problem)}") from None
    except (ValueError, OverflowError) as exc:  # e.g. an integer of 5000 digits, a bad date
        raise ConfigError(f"{source}: not valid YAML: {one_line(exc)}") from None
    _check_nodes(data, source)
    return _unshared(data)


def _check_depth(text: str, source: str) -> None:
    loader = _Base(text)
    depth = 0
    try:
        while loader.check_event():
            event = loader.get_event()
            if isinstance(event, _OPEN):
                depth += 1
                if depth > MAX_DEPTH:
                    line = event.start_mark.line + 1 if event.start_mark else "?"
                    raise ConfigError(
                        f"{source}: nested deeper than {MAX_DEPTH} lists / mappings (line {line})"
                    )
            elif isinstance(event, _CLOSE):
                depth -= 1
    finally:
        loader.dispose()


def _children(value: Any) -> Any:
    if isinstance(value, dict):
        return value.values()
    return value if isinstance(value, (list, tuple)) else ()


def _check_nodes(data: Any, source: str) -> None:
    """Refuse data with more than MAX_NODES values, or nested deeper than MAX_DEPTH, once
    aliases are expanded, and an alias inside itself. Sizes and depths are memoised per
    shared container: the walk is linear in the text, not in the expansion."""
    sizes: dict[int, tuple[int, int]] = {}  # id -> (values, depth) of a counted container
    open_: set[int] = set()  # containers whose children are being counted
    stack: list[tuple[Any, bool]] = [(data, False)]
    while stack:
        value, counted = stack.pop()
        key = id(value)
        if counted:
            below = [sizes.get(id(c), (1, 0)) for c in _children(value)]
            size = 1 + sum(n for n, _ in below)
            depth = 1 + max((d for _, d in below), default=0)
            if size > MAX_NODES:
                raise ConfigError(
                    f"{source}: more than {MAX_NODES} values once its aliases (*name) are "
                    "expanded: too large for a config"
                )
            if depth > MAX_DEPTH:
                raise ConfigError(
                    f"{source}: nested deeper than {MAX_DEPTH} lists / mappings once its "
                    "aliases (*name) are expanded"
                )
            sizes[key] = (size, depth)
            open_.discard(key)
            continue
        if key in sizes or not isinstance(value, (dict, list, tuple)):
            continue
        if key in open_:
            raise ConfigError(f"{source}: an alias (*name) refers to a value that contains it")
        open_.add(key)
        stack.append((value, True))
        stack.extend((c, False) for c in _children(value) if id(c) not in sizes)


def _unshared(value: Any) -> Any:
    """A copy in which no two places share a list or mapping (an alias is a copy of its
    anchor, so that changing one place, e.g. by ``--set``, leaves the other as written)."""
    if isinstance(value, dict):
        return {k: _unshared(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_unshared(v) for v in value]
    if isinstance(value, tuple):
        return tuple(_unshared(v) for v in value)
    return value


def one_line(text: Any, limit: int = 200) -> str:
    """`text` on one line, at most `limit` characters."""
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."
