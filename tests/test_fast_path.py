"""The fast controller (pidexp.control.fast) computes what the reference controller computes.

Tolerances:
- everything before the QP (tau_u, eta, F_2, the estimate F-hat_x, the gravity
  term) agrees to EXACT = 1e-9 [N, Nm]: the same formulas, other factorisations.
- the QP outputs (tau_c, tau, predicted contact forces) agree to QP_REL = 1e-6
  relative to the torque's size: the reference's interior-point solution is only
  as exact as its tolerance (both sides solved with piqp at TIGHT tolerances).
  When the unconstrained optimum F_c = 0 satisfies the cones the fast path returns
  it exactly; the reference is then usually within ~1e-11, but its interior point
  can stop 3e-5 Nm off (objective 1e-9 above the optimum 0, seen in the walk):
  there, the objective values are compared to QP_REL and the torques to the
  square root of that.
- when a slack is positive (a cone that cannot be met, e.g. the tick a foot lifts
  without a torso shift), the objective is dominated by the slack's cost and
  fixes tau_c only to the solver's tolerance relative to that cost (seen: tau_c
  1.9e-3 Nm apart while the objectives agree to 1e-12): the slacks and the
  objective values are compared instead, to QP_REL.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import qpsolvers

import pidexp.control.controller as reference
from pidexp.config import load_config_dict
from pidexp.control.contact_qp import ContactSolution, contact_frame
from pidexp.control.fast import FastHierarchicalController, make_controller
from pidexp.orchestration.runner import Simulation, controller_settings

EXACT = 1e-9
QP_REL = 1e-6
SLACK_ACTIVE = 1e-6  # [N] a slack above this: the cones cannot all be met
TIGHT = dict(eps_abs=1e-12, eps_rel=1e-12, eps_duality_gap_abs=1e-12, eps_duality_gap_rel=1e-12)

FOUR = {}
THREE = {"stance": {"swing_leg": "LF", "swing_start": 0.0}}
PUSH = {"disturbances": [{"start": 0.0, "duration": 1.0, "force": [45.0, 45.0, 0.0]}]}


@pytest.fixture
def tight(monkeypatch):
    """Both QPs solved by piqp at TIGHT tolerances."""

    def solve(qp, solver="piqp"):
        sol = qpsolvers.solve_problem(qp.problem, solver="piqp", **TIGHT)
        F_c = sol.x[: qp.k]
        return ContactSolution(F_c, sol.x[qp.k :], qp.eta - qp.R @ F_c, 0.0, bool(sol.found))

    monkeypatch.setattr(reference, "solve_contact_qp", solve)
    monkeypatch.setattr(FastHierarchicalController, "piqp_settings", TIGHT)


def _sim(data: dict, overrides=()) -> Simulation:
    return Simulation(load_config_dict(data, "bench", overrides))


def qp_objective(out, settings, refs, slack: bool = True) -> float:
    """The value of Eq. (25)'s objective at a tick's solution, with its slack's cost
    when `slack` (1e6 per N: a slack that round-off leaves at -1e-10 N adds -1e-4)."""
    value = out.tau_c @ out.tau_c + settings.epsilon * out.F_c @ out.F_c
    if slack:
        value += settings.slack_weight * (out.slack @ out.slack + out.slack.sum())
    for leg, lam in out.contact_force.items():
        tangential = contact_frame(refs.normals[leg])[:2] @ lam
        value += settings.tangential_weight * tangential @ tangential
    return float(value)


def assert_same(a, b, settings, refs) -> None:
    """Reference output a and fast output b of one tick (settings and refs of both)."""
    for name in ("tau_u", "eta", "F_2", "fext_hat"):
        np.testing.assert_allclose(getattr(b, name), getattr(a, name), rtol=0, atol=EXACT,
                                   err_msg=name)
    assert abs(a.gravity_norm - b.gravity_norm) < EXACT
    assert (a.F_1 is None) == (b.F_1 is None)
    if a.F_1 is not None:
        np.testing.assert_allclose(b.F_1, a.F_1, rtol=0, atol=EXACT)
        np.testing.assert_allclose(b.fext_hat_swing, a.fext_hat_swing, rtol=0, atol=EXACT)
    assert a.qp_status == b.qp_status
    assert set(a.contact_force) == set(b.contact_force)
    assert np.abs(b.tau[:6]).max() < 1e-8  # admissible: zero base rows
    if max(a.slack.max(), b.slack.max()) > SLACK_ACTIVE:
        # A cone cannot be met: the objective is dominated by the slack's cost (1e6 s + 1e6 s^2)
        # and fixes tau_c only to the solver's tolerance relative to it. Compare the optimum.
        np.testing.assert_allclose(b.slack, a.slack, rtol=QP_REL, atol=SLACK_ACTIVE)
        obj_a, obj_b = qp_objective(a, settings, refs), qp_objective(b, settings, refs)
        assert abs(obj_a - obj_b) <= QP_REL * max(1.0, abs(obj_a)), (obj_a, obj_b)
        return
    obj_a, obj_b = (qp_objective(x, settings, refs, slack=False) for x in (a, b))
    obj_tol = QP_REL * max(1.0, abs(obj_a))
    assert abs(obj_a - obj_b) <= obj_tol, (obj_a, obj_b)
    if b.qp_status == "solved" and not np.any(b.F_c):
        # The fast path skipped the solver: F_c = 0 is the exact optimum (eta inside the
        # cones). The reference's interior point is off it by its objective's tolerance
        # (seen: |tau_c| 3e-5 Nm, F_c 1 N along the null space of M_g J_c^T, objective 1e-9).
        np.testing.assert_array_equal(b.tau, b.tau_u)
        atol = np.sqrt(obj_tol)
    else:
        atol = QP_REL * max(1.0, float(np.abs(a.tau).max()))
    np.testing.assert_allclose(b.tau_c, a.tau_c, rtol=0, atol=atol, err_msg="tau_c")
    np.testing.assert_allclose(b.tau, a.tau, rtol=0, atol=atol, err_msg="tau")
    for leg in a.contact_force:
        np.testing.assert_allclose(b.contact_force[leg], a.contact_force[leg], rtol=0,
                                   atol=atol * 10, err_msg=f"contact force {leg}")


@pytest.mark.parametrize("data", [FOUR, THREE, PUSH], ids=["four_feet", "three_feet", "push"])
def test_bench_states_agree(tight, data):
    """Forty ticks of each bench scenario, both controllers fed the same states."""
    sim = _sim(data)
    settings = controller_settings(sim.cfg)
    ref_c = reference.HierarchicalController(sim.robot, settings)
    fast_c = FastHierarchicalController(sim.robot, settings)
    for _ in range(40):
        q, v = sim.world.state()
        refs = sim.scenario.references(sim.world.time)
        assert_same(ref_c.step(q, v, refs), fast_c.step(q, v, refs), settings, refs)
        if data is THREE and sim.world.time > 0.02:  # this stance diverges from 0.03 s on
            break
        sim.tick()


def _random_state(rng, q0):
    q = q0.copy()
    q[:3] += rng.normal(0.0, 0.01, 3)
    R = pin.exp3(rng.normal(0.0, 0.05, 3)) @ pin.Quaternion(q0[3:7]).toRotationMatrix()
    q[3:7] = pin.Quaternion(R).coeffs()
    q[7:] += rng.normal(0.0, 0.05, 12)
    return q, rng.normal(0.0, 0.3, 18)


@pytest.mark.parametrize("data", [FOUR, THREE], ids=["four_feet", "three_feet"])
@pytest.mark.parametrize(
    "overrides",
    [(), ("controller.nullspace=printed", "controller.contact_prediction=printed"),
     ("controller.tangential_weight=0.01",), ("controller.use_fext_hat=false",)],
    ids=["default", "printed", "tangential", "no_fext"],
)
def test_random_states_agree(tight, data, overrides):
    """Twelve random states near standing with random velocities, two ticks each."""
    sim = _sim(data, overrides)
    settings = controller_settings(sim.cfg)
    q0, _ = sim.world.state()
    refs = sim.scenario.references(0.0)
    rng = np.random.default_rng(len(refs.stance) + len(overrides))
    for _ in range(12):
        q, v = _random_state(rng, q0)
        ref_c = reference.HierarchicalController(sim.robot, settings)
        fast_c = FastHierarchicalController(sim.robot, settings)
        for _ in range(2):  # the second tick uses the estimator's finite difference
            assert_same(ref_c.step(q, v, refs), fast_c.step(q, v, refs), settings, refs)
            v = v + rng.normal(0.0, 0.01, 18)


def test_make_controller_switch():
    sim = _sim(FOUR)
    settings = controller_settings(sim.cfg)
    assert type(make_controller(sim.robot, settings, fast=True)) is FastHierarchicalController
    assert type(make_controller(sim.robot, settings, fast=False)) is reference.HierarchicalController


@pytest.mark.parametrize("perturbed", [False, True], ids=["model", "perturbed_model"])
def test_fast_terms_match_pinocchio_frames(perturbed):
    """FastTerms (joint Jacobians and their time variation, compiled) against the
    reference TermsComputer (pinocchio's frame Jacobians and classical accelerations)."""
    from pidexp.control.dynamics import ModelErrors, TermsComputer, perturbed_model
    from pidexp.control.fast import FastTerms
    from pidexp.model.robot import FEET

    sim = _sim(FOUR)
    model = perturbed_model(sim.robot, ModelErrors(1.2, (0.02, -0.01, 0.0))) if perturbed else None
    slow, fast = TermsComputer(sim.robot, model), FastTerms(sim.robot, model)
    rng = np.random.default_rng(3)
    q0, _ = sim.world.state()
    for _ in range(10):
        q, v = _random_state(rng, q0)
        v = v * 10.0  # fast swings: the drift terms matter
        normals = {leg: n / np.linalg.norm(n) for leg, n in
                   zip(FEET, rng.normal([0, 0, 1], 0.3, (4, 3)))}
        a = slow.compute(q, v, normals, 0.7)
        b = fast.compute(q, v, normals, 0.7)
        for name in ("M", "h", "g", "base_pos", "base_rot", "J_base", "drift_base"):
            np.testing.assert_allclose(getattr(b, name), getattr(a, name), rtol=0, atol=1e-11,
                                       err_msg=name)
        for name in ("foot_pos", "J_foot", "drift_foot"):
            for leg in FEET:
                np.testing.assert_allclose(getattr(b, name)[leg], getattr(a, name)[leg],
                                           rtol=0, atol=1e-11, err_msg=f"{name} {leg}")


def test_walk_agrees_tick_by_tick_through_swing_changes_and_fallbacks(tight):
    """2.6 s of the flat walk (stand, shift, LH's swing, load, shift, the next swing): the
    fast controller drives, the reference is fed the same states. Every 25th tick the
    fast controller takes its reference fallback, which must pick up and hand back the
    estimators' state (Eq. 21's filter)."""
    sim = _sim({"name": "walk", "scenario": "walk"})
    settings = controller_settings(sim.cfg)
    ref_c = reference.HierarchicalController(sim.robot, settings)
    fast_c = FastHierarchicalController(sim.robot, settings)
    swing_legs = set()
    for i in range(int(round(2.6 / sim.cfg.control.dt))):
        q, v = sim.world.state()
        refs = sim.scenario.references(sim.world.time, q, v)
        a = ref_c.step(q, v, refs)
        b = fast_c.reference_step(q, v, refs) if i % 25 == 24 else fast_c.step(q, v, refs)
        assert_same(a, b, settings, refs)
        swing_legs.add(refs.swing_leg)
        sim.world.step(b.tau_joints, sim.substeps, sim.pushes)
    assert len(swing_legs - {None}) >= 2 and None in swing_legs


@pytest.mark.parametrize("stance", [("LF", "RF", "LH", "RH"), ("RF", "LH", "RH"), ("LF", "RH")],
                         ids=["four", "three", "two"])
def test_nullspace_route_is_the_constrained_inverse_inertia(stance):
    """M_c^-1 P from the null-space basis of J_c (the kernel's usual route) against
    M^-1 - X S^-1 X^T by numpy's inverses, with the identities it must satisfy:
    W J_c^T = 0, W M W = W, W = W^T; on random states and stance sets."""
    from pidexp.control import kernel
    from pidexp.control.fast import FastTerms
    from pidexp.model.robot import FEET

    sim = _sim(FOUR)
    terms = FastTerms(sim.robot)
    rows = np.array([FEET.index(leg) for leg in stance])
    rng = np.random.default_rng(11)
    q0, _ = sim.world.state()
    normals = {leg: np.array([0.0, 0.0, 1.0]) for leg in FEET}
    for _ in range(10):
        q, v = _random_state(rng, q0)
        t = terms.compute(q, v, normals, 1.0)
        J_c = np.vstack([t.J_foot[leg] for leg in stance])
        cols, legs = kernel.leg_columns(terms._masks, rows)
        assert legs and sorted(cols.tolist()) == sorted(set(cols.tolist()))
        W, ok = kernel._nullspace_inverse(t.M, J_c, cols)
        assert ok
        Minv = np.linalg.inv(t.M)
        X = Minv @ J_c.T
        expected = Minv - X @ np.linalg.inv(J_c @ X) @ X.T
        scale = np.abs(expected).max()
        np.testing.assert_allclose(W, expected, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(W @ J_c.T, 0.0, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(W @ t.M @ W, W, rtol=0, atol=1e-11 * scale)
        np.testing.assert_array_equal(W, W.T)


def test_inverse3_refuses_an_ill_conditioned_leg_block():
    """A leg block whose condition number passes 1e6 (a straight knee) is refused, so the
    kernel takes the M^-1 route (which `test_both_routes_give_the_same_tick` checks); a
    well-conditioned one is inverted to numpy's inverse."""
    from pidexp.control import kernel

    B = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 1.0], [0.0, 1.0, 1.0 + 1e-9]])
    assert not kernel._inverse3(B)[1]
    Binv, ok = kernel._inverse3(np.array([[2.0, 1.0, 0.0], [0.0, 1.0, 3.0], [1.0, 0.0, 1.0]]))
    assert ok
    np.testing.assert_allclose(
        Binv, np.linalg.inv([[2.0, 1.0, 0.0], [0.0, 1.0, 3.0], [1.0, 0.0, 1.0]]), atol=1e-15
    )


