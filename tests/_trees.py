"""Helpers shared by the tests: walking nested config data."""

from __future__ import annotations


def key_paths(node, prefix=()):
    """Every (container path, key) in a nested dict/list."""
    if isinstance(node, dict):
        for key, value in node.items():
            yield prefix, key
            yield from key_paths(value, prefix + (key,))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            yield prefix, i
            yield from key_paths(value, prefix + (i,))


def mutate(config, data, junk, steps: int, key_size: int) -> None:
    """Mutate `config` in place 1 to `steps` times, each drawn from hypothesis' `data`: a
    key dropped, an unknown key (text of 1 to `key_size` characters) added with a `junk`
    value, or a value replaced by `junk`."""
    from hypothesis import strategies as st

    for _ in range(data.draw(st.integers(1, steps))):
        paths = list(key_paths(config))
        if not paths:
            break
        parent, key = data.draw(st.sampled_from(paths))
        container = config
        for part in parent:
            container = container[part]
        action = data.draw(st.sampled_from(["drop", "unknown", "junk"]))
        if action == "drop":
            del container[key]
        elif action == "unknown" and isinstance(container, dict):
            container[data.draw(st.text(min_size=1, max_size=key_size))] = data.draw(junk)
        else:
            container[key] = data.draw(junk)
