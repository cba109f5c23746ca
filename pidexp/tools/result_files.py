"""The files `pidexp report` reads, each read whole or not at all.

A results file that cannot be read (bad JSON, bad UTF-8, a CSV cut short or with a
malformed row) is never shown in part as if it were whole: the reader returns it as
`Unreadable` (the file and why), the report says so in its section and the command
prints one line per file on stderr (`pidexp report --check` then exits 2).

Every file of a results folder is written whole (`pidexp.io.write_text_atomic`), so
a short one was cut or written over by something else.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any, NamedTuple

SWEEP_REQUIRED = ("point", "variant", "status")  # columns every sweep.csv row has


class Unreadable(NamedTuple):
    path: Path
    why: str

    def line(self) -> str:
        return f"{self.path}: unreadable: {self.why}"


def _one_line(text: Any) -> str:
    return " ".join(str(text).split())


def read_text(path: Path) -> str | Unreadable:
    """A file's UTF-8 text, or why it cannot be read."""
    try:
        return path.read_bytes().decode("utf-8")
    except OSError as exc:
        return Unreadable(path, _one_line(exc.strerror or exc))
    except UnicodeDecodeError as exc:
        return Unreadable(path, f"not UTF-8 text (byte {exc.start})")


def read_json_object(path: Path) -> dict | Unreadable:
    """A JSON object (metrics.json, verdict.json, regions.json), or why not."""
    text = read_text(path)
    if isinstance(text, Unreadable):
        return text
    try:
        data = json.loads(text)
    except ValueError as exc:  # a truncated file: "Expecting ',' delimiter: line 19 ..."
        return Unreadable(path, f"bad JSON: {_one_line(exc)}")
    return data if isinstance(data, dict) else Unreadable(path, "not a JSON object")


def read_sweep_rows(path: Path) -> list[dict[str, str]] | Unreadable:
    """The rows of a sweep.csv (cells as text), or why not: every row has the header's
    fields and the file ends with a line end (`pidexp.io.write_csv_atomic` writes both)."""
    text = read_text(path)
    if isinstance(text, Unreadable):
        return text
    if not text:
        return Unreadable(path, "empty")
    if not text.endswith("\n"):
        return Unreadable(path, "cut: its last line has no line end")
    try:
        table = list(csv.reader(io.StringIO(text, newline=""), strict=True))
    except csv.Error as exc:
        return Unreadable(path, f"malformed CSV: {_one_line(exc)}")
    header, body = table[0], table[1:]
    missing = [c for c in SWEEP_REQUIRED if c not in header]
    if missing:
        return Unreadable(path, f"no column {', '.join(missing)} in its header")
    if not body:  # pidexp writes every run of the plan, pending ones too, from the start
        return Unreadable(path, "no rows: cut after its header")
    for number, row in enumerate(body, 2):
        if len(row) != len(header):
            return Unreadable(path, f"line {number} has {len(row)} fields, the header "
                                    f"{len(header)}")
    return [dict(zip(header, row)) for row in body]


def read_config(folder: Path) -> dict | Unreadable:
    """A results folder's config.yaml as plain YAML (an older run's config may not validate
    against today's schema), or why not."""
    import yaml  # lazy: `pidexp report` only

    path = folder / "config.yaml"
    text = read_text(path)
    if isinstance(text, Unreadable):
        return text
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        return Unreadable(path, f"bad YAML: {_one_line(exc)}")
    return data if isinstance(data, dict) else Unreadable(path, "not a mapping")


def plain_config(folder: Path) -> dict:
    """`read_config`, {} when there is none or it cannot be read (what only describes a
    folder: its description, a comparison's grid)."""
    data = read_config(folder)
    return {} if isinstance(data, Unreadable) else data


def read_study_config(folder: Path) -> dict | Unreadable:
    """A study's `read_config`, or why not: its `sweep` block says the study's hold rule,
    grid and plot, so a file without one (cut, or not a study's config) is unreadable, not
    a study with the default rule."""
    data = read_config(folder)
    if isinstance(data, Unreadable) or isinstance(data.get("sweep"), dict):
        return data
    return Unreadable(folder / "config.yaml", "no sweep block (cut, or not a study's config)")