def test_both_routes_give_the_same_tick(tight, monkeypatch):
    """The whole tick by the null-space route and by the M^-1 route (switched off by
    `nullspace_route`) agree with the reference, with and without a QP to solve."""
    for data in (THREE, PUSH):
        sim = _sim(data)
        settings = controller_settings(sim.cfg)
        q0, _ = sim.world.state()
        refs = sim.scenario.references(0.0)
        rng = np.random.default_rng(5)
        for _ in range(4):
            q, v = _random_state(rng, q0)
            outs = {}
            for route in (True, False):
                monkeypatch.setattr(FastHierarchicalController, "nullspace_route", route)
                outs[route] = FastHierarchicalController(sim.robot, settings).step(q, v, refs)
            ref_out = reference.HierarchicalController(sim.robot, settings).step(q, v, refs)
            for out in outs.values():
                assert_same(ref_out, out, settings, refs)
            np.testing.assert_allclose(outs[True].tau_u, outs[False].tau_u, rtol=0, atol=EXACT)


@pytest.mark.parametrize("data", [FOUR, THREE, PUSH], ids=["four_feet", "three_feet", "push"])
def test_fast_output_reads_as_a_control_output(tight, data):
    """Every ControlOutput field of the fast tick's lazily made output is there, of the
    reference's type, its model terms equal to the reference's to 1e-11; a field is made
    once (the same object on a second read) and an unknown name is an AttributeError."""
    sim = _sim(data)
    settings = controller_settings(sim.cfg)
    q, v = sim.world.state()
    refs = sim.scenario.references(0.0)
    a = reference.HierarchicalController(sim.robot, settings).step(q, v, refs)
    b = FastHierarchicalController(sim.robot, settings).step(q, v, refs)
    for name in reference.ControlOutput._fields:
        x, y = getattr(a, name), getattr(b, name)
        assert type(x) is type(y) or isinstance(x, np.ndarray) and isinstance(y, np.ndarray), name
        assert getattr(b, name) is y, name
    assert set(b.timing_us) == set(a.timing_us)
    for name in ("M", "h", "g", "base_pos", "base_rot", "J_base", "drift_base"):
        np.testing.assert_allclose(getattr(b.terms, name), getattr(a.terms, name), rtol=0,
                                   atol=1e-11, err_msg=name)
    for name in ("foot_pos", "J_foot", "drift_foot"):
        assert set(getattr(b.terms, name)) == set(getattr(a.terms, name))
        for leg, value in getattr(a.terms, name).items():
            np.testing.assert_allclose(getattr(b.terms, name)[leg], value, rtol=0, atol=1e-11)
    with pytest.raises(AttributeError):
        b.no_such_field
