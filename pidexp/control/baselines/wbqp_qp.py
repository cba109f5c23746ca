"""The whole-body QP of the `wbqp` baseline: built as a `qpsolvers.Problem`, then solved
through qpsolvers with its residuals checked (the formulation: `pidexp.control.baselines.wbqp`).

x = [qdd (n); F (k); tau (n - 6)]. `build_wbqp` fills the cost of the weighted tasks
and regularisation, the dynamics and contact equalities, the friction pyramids and the
torque bounds; `solve_wbqp` solves it, warm-started from the last solution, and accepts
the answer by the paper's contact QP's tolerances (`QPTolerance`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from pidexp.control.contact_qp import ConeSpec, cone_rows
from pidexp.control.qp_solvers import QPTolerance

if TYPE_CHECKING:
    import qpsolvers


class WBQPWeights(NamedTuple):
    """Cost weights of the whole-body QP (docs/BASELINES.md gives the reasons)."""

    swing: float = 1.0e3  # swing-foot acceleration task [(m/s^2)^-2]: far above the torso
    torso: float = 1.0  # torso acceleration task (TSID's w_com, placo's soft-task weight)
    acceleration: float = 1.0e-6  # |qdd|^2: regularisation
    force: float = 1.0e-5  # |F - F_ref|^2 [N^-2]: TSID's contact-force regularisation
    torque: float = 1.0e-6  # |tau|^2 [(Nm)^-2]: regularisation (a positive-definite Hessian)


class AccelerationTask(NamedTuple):
    """One weighted task of the cost: J qdd + drift should equal acc."""

    J: np.ndarray  # (d, n)
    drift: np.ndarray  # (d,) Jdot qdot
    acc: np.ndarray  # (d,) the commanded task acceleration xdd*
    weight: float


class WholeBodyQP(NamedTuple):
    problem: qpsolvers.Problem
    n: int  # generalised velocities: qdd is x[:n]
    k: int  # stacked contact force components: F is x[n:n + k]


class WBQPSolution(NamedTuple):
    qdd: np.ndarray  # (n,)
    F: np.ndarray  # (k,) contact forces of the stance feet, world [N]
    tau: np.ndarray  # (n - 6,) joint torques [Nm]
    x: np.ndarray  # the whole solution (the next tick's warm start)
    found: bool  # the solver found it and its residuals are within tolerance
    primal_residual: float  # [N, Nm, m/s^2] largest equality / inequality violation
    dual_residual: float  # relative to its scale (as `QPTolerance`)
    duality_gap: float  # relative to its scale


def compute_constrained_inverse_inertia(M: np.ndarray, J_c: np.ndarray) -> np.ndarray:
    """W = M^-1 - M^-1 J_c^T (J_c M^-1 J_c^T)^-1 J_c M^-1 (n, n): the inverse inertia of
    the constrained robot, the matrix `projections.compute_Mc_inv_P` gives as M_c^-1 P
    (both are Z (Z^T M Z)^-1 Z^T for a basis Z of the null space of J_c:
    docs/DERIVATIONS.md), from two Cholesky solves instead of an SVD and an inverse."""
    L = np.linalg.cholesky(M)
    M_inv = np.linalg.inv(L).T @ np.linalg.inv(L)
    MJ = M_inv @ J_c.T  # (n, k)
    return M_inv - MJ @ np.linalg.solve(J_c @ MJ, MJ.T)


def cone_block(frames: list[np.ndarray], cone: ConeSpec) -> tuple[np.ndarray, np.ndarray]:
    """(G_F (5m, 3m), h (5m,)): the friction pyramids of m stance feet on their forces,
    G_F F <= h (`contact_qp.cone_rows` per foot, block diagonal)."""
    m = len(frames)
    G, g = np.zeros((5 * m, 3 * m)), np.zeros(5 * m)
    for i, frame in enumerate(frames):
        G[5 * i : 5 * i + 5, 3 * i : 3 * i + 3], g[5 * i : 5 * i + 5] = cone_rows(frame, cone)
    return G, g


def build_wbqp(
    M: np.ndarray, h: np.ndarray, J_c: np.ndarray, drift_c: np.ndarray,
    tasks: list[AccelerationTask], cones: tuple[np.ndarray, np.ndarray],
    weights: WBQPWeights, tau_limit: np.ndarray, F_ref: np.ndarray, Jx_F: np.ndarray,
) -> WholeBodyQP:
    """The whole-body QP of the module docstring in qpsolvers' form
    (min 1/2 x^T P x + q^T x, G x <= h, A x = b, lb <= x <= ub); `cones` from
    `cone_block`."""
    n, k = M.shape[0], J_c.shape[0]
    nj = n - 6
    nx = n + k + nj
    P = np.zeros((nx, nx))
    q = np.zeros(nx)
    Pa = weights.acceleration * np.eye(n)
    qa = np.zeros(n)
    for task in tasks:
        Pa += task.weight * task.J.T @ task.J
        qa += task.weight * task.J.T @ (task.drift - task.acc)
    P[:n, :n] = 2.0 * Pa
    q[:n] = 2.0 * qa
    P[n : n + k, n : n + k] = 2.0 * weights.force * np.eye(k)
    q[n : n + k] = -2.0 * weights.force * F_ref
    P[n + k :, n + k :] = 2.0 * weights.torque * np.eye(nj)
    A = np.zeros((n + k, nx))  # dynamics rows, then contact rows
    A[:n, :n] = M
    A[:n, n : n + k] = -J_c.T
    A[6:n, n + k :] = -np.eye(nj)
    A[n:, :n] = J_c
    b = np.concatenate([Jx_F - h, -drift_c])
    G_F, g = cones
    G = np.zeros((G_F.shape[0], nx))
    G[:, n : n + k] = G_F
    lb = np.concatenate([np.full(n + k, -np.inf), -tau_limit])
    ub = np.concatenate([np.full(n + k, np.inf), tau_limit])
    import qpsolvers  # lazy: only the wbqp baseline needs it (it imports every solver it knows)

    return WholeBodyQP(qpsolvers.Problem(P=P, q=q, G=G, h=g, A=A, b=b, lb=lb, ub=ub), n, k)


def solve_wbqp(qp: WholeBodyQP, solver: str, initvals: np.ndarray | None,
               tolerance: QPTolerance = QPTolerance()) -> WBQPSolution:
    """Solve `qp` with `solver` through qpsolvers, from `initvals` (the last tick's
    solution, when its shape fits), and judge qpsolvers' residuals of the answer."""
    import qpsolvers  # lazy: see build_wbqp

    problem = qp.problem
    if initvals is not None and initvals.shape != problem.q.shape:
        initvals = None
    sol = qpsolvers.solve_problem(problem, solver=solver, initvals=initvals)
    n, k = qp.n, qp.k
    if not sol.found or sol.x is None or not np.all(np.isfinite(sol.x)):
        nan = np.full(problem.q.shape[0], np.nan)
        return WBQPSolution(nan[:n], nan[n : n + k], nan[n + k :], nan, False,
                            np.inf, np.inf, np.inf)
    x = np.asarray(sol.x)
    primal = sol.primal_residual()
    dual, gap = _relative_dual(sol), _relative_gap(sol)
    found = tolerance.accepts(primal, dual, gap)
    return WBQPSolution(x[:n].copy(), x[n : n + k].copy(), x[n + k :].copy(), x, found,
                        primal, dual, gap)


def _relative_dual(sol: qpsolvers.Solution) -> float:
    """qpsolvers' dual residual over the largest of 1, |q|, |P x|, |A^T y|, |G^T z| (inf norms)."""
    p = sol.problem
    x = sol.x
    terms = [p.q, p.P @ x, p.A.T @ sol.y if sol.y is not None else 0.0,
             p.G.T @ sol.z if sol.z is not None else 0.0]
    scale = max([1.0] + [float(np.max(np.abs(t))) for t in terms])
    return sol.dual_residual() / scale


def _relative_gap(sol: qpsolvers.Solution) -> float:
    """qpsolvers' duality gap over the largest of 1, |x^T P x|, |q^T x|, |b^T y|, |h^T z|."""
    p = sol.problem
    x = sol.x
    terms = [x @ p.P @ x, p.q @ x, p.b @ sol.y if sol.y is not None else 0.0,
             p.h @ sol.z if sol.z is not None else 0.0]
    return sol.duality_gap() / max([1.0] + [abs(float(t)) for t in terms])
