"""The one exception hierarchy of pidexp.

Every message is a single line: the command line prints ``error: <message>``
and exits with a non-zero code instead of showing a traceback.
"""

from __future__ import annotations

from typing import Any


class PidexpError(Exception):
    """Base of all pidexp errors; ``str(e)`` is one line for the CLI."""

    def __str__(self) -> str:
        return " ".join(super().__str__().splitlines())


class ConfigError(PidexpError):
    """Bad YAML, unknown key, out-of-range value or malformed override (exit 2)."""


class ExperimentError(PidexpError):
    """Unknown scenario or variant, or an unusable run folder (exit 2)."""


class SimulationDiverged(PidexpError):
    """The simulated state became NaN or implausibly large during a run.

    Attributes:
        time: [s] when it happened, when the simulation's own clock no longer says so
            (MuJoCo reset it); None: the world's time at the end of the tick.
    """

    def __init__(self, message: str, time: float | None = None):
        super().__init__(message)
        self.time = time


class QPFailure(PidexpError):
    """The contact QP could not be solved.

    Attributes:
        problem: The QP that was given to the solver.
        solution: What the solver returned (may be ``None``).
    """

    def __init__(self, message: str, problem: Any = None, solution: Any = None):
        super().__init__(message)
        self.problem = problem
        self.solution = solution


class FilesCut(PidexpError):
    """After a stop, a run's writer process had not finished its files in the time a
    healthy one needs (`pidexp.log.writer.STOPPED_S`) and was killed: they end at their
    last written block; the run is interrupted, not failed."""


class RunInterrupted(PidexpError):
    """SIGINT / SIGTERM stopped a run; its logs are finished and marked ``interrupted``.

    Attributes:
        signum: The signal received; the command line exits with ``128 + signum``.
    """

    def __init__(self, message: str, signum: int):
        super().__init__(message)
        self.signum = signum

    @property
    def exit_code(self) -> int:
        return 128 + self.signum


class RenderUnavailable(ExperimentError):
    """Rendering was asked for but cannot work here (no OpenGL, no ffmpeg); names the fix."""
