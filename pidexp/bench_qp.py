"""`pidexp bench`'s contact-QP table: the controller's own QPs under every dense solver.

The QPs are those the controller solves, tick after tick, in runs where the contact
QP is active (F_c = 0 does not already satisfy the cones): each tick's `ContactQP`
arrays (H, q, G, h, lb) are copied as the controller filled them. Every solver then
solves the same sequence in order, with its solver kept between ticks as the
controller keeps it (warm starts where the solver has them), timed per solve. Each
answer is checked against one tolerance: `QPTolerance` on its residuals, and the
contact torque tau_c = tau_c_map F_c and predicted contact force lambda = eta - R F_c
it commands within TAU_TOL and FORCE_TOL of a tight reference solve (piqp at 1e-12).
F_c itself is not unique (the cost is nearly flat along the null space of tau_c_map,
regularised by eps = 1e-10 only), but tau_c and lambda are: R F_c depends on F_c
through tau_c_map F_c only. Numbers only; nothing asserts a time.
"""

from __future__ import annotations

import time
import warnings
from typing import NamedTuple

import numpy as np
import qpsolvers

from pidexp.config import load_config_dict
from pidexp.control.qp_solvers import (
    BACKENDS,
    PiqpBackend,
    QPTolerance,
    QpsolversBackend,
    qp_residuals,
)
from pidexp.orchestration.runner import Simulation

# The answer's tau_c and lambda within these of the reference solve: a hundredth of a
# newton, well below what the controller resolves (its predicted contact forces match
# MuJoCo's measured ones to 0.16 N rms in the Fig. 4 push)
TAU_TOL = 1e-2  # [Nm]
FORCE_TOL = 1e-2  # [N]
REFERENCE = {"eps_abs": 1e-12, "eps_rel": 1e-12, "eps_duality_gap_abs": 1e-12,
             "eps_duality_gap_rel": 1e-12}  # piqp's settings for the reference solve

# Runs whose contact QP is active: (config, the first tick taken [s]). The Fig. 4 push
# (with F-hat_x) loads the cones from about 1.6 s; the walk's shifts and swings need the QP.
QP_RUNS = {
    "fig04_push": ({"duration": 4.0, "sim": {"friction": 0.5}, "controller": {"mu": 0.45},
                    "disturbances": [{"start": 1.0, "duration": 3.0, "force": [45.0, 45.0, 0.0]}]},
                   2.0),
    "walk": ({"scenario": "walk", "duration": 6.0}, 0.0),
}


