"""How a command ends when it cannot finish: one line on stderr and an exit code.

- bad input (a pidexp error, an OS error about a path or name): ``error: <what>``, exit 2;
- a stop (SIGINT / SIGTERM): ``error: <what was interrupted>; <what is left on disk>``, exit
  128 + signal. A command whose runs catch the stop (`pidexp.orchestration.interrupt`)
  ends them first and raises `RunInterrupted`, which names them. A stop that ends the
  command at once (a second Ctrl-C, or one where no run catches it: while configs load,
  a report is written, the bench times) says what the innermost
  `pidexp.orchestration.interrupt.leaving` block describes, else ``nothing written``
  (typer alone would exit 130 without a word);
- a reader that closed standard output (``pidexp list | head -1``): the rest of the
  output goes nowhere and the command ends with its own exit code (`QuietClosedPipe`);
- anything else: ``error: internal error: <type>: <text>``, exit 1 (``PIDEXP_TRACEBACK=1``
  shows the traceback instead).

A stop before the command begins (while Python imports this module and typer, typer
parses the arguments) is `pidexp.entry`'s: one line too, exit 128 + signal; once the
command has ended, stops are ignored (it has printed its last line and set its exit code).
"""

from __future__ import annotations

import contextlib
import errno
import os
import signal
import stat
import sys
import threading
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any, NoReturn, Optional

import typer
from typer.core import TyperGroup

from pidexp.errors import ConfigError, ExperimentError, PidexpError, RunInterrupted
from pidexp.orchestration.interrupt import (STOP_SIGNALS, StopNow, stop_seen,
                                            stopped_while_starting)

# OS errors that say the input (a path, a name) is at fault: exit 2, as for bad input
INPUT_ERRNOS = {errno.ENOENT, errno.ENOTDIR, errno.EISDIR, errno.EEXIST, errno.EACCES,
                errno.EPERM, errno.EROFS, errno.ENAMETOOLONG, errno.ELOOP, errno.EINVAL}


def one_line(text: Any) -> str:
    return " ".join(str(text).split())


class OneLineErrors(TyperGroup):
    """Usage errors (an unknown option, a missing argument) as one line ``error: ...`` and
    exit 2, not a box; any other error escaping a command as one line too (exit 1;
    ``PIDEXP_TRACEBACK=1`` shows the traceback instead).

    Click's exceptions are recognised by what they have (``format_message``, an integer
    ``exit_code``): typer >= 0.20 raises those of its own copy of click."""

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True,
             **extra):
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, standalone_mode, **extra)
        if not isinstance(sys.stdout, QuietClosedPipe) and _is_pipe(sys.stdout):
            sys.stdout = QuietClosedPipe(sys.stdout)  # type: ignore[assignment]
        try:
            code = super().main(args, prog_name, complete_var, False, **extra)
        except Exception as exc:  # noqa: BLE001 (never a traceback on the command line)
            if type(exc).__name__ == "NoArgsIsHelpError":
                exc.show()  # `pidexp` alone: the help
                sys.exit(exc.exit_code)
            if callable(getattr(exc, "format_message", None)) and isinstance(
                getattr(exc, "exit_code", None), int
            ):
                ctx = getattr(exc, "ctx", None)
                hint = f" ({ctx.command_path} --help)" if ctx is not None else ""
                typer.echo(f"error: {one_line(exc.format_message())}{hint}", err=True)
                sys.exit(exc.exit_code)
            if type(exc).__name__ == "Abort":
                typer.echo("error: aborted", err=True)
                sys.exit(1)
            if os.environ.get("PIDEXP_TRACEBACK"):
                raise
            typer.echo(f"error: internal error: {type(exc).__name__}: {one_line(exc)} "
                       "(PIDEXP_TRACEBACK=1 shows where)", err=True)
            sys.exit(1)
        sys.exit(code or 0)

    def invoke(self, ctx: Any) -> Any:
        """The command, with a stop that ends it at once reported in one line (module
        docstring). SIGINT and SIGTERM outside a run raise `StopNow` (SIGTERM would kill
        the process without a word); an error that follows a stop is reported as it."""
        main = threading.current_thread() is threading.main_thread()  # where handlers go
        previous = {s: signal.signal(s, _stop_now) for s in STOP_SIGNALS} if main else {}
        stop_seen(forget=True)
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt as exc:
            cause = exc.__context__  # a stop while a RunInterrupted unwound: report that one
            while cause is not None and not isinstance(cause, RunInterrupted):
                cause = cause.__context__
            if cause is not None:
                fail(cause)
            self._interrupted(ctx, getattr(exc, "signum", signal.SIGINT), exc)
        except Exception as exc:  # noqa: BLE001 (an error after a stop: see below)
            signum = stop_seen()
            if signum is None or hasattr(exc, "exit_code"):  # not after a stop; an exit code
                raise
            # a stop that landed inside a library (say, in a finaliser, which Python
            # reports and ignores) can leave it half-done and fail later: the stop's doing
            self._interrupted(ctx, signum, exc, f" (then {type(exc).__name__}: {one_line(exc)})")
        finally:
            if main:
                _no_more_stops()
            for s, handler in previous.items():  # the program's (pidexp.entry): now ignored
                signal.signal(s, signal.SIG_IGN if handler is stopped_while_starting else handler)

    @staticmethod
    def _interrupted(ctx: Any, signum: int, exc: BaseException, then: str = "") -> NoReturn:
        _last_line()
        left = getattr(exc, "left", None) or "nothing written"
        typer.echo(f"error: pidexp {ctx.invoked_subcommand}: interrupted by "
                   f"{signal.Signals(signum).name}; {one_line(left)}{then}", err=True)
        raise typer.Exit(128 + signum) from None


