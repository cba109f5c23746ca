"""What the contact and task overlays show at a tick, for both back ends: the MuJoCo
snapshots (`pidexp.tools.render`) and the Foxglove scene (`pidexp.log.foxglove`) draw the same
things, each in its own primitives."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from pidexp.model.robot import FEET


class FootOverlay(NamedTuple):
    leg: str
    centre: np.ndarray  # foot sphere centre [m], world
    point: np.ndarray  # its lowest point along the terrain normal
    normal: np.ndarray
    stance: bool
    usage: float  # measured friction-cone usage (nan without contact)
    force: np.ndarray | None  # measured contact force [N], when in contact
    swing: bool
    target: np.ndarray | None  # swing-foot reference position [m]


def usage_color(usage: float) -> tuple[float, float, float]:
    """RGB of a friction-cone usage: green at zero, yellow at half, red at the edge and
    beyond (nan: green)."""
    u = 0.0 if not math.isfinite(usage) else min(max(usage, 0.0), 1.0)
    return min(1.0, 2 * u), min(1.0, 2 * (1 - u)), 0.0


def foot_overlays(sim, data, foot_geom: dict[str, int], stance, swing_leg: str | None,
                  swing_target, contacts) -> list[FootOverlay]:
    """Each foot at the state in `data`: its contact point, cone and force, swing target
    (`stance`: the stance legs; `swing_target`: the swing-foot reference position [m],
    None without one; `contacts`: leg -> `pidexp.sim.world.FootContact`)."""
    radius = sim.robot.foot_radius
    out = []
    for leg in FEET:
        centre = data.geom_xpos[foot_geom[leg]]
        normal = sim.terrain.normal(centre[0], centre[1])
        contact = contacts[leg]
        swing = leg == swing_leg
        out.append(FootOverlay(
            leg=leg, centre=centre, point=centre - radius * normal, normal=normal,
            stance=leg in stance,
            usage=contact.cone_usage if contact.in_contact else float("nan"),
            force=np.asarray(contact.force) if contact.in_contact else None,
            swing=swing,
            target=np.asarray(swing_target, float) if swing and swing_target is not None
            else None,
        ))
    return out


def push_arrows(sim, data, t: float, body_id: dict[str, int], pushes=None
                ) -> list[tuple[np.ndarray, np.ndarray]]:
    """(application point [m], force [N]) of each push acting at t with a force (among
    `pushes`, default `sim.pushes`: those of the tick just simulated)."""
    out = []
    for push in sim.pushes if pushes is None else pushes:
        if push.scale(t) > 0.0 and np.any(push.force):
            bid = body_id[push.body]
            point = data.xpos[bid] + data.xmat[bid].reshape(3, 3) @ push.offset
            out.append((point, push.scale(t) * push.force))
    return out
