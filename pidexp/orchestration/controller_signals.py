"""A bridge until the Controller interface lands (`pidexp.control.interface`, issue 16):
the signals main's hierarchical controller logs, declared as the interface declares
them (`pidexp.control.outputs.hierarchical_signals`), and its `ControlOutput` packed
into one flat vector of them. With the interface merged, the runner takes
`controller.layout` and `out.values` instead and this module goes.
"""

from __future__ import annotations

import numpy as np

from pidexp.log.columns import Signal
from pidexp.model.robot import FEET

QP_STATUS = ("off", "solved", "skipped", "fallback")
TIMING = ("dynamics_us", "tasks_us", "estimate_us", "qp_build_us", "qp_solve_us", "tick_us")


def hierarchical_signals(nv: int) -> tuple[Signal, ...]:
    nj, nf = nv - 6, len(FEET)
    return (
        Signal("tau_joints", (nj,), "Nm", "joint torques applied (pinocchio joint order)"),
        Signal("tau", (nv,), "N, Nm", "tau = tau_u + tau_c (Eq. 12); base rows ~0"),
        Signal("tau_u", (nv,), "N, Nm", "motion torque, Eq. 15"),
        Signal("tau_c", (nv,), "N, Nm", "contact torque M_g J_c^T F_c, Eq. 12"),
        Signal("F_1", (3,), "N", "swing-foot impedance force; NaN on four feet"),
        Signal("F_2", (6,), "N, Nm", "torso impedance wrench, world"),
        Signal("fext_hat", (6,), "N, Nm", "estimated external wrench on the torso, Eq. 21"),
        Signal("fext_hat_swing", (3,), "N", "estimated external force on the swing foot"),
        Signal("eta", (nf, 3), "N", "predicted contact force with F_c = 0, Eq. 24"),
        Signal("contact_force", (nf, 3), "N", "predicted contact force lambda, Eq. 24"),
        Signal("F_c", (nf, 3), "N", "commanded force of the contact QP, Eq. 25"),
        Signal("slack", (nf,), "N", "cone slack of the contact QP"),
        Signal("gravity_norm", (), "N, Nm", "|gravity part of the torso's h_c|"),
        Signal("qp_status", (), "", "the contact QP's outcome", QP_STATUS),
        *(Signal(name, (), "us", f"wall time of the tick's {name[:-3].replace('_', ' ')}")
          for name in TIMING),
    )


class LegacyOutput:
    """Packs main's ControlOutput into the declared signals' flat vector."""

    def __init__(self, nv: int):
        self.signals = hierarchical_signals(nv)
        self.slices, start = {}, 0
        for s in self.signals:
            size = int(np.prod(s.shape, dtype=int))
            self.slices[s.name] = slice(start, start + size)
            start += size
        self.width = start

    def values(self, out, stance: tuple[str, ...]) -> np.ndarray:
        values = np.full(self.width, np.nan)
        at = self.slices
        for name in ("tau_joints", "tau", "tau_u", "tau_c", "F_2", "fext_hat"):
            values[at[name]] = getattr(out, name)
        if out.F_1 is not None:
            values[at["F_1"]] = out.F_1
        if out.fext_hat_swing is not None:
            values[at["fext_hat_swing"]] = out.fext_hat_swing
        rows = [FEET.index(leg) for leg in stance]
        for name in ("eta", "F_c"):
            flat = np.asarray(getattr(out, name), dtype=float).ravel()
            per_foot = values[at[name]].reshape(len(FEET), 3)
            if flat.size == 3 * len(rows):
                per_foot[rows] = flat.reshape(-1, 3)
        slack = np.asarray(out.slack, dtype=float).ravel()
        if slack.size == len(rows):
            values[at["slack"]][rows] = slack
        force = values[at["contact_force"]].reshape(len(FEET), 3)
        for leg, f in out.contact_force.items():
            force[FEET.index(leg)] = f
        values[at["gravity_norm"]] = out.gravity_norm
        values[at["qp_status"]] = QP_STATUS.index(out.qp_status)
        for name in TIMING:
            values[at[name]] = out.timing_us.get(name, np.nan)
        return values


def foot_kinematics(out) -> tuple[np.ndarray, np.ndarray]:
    """(4, 3) contact points [m] and their velocities [m/s] at the tick's state, from
    main's controller terms (the interface's runner computes them from the state)."""
    terms = out.terms
    pos = np.array([terms.foot_pos[leg] for leg in FEET])
    vel = np.array([terms.J_foot[leg] for leg in FEET]) @ out.v
    return pos, vel
