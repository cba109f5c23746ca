"""Where pidexp's compiled (numba) functions are cached, so that a cache never runs old code.

numba's own cache checks only the source file of the function it compiled: after an
update that changes a compiled function in another module (the tick calls `linalg`,
`projections`, ... from `tick.py`), it would load the old machine code of the caller
with the old callee inlined. `compile_options()` therefore points numba's cache at a
folder named after a digest of every pidexp module that uses numba, so that any change
to one of them compiles everything afresh, once (1-2 min) and the old folder is no
longer read. The folder lies under ``$NUMBA_CACHE_DIR`` if set, else under
``$XDG_CACHE_HOME/pidexp`` (``~/.cache/pidexp``): ``numba-<digest>``. Old folders
may be deleted at any time.
"""

from __future__ import annotations

import hashlib
import os
import re
from functools import cache
from pathlib import Path

import numba

PACKAGE = Path(__file__).resolve().parent
IMPORTS_NUMBA = re.compile(r"^(import numba|from numba[ .])", re.MULTILINE)


def compiled_sources(package: Path = PACKAGE) -> list[Path]:
    """The package's modules that import numba (this one aside), in a fixed order."""
    return [path for path in sorted(package.rglob("*.py")) if path.name != "compiled.py"
            and IMPORTS_NUMBA.search(path.read_text(encoding="utf-8"))]


def source_digest(package: Path = PACKAGE) -> str:
    """A digest of the compiled modules' paths (within the package) and sources."""
    digest = hashlib.sha256()
    for path in compiled_sources(package):
        digest.update(path.relative_to(package).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def cache_root() -> Path:
    user = os.environ.get("NUMBA_CACHE_DIR")
    if user:
        return Path(user)
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "pidexp"


@cache
def compile_options() -> dict:
    """numba.njit's options for pidexp's compiled functions (cached, released GIL),
    with numba's cache pointed at this source's folder (see the module's docstring).
    Called by each compiled module before its first decorator."""
    numba.config.CACHE_DIR = str(cache_root() / f"numba-{source_digest()}")
    return {"cache": True, "nogil": True}