class QuietClosedPipe:
    """Standard output that a reader closed (``pidexp list | head -1``): what is still
    written goes nowhere, and the command carries on to its own exit code, as if its
    reader had read it all. Click would exit 1 at the first write; an error writing
    anything else (a full disk, /dev/full) stays an error. Wraps the text stream and its
    binary buffer (click may write through that)."""

    def __init__(self, stream: Any):
        self._stream = stream

    def write(self, data: Any) -> int:
        try:
            return self._stream.write(data)
        except BrokenPipeError:
            self._to_nowhere()
            return len(data)

    def flush(self) -> None:
        try:
            self._stream.flush()
        except BrokenPipeError:
            self._to_nowhere()

    @property
    def buffer(self) -> "QuietClosedPipe":
        return QuietClosedPipe(self._stream.buffer)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)

    def _to_nowhere(self) -> None:
        """Standard output's descriptor onto /dev/null: Python's flush at exit, and any
        later write, then succeed."""
        nowhere = os.open(os.devnull, os.O_WRONLY)
        try:
            os.dup2(nowhere, self._stream.fileno())
        finally:
            os.close(nowhere)


def _is_pipe(stream: Any) -> bool:
    try:
        return stat.S_ISFIFO(os.fstat(stream.fileno()).st_mode)
    except (AttributeError, OSError, ValueError):  # not a file (click's runner, a test)
        return False


AGAIN = 1.0  # [s] a stop that ends a command at once is raised again after this, until
# it ends it: Python drops an exception raised in a finaliser ("Exception ignored in"), and
# a library may catch it; the command must not carry on as if nothing had happened


def _stop_now(signum: int, frame: object) -> None:
    if signal.getsignal(signal.SIGALRM) is not _stop_again:
        _alarm_before[:] = [signal.signal(signal.SIGALRM, _stop_again)]
    signal.setitimer(signal.ITIMER_REAL, AGAIN)
    raise StopNow(signum)


def _stop_again(signum: int, frame: object) -> None:
    signal.setitimer(signal.ITIMER_REAL, AGAIN)
    raise StopNow(stop_seen() or signal.SIGINT)


_alarm_before: list = []  # the SIGALRM handler `_stop_now` replaced


def _no_more_stops() -> None:
    """Cancel `_stop_again` (the stop reached the top) and put SIGALRM's handler back."""
    signal.setitimer(signal.ITIMER_REAL, 0)
    if _alarm_before:
        signal.signal(signal.SIGALRM, _alarm_before.pop())


def _last_line() -> None:
    """The line about to be printed is the command's last: no stop now adds another
    (`OneLineErrors.invoke` puts the handlers back)."""
    if threading.current_thread() is threading.main_thread():
        _no_more_stops()
        for signum in STOP_SIGNALS:
            signal.signal(signum, signal.SIG_IGN)


def fail(exc: PidexpError | OSError) -> NoReturn:
    """Print ``error: <message>`` on stderr; exit 2 for bad input (an OS error about a
    path or name included), 128 + signal when interrupted, 1 otherwise."""
    _last_line()
    if isinstance(exc, OSError):
        where = f"{exc.filename}: " if exc.filename else ""
        typer.echo(f"error: {where}{one_line(exc.strerror or exc)}", err=True)
        raise typer.Exit(2 if exc.errno in INPUT_ERRNOS else 1)
    typer.echo(f"error: {one_line(exc)}", err=True)
    if isinstance(exc, RunInterrupted):
        raise typer.Exit(exc.exit_code)
    raise typer.Exit(2 if isinstance(exc, (ConfigError, ExperimentError)) else 1)


@contextlib.contextmanager
def errors() -> Iterator[None]:
    """A pidexp or OS error inside the block: one line and the exit code of `fail`."""
    try:
        yield
    except (PidexpError, OSError) as exc:
        fail(exc)


def written_since(paths: Iterable[Path], folder: Optional[Path] = None,
                  below: bool = True) -> Callable[[], str]:
    """What describes, when called, which of `paths` (and of the files in `folder`, and
    `below` it) were written since now (a new inode or modification time): ``wrote a, b; c
    as before`` or ``nothing written``. For a command stopped at once (`leaving`). Folders
    that cannot be listed are passed over; `below=False` for a command that writes only
    into `folder` itself (`plot`, `check`: a folder given by mistake, say ``/``, is then not
    walked before it is refused)."""
    def files() -> list[Path]:
        if folder is None:
            return []
        found = []
        for top, dirs, names in os.walk(folder):  # (errors ignored: an unlistable folder)
            found += [Path(top) / name for name in names]
            if not below:
                break
        return sorted(found)

    def snapshot() -> dict[Path, tuple[int, int]]:
        found = list(paths) + files()
        seen = {}
        for path in found:
            with contextlib.suppress(OSError):
                st = path.stat()
                seen[path] = (st.st_ino, st.st_mtime_ns)
        return seen

    before = snapshot()

    def describe() -> str:
        now = snapshot()
        wrote = [str(p) for p, key in now.items() if before.get(p) != key]
        if not wrote:
            return "nothing written"
        more = f" and {len(wrote) - 5} more" if len(wrote) > 5 else ""
        kept = [str(p) for p in paths if str(p) not in wrote]
        return (f"wrote {', '.join(wrote[:5])}{more}"
                + (f"; {', '.join(kept)} as before" if kept else ""))

    return describe
