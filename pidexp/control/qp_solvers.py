"""Dense QP back ends for the contact QP, kept warm between ticks, and the residuals of
their answers (qpsolvers' `Solution.primal_residual` / `dual_residual` / `duality_gap`).

Each back end solves min 1/2 x^T H x + q^T x s.t. G x <= h, x >= lb and reports its
multipliers in qpsolvers' convention (z >= 0 for G x <= h; z_box < 0 where a lower
bound binds), so that one `qp_residuals` checks every solver alike:

- ``daqp``: DAQP's dual active-set method (`daqp.Model`, set up once, then updated;
  the active set of the last tick is its starting guess);
- ``piqp``: PIQP's dense interior point (`piqp.DenseSolver`, set up once, then updated);
- ``proxqp``: ProxQP's dense augmented Lagrangian, warm-started from the last solution;
- ``quadprog``: Goldfarb-Idnani's dual active set, called directly (no warm start);
- any other name of `qpsolvers.available_solvers`, through `qpsolvers.solve_problem`
  with the last solution as initial guess.
"""

from __future__ import annotations

from typing import NamedTuple

import daqp
import numpy as np
import piqp
from numba import njit

from pidexp.control.fast.linalg import OPTS

INF = 1e30  # a bound at or beyond this is none (DAQP's and ProxQP's infinity)


class QPTolerance(NamedTuple):
    """When a solver's answer is accepted: every residual within its bound."""

    primal: float = 1e-4  # [N] largest violation of a cone row or a slack bound (forces ~100 N)
    dual: float = 1e-6  # relative to the largest of 1, |q|, |H x|, |G^T z| (inf norms)
    gap: float = 1e-3  # relative to the largest of 1, |x^T H x|, |q^T x|, |h^T z|

    def accepts(self, primal: float, dual: float, gap: float) -> bool:
        return primal <= self.primal and dual <= self.dual and gap <= self.gap


class QPResult(NamedTuple):
    x: np.ndarray
    z: np.ndarray  # multipliers of G x <= h
    z_box: np.ndarray  # multipliers of the bounds (negative: a lower bound binds)
    ok: bool  # the solver reports an optimum and x is finite
    status: str
    iterations: int


class SolverError(Exception):
    """qpsolvers' SolverError, raised again by `QpsolversBackend` (qpsolvers, which imports
    every solver it knows, is imported only when one of its solvers is chosen)."""


# What a solver raises for a problem it cannot take (bad scaling, a singular Hessian):
# `solve_contact_qp` counts it as no answer (a fallback), not a crash.
SOLVER_ERRORS = (ValueError, RuntimeError, ArithmeticError, SolverError)


def failed_result(n: int, m: int, status: str) -> QPResult:
    """No answer: x NaN (its residuals are inf), not ok."""
    return QPResult(np.full(n, np.nan), np.zeros(m), np.zeros(n), False, status, 0)


@njit(**OPTS)
def qp_residuals(H, q, G, h, lb, x, z, z_box):
    """(primal residual [N], relative dual residual, relative duality gap) of (x, z, z_box)
    as qpsolvers defines them, the dual residual and gap divided by their scales (see
    `QPTolerance`); inf for a non-finite x."""
    n = x.shape[0]
    for i in range(n):
        if not np.isfinite(x[i]):
            return np.inf, np.inf, np.inf
    primal = 0.0
    hz = 0.0
    Gz = np.zeros(n)
    for r in range(G.shape[0]):
        s = 0.0
        for j in range(n):
            s += G[r, j] * x[j]
            Gz[j] += G[r, j] * z[r]
        primal = max(primal, s - h[r])
        hz += h[r] * z[r]
    dual = 0.0
    xHx = 0.0
    qx = 0.0
    Hx_max = q_max = Gz_max = 1.0
    for i in range(n):
        primal = max(primal, lb[i] - x[i])
        Hx = 0.0
        for j in range(n):
            Hx += H[i, j] * x[j]
        dual = max(dual, abs(Hx + q[i] + Gz[i] + z_box[i]))
        xHx += x[i] * Hx
        qx += q[i] * x[i]
        Hx_max, q_max, Gz_max = max(Hx_max, abs(Hx)), max(q_max, abs(q[i])), max(Gz_max, abs(Gz[i]))
    gap = abs(xHx + qx + hz)  # lb^T z_box^- is 0: lb is 0 where finite
    gap_scale = max(1.0, abs(xHx), abs(qx), abs(hz))
    return primal, dual / max(Hx_max, q_max, Gz_max), gap / gap_scale


class DaqpBackend:
    name = "daqp"

    def __init__(self):
        self.model = None
        self._shape = None
        self._upper = self._lower = None

    def solve(self, H, q, G, h, lb) -> QPResult:
        n = H.shape[0]
        if self.model is None or self._shape != G.shape:
            # the first n rows of the bounds are bounds on x, then the rows of G
            self._upper = np.concatenate([np.full(n, INF), h])
            self._lower = np.concatenate([np.where(np.isfinite(lb), lb, -INF),
                                          np.full(h.shape[0], -INF)])
            self.model = daqp.Model()
            self.model.setup(H, q, G, self._upper, self._lower,
                             np.zeros(self._upper.shape[0], dtype=np.int32))
            self._shape = G.shape
        else:
            self._upper[n:] = h
            self.model.update(H=H, f=q, A=G, bupper=self._upper)
        x, _, flag, info = self.model.solve()
        lam = np.asarray(info["lam"])
        x = np.asarray(x)
        return QPResult(x=x, z=lam[n:], z_box=lam[:n], ok=flag == 1 and bool(np.isfinite(x).all()),
                        status=f"exitflag {flag}", iterations=int(info["iterations"]))


