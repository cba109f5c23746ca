"""Any error inside a run fails that run, with its reason and time, instead of escaping.

`RunFailure` is a context manager around the parts of a run that can go wrong (the
tick loop, the logs' close, reading them back): the first exception (not a
KeyboardInterrupt / SystemExit) is recorded as ``reason`` and ``time`` and suppressed,
so the run still ends with a metrics.json that says ``failed`` and why.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Optional

from pidexp.errors import PidexpError, SimulationDiverged


def describe(exc: BaseException) -> str:
    """One line: a pidexp error's own message, else ``<ExceptionType>: <message>``."""
    text = str(exc) if isinstance(exc, PidexpError) else f"{type(exc).__name__}: {exc}"
    return " ".join(text.split())


class RunFailure:
    """Records the first exception raised inside its blocks (it may be entered again)."""

    def __init__(self, clock: Callable[[], float]):
        self._clock = clock  # the run's simulated time [s]
        self.reason: Optional[str] = None
        self.time: Optional[float] = None
        self.error: Optional[Exception] = None  # the exception of `reason`

    @property
    def failed(self) -> bool:
        return self.reason is not None

    def __enter__(self) -> RunFailure:
        return self

    def __exit__(self, kind, exc, tb) -> bool:
        if exc is None or not isinstance(exc, Exception):
            return False
        if self.reason is None:
            when = exc.time if isinstance(exc, SimulationDiverged) else None
            self.time = when if when is not None else self._clock()
            reason = describe(exc)
            if not isinstance(exc, SimulationDiverged):
                reason = f"{reason} (at t = {self.time:.4f} s)"
            self.reason, self.error = reason, exc
        return True
