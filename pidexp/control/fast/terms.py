"""The model terms of a tick (`pidexp.control.dynamics.TermsComputer`), compiled.

One pinocchio call (`computeAllTerms`) per tick, then `compute_robot_terms` reads
pinocchio's arrays where they are (M, the joint Jacobians `data.J` and their time
variation `data.dJ`, both world frame at the world origin, nle, g and the joint
placements): the contact-point and torso Jacobians and drifts without a frame call per
foot. The addresses of those arrays belong to one `pinocchio.Data`; `TermsComputer`
takes them again whenever its `data` is replaced, so they never point at a freed one.
"""

from __future__ import annotations

import numba
import numpy as np
import pinocchio as pin
from numba import njit, types
from numba.extending import intrinsic

from pidexp.control.dynamics import RobotTerms
from pidexp.control.fast.linalg import OPTS, mv
from pidexp.model.robot import FEET, PinocchioRobot

N_FRAMES = 5  # the four foot frames (FEET order), then the base frame


@njit(**OPTS)
def _chain_twist(J, v, mask):
    """(J v) over the columns of one frame's supporting chain: the linear part at the world
    origin, then the angular part, as six scalars (a small array per vector costs more
    than the arithmetic). With dJ for J: the acceleration at q-dd = 0."""
    u0 = u1 = u2 = w0 = w1 = w2 = 0.0
    for j in range(J.shape[1]):
        if mask[j]:
            vj = v[j]
            u0 += J[0, j] * vj
            u1 += J[1, j] * vj
            u2 += J[2, j] * vj
            w0 += J[3, j] * vj
            w1 += J[4, j] * vj
            w2 += J[5, j] * vj
    return u0, u1, u2, w0, w1, w2


@njit(**OPTS)
def _point(J, dJ, v, mask, p_frame, p_point, Jp, drift):
    """Jacobian Jp (3, n) and drift (3,) (J-dot q-dot, q-dd = 0) of a point p_point that
    moves with the frame at p_frame in translation only (a world-fixed offset, as the foot
    sphere's lowest point): drift = a_frame + alpha x (p_point - p_frame). Written into
    Jp and drift (rows of the terms' arrays); returns the frame's alpha as three scalars."""
    n = J.shape[1]
    px, py, pz = p_point[0], p_point[1], p_point[2]
    for j in range(n):
        if mask[j]:
            a0, a1, a2 = J[3, j], J[4, j], J[5, j]
            Jp[0, j] = J[0, j] - (py * a2 - pz * a1)
            Jp[1, j] = J[1, j] - (pz * a0 - px * a2)
            Jp[2, j] = J[2, j] - (px * a1 - py * a0)
        else:
            Jp[0, j] = Jp[1, j] = Jp[2, j] = 0.0
    u0, u1, u2, w0, w1, w2 = _chain_twist(J, v, mask)  # velocity at the origin, omega
    c0, c1, c2, b0, b1, b2 = _chain_twist(dJ, v, mask)  # its acceleration, alpha
    fx, fy, fz = p_frame[0], p_frame[1], p_frame[2]
    f0 = u0 - (fy * w2 - fz * w1)  # v_frame = vel - p_frame x omega
    f1 = u1 - (fz * w0 - fx * w2)
    f2 = u2 - (fx * w1 - fy * w0)
    # acc - p_point x alpha + omega x v_frame
    drift[0] = c0 - (py * b2 - pz * b1) + (w1 * f2 - w2 * f1)
    drift[1] = c1 - (pz * b0 - px * b2) + (w2 * f0 - w0 * f2)
    drift[2] = c2 - (px * b1 - py * b0) + (w0 * f1 - w1 * f0)
    return b0, b1, b2


@njit(**OPTS)
def _frame_origin(rot, trans, local, out):
    """rot local + trans (3,): a frame's origin from its joint's placement, into out."""
    for r in range(3):  # the sums of `mv` in its order
        acc = 0.0
        for c in range(3):
            acc += rot[r, c] * local[c]
        out[r] = acc + trans[r]