class PiqpBackend:
    name = "piqp"
    settings: dict = {}  # piqp settings (eps_abs, ...); the solver's defaults when empty

    def __init__(self, settings: dict | None = None):
        if settings is not None:
            self.settings = settings
        self.solver = None
        self._shape = None

    def solve(self, H, q, G, h, lb) -> QPResult:
        n = H.shape[0]
        if self.solver is None or self._shape != G.shape:
            self.solver = piqp.DenseSolver()
            for key, value in self.settings.items():
                setattr(self.solver.settings, key, value)
            self.solver.setup(H, q, np.zeros((0, n)), np.zeros(0), G, None, h, lb, None)
            self._shape = G.shape
        else:
            self.solver.update(P=H, c=q, G=G, h_u=h)
        status = self.solver.solve()
        r = self.solver.result
        x = np.array(r.x)
        return QPResult(x=x, z=np.array(r.z_u), z_box=np.array(r.z_bu) - np.array(r.z_bl),
                        ok=status == piqp.PIQP_SOLVED and bool(np.isfinite(x).all()),
                        status=str(status), iterations=int(r.info.iter))


class ProxqpBackend:
    name = "proxqp"
    settings: dict = {"eps_abs": 1e-9, "eps_rel": 0.0}

    def __init__(self):
        from proxsuite import proxqp  # optional (not a dependency): imported when chosen

        self._proxqp = proxqp
        self.qp = None
        self._shape = None

    def solve(self, H, q, G, h, lb) -> QPResult:
        proxqp = self._proxqp
        n, m = H.shape[0], G.shape[0]
        low = np.full(m, -INF)
        lbox = np.where(np.isfinite(lb), lb, -INF)
        ubox = np.full(n, INF)
        if self.qp is None or self._shape != G.shape:
            self.qp = proxqp.dense.QP(n, 0, m, True)
            for key, value in self.settings.items():
                setattr(self.qp.settings, key, value)
            self.qp.settings.initial_guess = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            self.qp.init(H, q, None, None, G, low, h, lbox, ubox)
            self._shape = G.shape
        else:
            self.qp.update(H, q, None, None, G, low, h, lbox, ubox)
        self.qp.solve()
        r = self.qp.results
        x = np.array(r.x)
        solved = r.info.status == proxqp.QPSolverOutput.PROXQP_SOLVED
        return QPResult(x=x, z=np.array(r.z[:m]), z_box=np.array(r.z[m:]),
                        ok=solved and bool(np.isfinite(x).all()), status=str(r.info.status),
                        iterations=int(r.info.iter))


class QuadprogBackend:
    """Goldfarb-Idnani's dual method (quadprog), called directly: no warm start, the
    bounds as rows (it needs H positive definite: the QP's eps makes it so)."""

    name = "quadprog"

    def __init__(self):
        import quadprog  # optional (not a dependency): imported when chosen

        self._solve = quadprog.solve_qp

    def solve(self, H, q, G, h, lb) -> QPResult:
        n, m = H.shape[0], G.shape[0]
        bounded = np.isfinite(lb)
        C = np.vstack([-G, np.eye(n)[bounded]]).T  # C^T x >= b
        b = np.concatenate([-h, lb[bounded]])
        try:
            x, _, _, iterations, lagrange, _ = self._solve(H, -q, C, b, 0)
        except ValueError as exc:  # quadprog's "constraints are inconsistent" / not PD
            return failed_result(n, m, str(exc))
        z_box = np.zeros(n)
        z_box[bounded] = -lagrange[m:]
        return QPResult(x=x, z=lagrange[:m], z_box=z_box, ok=bool(np.isfinite(x).all()),
                        status="solved", iterations=int(iterations[0]))


class QpsolversBackend:
    """Any solver of qpsolvers, through `solve_problem`, from the last solution."""

    def __init__(self, name: str):
        import qpsolvers  # lazy: keeps a run's start-up light (~0.7 s of CPU)

        self._qpsolvers = qpsolvers
        self.name = name
        self._last: np.ndarray | None = None

    def solve(self, H, q, G, h, lb) -> QPResult:
        qpsolvers = self._qpsolvers
        problem = qpsolvers.Problem(P=H, q=q, G=G, h=h, lb=lb)
        initvals = self._last if self._last is not None and self._last.shape == q.shape else None
        try:
            sol = qpsolvers.solve_problem(problem, solver=self.name, initvals=initvals)
        except qpsolvers.SolverError as exc:
            raise SolverError(str(exc)) from exc
        n, m = H.shape[0], G.shape[0]
        x = sol.x if sol.x is not None else np.full(n, np.nan)
        ok = bool(sol.found) and bool(np.isfinite(x).all())
        if ok:
            self._last = x
        z = sol.z if sol.z is not None else np.zeros(m)
        z_box = sol.z_box if sol.z_box is not None else np.zeros(n)
        return QPResult(x=x, z=z, z_box=z_box, ok=ok, status="found" if ok else "not found",
                        iterations=-1)  # qpsolvers' Solution has no common iteration count


BACKENDS = {"daqp": DaqpBackend, "piqp": PiqpBackend, "proxqp": ProxqpBackend,
            "quadprog": QuadprogBackend}


def available_solvers() -> list[str]:
    """Solver names `make_backend` accepts here."""
    import qpsolvers  # lazy: keeps a run's start-up light

    return sorted(qpsolvers.available_solvers)


def make_backend(name: str):
    """A fresh back end for `name` (its own solver, no warm start yet)."""
    if name in BACKENDS:
        return BACKENDS[name]()
    if name in available_solvers():
        return QpsolversBackend(name)
    raise ValueError(f"QP solver {name!r}: must be one of {', '.join(available_solvers())}")
