"""What a run logs per tick: the declared groups, the tick's row, the derived columns.

`run_groups` declares the run's signals (state, feet, contacts, references,
disturbances, the scenario's numeric gait columns, the controller's declared signals);
`RunLog.record` copies one tick's vectors into the tick log's row; `derive` computes,
for a whole block at once, what the files show beside the raw signals (the base's roll,
pitch, yaw, the sliding velocities, the predicted cone usages, the force norms of
Fig. 5); `RunLog.frame` gives the documented ``timeseries.csv`` table of the rows so far
(the metrics' input, in memory). The CSV and MCAP writers (`pidexp.log.csvfile`,
`pidexp.log.mcapfile`) receive each finished block with its derived columns.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np

from pidexp.control.contact_qp import contact_frame, cone_usages
from pidexp.log.columns import Group, Signal, TickLog, flag
from pidexp.model.robot import FEET
from pidexp.sim.world import cone_usages_of

NO_SWING = "none"  # the swing_leg label without a swing foot
_F0, _F1, _F2, _F3 = FEET
SWING_LABELS = (NO_SWING, *FEET)


def run_groups(joint_names: Sequence[str], push_bodies: Sequence[str], controller: Sequence,
               scenario_numbers: Sequence[str] = ()) -> list[Group]:
    """The run's groups. `controller`: the controller's declared signals (its layout);
    `scenario_numbers`: the numeric keys of the scenario's `columns`."""
    nj = len(joint_names)
    nq, nv = 7 + nj, 6 + nj
    nf = len(FEET)
    return [
        Group("state", (
            Signal("t", (), "s", "simulated time of the tick"),
            Signal("q", (nq,), "m, -, rad", "configuration the tick's control was computed "
                   "at: base position, quaternion x y z w, joint angles (pinocchio order)"),
            Signal("v", (nv,), "m/s, rad/s", "generalised velocity: base twist in the base "
                   "frame, joint rates"),
        )),
        Group("feet", (
            Signal("pos", (nf, 3), "m", "contact point of each foot at the tick's state, world"),
            Signal("vel", (nf, 3), "m/s", "velocity of the contact point's material point"),
        )),
        Group("contact", (
            flag("in_contact", "MuJoCo reports a contact at the foot after the tick's steps",
                 (nf,)),
            Signal("grf", (nf, 3), "N", "measured contact force on the foot, world"),
            Signal("frame", (nf, 3, 3), "", "the contact frame at each foot, rows t1, t2, n "
                   "(the first of its contacts; identity without contact)"),
            Signal("cone", (nf,), "", "measured friction-cone usage |f_t| / (mu f_n) "
                   "(a block at a time; several contacts: the largest of theirs)"),
        )),
        Group("reference", (
            Signal("torso_pos", (3,), "m", "torso position reference"),
            Signal("swing_leg", (), "", "the swing leg", SWING_LABELS),
            Signal("swing_pos", (3,), "m", "swing-foot position reference"),
            flag("stance", "the controller treats the foot as a stance foot", (nf,)),
            Signal("gravity_comp", (), "", "share of gravity the controller's model compensates"),
            Signal("normal", (nf, 3), "", "terrain normal under each foot, world"),
        )),
        Group("disturbance", (
            Signal("wrench", (6,), "N, Nm", "sum of the active pushes' forces and torques, world"),
            *(Signal(f"force_{body}", (3,), "N", f"sum of the active pushes on {body}")
              for body in push_bodies),
        )),
        Group("scenario", tuple(Signal(name, (), "", "the scenario's tick column")
                                for name in scenario_numbers)),
        Group("controller", tuple(controller)),
    ]


class Derived(NamedTuple):
    """Per-block columns computed from the raw signals (rows: ticks)."""

    base_rpy: np.ndarray  # (n, 3) [rad] of the base's rotation (pinocchio's rpy convention)
    swing_actual: np.ndarray  # (n, 3) [m] the swing foot's contact point (NaN without swing)
    slidevel: np.ndarray  # (n, 4, 3) [m/s] J v - (J v . n) n per foot
    cone_pred: np.ndarray  # (n, 4) predicted cone usage (NaN off stance or not finite)
    torso_error: np.ndarray  # (n, 3) [m] base position - torso position reference


