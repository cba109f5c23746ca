"""The run's writer process (``log.writer: process``): the block writes off the loop.

`WriterProcess(sim, run_dir)` forks the run's process when its files open (a plain
``os.fork`` and two pipes: it works in the local pool's forked workers and in Dask's
alike) and gives the `BlockFiles` interface: `declare`, `write_block`, `finish` (ask
for the close), `close` (wait for it). The child creates its own `BlockFiles` (its
foxglove-sdk and pyarrow writers are its own; the parent has none) and does what the
inline sink does, message by message, in order:

- data pipe (parent -> child): each message's length, then its pickle: ``("declare",
  Declaration)``, ``("block", rows, derived, texts, first)``, ``("close",)``; the pipe
  holds 1 MiB (a 256-tick block is ~0.6-0.9 MB), so a hand-off only copies, unless the
  writer has fallen behind by a block: then the loop waits on the pipe until the writer
  has read the previous one;
- status pipe (child -> parent), framed alike: ``("opened",)`` once its files are open
  (the parent waits for it: a folder that cannot be written fails at open, as inline),
  ``("closed",)`` once both files are finished (a run is complete only after it), or
  ``("error", exception)``: the first error of a write (its one line, e.g. ``writing
  run.mcap failed: ...``), raised in the parent at its next hand-off or at `close`.

The child ignores SIGINT and SIGTERM (Ctrl-C reaches the whole process group: the
parent decides, and closes the files with ``("close",)`` as inline), and leaves by
``os._exit``. A writer that reads nothing, says nothing or does not exit for
`ANSWER_S` (stuck or stopped: at open, mid-run with the pipe full, at close) is killed
and the run fails with one line; once the run is stopped (a first Ctrl-C: the caller's
``stopped()``) it gets `STOPPED_S` from then, the time a healthy writer needs to finish
its queued blocks, and is then killed (`FilesCut`: the run is interrupted, its files end
at their last written block); after a stop that ends the command at once (a second
Ctrl-C) it gets `STOP_ANSWER_S` more. The parent killed (SIGKILL): the child reads EOF,
waits for the CSV's last block, writes nothing more (no MCAP summary: both files read
back to their last block) and exits. `close` reaps the child in every case (no zombie) and keeps its CPU time
(`cpu_s`, user + system of all its threads, from ``os.wait4``).
"""

from __future__ import annotations

import fcntl
import os
import pickle
import select
import signal
import struct
import threading
import time
from collections.abc import Callable
from pathlib import Path

from pidexp.errors import FilesCut
from pidexp.log.blockfiles import BlockFiles, Declaration
from pidexp.log.csvfile import CSV_NAME
from pidexp.log.mcapfile import MCAP_NAME

ANSWER_S = 300.0  # [s] the longest the run waits for the writer (to open, read, close)
STOPPED_S = 5.0  # [s] the longest it waits once the run is stopped (a first Ctrl-C): a
# healthy writer finished its queued blocks and closed a full-length fig11b run's files in
# 0.16-0.27 s after a stop (docs/RELIABILITY.md); a stuck one is then killed (`FilesCut`)
STOP_ANSWER_S = 5.0  # [s] the longest it waits more once a stop ends the command
SLICE_S = 0.25  # [s] a wait looks whether the run was stopped this often
PIPE_BYTES = 1 << 20  # the data pipe's capacity (Linux's default limit for a user)
STOP_SIGNALS = {signal.SIGINT, signal.SIGTERM}
_F_SETPIPE_SZ = getattr(fcntl, "F_SETPIPE_SZ", 1031)  # (Linux)
FILES = f"{CSV_NAME} and {MCAP_NAME}"
_live: set[int] = set()  # this process's writers' data pipes: a new writer closes them
_forking = threading.Lock()


