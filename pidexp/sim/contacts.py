"""MuJoCo's contacts at the feet, read from its contact arrays in compiled passes.

`foot_contact_rows` visits MuJoCo's contacts in order (within one, geom2 before geom1)
and gathers each foot contact's frame and its force in that frame, from ``efc_force``
at the contact's ``efc_address`` (what ``mj_contactForce`` copies for an elliptic
cone); numpy turns all of them into the world frame in one stacked product (R^T f,
numpy's own matrix product, as the contact-by-contact form computes it: the same
bits); `foot_sums` adds them up per foot, from zero in contact order with the sign of
the foot's side, and takes each foot's first contact's frame.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pidexp.compiled import compile_options


@njit(**compile_options())
def foot_contact_rows(geom, frame, efc_address, dim, efc_force, leg_index):
    """The feet's contacts among MuJoCo's (``geom`` (ncon, 2), ``frame`` (ncon, 9) rows
    n, t1, t2, ``efc_address``, ``dim``, ``efc_force``; ``leg_index``: geom id -> foot
    in FEET order or -1), in contact order: their frames (m, 3, 3), their forces in the
    contact frame (m, 6) (mj_contactForce's layout), feet (m,) and whether the foot is
    geom1 (m,)."""
    ncon = geom.shape[0]
    m = 0
    for i in range(ncon):
        m += (leg_index[geom[i, 0]] >= 0) + (leg_index[geom[i, 1]] >= 0)
    frames = np.empty((m, 3, 3))
    local = np.zeros((m, 6))
    legs = np.empty(m, dtype=np.intp)
    flipped = np.zeros(m, dtype=np.bool_)
    j = 0
    for i in range(ncon):
        for side in (1, 0):  # geom2's foot, then geom1's
            k = leg_index[geom[i, side]]
            if k < 0:
                continue
            for r in range(3):
                for c in range(3):
                    frames[j, r, c] = frame[i, 3 * r + c]
            a = efc_address[i]
            if a >= 0:
                for r in range(min(dim[i], 3)):
                    local[j, r] = efc_force[a + r]
            legs[j] = k
            flipped[j] = side == 0
            j += 1
    return frames, local, legs, flipped


@njit(**compile_options())
def foot_sums(world_force, frames, legs, flipped):
    """Per foot (FEET order): in contact (4,), the sum of its contacts' forces from zero
    in contact order, negated where the foot is geom1 (4, 3) [N], and its first
    contact's frame, rows t1, t2, n with n out of the ground (4, 3, 3); no contact:
    zero force, identity frame."""
    in_contact = np.zeros(4, dtype=np.bool_)
    force = np.zeros((4, 3))
    axes = np.zeros((4, 3, 3))
    for k in range(4):
        for r in range(3):
            axes[k, r, r] = 1.0
    for j in range(legs.shape[0]):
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
    return in_contact, force, axes
