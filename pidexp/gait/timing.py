"""The crawl's timing law: phase times from the commanded velocity.

A crawl moves one foot at a time: every foot steps once per cycle T of four steps,
and a foot's stride is the distance the command moves it in a cycle, L = s T, with s
the speed the command asks of the fastest foot (`BodyCommand.foot_speed`, turning
included). Each step is a shift (four feet down, the torso moving into the coming
support triangle), a swing and a load (four feet down, the new foot taking its
share). The phase times are the shortest that keep two accelerations inside their
budgets, each motion being a minimum-jerk-like blend whose peak acceleration is
A d / t^2 for a distance d in a time t (A = 5.77, `PEAK`):

- **swing**: the foot rises `apex`, travels L horizontally and comes down again, each
  in its window of the swing (`pidexp.gait.swing.duration_for`): t_swing is the
  shortest swing whose three blends peak at no more than a_swing =
  `walk.swing_acceleration`. The swing leg's acceleration pushes back
  on the body: it moves the centre of pressure inside the support triangle and takes
  a share of the friction budget (on the slope most of it).
- **torso transfer**: the crawl LH, LF, RH, RF lifts both legs of one side in turn,
  so the torso only crosses to the other side twice per cycle, before the first leg of
  each side; it must move `sway` (the distance between the two sides' support regions,
  from the nominal footprint and the support margin: `nominal_sway`) in the four-feet
  time of that step, load + shift: t_transfer = sqrt(A sway / a_sway), a_sway =
  `walk.sway_acceleration`. The shift of a step that stays on its side lasts
  SHIFT_MIN.
- **load**: `walk.load_time`.

    T = 4 (t_swing + t_load) + 2 SHIFT_MIN + 2 max(t_transfer - t_load, SHIFT_MIN)

Since t_swing grows with L = s T, T is the fixed point of that equation (found by
iteration; it exists while the swing's share of T shrinks as T grows). Its stride is
capped at `walk.stride`: a command that would need a longer one keeps the timing
of the cap and the reach correction then shortens the steps (`walk_speed_mean` is
lower than commanded).

**Start ramp.** The walk starts from the standing pose, every foot at its nominal offset
under its hip, and the command ramps up linearly from zero over R seconds (the nominal
path then runs on the time sigma(t) = t^2 / (2 R), later t - R / 2). A foot's first
foothold is the nominal path's point at its first mid-stance m_k (`footholds`), so its
first step is v sigma(m_k); it must be no longer than a stride, v T, for every foot:

    R = 2 max_k max(m_k - T, 0),   m_k = lift-off_k + t_swing + (T - t_swing) / 2

with the lift-offs of the first cycle as the law times them (`start_ramp`). The ramp
costs v R / 2 of distance; a whole cycle's ramp (R = T) would cost more than needed.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from pidexp.gait.config import SHORTEST_PHASE
from pidexp.gait.swing import PEAK, duration_for

SHIFT_MIN = SHORTEST_PHASE  # [s] shift of a step whose torso stays on its side
SWING_MIN = 2 * SHORTEST_PHASE  # [s] shortest swing, whatever the accelerations allow


class GaitTiming(NamedTuple):
    cycle: float  # [s] T, every foot stepping once
    swing: float  # [s]
    load: float  # [s]
    shift_side: float  # [s] shift of a step on the torso's side
    shift_transfer: float  # [s] shift of a step whose torso crosses over
    stride: float  # [m] the fastest foot's step per cycle

    def shift(self, transfer: bool) -> float:
        return self.shift_transfer if transfer else self.shift_side


def transfer_time(sway: float, acceleration: float) -> float:
    """[s] the shortest rest-to-rest blend over sway [m] within the acceleration [m/s^2]."""
    return math.sqrt(PEAK * sway / acceleration)


def timing_law(foot_speed: float, sway: float, walk) -> GaitTiming:
    """Phase times [s] for a command whose fastest foot moves at foot_speed [m/s] and a
    torso sway [m] (module docstring); `walk`: the config's `walk` block."""
    load = walk.load_time
    shift_transfer = max(transfer_time(sway, walk.sway_acceleration) - load, SHIFT_MIN)
    fixed = 4 * load + 2 * SHIFT_MIN + 2 * shift_transfer

    def swing_for(stride: float) -> float:
        return max(duration_for(stride, walk.apex_height, walk.apex_height,
                                walk.swing_acceleration), SWING_MIN)

    cycle = fixed + 4 * swing_for(0.0)
    for _ in range(100):
        new = fixed + 4 * swing_for(min(foot_speed * cycle, walk.stride))
        if abs(new - cycle) < 1e-9:
            break
        cycle = new
    stride = min(foot_speed * cycle, walk.stride)
    return GaitTiming(cycle=cycle, swing=swing_for(stride), load=load, shift_side=SHIFT_MIN,
                      shift_transfer=shift_transfer, stride=stride)


def start_ramp(timing: GaitTiming, sequence: tuple[str, ...]) -> float:
    """[s] the shortest start ramp of the command that keeps every foot's first step within
    one stride (module docstring, "Start ramp")."""
    t, worst = 0.0, 0.0
    for crossing in transfers(tuple(sequence)):
        liftoff = t + timing.shift(crossing)
        mid_stance = liftoff + timing.swing + (timing.cycle - timing.swing) / 2
        worst = max(worst, mid_stance - timing.cycle)
        t = liftoff + timing.swing + timing.load
    return 2.0 * worst


def transfers(sequence: tuple[str, ...]) -> tuple[bool, ...]:
    """Per step of the sequence: whether its swing leg is on the other side (L / R) of the
    previous step's, i.e. the torso crosses over in its shift."""
    return tuple(leg[0] != sequence[i - 1][0] for i, leg in enumerate(sequence))