class WriterProcess:
    """A `BlockFiles` in a child process, fed over a pipe."""

    def __init__(self, sim, run_dir: str | Path, stopped: Callable[[], bool] = lambda: False):
        self.run_dir = Path(run_dir)
        self._stopped = stopped  # whether the run was stopped: its waits are `STOPPED_S`
        self._stop_seen: float | None = None  # (monotonic) when a wait here first saw it
        self.cpu_s: float | None = None  # the child's CPU time [s], once reaped
        self.pid = 0
        self._error: BaseException | None = None  # the child's, once raised
        self._closing = False  # ("close",) sent
        self._data = self._status = None
        try:
            with _forking:  # one writer's pipes and fork at a time (runs in threads)
                self._fork(sim)
            self._expect("opened")
        except BaseException:
            self._reap()
            raise

    def _fork(self, sim) -> None:
        """The pipes and the child; its pipes' parent ends in `_live` before another
        thread's writer forks (else that child would hold this one's data pipe, and this
        writer never read EOF while it lives)."""
        data_r, data_w = os.pipe()
        status_r, status_w = os.pipe()
        try:
            fcntl.fcntl(data_w, _F_SETPIPE_SZ, PIPE_BYTES)
        except OSError:  # a lower limit (/proc/sys/fs/pipe-max-size): the default 64 KiB
            pass
        # no stop signal between the fork and the child's SIG_IGN (pending ones reach the
        # parent when it unblocks them)
        mask = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
        try:
            self.pid = os.fork()
        except BaseException:  # (no process: EAGAIN, ENOMEM)
            signal.pthread_sigmask(signal.SIG_SETMASK, mask)
            for fd in (data_r, data_w, status_r, status_w):
                os.close(fd)
            raise
        if self.pid == 0:
            _child(sim, self.run_dir, data_r, status_w, (data_w, status_r, *_live), mask)
        os.close(data_r)  # (the stops still blocked in this thread)
        os.close(status_w)
        os.set_blocking(data_w, False)  # a hand-off waits in `_ready`, never unbounded
        self._data, self._status = data_w, status_r
        _live.add(data_w)
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)

    # ------------------------------------------------------------------ the parent's side

    def declare(self, declaration: Declaration) -> None:
        self._send(("declare", declaration))

    def write_block(self, rows, derived, texts, first) -> None:
        """Hand a finished block to the writer (a write error of an earlier block raised
        here)."""
        self._raise_reported()
        self._send(("block", rows, derived, texts, first))

    def finish(self) -> None:
        """Ask the writer to finish both files (after the blocks handed over), without
        waiting: the run computes its metrics meanwhile, then `close` waits."""
        if self._data is not None and not self._closing:
            self._raise_reported()
            self._closing = True
            self._send(("close",))

    def close(self) -> None:
        """Finish both files and wait until the writer says they are; the writer reaped
        (also after an error, raised once)."""
        if self._data is None:
            return
        try:
            if self._error is None:
                if not self._closing:
                    self._closing = True
                    self._send(("close",))
                self._expect("closed")
        finally:
            self._reap()

    def _send(self, message) -> None:
        """One message: its length (8 bytes), then its pickle (numpy's arrays in place).
        The pipe full, the loop waits for the writer to read, `ANSWER_S` at most (then
        the writer is killed and the run fails)."""
        interrupted = None
        deadline = time.monotonic() + ANSWER_S
        for part in _frame(message):
            view, sent = memoryview(part), 0
            while sent < len(view):
                try:
                    try:
                        sent += os.write(self._data, view[sent:])
                        deadline = time.monotonic() + (STOP_ANSWER_S if interrupted
                                                       else ANSWER_S)  # it reads
                    except BlockingIOError:  # the pipe full: until the writer reads
                        if not self._wait(self._data, select.POLLOUT, deadline):
                            self._fail(self._silenced())
                    except BrokenPipeError:  # the writer has ended: its error, if it said one
                        self._fail(self._status_message(wait=True))
                except KeyboardInterrupt as exc:  # (a second stop) the message finished
                    interrupted = exc  # first: the writer never reads half a block
                    deadline = min(deadline, time.monotonic() + STOP_ANSWER_S)
                except (OSError, FilesCut):  # the writer failed or was killed: a stop first
                    if interrupted is not None:
                        raise interrupted from None
                    raise
        if interrupted is not None:
            raise interrupted

    def _raise_reported(self) -> None:
        if self._error is None:
            message = self._status_message(wait=False)
            if message is not None:
                self._fail(message)

    def _expect(self, word: str) -> None:
        message = self._status_message(wait=True)
        if message != (word,):
            self._fail(message)

    def _fail(self, message) -> None:
        if message is not None and message[0] == "error":
            exc = message[1]
        else:
            exc = OSError(f"writing {FILES} failed: the writer process (pid {self.pid}) "
                          "ended without finishing them")
        self._error = exc
        raise exc

    def _status_message(self, wait: bool):
        """The writer's next status message (None: none yet, or the pipe closed). A
        writer silent for `ANSWER_S` (stuck: e.g. a lock another thread of the parent
        held when it forked) is killed: the run fails, it does not hang."""
        if not wait:
            if not _ready(self._status, select.POLLIN, 0.0):
                return None
        elif not self._wait(self._status, select.POLLIN, time.monotonic() + ANSWER_S):
            return self._silenced()
        return _receive(lambda n: _read(self._status, n))

    def _bound(self, deadline: float) -> float:
        """`deadline` (monotonic), or once the run is stopped, `STOPPED_S` after a wait
        here first saw it if that is sooner."""
        if self._stop_seen is None and self._stopped():
            self._stop_seen = time.monotonic()
        return deadline if self._stop_seen is None else min(deadline,
                                                             self._stop_seen + STOPPED_S)

    def _wait(self, fd: int, events: int, deadline: float) -> bool:
        """Whether `fd` is ready for `events` by `deadline`, bounded by `_bound` (looked
        at every `SLICE_S`: a stop while it waits shortens the wait)."""
        while True:
            left = self._bound(deadline) - time.monotonic()
            if _ready(fd, events, min(max(left, 0.0), SLICE_S)):
                return True
            if left <= SLICE_S and time.monotonic() >= self._bound(deadline):
                return False

    def _silenced(self):
        """Kill the writer that did not answer in time; the run's error message (after
        a stop: `FilesCut`, the run is interrupted)."""
        os.kill(self.pid, signal.SIGKILL)
        if self._stop_seen is not None and time.monotonic() >= self._stop_seen + STOPPED_S:
            return ("error", FilesCut(
                f"the writer process (pid {self.pid}) had not finished {FILES} "
                f"{STOPPED_S:g} s after the stop and was killed: they end at their last "
                "written block"))
        return ("error", OSError(f"writing {FILES} failed: the writer process (pid "
                                 f"{self.pid}) did not answer in {ANSWER_S:g} s and was "
                                 "killed"))

    def _reap(self) -> None:
        """Close the pipes (the writer reads EOF) and wait for the writer to exit."""
        for fd in (self._data, self._status):
            if fd is not None:
                os.close(fd)
        _live.discard(self._data)
        self._data = self._status = None
        if not self.pid:  # (no child: the fork failed)
            return
        interrupted, usage, killed = None, None, False
        deadline, pause = time.monotonic() + ANSWER_S, 0.0005
        while True:  # polled: a writer that does not exit in time is killed
            try:
                pid, _, usage = os.wait4(self.pid, os.WNOHANG)
                if pid:
                    break
                if not killed and time.monotonic() > self._bound(deadline):
                    os.kill(self.pid, signal.SIGKILL)
                    killed = True
                time.sleep(pause)
                pause = min(2 * pause, 0.05)
            except ChildProcessError:  # (reaped elsewhere)
                usage = None
                break
            except KeyboardInterrupt as exc:  # the writer is finishing: wait for it, briefly
                interrupted = exc
                deadline = min(deadline, time.monotonic() + STOP_ANSWER_S)
        if usage is not None:
            self.cpu_s = usage.ru_utime + usage.ru_stime
        if interrupted is not None:
            raise interrupted


