"""One run at a time per output folder: an advisory lock on ``<folder>/.lock``.

The lock is ``flock`` on the file, which the kernel releases when the holder
exits for any reason (SIGKILL included), so a lock left by a dead run is never
in the way: the file's pid is only there to name the holder in the error. A forked
child (a pool worker, `pidexp.orchestration.executor`) closes its copies of the
parent's lock files: the lock ends with the process that took it, as with a spawned one.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from collections.abc import Iterator
from pathlib import Path

from pidexp.errors import ExperimentError

LOCK_NAME = ".lock"
_held: set[int] = set()  # the descriptors of the locks this process holds


def _close_inherited() -> None:
    """In a forked child: close the parent's lock descriptors (the lock stays the parent's)."""
    for fd in _held:
        os.close(fd)
    _held.clear()


os.register_at_fork(after_in_child=_close_inherited)


def _holder(fd: int) -> str:
    os.lseek(fd, 0, os.SEEK_SET)
    text = os.read(fd, 64).decode(errors="replace").strip()
    return text if text.isdigit() else "unknown"


@contextlib.contextmanager
def lock_output(folder: str | Path) -> Iterator[Path]:
    """Hold ``folder/.lock`` for the block (the folder must exist).

    Raises:
        ExperimentError: another process holds it (the message names its pid).
    """
    path = Path(folder) / LOCK_NAME
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            pid = _holder(fd)
            os.close(fd)
            raise ExperimentError(
                f"{folder}: another pidexp run is writing here (pid {pid}, lock {path}); "
                "wait for it to finish or choose another --out"
            ) from None
        try:
            same = os.fstat(fd).st_ino == os.stat(path).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)  # the holder removed the file between our open and flock: retry
    _held.add(fd)
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        yield path
    finally:
        path.unlink(missing_ok=True)
        _held.discard(fd)
        os.close(fd)
