"""MuJoCo's warnings during a run: its counters read after every physics step, its
messages kept for the run's record instead of MuJoCo's default handler (which prints and
appends to ``MUJOCO_LOG.TXT`` in the working directory).

MuJoCo counts each kind of warning in ``data.warning[kind].number``. For a non-finite or
huge position, velocity or acceleration it also *resets* the simulation to the model's
initial state and carries on (``mj_resetData``: time 0, the robot back at its
keyframe), which would hide a divergence as a run that restarted. A bad control input is
zeroed and the step goes on. Those kinds (`FATAL`) end the run as failed; the others
(too many contacts or constraints, a bad inertia) are recorded and the run goes on.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import mujoco
import numpy as np

from pidexp.errors import SimulationDiverged

KINDS = tuple(mujoco.mjtWarning(i).name.removeprefix("mjWARN_").lower()
              for i in range(int(mujoco.mjtWarning.mjNWARNING)))
"""inertia, contactfull, cnstrfull, badqpos, badqvel, badqacc, badctrl (MuJoCo's order)."""
FATAL = {"badqpos": "position", "badqvel": "velocity", "badqacc": "acceleration",
         "badctrl": "control input"}
MAX_MESSAGES = 20  # MuJoCo's texts kept per run (it prints each kind once per reset anyway)


class SimulationReset(SimulationDiverged):
    """MuJoCo found a non-finite or huge value and reset (or zeroed) it."""


class WarningCounters:
    """What MuJoCo counted in one MjData since its last reset, read after each step.

    `check` is the per-step call: one comparison of the 7 counters' bytes with the last
    ones seen when nothing new happened (the common case, well under a microsecond)."""

    def __init__(self, data: mujoco.MjData, rate: int):
        self._data, self._rate = data, rate  # physics steps per second
        self._dt = 1.0 / rate  # [s] the physics step
        self._number = data.warning.number  # (7,) view of MuJoCo's counters
        self._seen = np.zeros_like(self._number)
        self._seen_bytes = self._seen.tobytes()
        self.counts = dict.fromkeys(KINDS, 0)
        self.first_time: dict[str, float] = {}  # [s] the physics step in which it began
        self.last_info: dict[str, int] = {}  # MuJoCo's index: the dof, actuator, ...

    def restart(self) -> None:
        """After `mj_resetData` by the caller: MuJoCo's counters start again from 0."""
        self._seen[:] = 0
        self._seen_bytes = self._seen.tobytes()

    def check(self, first: int, n_steps: int) -> None:
        """After n_steps physics steps from step `first` (its time first / rate), before
        anything sets `data.time`: record what MuJoCo counted anew; raise SimulationReset for
        a FATAL kind (with the time of the step that reset)."""
        if self._number.tobytes() == self._seen_bytes:
            return
        number = self._number.copy()
        fatal = None
        for i, kind in enumerate(KINDS):
            now, before = int(number[i]), int(self._seen[i])
            if now == before:
                continue
            new = now - before if now > before else now  # a reset cleared the counters
            self.counts[kind] += new
            self.last_info[kind] = int(self._data.warning.lastinfo[i])
            t = self._step_time(first, n_steps) if kind in FATAL else first / self._rate
            self.first_time.setdefault(kind, t)
            if kind in FATAL and fatal is None:
                fatal = kind
        self._seen = number
        self._seen_bytes = number.tobytes()
        if fatal is not None:
            t = self.first_time[fatal]
            what = FATAL[fatal]
            index = "actuator" if fatal == "badctrl" else "dof"
            raise SimulationReset(
                f"simulation diverged at t = {t:.4f} s: MuJoCo found a non-finite or huge "
                f"{what} ({index} {self.last_info[fatal]}) and "
                + ("zeroed it" if fatal == "badctrl" else "reset the simulation"),
                time=t,
            )

    def _step_time(self, first: int, n_steps: int) -> float:
        """[s] Start of the step that reset: MuJoCo set its time to 0 and went on stepping,
        so its time now counts the steps after it (a bad control resets nothing: the first
        step's time)."""
        after = round(float(self._data.time) / self._dt)
        k = min(max(n_steps - after, 0), n_steps - 1)
        return (first + k) / self._rate

    def summary(self) -> dict[str, dict]:
        """Every kind MuJoCo counted: ``{kind: {count, first_time, last_info}}`` (metrics.json)."""
        return {kind: {"count": n, "first_time": self.first_time.get(kind),
                       "last_info": self.last_info.get(kind)}
                for kind, n in self.counts.items() if n}


@contextlib.contextmanager
def mujoco_messages() -> Iterator[list[str]]:
    """Collect MuJoCo's warning texts (at most MAX_MESSAGES) instead of its default handler
    printing them and writing ``MUJOCO_LOG.TXT`` into the working directory.

    The handler is MuJoCo's one per process; the previous one is restored afterwards."""
    messages: list[str] = []

    def keep(text: str) -> None:
        if len(messages) < MAX_MESSAGES:
            messages.append(" ".join(str(text).split()))

    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(keep)
    try:
        yield messages
    finally:
        mujoco.set_mju_user_warning(previous)
