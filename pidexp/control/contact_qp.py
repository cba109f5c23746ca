"""Constrained-space QP over the commanded force F_c, Eq. (25).

The decision variable is F_c (k = 3 x stance feet) plus one cone slack per
foot. The contact force the robot will feel is lambda = eta - R F_c (Eq. 24,
rho = R F_c), and the unilateral and 4-edge linearised friction-cone
constraints (16)-(17) act on lambda in each foot's contact frame.
"""

from __future__ import annotations

import math
import time
from typing import NamedTuple

import numpy as np
import qpsolvers

from pidexp.errors import QPFailure


class ConeSpec(NamedTuple):
    """Linearised friction cone parameters used by the QP."""

    mu: float  # friction coefficient assumed by the controller
    margin: float = 0.0  # the QP uses mu * (1 - margin)
    inscribed: bool = True  # edges at mu/sqrt(2): the pyramid inside the true cone
    min_normal: float = 0.0  # [N]

    @property
    def edge_slope(self) -> float:
        mu = self.mu * (1.0 - self.margin)
        return mu / math.sqrt(2.0) if self.inscribed else mu


def contact_frame(normal: np.ndarray) -> np.ndarray:
    """Rows (t1, t2, n) of an orthonormal contact frame with z along the terrain normal."""
    n = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    ref = np.array([0.0, 1.0, 0.0]) if abs(n[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    t1 = np.cross(ref, n)
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(n, t1)
    return np.vstack([t1, t2, n])


def cone_rows(frame: np.ndarray, cone: ConeSpec) -> tuple[np.ndarray, np.ndarray]:
    """A (5, 3), b (5,) with A lambda <= b: -n.lambda <= -f_min and the 4 edges."""
    t1, t2, n = frame
    mu = cone.edge_slope
    A = np.vstack([-n, t1 - mu * n, -t1 - mu * n, t2 - mu * n, -t2 - mu * n])
    b = np.array([-cone.min_normal, 0.0, 0.0, 0.0, 0.0])
    return A, b


def cone_usages(forces: np.ndarray, frames: np.ndarray, mu: float) -> list[float]:
    """|tangential| / (mu normal) of each force (m, 3) in its contact frame (m, 3, 3),
    for all at once (a stack of matrix-vector products gives the bits of the products
    one by one); inf for a non-positive normal (or one whose mu-scaled value is 0)."""
    local = (np.asarray(frames) @ np.asarray(forces)[:, :, None])[:, :, 0]
    hypot = np.hypot(local[:, 0], local[:, 1]).tolist()
    out = []
    for h, fn in zip(hypot, local[:, 2].tolist()):
        scale = mu * fn
        out.append(h / scale if fn > 0.0 and scale != 0.0 else math.inf)
    return out


def cone_usage(force: np.ndarray, frame: np.ndarray, mu: float) -> float:
    """`cone_usages` of one force in its contact frame."""
    return cone_usages(np.asarray(force)[None], np.asarray(frame)[None], mu)[0]


class ContactQP(NamedTuple):
    """The QP of Eq. (25) with its data, built apart from solving."""

    problem: qpsolvers.Problem
    eta: np.ndarray  # (k,)
    R: np.ndarray  # (k, k), rho = R F_c
    k: int
    n_feet: int


class ContactSolution(NamedTuple):
    F_c: np.ndarray  # (k,)
    slack: np.ndarray  # (n_feet,)
    contact_force: np.ndarray  # (k,) predicted lambda = eta - R F_c
    solve_us: float
    found: bool


def build_contact_qp(
    eta: np.ndarray,
    R: np.ndarray,
    tau_map: np.ndarray,
    frames: list[np.ndarray],
    cone: ConeSpec,
    epsilon: float,
    tangential_weight: float,
    slack_weight: float,
) -> ContactQP:
    """Minimise |tau_c|^2 + eps |F_c|^2 + w_t |lambda_t|^2 + w_s (s + s^2) s.t. cones.

    `tau_map` is M_g J_c^T (tau_c = tau_map F_c); cost (18) is |tau_c|^2.
    """
    k = eta.shape[0]
    m = len(frames)
    H = np.zeros((k + m, k + m))
    c = np.zeros(k + m)
    H[:k, :k] = 2.0 * (tau_map.T @ tau_map + epsilon * np.eye(k))
    if tangential_weight > 0.0:
        T = np.zeros((2 * m, k))
        for i, frame in enumerate(frames):
            T[2 * i : 2 * i + 2, 3 * i : 3 * i + 3] = frame[:2]
        TR = T @ R
        H[:k, :k] += 2.0 * tangential_weight * TR.T @ TR
        c[:k] -= 2.0 * tangential_weight * TR.T @ (T @ eta)
    H[k:, k:] = 2.0 * slack_weight * np.eye(m)
    c[k:] = slack_weight
    G = np.zeros((5 * m, k + m))
    h = np.zeros(5 * m)
    for i, frame in enumerate(frames):
        A, b = cone_rows(frame, cone)
        rows = slice(5 * i, 5 * i + 5)
        # A (eta_i - R_i F) <= b + s_i
        G[rows, :k] = -A @ R[3 * i : 3 * i + 3]
        G[rows, k + i] = -1.0
        h[rows] = b - A @ eta[3 * i : 3 * i + 3]
    lb = np.concatenate([np.full(k, -np.inf), np.zeros(m)])
    problem = qpsolvers.Problem(P=H, q=c, G=G, h=h, lb=lb)
    return ContactQP(problem=problem, eta=eta, R=R, k=k, n_feet=m)


def solve_contact_qp(qp: ContactQP, solver: str = "piqp") -> ContactSolution:
    """Solve with `solver`; raises QPFailure when it finds no solution."""
    start = time.perf_counter()
    solution = qpsolvers.solve_problem(qp.problem, solver=solver)
    solve_us = (time.perf_counter() - start) * 1e6
    if not solution.found or solution.x is None or not np.all(np.isfinite(solution.x)):
        raise QPFailure(f"contact QP: {solver} found no solution", qp.problem, solution)
    F_c = solution.x[: qp.k]
    return ContactSolution(
        F_c=F_c,
        slack=solution.x[qp.k :],
        contact_force=qp.eta - qp.R @ F_c,
        solve_us=solve_us,
        found=True,
    )