def rpy_of_quaternions(quat_xyzw: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw [rad] of unit quaternions (n, 4), as pinocchio.rpy.matrixToRpy
    reads them off the rotation matrix."""
    x, y, z, w = quat_xyzw.T
    r00 = 1 - 2 * (y * y + z * z)
    r10 = 2 * (x * y + z * w)
    r20 = 2 * (x * z - y * w)
    r21 = 2 * (y * z + x * w)
    r22 = 1 - 2 * (x * x + y * y)
    return np.stack([np.arctan2(r21, r22), np.arctan2(-r20, np.hypot(r00, r10)),
                     np.arctan2(r10, r00)], axis=1)


class RunLog:
    """The run's tick log with the producers' places in a row precomputed."""

    def __init__(self, groups: Sequence[Group], mu: float, friction: float, contacts,
                 feet: Callable, sinks: Sequence[Callable] = (),
                 text_columns: Sequence[str] = (), block_columns: Callable | None = None,
                 block_keys: Sequence[str] = (), capacity: int = 0):
        self.log = TickLog(groups, sinks=[self._write_block], capacity=capacity)
        self.contacts = contacts  # pidexp.sim.contacts.FootContactBlock of the world
        # (q, v, normals) of a block -> its feet's contact points and velocities (n, 4, 3)
        # (pidexp.control.fast.terms.TermsComputer.contact_kinematics_of)
        self.feet = feet
        self.mu = mu  # the QP's friction coefficient (predicted cone usage)
        self.friction = friction  # the world's (measured cone usage)
        self.sinks = list(sinks)
        self.text_columns = tuple(text_columns)  # the scenario's text tick columns
        self._text_rows: list[tuple] = []  # the open block's text tuples, a tick each
        self._all_texts: dict[str, list] = {name: [] for name in self.text_columns}
        self._derived: list[Derived] = []
        s = self.log.slots
        self.controller_signals = tuple(g for g in groups if g.name == "controller")[0].signals
        self._at = {key: slot.columns for key, slot in s.items()}
        # the scenario's block columns (q (n, nq) of a block -> (n, len(block_keys)),
        # filled when the block is written) sit after its tick columns in the group
        self.block_columns = block_columns
        self._block_keys = tuple(block_keys)
        self._block_at = (slice(s[("scenario", block_keys[0])].columns.start,
                                s[("scenario", block_keys[-1])].columns.stop)
                          if block_keys else slice(0, 0))
        self._scenario = [(name, s[("scenario", name)].columns.start)
                          for g in groups if g.name == "scenario" for name in
                          (sig.name for sig in g.signals) if name not in self._block_keys]
        # the scenario's scalar columns, side by side in the row (a group's signals are)
        starts = [i for _, i in self._scenario]
        self._scenario_columns = slice(starts[0], starts[-1] + 1) if starts else slice(0, 0)
        slots = [s[("controller", x.name)].columns for x in self.controller_signals]
        self._controller = slice(slots[0].start, slots[-1].stop) if slots else slice(0, 0)
        self._body_columns = [(name[len("force_"):], slot.columns) for (group, name), slot
                              in s.items() if group == "disturbance" and name != "wrench"]
        self._body_of = dict(self._body_columns)
        self._bodies = (slice(self._body_columns[0][1].start, self._body_columns[-1][1].stop)
                        if self._body_columns else slice(0, 0))  # every body's columns
        self._feet_pos, self._feet_vel = s[("feet", "pos")].columns, s[("feet", "vel")].columns
        self._t = s[("state", "t")].columns.start
        self.references = ReferenceColumns(self.log)

    @property
    def ticks(self) -> int:
        return self.log.ticks

    def record(self, t, q, v, ref, wrench, pushes, values, scenario=None, feet=None) -> None:
        """Copy one tick into the log (vectors in their declared shapes; `values`: the
        controller's declared signals, flat), and gather MuJoCo's foot contacts after
        the tick's steps (summed per foot when the block is written); `scenario`: the
        scenario's `ScenarioColumns`, their values now; `feet`: the feet's contact points
        and velocities (4, 3) at (q, v) with the references' normals, if the tick has
        computed them (else they are computed when the block is written, `feet`)."""
        at = self._at
        row = self.log.next_row()  # (a full block is written first)
        self.contacts.gather()
        row[self._t] = t
        row[at["state", "q"]] = q
        row[at["state", "v"]] = v
        references = self.references
        row[references.columns] = references.now(ref)
        row[at["disturbance", "wrench"]] = wrench
        if self._body_columns:
            row[self._bodies] = 0.0  # no push on the body at t
            for p in pushes:
                if p.active(t):  # (a ramp's share of the push)
                    row[self._body_of[p.body]] += p.scale(t) * p.force
        row[self._controller] = values
        if feet is not None:
            pos, vel = feet
            row[self._feet_pos] = pos.reshape(-1)
            row[self._feet_vel] = vel.reshape(-1)
        if scenario is not None:
            row[self._scenario_columns] = scenario.numbers  # side by side: one assignment
            self._text_rows.append(scenario.text)

    def flush(self) -> None:
        self.log.flush()

    def _write_block(self, rows: np.ndarray, first: int) -> None:
        in_contact, force, frame, several_usage = self.contacts.take()
        n, slot, view = len(rows), self.log.slot, self.log.view
        todo = np.flatnonzero(np.isnan(rows[:, self._feet_pos.start]))  # not recorded
        if len(todo):
            pos, vel = self.feet(view(rows, "state", "q")[todo], view(rows, "state", "v")[todo],
                                 view(rows, "reference", "normal")[todo])
            rows[todo, self._feet_pos] = pos.reshape(len(todo), -1)
            rows[todo, self._feet_vel] = vel.reshape(len(todo), -1)
        rows[:, slot("contact", "in_contact").columns] = in_contact
        rows[:, slot("contact", "grf").columns] = force.reshape(n, -1)
        rows[:, slot("contact", "frame").columns] = frame.reshape(n, -1)
        if self.block_columns is not None:
            rows[:, self._block_at] = self.block_columns(view(rows, "state", "q"))
        measured_cone_usages(self.log, rows, self.friction, several_usage)
        by_column = list(zip(*self._text_rows)) or [()] * len(self.text_columns)
        texts = {name: [x or None for x in by_column[i]]
                 for i, name in enumerate(self.text_columns)}
        for name in self.text_columns:
            self._all_texts[name] += texts[name]
        self._text_rows = []
        derived = derive(self.log, rows, self.mu)
        self._derived.append(derived)
        for sink in self.sinks:
            sink(rows, derived, texts, first)

    def view(self, rows: np.ndarray, group: str, name: str) -> np.ndarray:
        return self.log.view(rows, group, name)

    def all_rows(self) -> tuple[np.ndarray, Derived, dict[str, list]]:
        """Every logged row (after `flush`), its derived columns and the text columns."""
        rows = self.log.columns()
        if not self._derived:
            return rows, derive(self.log, rows, self.mu), dict(self._all_texts)
        if len(self._derived) > 1:
            self._derived = [Derived(*(np.concatenate(parts) for parts in zip(*self._derived)))]
        return rows, self._derived[0], dict(self._all_texts)


class ReferenceColumns:
    """The reference group's values of the current tick, side by side as in the row (one
    copy per tick): the torso's (and a swing foot's) position every tick, the swing leg,
    the stance flags, the gravity share and the normals only when they change (the
    normals: another dict or array, as the fast controller tells them apart)."""

    def __init__(self, log: TickLog):
        at = {name: log.slot("reference", name).columns
              for name in ("torso_pos", "swing_leg", "swing_pos", "stance", "gravity_comp",
                           "normal")}
        self.columns = slice(min(c.start for c in at.values()), max(c.stop for c in at.values()))
        if self.columns.stop - self.columns.start != sum(c.stop - c.start for c in at.values()):
            raise ValueError("the reference group's columns are not side by side")
        o = self.columns.start
        self._at = {name: slice(c.start - o, c.stop - o) for name, c in at.items()}
        self._leg, self._gravity = at["swing_leg"].start - o, at["gravity_comp"].start - o
        self.values = np.full(self.columns.stop - o, np.nan)
        self._swing_code = {None: 0.0, **{leg: float(SWING_LABELS.index(leg)) for leg in FEET}}
        self._swing_shown = False  # the values hold a swing position
        self._stance: tuple | None = None  # the stance, normals and arrays the values show
        self._normals: tuple = (None,) * (1 + len(FEET))

    def now(self, ref) -> np.ndarray:
        """The values of the tick of references `ref` (the same vector, updated)."""
        values, at = self.values, self._at
        values[at["torso_pos"]] = ref.torso.pos[0]
        swing = ref.swing if ref.swing_leg is not None else None
        if swing is not None:
            values[at["swing_pos"]] = swing.pos
            self._swing_shown = True
        elif self._swing_shown:
            values[at["swing_pos"]] = np.nan
            self._swing_shown = False
        values[self._leg] = self._swing_code[ref.swing_leg]
        values[self._gravity] = ref.gravity_scale
        if ref.stance != self._stance:
            self._stance = ref.stance
            values[at["stance"]] = [float(leg in ref.stance) for leg in FEET]
        normals, (seen, a0, a1, a2, a3) = ref.normals, self._normals
        if not (normals is seen and normals[_F0] is a0 and normals[_F1] is a1
                and normals[_F2] is a2 and normals[_F3] is a3):
            arrays = [normals[leg] for leg in FEET]
            self._normals = (normals, *arrays)
            values[at["normal"]] = np.concatenate(arrays)
        return values


def measured_cone_usages(log: TickLog, rows: np.ndarray, friction: float,
                         several_usage: np.ndarray) -> None:
    """Fill the block's measured cone usages (`contact.cone`, NaN without contact): a foot
    with one contact, from its measured force in its contact frame
    (`pidexp.sim.world.cone_usages_of`); a foot with several, the largest of its contacts'
    own (`several_usage`, `pidexp.sim.contacts.own_frame_usages`)."""
    usage = cone_usages_of(log.view(rows, "contact", "grf"), log.view(rows, "contact", "frame"),
                           friction)
    usage = np.where(np.isnan(several_usage), usage, several_usage)
    in_contact = log.view(rows, "contact", "in_contact") > 0.5
    rows[:, log.slot("contact", "cone").columns] = np.where(in_contact, usage, np.nan)


def derive(log: TickLog, rows: np.ndarray, mu: float) -> Derived:
    """The derived columns of a block of rows (see `Derived`)."""
    n = len(rows)
    q = log.view(rows, "state", "q")
    base_rpy = rpy_of_quaternions(q[:, 3:7])
    foot_pos = log.view(rows, "feet", "pos")
    vel = log.view(rows, "feet", "vel")
    normal = log.view(rows, "reference", "normal")
    slidevel = vel - np.sum(vel * normal, axis=2, keepdims=True) * normal
    code = log.view(rows, "reference", "swing_leg")
    swing_actual = np.full((n, 3), np.nan)
    for k in range(len(FEET)):
        at = code == k + 1
        swing_actual[at] = foot_pos[at, k]
    cone_pred = np.full((n, len(FEET)), np.nan)
    if log.has("controller", "contact_force") and n:
        force = log.view(rows, "controller", "contact_force").reshape(-1, 3)
        stance = log.view(rows, "reference", "stance").reshape(-1) > 0.5
        flat_normal = normal.reshape(-1, 3)
        usable = stance & np.isfinite(force).all(axis=1) & np.isfinite(flat_normal).all(axis=1)
        if usable.any():
            frames = _frames(flat_normal[usable])
            usage = np.array(cone_usages(force[usable], frames, mu))
            flat = cone_pred.reshape(-1)
            flat[np.flatnonzero(usable)] = np.where(np.isfinite(usage), usage, np.nan)
    torso_error = q[:, :3] - log.view(rows, "reference", "torso_pos")
    return Derived(base_rpy, swing_actual, slidevel, cone_pred, torso_error)


def _frames(normals: np.ndarray) -> np.ndarray:
    """`contact_frame` of each normal (m, 3), each distinct normal built once (found as
    one byte string per row: numpy's row-wise `unique(axis=0)` cost 4x more)."""
    flat = np.ascontiguousarray(normals, dtype=float)
    rows = flat.view(np.dtype((np.void, flat.itemsize * flat.shape[1])))[:, 0]
    _, first, inverse = np.unique(rows, return_index=True, return_inverse=True)
    return np.array([contact_frame(flat[i]) for i in first.tolist()])[inverse.reshape(-1)]
