"""MuJoCo's contacts at the feet, read from its contact arrays in compiled passes.

`foot_contact_rows` visits MuJoCo's contacts in order (within one, geom2 before geom1)
and gathers each foot contact's frame and its force in that frame, from ``efc_force``
at the contact's ``efc_address`` (what ``mj_contactForce`` copies for an elliptic
cone); numpy turns all of them into the world frame in one stacked product (R^T f,
numpy's own matrix product, as the contact-by-contact form computes it: the same
bits); `foot_sums` adds them up per foot, from zero in contact order with the sign of
the foot's side, and takes each foot's first contact's frame.

`FootContactBlock` does the same for a block of ticks: each tick one compiled call
copies its foot contacts into the block's buffers, and when the block is written one
stacked product and one compiled pass give every tick's per-foot sums (each contact's
product and each foot's sum as the tick-by-tick form computes them).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from pidexp.compiled import compile_options


@njit(**compile_options())
def gather_foot_contacts(geom, frame, efc_address, dim, efc_force, leg_index, frames,
                         local, legs, flipped, start):
    """Copy the feet's contacts among MuJoCo's (``geom`` (ncon, 2), ``frame`` (ncon, 9)
    rows n, t1, t2, ``efc_address``, ``dim``, ``efc_force``; ``leg_index``: geom id ->
    foot in FEET order or -1), in contact order, into rows start.. of ``frames`` (., 3,
    3), ``local`` (., 6: the force in the contact frame, mj_contactForce's layout),
    ``legs`` and ``flipped`` (the foot is geom1). Returns the row after the last, or
    minus the rows needed when the buffers are too short (nothing written)."""
    ncon = geom.shape[0]
    m = 0
    for i in range(ncon):
        m += (leg_index[geom[i, 0]] >= 0) + (leg_index[geom[i, 1]] >= 0)
    if start + m > legs.shape[0]:
        return -(start + m)
    j = start
    for i in range(ncon):
        for side in (1, 0):  # geom2's foot, then geom1's
            k = leg_index[geom[i, side]]
            if k < 0:
                continue
            for r in range(3):
                for c in range(3):
                    frames[j, r, c] = frame[i, 3 * r + c]
            for r in range(6):
                local[j, r] = 0.0
            a = efc_address[i]
            if a >= 0:
                for r in range(min(dim[i], 3)):
                    local[j, r] = efc_force[a + r]
            legs[j] = k
            flipped[j] = side == 0
            j += 1
    return j


@njit(**compile_options())
def foot_contact_rows(geom, frame, efc_address, dim, efc_force, leg_index):
    """The feet's contacts among MuJoCo's (`gather_foot_contacts`' arguments), in
    contact order: their frames (m, 3, 3), their forces in the contact frame (m, 6),
    feet (m,) and whether the foot is geom1 (m,)."""
    ncon = geom.shape[0]
    m = 0
    for i in range(ncon):
        m += (leg_index[geom[i, 0]] >= 0) + (leg_index[geom[i, 1]] >= 0)
    frames = np.empty((m, 3, 3))
    local = np.zeros((m, 6))
    legs = np.empty(m, dtype=np.intp)
    flipped = np.zeros(m, dtype=np.bool_)
    gather_foot_contacts(geom, frame, efc_address, dim, efc_force, leg_index, frames, local,
                         legs, flipped, 0)
    return frames, local, legs, flipped


@njit(**compile_options())
def _sum_feet(world_force, frames, legs, flipped, a, b, in_contact, force, axes):
    """`foot_sums` of contacts a..b-1 into one tick's (4,), (4, 3), (4, 3, 3)."""
    for k in range(4):
        in_contact[k] = False
        for r in range(3):
            force[k, r] = 0.0
            for c in range(3):
                axes[k, r, c] = 1.0 if r == c else 0.0
    for j in range(a, b):
        k = legs[j]
        sign = -1.0 if flipped[j] else 1.0
        for c in range(3):
            force[k, c] += sign * world_force[j, c]
        if not in_contact[k]:
            in_contact[k] = True
            for c in range(3):
                axes[k, 0, c] = sign * frames[j, 1, c]  # t1
                axes[k, 1, c] = frames[j, 2, c]  # t2
                axes[k, 2, c] = sign * frames[j, 0, c]  # n


@njit(**compile_options())
def foot_sums(world_force, frames, legs, flipped):
    """Per foot (FEET order): in contact (4,), the sum of its contacts' forces from zero
    in contact order, negated where the foot is geom1 (4, 3) [N], and its first
    contact's frame, rows t1, t2, n with n out of the ground (4, 3, 3); no contact:
    zero force, identity frame."""
    in_contact = np.zeros(4, dtype=np.bool_)
    force = np.zeros((4, 3))
    axes = np.zeros((4, 3, 3))
    _sum_feet(world_force, frames, legs, flipped, 0, legs.shape[0], in_contact, force, axes)
    return in_contact, force, axes


@njit(**compile_options())
def block_foot_sums(world_force, frames, legs, flipped, bounds):
    """`foot_sums` of each tick of a block, tick i's contacts at bounds[i]..bounds[i + 1]
    - 1: (n, 4), (n, 4, 3), (n, 4, 3, 3)."""
    n = bounds.shape[0] - 1
    in_contact = np.zeros((n, 4), dtype=np.bool_)
    force = np.zeros((n, 4, 3))
    axes = np.zeros((n, 4, 3, 3))
    for i in range(n):
        _sum_feet(world_force, frames, legs, flipped, bounds[i], bounds[i + 1],
                  in_contact[i], force[i], axes[i])
    return in_contact, force, axes


def own_frame_usages(local: np.ndarray, legs: np.ndarray, bounds: np.ndarray,
                     friction: float) -> np.ndarray:
    """(n, 4), tick i's contacts at bounds[i]..bounds[i + 1] - 1: for a foot with two or
    more contacts, the largest friction-cone usage |f_t| / (mu f_n) among those that carry
    a force, each in its own contact frame (inf where f_n <= 1e-9 N and f_t is not zero);
    NaN for a foot with fewer contacts, or none carrying a force. A foot touching two faces
    (a block's top and its edge) slides where one of its contacts is at its cone's edge; the
    sum of its forces in its first contact's frame says neither that nor how far."""
    n = bounds.shape[0] - 1
    tick = np.repeat(np.arange(n), np.diff(bounds))
    fn, ft = local[:, 0], np.hypot(local[:, 1], local[:, 2])
    usage = np.divide(ft, friction * fn, out=np.full(fn.shape, np.inf), where=fn > 1e-9)
    count = np.zeros((n, 4), dtype=np.intp)
    np.add.at(count, (tick, legs), 1)
    loaded = (fn > 1e-9) | (ft > 1e-9)
    largest = np.full((n, 4), -np.inf)
    np.maximum.at(largest, (tick[loaded], legs[loaded]), usage[loaded])
    return np.where((count >= 2) & (largest > -np.inf), largest, np.nan)


def world_forces(frames: np.ndarray, local: np.ndarray) -> np.ndarray:
    """Each contact's force on geom2 in the world frame, R^T f (m, 3), by numpy's
    stacked matrix product."""
    return (frames.transpose(0, 2, 1) @ local[:, :3, None])[:, :, 0]


class BlockContacts(NamedTuple):
    """A block's foot contacts (rows: ticks; feet in FEET order)."""

    in_contact: np.ndarray  # (n, 4) bool
    force: np.ndarray  # (n, 4, 3) [N] the sum of each foot's contact forces, world
    frame: np.ndarray  # (n, 4, 3, 3) each foot's first contact's frame, rows t1, t2, n
    several_usage: np.ndarray  # (n, 4) `own_frame_usages` (NaN: one contact or none)


class FootContactBlock:
    """The feet's contacts of the ticks of one block: `gather` each tick (after its
    physics steps), `take` the block's per-foot arrays when it is written."""

    def __init__(self, data, leg_index: np.ndarray, friction: float, capacity: int = 2048):
        self.data = data  # MuJoCo's MjData (its contact arrays are read at each gather)
        self.leg_index = leg_index
        self.friction = friction  # of the cone usages of feet with several contacts
        self._grow(capacity)
        self._bounds = [0]  # each gathered tick's first row, then the end

    def _grow(self, capacity: int) -> None:
        old = getattr(self, "_buffers", None)
        self._buffers = (np.zeros((capacity, 3, 3)), np.zeros((capacity, 6)),
                         np.zeros(capacity, dtype=np.intp), np.zeros(capacity, dtype=np.bool_))
        if old is not None:
            end = self._bounds[-1]
            for new, buf in zip(self._buffers, old):
                new[:end] = buf[:end]

    def gather(self) -> None:
        """Append the tick's foot contacts (MuJoCo's state now)."""
        data = self.data
        end = self._bounds[-1]
        if data.ncon:
            c = data.contact
            args = (c.geom, c.frame, c.efc_address, c.dim, data.efc_force, self.leg_index)
            got = gather_foot_contacts(*args, *self._buffers, end)
            if got < 0:  # more contacts than room: twice what is needed, then again
                self._grow(2 * -got)
                got = gather_foot_contacts(*args, *self._buffers, end)
            end = got
        self._bounds.append(end)

    def last(self) -> BlockContacts:
        """The tick gathered last: in contact (4,), forces (4, 3) [N], first contact
        frames (4, 3, 3), several contacts' usages (4,), as `take` gives that tick's (and
        `World.foot_contacts` gave it then: the same contacts in the same order, the same
        products and sums)."""
        a, b = self._bounds[-2], self._bounds[-1]
        frames, local, legs, flipped = (buf[a:b] for buf in self._buffers)
        several = own_frame_usages(local, legs, np.array([0, b - a]), self.friction)[0]
        return BlockContacts(*foot_sums(world_forces(frames, local), frames, legs, flipped),
                             several)

    def take(self) -> BlockContacts:
        """The gathered ticks' in contact (n, 4), forces (n, 4, 3) [N] and first contact
        frames (n, 4, 3, 3) (`foot_sums` of each), the cone usages of feet with several
        contacts (n, 4) (`own_frame_usages`), and a new block begun."""
        end = self._bounds[-1]
        frames, local, legs, flipped = (b[:end] for b in self._buffers)
        bounds = np.array(self._bounds, dtype=np.intp)
        sums = block_foot_sums(world_forces(frames, local), frames, legs, flipped, bounds)
        several = own_frame_usages(local, legs, bounds, self.friction)
        self._bounds = [0]
        return BlockContacts(*sums, several)