class QPData(NamedTuple):
    H: np.ndarray
    q: np.ndarray
    G: np.ndarray
    h: np.ndarray
    lb: np.ndarray
    tau_c_map: np.ndarray  # (n, k)
    eta: np.ndarray  # (k,)
    R: np.ndarray  # (k, k)

    @property
    def arrays(self) -> tuple:
        return self.H, self.q, self.G, self.h, self.lb

    def commanded(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """tau_c and lambda of an answer x = [F_c; s]."""
        F_c = x[: self.eta.shape[0]]
        return self.tau_c_map @ F_c, self.eta - self.R @ F_c


def qp_of(controller, ref) -> QPData:
    """A copy of the QP the controller filled this tick for `ref`'s stance."""
    qp = controller.contact_qp(ref)
    return QPData(*(a.copy() for a in (qp.H, qp.q, qp.G, qp.h, qp.lb, qp.tau_map, qp.eta, qp.R)))


def collect_qps(data: dict, t_start: float, count: int) -> list[QPData]:
    """Up to `count` consecutive QPs the controller solved in the run `data` after
    `t_start` [s] (ticks whose QP was skipped are passed over)."""
    sim = Simulation(load_config_dict({**data, "controller": {**data.get("controller", {}),
                                                              "solver": "piqp"}}, "bench_qp"))
    out: list[QPData] = []
    while len(out) < count and sim.world.time < sim.cfg.duration - 1e-9:
        t, ref, result, _, _ = sim.tick()
        if t >= t_start and result.label("qp_status") in ("solved", "fallback"):
            out.append(qp_of(sim.controller, ref))
    return out


def solver_entries() -> dict[str, object]:
    """name -> a factory of a fresh back end: the kept ones (called directly) and every
    solver installed for qpsolvers (called through `qpsolvers.solve_problem`)."""
    entries: dict[str, object] = {}
    for name, cls in BACKENDS.items():
        if name in qpsolvers.available_solvers:
            entries[name] = cls
    for name in qpsolvers.available_solvers:
        entries[f"qpsolvers:{name}"] = lambda name=name: QpsolversBackend(name)
    return entries


def run_solver(factory, qps: list[QPData], tolerance: QPTolerance,
               reference: list[tuple[np.ndarray, np.ndarray]] | None = None) -> dict:
    """Solve `qps` in order with one back end from `factory`: times, residuals, and the
    distance of tau_c and lambda from `reference`'s (when given)."""
    backend = factory()
    times, accepted, iterations, primal, tau_err, force_err, answers = [], [], [], [], [], [], []
    for i, qp in enumerate(qps):
        with warnings.catch_warnings():  # qpsolvers' conversion notes: the table says it all
            warnings.simplefilter("ignore")
            t0 = time.perf_counter()
            try:
                r = backend.solve(*qp.arrays)
            except Exception as exc:  # a solver that cannot take this problem at all
                return {"error": f"{type(exc).__name__}: {' '.join(str(exc).split())[:120]}"}
            times.append((time.perf_counter() - t0) * 1e6)
        p, d, g = qp_residuals(*qp.arrays, r.x, r.z, r.z_box)
        ok = bool(r.ok and tolerance.accepts(p, d, g))
        tau_c, lam = qp.commanded(r.x)
        answers.append((tau_c, lam))
        if reference is not None:
            tau_err.append(float(np.abs(tau_c - reference[i][0]).max()))
            force_err.append(float(np.abs(lam - reference[i][1]).max()))
            ok = ok and tau_err[-1] <= TAU_TOL and force_err[-1] <= FORCE_TOL
        accepted.append(ok)
        iterations.append(r.iterations)
        primal.append(p)
    return {"times": times, "accepted": accepted, "iterations": iterations, "primal": primal,
            "tau_err": tau_err, "force_err": force_err, "answers": answers}


def bench_qp(ticks: int = 200, tolerance: QPTolerance = QPTolerance(),
             extra: dict[str, list[QPData]] | None = None) -> dict:
    """Per QP sequence (`QP_RUNS`' runs, then `extra`'s) and solver: median / p90 solve
    time [us], the share of answers accepted (residuals within `tolerance`, tau_c and
    lambda within TAU_TOL and FORCE_TOL of the reference solve), the worst of those
    distances and of the primal residual, median iterations; and the fastest solver
    accepted on every QP of every sequence."""
    entries = solver_entries()
    result: dict = {"tolerance": tolerance._asdict(), "tau_tol": TAU_TOL,
                    "force_tol": FORCE_TOL, "runs": {}}
    ok_everywhere = set(entries)
    medians: dict[str, list[float]] = {name: [] for name in entries}
    sequences = {name: collect_qps(data, t_start, ticks) for name, (data, t_start) in
                 QP_RUNS.items()}
    sequences.update(extra or {})
    for run_name, qps in sequences.items():
        if not qps:
            result["runs"][run_name] = {"qps": 0, "solvers": {}}
            continue
        ref = run_solver(lambda: PiqpBackend(REFERENCE), qps, tolerance)
        table = {}
        for name, factory in entries.items():
            r = run_solver(factory, qps, tolerance, ref["answers"])
            if "error" in r:
                table[name] = {"error": r["error"]}
                ok_everywhere.discard(name)
                continue
            t = np.asarray(r["times"])
            table[name] = {
                "median_us": float(np.median(t)), "p90_us": float(np.percentile(t, 90)),
                "accepted": float(np.mean(r["accepted"])),
                "tau_err_max": float(np.max(r["tau_err"])),
                "force_err_max": float(np.max(r["force_err"])),
                "primal_residual_max": float(np.max(r["primal"])),
                "iterations_median": float(np.median(r["iterations"])),
            }
            medians[name].append(table[name]["median_us"])
            if not all(r["accepted"]):
                ok_everywhere.discard(name)
        result["runs"][run_name] = {"qps": len(qps), "reference_accepted":
                                    float(np.mean(ref["accepted"])), "solvers": table}
    candidates = {n: float(np.mean(medians[n])) for n in ok_everywhere if medians[n]}
    result["fastest_accepted"] = min(candidates, key=candidates.get) if candidates else None
    return result


def format_bench_qp(result: dict) -> list[str]:
    tol = result["tolerance"]
    lines = [f"contact QP: the controller's own QPs in order, each solver kept warm; accepted = "
             f"primal <= {tol['primal']:g} N, dual <= {tol['dual']:g} and gap <= {tol['gap']:g} "
             f"relative, tau_c within {result['tau_tol']:g} Nm and lambda within "
             f"{result['force_tol']:g} N of piqp at 1e-12"]
    for run_name, run in result["runs"].items():
        lines.append(f"  {run_name} ({run['qps']} QPs)")
        lines.append(f"    {'solver':20s} {'median':>8s} {'p90':>8s} {'accepted':>9s} "
                     f"{'tau_c err':>9s} {'lam err':>9s} {'primal':>9s} {'iter':>6s}")
        rows = sorted(run["solvers"].items(), key=lambda kv: kv[1].get("median_us", np.inf))
        for name, r in rows:
            if "error" in r:
                lines.append(f"    {name:20s} error: {r['error']}")
                continue
            lines.append(f"    {name:20s} {r['median_us']:8.1f} {r['p90_us']:8.1f} "
                         f"{r['accepted']:9.3f} {r['tau_err_max']:9.1e} {r['force_err_max']:9.1e} "
                         f"{r['primal_residual_max']:9.1e} {r['iterations_median']:6.0f}")
    lines.append(f"  fastest accepted on every QP: {result['fastest_accepted']}")
    return lines