@njit(**OPTS)
def compute_robot_terms(M_upper, J, dJ, v, rots, trans, local, masks, offsets):
    """M (n, n) symmetric, the contact points' positions (4, 3) [m], Jacobians (4, 3, n)
    and drifts (4, 3) [m/s^2], and the torso's position (3,), rotation (3, 3), twist
    Jacobian (6, n) and drift (6,) of one state (`TermsComputer.compute` of the reference).

    rots, trans: (5, 3, 3), (5, 3) world placement of the parent joint of each foot
    frame (FEET order) and of the base frame (last); local: (5, 3) frame origins in
    their joint; masks: (5, n) the columns of each frame's supporting chain;
    offsets: (4, 3) contact point minus foot centre, world (d = -r n, the rolling
    contact point, docs/DERIVATIONS.md).
    """
    n = M_upper.shape[0]
    M = np.empty((n, n))
    for i in range(n):
        for j in range(i, n):
            M[i, j] = M_upper[i, j]
            M[j, i] = M_upper[i, j]
    foot_pos = np.empty((4, 3))
    J_feet = np.empty((4, 3, n))
    drift_feet = np.empty((4, 3))
    centre = np.empty(3)
    for f in range(4):
        _frame_origin(rots[f], trans[f], local[f], centre)
        for r in range(3):
            foot_pos[f, r] = centre[r] + offsets[f, r]
        _point(J, dJ, v, masks[f], centre, foot_pos[f], J_feet[f], drift_feet[f])
    base_rot = rots[4].copy()
    base_pos = np.empty(3)
    _frame_origin(rots[4], trans[4], local[4], base_pos)
    J_base = np.zeros((6, n))
    drift_base = np.empty(6)
    b0, b1, b2 = _point(J, dJ, v, masks[4], base_pos, base_pos, J_base[:3], drift_base[:3])
    drift_base[3], drift_base[4], drift_base[5] = b0, b1, b2
    for j in range(n):
        if masks[4, j]:
            J_base[3:, j] = J[3:, j]
    return M, foot_pos, J_feet, drift_feet, base_pos, base_rot, J_base, drift_base


@intrinsic
def _float_pointer(typingctx, address):
    """The float64 pointer at an integer address (for `pinocchio_arrays`)."""
    sig = types.CPointer(types.float64)(types.int64)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(signature.return_type))

    return sig, codegen


def data_addresses(data: pin.Data, joints: list[int]) -> np.ndarray:
    """The addresses (15,) of `data`'s M, J, dJ, nle, g, and the rotations, then the
    translations, of the placements of `joints` (the parents of the five frames):
    pinocchio's own arrays, fixed for the life of `data` (pinocchio updates them in
    place), handed to the compiled code as one int64 array instead of fifteen arrays."""
    arrays = (data.M, data.J, data.dJ, data.nle, data.g,
              *[data.oMi[j].rotation for j in joints], *[data.oMi[j].translation for j in joints])
    for a in arrays:
        if a.dtype != np.float64 or not a.flags.f_contiguous:
            raise ValueError("pinocchio arrays must be column-major float64")
    addresses = np.array([a.ctypes.data for a in arrays], dtype=np.int64)
    addresses.setflags(write=False)
    return addresses


@njit(**OPTS)
def pinocchio_arrays(addresses, n):
    """M (upper triangle), J, dJ, nle, g, the (5, 3, 3) rotations and (5, 3) translations
    at `data_addresses` (column-major, as Eigen stores them)."""
    M_upper = numba.farray(_float_pointer(addresses[0]), (n, n))
    J = numba.farray(_float_pointer(addresses[1]), (6, n))
    dJ = numba.farray(_float_pointer(addresses[2]), (6, n))
    nle = numba.farray(_float_pointer(addresses[3]), (n,))
    g = numba.farray(_float_pointer(addresses[4]), (n,))
    rots = np.empty((N_FRAMES, 3, 3))
    trans = np.empty((N_FRAMES, 3))
    for f in range(N_FRAMES):
        rots[f] = numba.farray(_float_pointer(addresses[5 + f]), (3, 3))
        trans[f] = numba.farray(_float_pointer(addresses[5 + N_FRAMES + f]), (3,))
    return M_upper, J, dJ, nle, g, rots, trans


@njit(**OPTS)
def robot_terms_at(addresses, v, local, masks, offsets):
    """`compute_robot_terms` of the pinocchio data at `addresses`."""
    M_upper, J, dJ, _, _, rots, trans = pinocchio_arrays(addresses, v.shape[0])
    return compute_robot_terms(M_upper, J, dJ, v, rots, trans, local, masks, offsets)


