"""Constrained-space QP over the commanded force F_c, Eq. (25): build it, then solve it.

The decision variable is x = [F_c; s]: F_c (k = 3 x stance feet) and one cone slack
per foot. The contact force the robot will feel is lambda = eta - R F_c (Eq. 24,
rho = R F_c), and the unilateral and 4-edge linearised friction-cone constraints
(16)-(17) act on lambda in each foot's contact frame. In qpsolvers' form:

    minimise 1/2 x^T H x + q^T x   subject to   G x <= h,   x >= lb

`build_contact_qp` fills a `ContactQP` (created once per stance set and normals,
then updated in place every tick; the fast path fills the same arrays with the
compiled function of the same name); `solve_contact_qp` solves it with one of
`pidexp.control.qp_solvers` and returns a `ContactSolution` with its residuals.
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numba import njit

from pidexp.control.fast.linalg import OPTS
from pidexp.control.qp_solvers import (
    INF,
    SOLVER_ERRORS,
    QPTolerance,
    failed_result,
    make_backend,
    qp_residuals,
)

if TYPE_CHECKING:
    import qpsolvers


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


def contact_data_size(n: int, k: int, m: int) -> int:
    """The length of a `ContactQP`'s `data` buffer (`cone_and_prediction`, then
    `problem_arrays`)."""
    nx, rows = k + m, 5 * m
    return (5 * m * k + 5 * m + k + k * k + n * k
            + nx * nx + nx + rows * nx + rows + 3 * nx + 3 * (nx + rows) + 2 * m * k)


@njit(**OPTS)
def cone_and_prediction(data, n, k, m):
    """Views of a `ContactQP`'s buffer, in this order: A (5m, k), b (5m,), eta (k,),
    R (k, k), tau_map (n, k) (row-major)."""
    A = data[: 5 * m * k].reshape((5 * m, k))
    o = 5 * m * k
    b = data[o : o + 5 * m]
    o += 5 * m
    eta = data[o : o + k]
    o += k
    R = data[o : o + k * k].reshape((k, k))
    o += k * k
    tau_map = data[o : o + n * k].reshape((n, k))
    return A, b, eta, R, tau_map


@njit(**OPTS)
def problem_arrays(data, n, k, m):
    """The QP's arrays in a `ContactQP`'s buffer after `cone_and_prediction`'s: H (nx, nx),
    q (nx,), G (5m, nx), h (5m,), lb (nx,) with nx = k + m; the solver's answer x (nx,)
    and multipliers lam (nx + 5m,); DAQP's bounds upper, lower (nx + 5m,); the contact
    frames' tangential rows T (2m, k)."""
    nx, rows = k + m, 5 * m
    o = 5 * m * k + 5 * m + k + k * k + n * k
    H = data[o : o + nx * nx].reshape((nx, nx))
    o += nx * nx
    q = data[o : o + nx]
    o += nx
    G = data[o : o + rows * nx].reshape((rows, nx))
    o += rows * nx
    h = data[o : o + rows]
    o += rows
    lb, x = data[o : o + nx], data[o + nx : o + 2 * nx]
    o += 3 * nx  # (one spare)
    lam = data[o : o + nx + rows]
    upper = data[o + nx + rows : o + 2 * (nx + rows)]
    lower = data[o + 2 * (nx + rows) : o + 3 * (nx + rows)]
    o += 3 * (nx + rows)
    T = data[o : o + 2 * m * k].reshape((2 * m, k))
    return H, q, G, h, lb, x, lam, upper, lower, T


class ContactQP:
    """Eq. (25) of one stance set: the constant parts (cones, slack cost) made once, the
    tick's data (eta, R, tau_map and from them H, q, G, h) updated in place, and the
    solver kept warm for the next tick (`solve_contact_qp`)."""

    def __init__(self, frames: list[np.ndarray], cone: ConeSpec, slack_weight: float, n: int):
        m = len(frames)
        k = 3 * m
        self.frames, self.cone, self.k, self.m = frames, cone, k, m
        # the cone rows and this tick's prediction in one buffer (`cone_and_prediction`):
        # the compiled tick reads and writes them through one argument
        self.data = np.zeros(contact_data_size(n, k, m))
        self.A, self.b, self.eta, self.R, self.tau_map = cone_and_prediction(self.data, n, k, m)
        # A (5m, k) block-diagonal cone rows, A lambda <= b (5m,); eta (k,) the predicted
        # contact force at F_c = 0 [N]; R (k, k) with rho = R F_c; tau_map (n, k) with
        # tau_c = tau_map F_c
        # the QP's arrays in the same buffer (`problem_arrays`): H (k+m, k+m), q (k+m,),
        # G (5m, k+m), h (5m,), lb (k+m,); x, lam, upper, lower for the compiled solve;
        # T (2m, k) the tangential rows of the contact frames
        (self.H, self.q, self.G, self.h, self.lb, self.x, self.lam, self.upper,
         self.lower, self.T) = problem_arrays(self.data, n, k, m)
        for i, frame in enumerate(frames):
            A, b = cone_rows(frame, cone)
            self.A[5 * i : 5 * i + 5, 3 * i : 3 * i + 3] = A
            self.b[5 * i : 5 * i + 5] = b
            self.T[2 * i : 2 * i + 2, 3 * i : 3 * i + 3] = frame[:2]
        for a in (self.A, self.b, self.T):
            a.setflags(write=False)
        self.H[k:, k:] = 2.0 * slack_weight * np.eye(m)
        self.q[k:] = slack_weight
        for i in range(m):
            self.G[5 * i : 5 * i + 5, k + i] = -1.0
        self.lb[:] = np.concatenate([np.full(k, -np.inf), np.zeros(m)])
        self.upper[:], self.lower[:] = INF, -INF  # DAQP's bounds: [x; G x]
        self.lower[k : k + m] = 0.0
        for a in (self.lb, self.lower):
            a.setflags(write=False)
        self.backend = None  # the solver that solved it last (kept for warm starts)
        self.workspace = None  # the compiled solve's DAQP workspace (made when first used)

    @property
    def problem(self) -> qpsolvers.Problem:
        """The QP in qpsolvers' form (views of this tick's arrays)."""
        import qpsolvers  # lazy: keeps a run's start-up light (tests and the bench use it)

        return qpsolvers.Problem(P=self.H, q=self.q, G=self.G, h=self.h, lb=self.lb)


