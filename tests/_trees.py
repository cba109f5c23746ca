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