@njit(**OPTS)
def compute_contact_kinematics(addresses, v, local, masks, offsets):
    """After pinocchio's `computeJointJacobians`: the contact points' positions (4, 3) [m]
    and velocities (4, 3) [m/s] (the material point at d = offsets[f] from the foot
    centre: v_centre + omega x d), and the base frame's position (3,) and rotation
    (3, 3), world. One (13, 3) result: positions, velocities, base position, rotation."""
    n = v.shape[0]
    _, J, _, _, _, rots, trans = pinocchio_arrays(addresses, n)
    out = np.empty((13, 3))
    for f in range(4):
        c = mv(rots[f], local[f]) + trans[f]
        u0, u1, u2, w0, w1, w2 = _chain_twist(J, v, masks[f])
        p = c + offsets[f]
        out[f] = p
        out[4 + f, 0] = u0 + (w1 * p[2] - w2 * p[1])  # origin-based J v at the point p
        out[4 + f, 1] = u1 + (w2 * p[0] - w0 * p[2])
        out[4 + f, 2] = u2 + (w0 * p[1] - w1 * p[0])
    out[8] = mv(rots[4], local[4]) + trans[4]
    out[9:12] = rots[4]
    out[12] = 0.0
    return out


@njit(**OPTS)
def _velocity_at(twist, p, out):
    """out (3,) = the velocity [m/s] at the point p (3,) [m] of the twist (u at the world
    origin, omega; six scalars, `_chain_twist`): u + omega x p."""
    u0, u1, u2, w0, w1, w2 = twist
    out[0] = u0 + (w1 * p[2] - w2 * p[1])
    out[1] = u1 + (w2 * p[0] - w0 * p[2])
    out[2] = u2 + (w0 * p[1] - w1 * p[0])


@njit(**OPTS)
def compute_feet_kinematics(addresses, v, local, masks, offsets):
    """`compute_contact_kinematics` of the foot centres (zero offsets) and of the material
    points at `offsets` (4, 3) [m] from them, in one pass (each foot's chain twist made
    once): the centres' positions (4, 3) [m] and velocities (4, 3) [m/s], then the points'
    velocities (4, 3) [m/s], world. One (12, 3) result."""
    n = v.shape[0]
    _, J, _, _, _, rots, trans = pinocchio_arrays(addresses, n)
    out = np.empty((12, 3))
    zero = np.zeros(3)
    for f in range(4):
        c = mv(rots[f], local[f]) + trans[f]
        twist = _chain_twist(J, v, masks[f])
        out[f] = c + zero
        _velocity_at(twist, c + zero, out[4 + f])
        _velocity_at(twist, c + offsets[f], out[8 + f])
    return out