class ContactSolution(NamedTuple):
    """A solved Eq. (25), with what qpsolvers' `Solution` reports about its optimality."""

    F_c: np.ndarray  # (k,) commanded force [N]
    slack: np.ndarray  # (m,) cone slack per stance foot [N]
    contact_force: np.ndarray  # (k,) predicted lambda = eta - R F_c [N]
    found: bool  # the solver reports success and every residual is within its tolerance
    status: str  # the solver's own word for its outcome
    primal_residual: float  # max constraint violation [N]
    dual_residual: float  # |H x + q + G^T z + z_box|_inf (cost units per N)
    duality_gap: float  # |x^T H x + q^T x + h^T z| (cost units)
    iterations: int
    solve_us: float
    solver: str


def build_contact_qp(
    eta: np.ndarray,
    R: np.ndarray,
    tau_map: np.ndarray,
    frames: list[np.ndarray],
    cone: ConeSpec,
    epsilon: float,
    tangential_weight: float,
    slack_weight: float,
    qp: ContactQP | None = None,
) -> ContactQP:
    """Minimise |tau_c|^2 + eps |F_c|^2 + w_t |lambda_t|^2 + w_s (s + s^2) s.t. the cones
    A (eta - R F_c) <= b + s (Eq. 25, cost (18) |tau_c|^2 with tau_c = tau_map F_c).

    Fills `qp` in place (a new `ContactQP` of `frames` when None) and returns it."""
    k = eta.shape[0]
    if qp is None:
        qp = ContactQP(frames, cone, slack_weight, tau_map.shape[0])
    qp.eta[:], qp.R[:], qp.tau_map[:] = eta, R, tau_map
    H = 2.0 * (tau_map.T @ tau_map + epsilon * np.eye(k))
    q = np.zeros(k)
    if tangential_weight > 0.0:
        TR = qp.T @ R
        H += 2.0 * tangential_weight * TR.T @ TR
        q -= 2.0 * tangential_weight * TR.T @ (qp.T @ eta)
    qp.H[:k, :k] = H
    qp.q[:k] = q
    qp.G[:, :k] = -qp.A @ R  # A (eta - R F) <= b + s
    qp.h[:] = qp.b - qp.A @ eta
    return qp


def zero_force_is_optimal(eta: np.ndarray, A: np.ndarray, b: np.ndarray,
                          tangential_weight: float) -> bool:
    """Whether F_c = 0, s = 0 solves Eq. (25) exactly: without a tangential cost the
    objective is a sum of squares and slack costs, zero there, and it is feasible when
    eta already satisfies the cones (A eta <= b). Then no solver is needed."""
    return tangential_weight == 0.0 and bool(np.all(A @ eta <= b))


def solve_contact_qp(qp: ContactQP, solver: str = "daqp",
                     tolerance: QPTolerance = QPTolerance()) -> ContactSolution:
    """Solve `qp` with `solver` (its kept solver warm-started from the last tick when it
    is the same one) and check the answer's residuals against `tolerance`."""
    backend = qp.backend
    if backend is None or backend.name != solver:
        backend = qp.backend = make_backend(solver)
    start = time.perf_counter()
    try:
        result = backend.solve(qp.H, qp.q, qp.G, qp.h, qp.lb)
    except SOLVER_ERRORS as exc:  # a problem the solver rejects: no answer this tick
        qp.backend = None  # set up afresh next tick
        result = failed_result(qp.H.shape[0], qp.G.shape[0], f"{type(exc).__name__}: {exc}")
    solve_us = (time.perf_counter() - start) * 1e6
    x = result.x
    primal, dual, gap = qp_residuals(qp.H, qp.q, qp.G, qp.h, qp.lb, x, result.z, result.z_box)
    found = result.ok and tolerance.accepts(primal, dual, gap)
    F_c = x[: qp.k].copy()
    return ContactSolution(
        F_c=F_c, slack=x[qp.k :].copy(), contact_force=qp.eta - qp.R @ F_c, found=found,
        status=result.status, primal_residual=primal, dual_residual=dual, duality_gap=gap,
        iterations=result.iterations, solve_us=solve_us, solver=solver,
    )
