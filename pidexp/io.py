"""Atomic file writes: a reader (or a crash) sees the old file or the new one, never half.

`write_text_atomic` is the one writer: a temporary file in the same folder, then
``os.replace``. JSON and CSV are formatted by their libraries and written through it.
"""

from __future__ import annotations

import csv
import io
import json
import os
import secrets
from pathlib import Path
from typing import Any


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write `text` (UTF-8) to `path` via a temporary file beside it and os.replace.

    The file gets the mode every other file gets (0666 less the umask), not mkstemp's 0600.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.parent / f".{path.name}.{secrets.token_hex(6)}.tmp"
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        try:
            os.replace(tmp, path)
        except OSError as exc:  # `path` is at fault (a folder there, say), not the temporary
            raise OSError(exc.errno, exc.strerror, str(path)) from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_json_atomic(path: str | Path, payload: Any) -> Path:
    """`payload` as indented JSON (no NaN: clean it first, `pidexp.analysis.metrics.clean`)."""
    return write_text_atomic(path, json.dumps(payload, indent=2, allow_nan=False) + "\n")


def write_csv_atomic(path: str | Path, rows: list[dict[str, Any]]) -> Path:
    """Rows as CSV, the union of their keys as columns in first-seen order; a None cell is
    blank, a bool 0 / 1, a float its shortest round-trip text (repr)."""
    columns: list[str] = []
    for row in rows:
        columns += [k for k in row if k not in columns]
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, columns, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: _cell(v) for k, v in row.items()})
    return write_text_atomic(path, buffer.getvalue())


def read_csv_rows(path: str | Path) -> list[dict[str, str]]:
    """The rows of a CSV written by `write_csv_atomic` (cells as text)."""
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def _cell(value: Any) -> Any:
    if value is None:
        return ""
    if isinstance(value, bool):
        return int(value)
    if isinstance(value, float):
        return repr(value)
    return value
