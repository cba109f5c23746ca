"""Stance schedule of the static walk (a crawl): one leg at a time.

Every step of the crawl has three phases:

- ``shift``: four feet down, the torso moves over the support triangle of the
  three feet that stay down;
- ``swing``: the step's leg follows its swing trajectory; the phase ends at
  its touch-down (early, planned or late: `pidexp.gait.touchdown`), not at a
  fixed time;
- ``load``: four feet down again while the new stance foot takes its share of
  the weight; then the next step's shift begins.

`GaitSchedule` holds the sequence and the phase times (`pidexp.gait.timing`); `next_phase` moves on
from a phase at a given time (the walking scenario calls it when a phase
ends), `planned_phases` is the nominal timeline (every touch-down planned).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

from pidexp.gait.timing import transfers

PHASES = ("shift", "swing", "load")


class GaitPhase(NamedTuple):
    """One phase of one step."""

    kind: str  # stand | shift | swing | load
    step: int  # step index (0 for the first step; -1 while standing before the walk)
    leg: str | None  # the step's leg (None while standing)
    t_start: float  # [s]
    duration: float  # [s] planned (a swing may end earlier or later)

    def progress(self, t: float) -> float:
        """Share of the planned duration elapsed at t [s], clipped to [0, 1]."""
        if self.duration <= 0:
            return 1.0
        return min(max((t - self.t_start) / self.duration, 0.0), 1.0)

    @property
    def t_end(self) -> float:
        """Planned end [s]."""
        return self.t_start + self.duration


@dataclass(frozen=True)
class GaitSchedule:
    sequence: tuple[str, ...]  # swing order, e.g. (LH, LF, RH, RF)
    start: float  # [s] standing before the first shift
    shift_times: tuple[float, ...]  # [s] per step of the sequence
    swing_time: float  # [s]
    load_time: float  # [s]

    @classmethod
    def from_timing(cls, sequence, start: float, timing) -> GaitSchedule:
        """From a `pidexp.gait.timing.GaitTiming`: the steps whose torso crosses to the
        other side (`timing.transfers`) get its transfer shift."""
        shifts = tuple(timing.shift(crossing) for crossing in transfers(tuple(sequence)))
        return cls(tuple(sequence), start, shifts, timing.swing, timing.load)

    @property
    def cycle_time(self) -> float:
        """[s] planned time for every leg to step once."""
        return sum(self.shift_times) + len(self.sequence) * (self.swing_time + self.load_time)

    def transfer(self, step: int) -> bool:
        """Whether the torso crosses to the other side in this step's shift."""
        return transfers(self.sequence)[step % len(self.sequence)]

    def shift_time(self, step: int) -> float:
        """[s] the shift of a step."""
        return self.shift_times[step % len(self.sequence)]

    def leg(self, step: int) -> str:
        return self.sequence[step % len(self.sequence)]

    def first_phase(self) -> GaitPhase:
        return GaitPhase("stand", -1, None, 0.0, self.start)

    def next_phase(self, phase: GaitPhase, t: float, shift: float | None = None) -> GaitPhase:
        """The phase that follows `phase` when it ends at t [s]; `shift` [s]: the duration
        of a shift that follows, if not the schedule's."""
        if phase.kind in ("stand", "load"):
            step = phase.step + 1
            return GaitPhase("shift", step, self.leg(step), t,
                             self.shift_time(step) if shift is None else shift)
        if phase.kind == "shift":
            return GaitPhase("swing", phase.step, phase.leg, t, self.swing_time)
        return GaitPhase("load", phase.step, phase.leg, t, self.load_time)

    def planned_phases(self, until: float) -> list[GaitPhase]:
        """The nominal timeline up to `until` [s]: each phase ends at its planned time."""
        phases = [self.first_phase()]
        while phases[-1].t_end < until:
            phases.append(self.next_phase(phases[-1], phases[-1].t_end))
        return phases