class TermsComputer:
    """`pidexp.control.dynamics.TermsComputer` with the compiled `compute_robot_terms`;
    holds the pinocchio data it reads (and that data's addresses)."""

    def __init__(self, robot: PinocchioRobot, model: pin.Model | None = None):
        self.robot = robot
        self.model = model if model is not None else robot.model
        model = self.model
        frames = [robot.foot_frames[leg] for leg in FEET] + [robot.base_frame]
        self._joints = [model.frames[f].parentJoint for f in frames]
        for f in frames:
            if not np.allclose(model.frames[f].placement.rotation, np.eye(3)):
                raise ValueError(f"frame {model.frames[f].name}: the compiled terms need "
                                 "frames parallel to their joint")
        self.local = _read_only(np.array([model.frames[f].placement.translation
                                          for f in frames]))  # (5, 3)
        masks = np.zeros((N_FRAMES, model.nv), dtype=np.bool_)  # (5, n)
        for row, joint in enumerate(self._joints):
            for j in model.supports[joint]:
                if j > 0:
                    idx, nv = model.joints[j].idx_v, model.joints[j].nv
                    masks[row, idx : idx + nv] = True
        self.masks = _read_only(masks)
        self.data = model.createData()
        self._offsets: dict[bytes, np.ndarray] = {}  # normals -> (4, 3) d = -r n per foot
        self._no_offsets = _read_only(np.zeros((4, 3)))  # the foot centres themselves

    @property
    def data(self) -> pin.Data:
        return self._data

    @data.setter
    def data(self, data: pin.Data) -> None:
        """A new `data` (and the addresses of its arrays, which the compiled code reads)."""
        pin.computeAllTerms(self.model, data, pin.neutral(self.model), np.zeros(self.model.nv))
        self._data = data
        self.addresses = data_addresses(data, self._joints)

    def offsets(self, normals: dict[str, np.ndarray]) -> np.ndarray:
        """(4, 3) contact point minus foot centre, d = -r n, FEET order (read-only, made
        once per set of normals)."""
        key = b"".join(np.asarray(normals[leg], dtype=float).tobytes() for leg in FEET)
        hit = self._offsets.get(key)
        if hit is None:
            hit = -self.robot.foot_radius * np.array([normals[leg] for leg in FEET], dtype=float)
            self._offsets[key] = hit = _read_only(hit)
        return hit

    def foot_centres(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """(8, 3): positions [m], then velocities [m/s], of the foot frames (the sphere
        centres, FEET order), world: one `computeJointJacobians` and one compiled call
        instead of a frame velocity call per foot."""
        pin.computeJointJacobians(self.model, self._data, q)
        return compute_contact_kinematics(self.addresses, v, self.local, self.masks,
                                          self._no_offsets)[:8]

    def contact_kinematics(self, q: np.ndarray, v: np.ndarray, normals: dict[str, np.ndarray]
                           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The contact points' positions (4, 3) [m] and velocities (4, 3) [m/s] (FEET
        order; the rolling contact point d = -r n below each foot centre), the base's
        position (3,) and rotation (3, 3), world, at (q, v): what a log needs of the
        state, from one `computeJointJacobians` and one compiled call."""
        pin.computeJointJacobians(self.model, self._data, q)
        out = compute_contact_kinematics(self.addresses, v, self.local, self.masks,
                                         self.offsets(normals))
        return out[:4], out[4:8], out[8], out[9:12]

    def feet_kinematics(self, q: np.ndarray, v: np.ndarray, offsets: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray]:
        """`foot_centres` (8, 3) and the velocities (4, 3) [m/s] of the material points at
        `offsets` (4, 3) [m] from the foot centres (`contact_kinematics`' velocities with
        offsets = d = -r n, read-only), world, at (q, v): from one `computeJointJacobians`
        (one compiled call, `compute_feet_kinematics`)."""
        pin.computeJointJacobians(self.model, self._data, q)
        out = compute_feet_kinematics(self.addresses, v, self.local, self.masks, offsets)
        return out[:8], out[8:]

    def contact_kinematics_of(self, q: np.ndarray, v: np.ndarray, normals: np.ndarray
                              ) -> tuple[np.ndarray, np.ndarray]:
        """`contact_kinematics`' contact points (n, 4, 3) [m] and velocities (n, 4, 3)
        [m/s] of n states q (n, nq), v (n, nv) with the terrain normals under the feet
        (n, 4, 3), FEET order, each as that call computes it: a block of a run's log at
        once (the offsets made once per run of equal normals)."""
        n = len(q)
        out = np.empty((n, 8, 3))
        q, v = np.ascontiguousarray(q), np.ascontiguousarray(v)
        model, data, addresses, local, masks = (self.model, self._data, self.addresses,
                                                self.local, self.masks)
        changes = np.flatnonzero((normals[1:] != normals[:-1]).any(axis=(1, 2))) + 1
        bounds = [0, *changes.tolist(), n] if n else [0]  # the runs of equal normals
        for a, b in zip(bounds[:-1], bounds[1:]):
            offsets = _read_only(-self.robot.foot_radius * np.array(normals[a], dtype=float))
            for i in range(a, b):
                pin.computeJointJacobians(model, data, q[i])
                out[i] = compute_contact_kinematics(addresses, v[i], local, masks, offsets)[:8]
        return out[:, :4], out[:, 4:]

    def compute(
        self, q: np.ndarray, v: np.ndarray, normals: dict[str, np.ndarray],
        gravity_scale: float = 1.0,
    ) -> RobotTerms:
        """The terms at (q, v), as the reference's `TermsComputer.compute` gives them."""
        pin.computeAllTerms(self.model, self._data, q, v)
        M, foot_pos, J_feet, drift_feet, base_pos, base_rot, J_base, drift_base = (
            robot_terms_at(self.addresses, v, self.local, self.masks, self.offsets(normals))
        )
        g = self._data.g.copy()
        return RobotTerms(
            M=M, h=self._data.nle - (1.0 - gravity_scale) * g, g=g,
            foot_pos=dict(zip(FEET, foot_pos)), J_foot=dict(zip(FEET, J_feet)),
            drift_foot=dict(zip(FEET, drift_feet)), base_pos=base_pos, base_rot=base_rot,
            J_base=J_base, drift_base=drift_base,
        )


def _read_only(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a
