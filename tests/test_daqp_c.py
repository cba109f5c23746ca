"""DAQP's C API from compiled code (pidexp.control.fast.daqp_c) against daqp's own Python
model, and the fast path that solves the contact QP in its compiled tick."""

from __future__ import annotations

import dataclasses

import daqp
import numpy as np
import pytest

from pidexp.bench import SCALING_STATE, scaling_refs, settled_state
from pidexp.control.controller import HierarchicalController
from pidexp.control.fast import daqp_c
from pidexp.control.fast.controller import FastHierarchicalController
from pidexp.control.registry import controller_settings

pytestmark = pytest.mark.skipif(not daqp_c.available(),
                                reason="daqp's struct layouts unknown for this version")


def _random_qp(rng, n=12, rows=15):
    L = rng.normal(size=(n, n))
    H = L @ L.T + np.eye(n)
    upper = np.concatenate([np.full(n, daqp_c.INF), rng.random(rows)])
    lower = np.full(n + rows, -daqp_c.INF)
    lower[n - 3 : n] = 0.0  # three bounded variables, as the cone slacks
    return H, rng.normal(size=n), rng.normal(size=(rows, n)), upper, lower


def test_the_compiled_solve_equals_daqps_model_tick_after_tick():
    """The same C calls as daqp.Model's setup, update and solve: the same x, multipliers,
    exit flag and iterations (bit for bit), warm-started from the last active set."""
    rng = np.random.default_rng(3)
    for _ in range(3):
        H, f, A, upper, lower = _random_qp(rng)
        n, m = H.shape[0], upper.shape[0]
        workspace = daqp_c.DaqpWorkspace(n, m - n)
        x, lam = np.zeros(n), np.zeros(m)
        model = daqp.Model()
        model.setup(H, f, A, upper, lower, np.zeros(m, dtype=np.int32))
        iterations = []
        for tick in range(8):
            if tick:  # the next tick's QP: a little different, its active set mostly the same
                H = H + 0.01 * np.eye(n)
                f = f + 0.05 * rng.normal(size=n)
                A = A + 0.01 * rng.normal(size=A.shape)
                upper[n:] += 0.01 * rng.normal(size=m - n)
                model.update(H=H, f=f, A=A, bupper=upper)
            flag, its, solve_s = daqp_c.daqp_solve(workspace.mem, H, f, A, upper, lower, x, lam)
            x_ref, _, flag_ref, info = model.solve()
            assert (flag, its) == (flag_ref, info["iterations"]) and flag == daqp_c.EXIT_OPTIMAL
            np.testing.assert_array_equal(x, x_ref)
            np.testing.assert_array_equal(lam, info["lam"])
            assert 0.0 < solve_s < 0.1
            assert workspace.layout_ok()
            iterations.append(its)
        assert max(iterations[1:]) < iterations[0]  # warm: fewer iterations than the cold one


def test_a_problem_daqp_refuses_is_an_exit_flag_not_a_crash():
    """A Hessian that is not positive definite: DAQP's setup refuses it (flag < 0), the
    workspace stays usable and solves the next, good problem."""
    rng = np.random.default_rng(4)
    H, f, A, upper, lower = _random_qp(rng)
    n, m = H.shape[0], upper.shape[0]
    workspace = daqp_c.DaqpWorkspace(n, m - n)
    x, lam = np.zeros(n), np.zeros(m)
    bad = -np.eye(n)
    flag, its, _ = daqp_c.daqp_solve(workspace.mem, bad, f, A, upper, lower, x, lam)
    assert flag < 0 and its == 0
    flag, _, _ = daqp_c.daqp_solve(workspace.mem, H, f, A, upper, lower, x, lam)
    x_ref, _, flag_ref, _ = daqp.solve(H, f, A, upper, lower, np.zeros(m, dtype=np.int32))
    assert flag == flag_ref == daqp_c.EXIT_OPTIMAL
    np.testing.assert_allclose(x, x_ref, rtol=0, atol=1e-9)


@pytest.fixture(scope="module")
def qp_active_state():
    """pidexp bench's scaling case 3_feet_swing: the contact QP active."""
    sim, q, v, refs = settled_state(*SCALING_STATE)
    return sim, q, v, scaling_refs(sim, q, v, refs)["3_feet_swing"]


@pytest.mark.parametrize("solver", ["daqp", "piqp"])
def test_the_fast_path_solves_the_qp_in_its_tick_with_daqp_only(qp_active_state, solver):
    """With daqp the compiled tick builds and solves the QP (no Python build: qp_build_us
    NaN, its time in tasks_us); with piqp the Python solve stays. Either way solved, with the same residual
    checks, tau_c and lambda the reference's; with daqp F_c too, to 1e-6 N. (F_c is not
    unique: piqp's F_c in the two paths, both optimal to 2e-11, differ by ~15 N, as on
    main before the compiled solve.)"""
    sim, q, v, ref = qp_active_state
    settings = dataclasses.replace(controller_settings(sim.cfg), solver=solver)
    fast = FastHierarchicalController(sim.robot, settings)
    slow = HierarchicalController(sim.robot, settings)
    for _ in range(3):
        a, b = fast.step(q, v, ref), slow.step(q, v, ref)
        assert a.label("qp_status") == b.label("qp_status") == "solved"
        assert np.isnan(a.signal("qp_build_us").item()) == (solver == "daqp")
        tol = settings.qp_tolerance
        assert a.signal("qp_primal_residual").item() <= tol.primal
        assert a.signal("qp_dual_residual").item() <= tol.dual
        # tau_c and lambda are unique (F_c is not: docs/DERIVATIONS.md)
        np.testing.assert_allclose(a.signal("tau_c"), b.signal("tau_c"), rtol=0, atol=1e-3)
        np.testing.assert_allclose(a.signal("contact_force"), b.signal("contact_force"),
                                   rtol=0, atol=1e-3)
        if solver == "daqp":
            F_a, F_b = a.signal("F_c"), b.signal("F_c")
            assert np.nanmax(np.abs(F_b)) > 0.1  # the QP changes the force (NaN: swing foot)
            np.testing.assert_allclose(F_a, F_b, rtol=0, atol=1e-6)