def _ready(fd: int, events: int, timeout: float) -> bool:
    """Whether `fd` is ready for `events` (``select.POLLIN``, ``POLLOUT``; its end closed
    counts) within `timeout` [s]: `poll`, which takes any descriptor (``select`` refuses
    those from 1024 on: a process with many files open failed every run)."""
    poller = select.poll()
    poller.register(fd, events)
    return bool(poller.poll(1000.0 * max(timeout, 0.0)))


# ---------------------------------------------------------------------- the child's side

def _child(sim, run_dir: Path, data_r: int, status_w: int, others, mask) -> None:
    """The writer process's life; it never returns into the parent's code."""
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)
        for fd in others:  # the parent's ends and other writers' pipes: EOF means EOF
            try:
                os.close(fd)
            except OSError:
                pass
        _serve(sim, run_dir, os.fdopen(data_r, "rb", buffering=PIPE_BYTES), status_w)
    finally:
        os._exit(1)  # (`_serve` exits itself)


def _serve(sim, run_dir: Path, source, status_w: int) -> None:
    """Serve the parent's messages, then ``os._exit`` with the files still referenced:
    returning would drop the MCAP writer, and foxglove-sdk finishes (a summary and
    footer) a writer it drops."""
    files, code = None, 1
    try:
        files = BlockFiles(sim, run_dir)
        _tell(status_w, ("opened",))
        while True:
            message = _receive(source.read)
            if message is None:  # the run's process is gone (EOF, maybe mid-message)
                files.settle()  # the last block handed over is on disk, nothing more
                code = 0
                break
            kind = message[0]
            if kind == "block":
                files.write_block(*message[1:])
            elif kind == "declare":
                files.declare(message[1])
            elif kind == "close":
                files.close()
                _tell(status_w, ("closed",))
                code = 0
                break
    except BaseException as exc:  # noqa: BLE001 (told to the parent, which fails the run)
        if files is not None:
            try:
                files.close()  # as inline: the files closed after a failed write
            except BaseException:  # noqa: BLE001 (the first error is the run's reason)
                pass
        _tell(status_w, ("error", _portable(exc)))
    finally:
        os._exit(code)


