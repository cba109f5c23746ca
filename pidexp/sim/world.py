"""The simulated world: ANYmal on a terrain in headless MuJoCo.

Elliptic friction cones with noslip iterations (MuJoCo's pyramidal cone is an L1
cone and let standing feet creep; docs/DERIVATIONS.md §10), torques held over the physics
steps of one control tick, pushes applied as body wrenches at a point.

The time is the count of physics steps over the rate (steps per second, `SimConfig.rate`),
not MuJoCo's running sum of the step (8 s of 0.5 ms steps sum to 1.7e-12 s off, and a
push declared at 4.0 s would start one step late); `data.time` is set to it after every
`mj_step` call (nothing in the model reads it).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import NamedTuple

import mujoco
import numpy as np

from pidexp.model.robot import FEET, PinocchioRobot, mujoco_robot_spec
from pidexp.sim.contacts import (
    FootContactBlock, foot_contact_rows, foot_sums, own_frame_usages, world_forces,
)
from pidexp.sim.mjwarnings import WarningCounters
from pidexp.sim.terrain import Terrain
from pidexp.model.state import StateMap


class Push(NamedTuple):
    """One disturbance: a wrench on a body over [start, start + duration) [s], ramped up
    over its first `rise` and down over its last `fall` seconds (0: a step)."""

    start: float
    duration: float
    force: np.ndarray  # (3,) [N], world, at full size
    torque: np.ndarray  # (3,) [Nm], world, at full size
    body: str
    offset: np.ndarray  # (3,) [m], point of action in the body frame
    rise: float = 0.0  # [s]
    fall: float = 0.0  # [s]

    def active(self, t: float) -> bool:
        return self.start <= t < self.start + self.duration

    def scale(self, t: float) -> float:
        """The fraction of the full wrench acting at t: 0 outside the push, 1 between the
        ramps, linear on them."""
        if not self.active(t):
            return 0.0
        s = 1.0
        if self.rise > 0.0:
            s = min(s, (t - self.start) / self.rise)
        if self.fall > 0.0:
            s = min(s, (self.start + self.duration - t) / self.fall)
        return s


class FootContact(NamedTuple):
    """MuJoCo's contact at one foot: force on the robot (world) and its frame."""

    in_contact: bool
    force: np.ndarray  # (3,) [N], world, on the robot
    frame: np.ndarray  # (3, 3) rows t1, t2, n (n out of the ground)
    cone_usage: float  # |f_t| / (mu f_n), nan when not in contact


def cone_usages_of(force: np.ndarray, frame: np.ndarray, friction: float) -> np.ndarray:
    """Friction-cone usage |f_t| / (mu f_n) of measured contact forces (..., 3) [N] in
    their feet's frames (..., 3, 3) (rows t1, t2, n); inf where f_n <= 1e-9 N."""
    in_frame = (frame @ force[..., None])[..., 0]  # the force in each foot's frame
    fz = in_frame[..., 2]
    return np.divide(np.hypot(in_frame[..., 0], in_frame[..., 1]), friction * fz,
                     out=np.full(fz.shape, np.inf), where=fz > 1e-9)


class FootContacts(Mapping):
    """MuJoCo's contacts at the four feet as arrays (rows in `FEET` order); also a
    mapping leg -> `FootContact`. The cone usages are computed when first read (the
    tick log computes them for a whole block at once, `cone_usages_of`)."""

    def __init__(self, in_contact: np.ndarray, force: np.ndarray, frame: np.ndarray,
                 friction: float, several_usage: np.ndarray | None = None):
        self.in_contact = in_contact  # (4,) bool
        self.force = force  # (4, 3) [N], world, on the robot (zero without contact)
        self.frame = frame  # (4, 3, 3) rows t1, t2, n (identity without contact)
        self.friction = friction
        self.several_usage = several_usage  # (4,) `contacts.own_frame_usages`, NaN: one
        self._cone: np.ndarray | None = None

    @property
    def cone(self) -> np.ndarray:
        """(4,) |f_t| / (mu f_n) (nan without contact, inf for f_n <= 1e-9 N)."""
        if self._cone is None:
            usage = cone_usages_of(self.force, self.frame, self.friction)
            if self.several_usage is not None:  # a foot with several contacts: their largest
                usage = np.where(np.isnan(self.several_usage), usage, self.several_usage)
            self._cone = np.where(self.in_contact, usage, np.nan)
        return self._cone

    def __getitem__(self, leg: str) -> FootContact:
        k = FEET.index(leg)
        return FootContact(bool(self.in_contact[k]), self.force[k], self.frame[k],
                           float(self.cone[k]))

    def __iter__(self) -> Iterator[str]:
        return iter(FEET)

    def __len__(self) -> int:
        return len(FEET)


