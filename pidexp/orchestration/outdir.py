"""An output folder that can be written, checked before anything is simulated or written."""

from __future__ import annotations

import os
from pathlib import Path

from pidexp.errors import ExperimentError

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


def _pathconf(path: Path, name: str, default: int) -> int:
    try:
        value = os.pathconf(path, name)
    except (OSError, ValueError):
        return default
    return value if value > 0 else default