def _frame(message) -> tuple[bytes, bytes]:
    """A message as both pipes carry it: its pickle's length (8 bytes), then its pickle
    (numpy's arrays in place)."""
    payload = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
    return struct.pack("<Q", len(payload)), payload


def _receive(read):
    """The next whole message from `read(n)` (up to n bytes, fewer only at EOF), None at
    EOF (before or inside a message)."""
    head = read(8)
    if len(head) < 8:
        return None
    (size,) = struct.unpack("<Q", head)
    payload = read(size)
    return pickle.loads(payload) if len(payload) == size else None


def _read(fd: int, n: int) -> bytes:
    """n bytes from the pipe `fd` (a blocking read: its writer has said something), fewer
    only at EOF."""
    data = bytearray()
    while len(data) < n:
        chunk = os.read(fd, n - len(data))
        if not chunk:
            break
        data += chunk
    return bytes(data)


def _portable(exc: BaseException) -> BaseException:
    """The exception, or an OSError with its text where it does not pickle."""
    try:
        pickle.loads(pickle.dumps(exc))
        return exc
    except Exception:  # noqa: BLE001
        return OSError(f"{type(exc).__name__}: {exc}")


def _tell(status_w: int, message) -> None:
    try:
        for part in _frame(message):
            view = memoryview(part)
            while view:
                view = view[os.write(status_w, view):]
    except OSError:  # the parent is gone
        pass