_NO_CONTACT = (np.zeros(len(FEET), dtype=bool), np.zeros((len(FEET), 3)),
               np.tile(np.eye(3), (len(FEET), 1, 1)))


class World:
    """MuJoCo model and data with the name maps to the controller's model."""

    def __init__(self, robot: PinocchioRobot, terrain: Terrain, sim_cfg):
        spec = mujoco_robot_spec(friction=sim_cfg.friction)
        for leg in FEET:
            spec.body(f"{leg}_FOOT").geoms[0].name = f"{leg}_foot"
        terrain.add_to_spec(spec, friction=sim_cfg.friction)
        spec.option.timestep = sim_cfg.dt
        spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
        spec.option.noslip_iterations = sim_cfg.noslip_iterations
        spec.option.impratio = sim_cfg.impratio
        spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self.rate = sim_cfg.rate  # physics steps per second (1 / dt, an integer)
        self.steps = 0  # physics steps since the reset: the time is steps / rate
        self.warnings = WarningCounters(self.data, self.rate)  # checked after every step
        self.terrain = terrain
        self.friction = sim_cfg.friction
        self.map = StateMap.build(robot.model, self.model)
        self.foot_geom = {
            leg: mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, f"{leg}_foot")
            for leg in FEET
        }
        self._leg_of_geom = {g: leg for leg, g in self.foot_geom.items()}
        self._leg_index = np.full(self.model.ngeom, -1, dtype=np.intp)  # geom -> foot (FEET)
        for k, leg in enumerate(FEET):
            self._leg_index[self.foot_geom[leg]] = k
        self.body_names = tuple(self.model.body(i).name for i in range(1, self.model.nbody))
        self._body_ids: dict[str, int] = {}
        self._pushed = False  # whether xfrc_applied holds a push from the last step
        self._state: tuple[np.ndarray, np.ndarray] | None = None  # state() since the last step
        d = self.data  # views of MuJoCo's buffers (fixed for the life of data), fetched once
        self._body_arrays = (d.xpos, d.xmat, d.xipos, d.xfrc_applied)

    @property
    def time(self) -> float:
        """[s] the physics steps taken since the reset over the rate (`data.time` too)."""
        return self.steps / self.rate

    def reset(self, q: np.ndarray, v: np.ndarray) -> None:
        mujoco.mj_resetData(self.model, self.data)  # data.time = 0
        self.steps = 0
        self.warnings.restart()
        self._pushed = False
        self._state = None
        self.map.to_mujoco(q, v, self.data.qpos, self.data.qvel)
        mujoco.mj_forward(self.model, self.data)

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """The robot's state in pinocchio's convention (fresh copies).

        Converted once per `step` / `reset` and cached: the loop asks for the state
        after a step three times (divergence check, fall check, the next tick). Code
        that writes `data.qpos` / `data.qvel` itself calls `reset` or `forget_state`."""
        if self._state is None:
            self._state = self.map.to_pin(self.data.qpos, self.data.qvel)
        q, v = self._state
        return q.copy(), v.copy()

    def peek_state(self) -> tuple[np.ndarray, np.ndarray]:
        """`state` without the copies, for code that only reads it (never write to them)."""
        if self._state is None:
            self._state = self.map.to_pin(self.data.qpos, self.data.qvel)
        return self._state

    def forget_state(self) -> None:
        """Drop the cached state (after writing MuJoCo's qpos / qvel directly)."""
        self._state = None

    def step(self, tau_joints: np.ndarray, n_steps: int, pushes: list[Push]) -> None:
        """Hold `tau_joints` (pinocchio joint order) for n_steps physics steps.

        Without a push acting in these steps (and none left in xfrc_applied) MuJoCo
        takes all n_steps in one call; otherwise the pushes are set step by step. MuJoCo's
        warning counters are read after each call (before `data.time` is set to the step
        count's time: a reset shows there as MuJoCo's time from 0): a reset raises
        `pidexp.sim.mjwarnings.SimulationReset` (a SimulationDiverged)."""
        self._state = None
        self.map.joint_torques_to_ctrl(tau_joints, self.data.ctrl)
        near = self._pushes_within(pushes, n_steps)
        if not self._pushed and not near:
            self._advance(n_steps)
            return
        for _ in range(n_steps):
            self._apply_pushes(near)
            self._advance(1)

    def _advance(self, n_steps: int) -> None:
        """n_steps physics steps in one `mj_step` call, counted; MuJoCo's warnings checked."""
        first = self.steps
        mujoco.mj_step(self.model, self.data, nstep=n_steps)
        self.steps = first + n_steps
        try:
            self.warnings.check(first, n_steps)
        finally:
            self.data.time = self.steps / self.rate

    def _pushes_within(self, pushes: list[Push], n_steps: int) -> list[Push]:
        """The pushes that may act during the next n_steps physics steps (one step of
        margin either side, so float rounding of the step times cannot hide one): the
        only ones `_apply_pushes` need look at in these steps."""
        if not pushes:
            return []
        t0 = (self.steps - 1) / self.rate
        t1 = (self.steps + n_steps + 1) / self.rate
        return [p for p in pushes if p.start <= t1 and p.start + p.duration > t0]

    def applied_wrench(self, pushes: list[Push], t: float | None = None) -> np.ndarray:
        """Sum of the active pushes' forces and torques [N, Nm], world (ground truth)."""
        t = self.time if t is None else t
        total = np.zeros(6)
        for push in pushes:
            if push.active(t):
                s = push.scale(t)
                total[:3] += s * push.force
                total[3:] += s * push.torque
        return total

    def _apply_pushes(self, pushes: list[Push]) -> None:
        t = self.time
        active = [push for push in pushes if push.active(t)]
        if not active and not self._pushed:
            return
        xpos, xmat, xipos, xfrc = self._body_arrays
        xfrc.fill(0.0)
        self._pushed = bool(active)
        for push in active:  # force at the point: torque + (point - CoM) x force
            bid = self._body_id(push.body)
            point = xpos[bid] + xmat[bid].reshape(3, 3).dot(push.offset)  # matmul's bits
            lx, ly, lz = (point - xipos[bid]).tolist()
            s = push.scale(t)
            fx, fy, fz = (s * push.force).tolist()
            tx, ty, tz = (s * push.torque).tolist()
            xfrc[bid] += (fx, fy, fz, tx + (ly * fz - lz * fy),
                          ty + (lz * fx - lx * fz), tz + (lx * fy - ly * fx))

    def _body_id(self, name: str) -> int:
        bid = self._body_ids.get(name)
        if bid is None:
            bid = self._body_ids[name] = mujoco.mj_name2id(
                self.model, mujoco.mjtObj.mjOBJ_BODY, name
            )
        return bid

    def foot_contacts(self) -> FootContacts:
        """Measured contact force at each foot (summed over its contacts), as arrays,
        from MuJoCo's contact arrays (`pidexp.sim.contacts`): no Python object or call
        per contact. The world force of each contact is R^T f by numpy's stacked matrix
        product (the bits of the contact-by-contact form); a foot's sum from zero in
        contact order, its first contact's frame (the force in that frame and the cone
        usage: `FootContacts.cone`)."""
        data = self.data
        if not data.ncon:
            return FootContacts(*(a.copy() for a in _NO_CONTACT), self.friction)
        c = data.contact
        frames, local, legs, flipped = foot_contact_rows(
            c.geom, c.frame, c.efc_address, c.dim, data.efc_force, self._leg_index)
        f = world_forces(frames, local)  # on geom2, world
        several = own_frame_usages(local, legs, np.array([0, len(legs)]), self.friction)[0]
        return FootContacts(*foot_sums(f, frames, legs, flipped), self.friction, several)

    def foot_contact_block(self) -> FootContactBlock:
        """`foot_contacts` of many ticks, gathered tick by tick and summed a block at a
        time (the tick log's)."""
        return FootContactBlock(self.data, self._leg_index, self.friction)

    def _foot_contact_rows(self, geom: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The feet's places in MuJoCo's contacts, in the order the contacts come (geom2
        before geom1 within one contact): contact indices, the feet (indices into FEET)
        and whether the foot is geom1 (its frame flips), as arrays."""
        legs = self._leg_index[geom[:, ::-1]]  # (ncon, 2): geom2's foot, geom1's (-1: none)
        rows, cols = np.nonzero(legs >= 0)  # row by row: geom2 before geom1
        return rows, legs[rows, cols], cols.astype(bool)

    def _foot_contact_list(self, geom: np.ndarray) -> list[tuple[int, str, float]]:
        """`_foot_contact_rows` as (contact index, leg, sign) triples, sign +1 when the
        foot is geom2 (for readers and tests)."""
        index, legs, flipped = self._foot_contact_rows(geom)
        return [(i, FEET[k], -1.0 if f else 1.0)
                for i, k, f in zip(index.tolist(), legs.tolist(), flipped.tolist())]
