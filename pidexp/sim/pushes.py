"""Seeded random pushes (Fig. 8: a person poking the swing leg and the torso).

`expand_random_pushes(spec)` turns a `random_pushes:` config block into plain
disturbances: the window is cut into `count` equal slots, push i lies inside
slot i (so pushes never overlap) and acts on `targets[i % len(targets)]`; its
duration, start, magnitude and direction are drawn from `numpy.random.default_rng(seed)`.
The same spec always gives the same pushes.

A push (fixed or random) may name the body `swing` (`SWING`): it then acts on the
foot of whichever leg swings at the tick (at the foot-sphere centre on that leg's
shank; its own offset is not used) and on nothing while four feet stand, as a
person poking a walking robot's moving leg would (`swing_pushes`).
"""

from __future__ import annotations

import math

import numpy as np

from pidexp.sim.config import Disturbance, RandomPushesConfig


def expand_random_pushes(spec: RandomPushesConfig) -> tuple[Disturbance, ...]:
    """The pushes described by `spec`, in time order."""
    rng = np.random.default_rng(spec.seed)
    start, end = spec.window
    slot = (end - start) / spec.count if spec.count else 0.0
    pushes = []
    for i in range(spec.count):
        duration = min(float(rng.uniform(*spec.duration)), slot)
        t0 = start + i * slot + float(rng.uniform(0.0, slot - duration))
        magnitude = float(rng.uniform(*spec.force))
        azimuth = float(rng.uniform(0.0, 2 * math.pi))
        vertical = float(rng.uniform(-spec.vertical, spec.vertical))
        horizontal = math.sqrt(1.0 - vertical**2)
        direction = (horizontal * math.cos(azimuth), horizontal * math.sin(azimuth), vertical)
        target = spec.targets[i % len(spec.targets)]
        magnitude *= target.scale
        pushes.append(Disturbance(
            start=t0, duration=duration, force=tuple(magnitude * c for c in direction),
            body=target.body, offset=target.offset,
        ))
    return tuple(pushes)


SWING = "swing"  # body alias: the shank of the leg swinging at the tick


def swing_body(leg: str) -> str:
    """The body a `swing` push acts on while `leg` swings."""
    return f"{leg}_SHANK"


def swing_pushes(pushes: list, feet: dict) -> dict[str, list]:
    """Per leg, the pushes naming `swing` turned onto that leg's shank, at `feet[leg]` (the
    foot-sphere centre in the shank's frame [m]); pushes are `Push`es (anything with `body`,
    `offset` and `_replace`)."""
    return {leg: [p._replace(body=swing_body(leg), offset=np.asarray(foot, dtype=float))
                  for p in pushes if p.body == SWING] for leg, foot in feet.items()}


def all_disturbances(cfg) -> tuple[Disturbance, ...]:
    """The config's fixed disturbances followed by its random pushes."""
    return tuple(cfg.disturbances) + expand_random_pushes(cfg.random_pushes)
