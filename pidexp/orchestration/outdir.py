"""An output folder that can be written, checked before anything is simulated or written."""

from __future__ import annotations

import json
import os
from collections.abc import Collection, Mapping
from pathlib import Path
from typing import Any

from pidexp.config.yamltext import parse_yaml
from pidexp.errors import ConfigError, ExperimentError

NAME_MAX, PATH_MAX = 255, 4096  # when the filesystem does not say (pathconf)
ROOM = 300  # [bytes] below the folder: '<variant>/<file>' or '<grid point>/<variant>/<file>'


def check_output_folder(folder: str | Path) -> None:
    """Raise ExperimentError (one line) for a folder pidexp cannot write its results into:
    an existing file (or device, e.g. /dev/null), a path through a file, a name longer than
    the filesystem allows, a read-only filesystem or a folder without write permission."""
    path = Path(folder)
    name_max = _pathconf(Path("."), "PC_NAME_MAX", NAME_MAX)
    for part in path.parts:
        if len(os.fsencode(part)) > name_max:
            raise ExperimentError(
                f"{str(path)[:40]}...: the name {part[:24]!r}... is longer than the "
                f"filesystem allows ({name_max} bytes)"
            )
    if path.exists() and not path.is_dir():
        raise ExperimentError(f"{path}: exists and is not a folder")
    ancestor = path.absolute()
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise ExperimentError(f"{path}: {ancestor} is a file, not a folder")
    path_max = _pathconf(ancestor, "PC_PATH_MAX", PATH_MAX)
    if len(os.fsencode(str(path.absolute()))) + ROOM > path_max:
        raise ExperimentError(f"{path}: the path is too long for the files below it "
                              f"(the filesystem allows {path_max} bytes)")
    try:
        read_only = bool(os.statvfs(ancestor).f_flag & os.ST_RDONLY)
    except OSError:
        read_only = False
    if read_only:
        raise ExperimentError(f"{path}: cannot write in {ancestor}: read-only filesystem")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise ExperimentError(f"{path}: cannot write in {ancestor}: permission denied")


def check_experiment_folder(folder: str | Path, name: str) -> None:
    """Raise ExperimentError (one line) when `folder` holds the results of another
    experiment than `name` (its config.yaml names another): a folder never mixes two
    experiments' runs. A sweep's folder (with its sweep.csv) is refused too, and a folder
    in one (a grid point's: its runs are the sweep's, which its sweep.csv describes)."""
    _check_folder(folder, name, "experiment", foreign=("sweep", "sweep.csv"))
    parent = Path(folder).absolute().parent
    if (parent / "sweep.csv").is_file():
        raise ExperimentError(f"{folder}: is inside the sweep folder {parent} (sweep.csv), "
                              "whose runs are the sweep's; give another --out folder")


def check_sweep_folder(folder: str | Path, name: str) -> None:
    """Raise ExperimentError (one line) when `folder` holds the results of an experiment
    (`pidexp run`: its verdict.json) or of another study than `name` (its config.yaml names
    another): a sweep's folder never mixes them with its own (the sweep would write its
    config.yaml over theirs and leave their folders beside its points)."""
    _check_folder(folder, name, "sweep", foreign=("experiment", "verdict.json"))


def check_sweep_points(folder: str | Path, points: Mapping[str, Collection[str]],
                       sweep_now: Mapping[str, Any]) -> None:
    """Raise ExperimentError (one line) when a study's `folder` holds a grid point that is
    not one of `points` (point -> the variant folders it may hold), or a variant folder
    one of them may not hold: the folder would mix two studies (sweep.csv lists the new
    one's runs only). `sweep_now`: the study's sweep block as planned, which says what
    differs from the folder's config.yaml."""
    folder = Path(folder)
    if not folder.is_dir():
        return
    extra = []
    for child in sorted(p for p in folder.iterdir() if p.is_dir() and p.name[:1] != "."):
        if child.name not in points:
            extra.append(child.name)
            continue
        extra += [f"{child.name}/{d.name}" for d in sorted(child.iterdir())
                  if d.is_dir() and d.name not in points[child.name]]
    if not extra:
        return
    count = len(extra)
    names = ", ".join(extra[:3]) + (f" and {count - 3} more" if count > 3 else "")
    differs = _sweep_changes(folder, sweep_now)
    raise ExperimentError(
        f"{folder}: holds {count} run folder{'s' * (count != 1)} this sweep does not have "
        f"({names}){': ' + differs if differs else ''}; a folder never mixes two studies: "
        "give another --out folder or remove it")


def _sweep_changes(folder: Path, now: Mapping[str, Any]) -> str:
    """``sweep.grid.k [1, 2] before, [3] now; ...``: how the sweep block of `folder`'s
    config.yaml differs from `now` ('' when it is unreadable or the same)."""
    try:
        before = parse_yaml((folder / "config.yaml").read_text(encoding="utf-8"), str(folder))
    except (OSError, UnicodeDecodeError, ConfigError):
        return ""
    before = (before.get("sweep") if isinstance(before, dict) else None) or {}
    changes = []
    for part in ("grid", "slices"):
        old, new = before.get(part) or {}, now.get(part) or {}
        for key in [*old, *(k for k in new if k not in old)]:
            if old.get(key) != new.get(key):
                text = (f"{_value(old.get(key))} before, {_value(new.get(key))} now"
                        if part == "grid" else "added" if key not in old
                        else "removed" if key not in new else "changed")
                changes.append(f"sweep.{part}.{key} {text}")
    return "; ".join(changes)


def _value(value: Any) -> str:
    return "absent" if value is None else json.dumps(value, separators=(", ", ": "))[:60]


def _check_folder(folder: str | Path, name: str, kind: str, foreign: tuple[str, str]) -> None:
    """`folder` may hold results of the `kind` ('experiment' or 'sweep') named `name`
    only: not of another of its kind, not of the other kind (`foreign`: its kind and the
    file that marks its folder)."""
    held = _held(folder)
    if held is None:
        return
    other, marker = foreign
    if (Path(folder) / marker).is_file():
        raise ExperimentError(f"{folder}: holds the results of the {other} '{held}' ({marker}), "
                              f"not of the {kind} '{name}'; give another --out folder or "
                              "remove it")
    if held != name:
        article = "" if kind == "experiment" else "the "
        raise ExperimentError(f"{folder}: holds the results of {article}{kind} '{held}', not "
                              f"of '{name}'; give another --out folder or remove it")


def _held(folder: str | Path) -> str | None:
    """The name in `folder`'s config.yaml (None: it has none); ExperimentError if that
    config.yaml is not an experiment's or a study's."""
    path = Path(folder) / "config.yaml"
    if not path.is_file():
        return None
    try:
        data = parse_yaml(path.read_text(encoding="utf-8"), str(path))
    except (OSError, UnicodeDecodeError, ConfigError):
        data = None
    held = data.get("name") if isinstance(data, dict) else None
    if not isinstance(held, str):
        raise ExperimentError(f"{folder}: holds a config.yaml that is not an experiment's; "
                              "give another --out folder or remove it")
    return held


def _pathconf(path: Path, name: str, default: int) -> int:
    try:
        value = os.pathconf(path, name)
    except (OSError, ValueError):
        return default
    return value if value > 0 else default
