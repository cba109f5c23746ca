"""Ctrl-C and SIGTERM during a run: finish the logs and mark the run interrupted.

Inside :func:`catch_stop_signals` the first SIGINT or SIGTERM only records the
signal; the run loop checks :attr:`StopRequest.requested` every control tick,
stops, closes the MCAP and CSV and writes metrics.json with ``status:
interrupted``. A second signal raises `StopNow`, a ``KeyboardInterrupt`` (the files are still
closed, but no metrics.json is written). SIGKILL cannot be caught: it leaves a
run folder without metrics.json, which every tool reads as "did not finish".

A process forked inside the block (a pool worker, `pidexp.orchestration.executor`)
starts as it would outside it: no stop request, the handlers from before the block;
its own runs catch the signals again. `StopRequest.on_stop` tells others at once, from
the handler (the pool's shared stop flag, which its workers read before a run starts).
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
from collections.abc import Callable, Iterator

from pidexp.errors import RunInterrupted

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def stopped_while_starting(signum: int, frame: object) -> None:
    """The handler of a stop before a command begins (`pidexp.entry`): no command has
    started, nothing is written; say so in one line and exit at once, 128 + signal."""
    name = signal.Signals(signum).name
    os.write(2, f"error: pidexp: interrupted by {name} while starting; nothing written\n"
             .encode())
    os._exit(128 + signum)


def catch_start() -> None:
    """Install `stopped_while_starting` for the stop signals (`pidexp.entry`, and the
    first lines of ``python -m pidexp.cli``)."""
    for signum in STOP_SIGNALS:
        signal.signal(signum, stopped_while_starting)


class StopNow(KeyboardInterrupt):
    """A stop signal that ends the command at once (a second one inside
    :func:`catch_stop_signals`, or one where nothing records it): ``signum`` says which."""

    def __init__(self, signum: int = signal.SIGINT):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum
        note_stop(signum)


class StopRequest:
    """The stop signal received while :func:`catch_stop_signals` was active, if any."""

    def __init__(self) -> None:
        self.signum: int | None = None
        self._listeners: list[Callable[[int], None]] = []

    def on_stop(self, listener: Callable[[int], None]) -> Callable[[], None]:
        """Call ``listener(signum)`` when the stop arrives (in the signal handler: it must
        only set a flag), or now if it has; returns what removes the listener."""
        self._listeners.append(listener)
        if self.signum is not None:
            listener(self.signum)
        return lambda: self._listeners.remove(listener) if listener in self._listeners else None

    def record(self, signum: int) -> None:
        """The stop `signum` arrived: remember it and tell the listeners."""
        self.signum = signum
        note_stop(signum)
        for listener in list(self._listeners):
            listener(signum)

    @property
    def requested(self) -> bool:
        return self.signum is not None

    @property
    def name(self) -> str:
        return signal.Signals(self.signum).name if self.signum is not None else ""


_active: StopRequest | None = None
_previous: dict = {}  # the handlers the active block replaced
_at_once = False  # inside `stop_at_once`: the blocks catch nothing
_seen: int | None = None  # the first stop signal this process received (`note_stop`)


def note_stop(signum: int) -> None:
    """Remember that the stop `signum` arrived (the first one is kept)."""
    global _seen
    if _seen is None:
        _seen = signum


def stop_seen(forget: bool = False) -> int | None:
    """The first stop signal received since the last ``stop_seen(forget=True)``, if any.
    An error that follows a stop may be its consequence (a library stopped half-way)."""
    global _seen
    seen = _seen
    if forget:
        _seen = None
    return seen


def _forget_in_child() -> None:
    """In a forked child: drop the parent's stop request and put its handlers back."""
    global _active, _at_once, _seen
    _at_once, _seen = False, None
    if _active is not None:
        _active = None
        for s, old in _previous.items():
            signal.signal(s, old)
        _previous.clear()


os.register_at_fork(after_in_child=_forget_in_child)


@contextlib.contextmanager
def catch_stop_signals() -> Iterator[StopRequest]:
    """Record SIGINT / SIGTERM instead of dying; nested blocks share one request.

    Signal handlers can only be installed from the main thread: elsewhere (and inside
    `stop_at_once`) the request never fires and the signals keep their previous handlers.
    """
    global _active
    if _active is not None:
        yield _active
        return
    stop = StopRequest()
    if _at_once or threading.current_thread() is not threading.main_thread():
        yield getattr(_outside, "request", None) or stop  # (`stop_from_outside`'s, if any)
        return

    def handler(signum: int, frame: object) -> None:
        if stop.requested:
            raise StopNow(signum)
        stop.record(signum)

    _previous.update((s, signal.signal(s, handler)) for s in STOP_SIGNALS)
    _active = stop
    try:
        yield stop
    finally:
        _active = None
        for s, old in _previous.items():
            signal.signal(s, old)
        _previous.clear()


_outside = threading.local()  # `stop_from_outside`'s request, in the thread it serves


@contextlib.contextmanager
def stop_from_outside(poll: Callable[[], int], every: float) -> Iterator[StopRequest]:
    """For a thread that no signal reaches (a Dask worker's, whose cluster shares no memory
    with the sweep): inside the block, `catch_stop_signals` in this thread yields a request
    that a watcher records once ``poll()`` (asked every `every` [s]) returns a signal
    number, not 0; the run inside then ends as after a Ctrl-C (interrupted)."""
    stop = StopRequest()
    ended = threading.Event()

    def watch() -> None:
        while not ended.wait(every):
            signum = poll()
            if signum:
                stop.record(signum)
                return

    watcher = threading.Thread(target=watch, name="pidexp-stop-watch", daemon=True)
    _outside.request = stop
    watcher.start()
    try:
        yield stop
    finally:
        ended.set()
        _outside.request = None
        watcher.join()


@contextlib.contextmanager
def leaving(describe: Callable[[], str]) -> Iterator[None]:
    """A stop that ends the block at once is reported with ``describe()``: what the
    command leaves on disk (an inner block's description wins)."""
    try:
        yield
    except (KeyboardInterrupt, Exception) as exc:
        if getattr(exc, "left", None) is None and (
                isinstance(exc, KeyboardInterrupt) or stop_seen() is not None):
            exc.left = describe()  # type: ignore[attr-defined]  (an error after a stop too)
        raise


@contextlib.contextmanager
def stop_at_once() -> Iterator[None]:
    """Inside the block a stop signal ends everything at once (the runs inside catch
    nothing): for a command whose runs are not results (`pidexp bench` times them in
    temporary folders), so that a stop does not leave it timing on. A process forked
    inside starts without it."""
    global _at_once
    _at_once, before = True, _at_once
    try:
        yield
    finally:
        _at_once = before


@contextlib.contextmanager
def reported_at_end(what: Callable[[], str]) -> Iterator[StopRequest]:
    """Record a stop inside the block (the runs inside end as it says) and, if the block
    ends without saying so itself, raise RunInterrupted ``interrupted by <signal> after
    <what()>`` at its end: a stop while the last figure is drawn or the results are
    printed is still reported."""
    with catch_stop_signals() as stop:
        yield stop
    if stop.signum is not None:
        raise RunInterrupted(f"interrupted by {stop.name} after {what()}", stop.signum)
