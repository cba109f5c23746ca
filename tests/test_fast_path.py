"""The fast controller (pidexp.control.fast) computes what the reference controller computes.

Tolerances:
- everything before the QP (tau_u, eta, F_2, the estimate F-hat_x, the gravity
  term) agrees to EXACT = 1e-9 [N, Nm]: the same formulas, other factorisations.
- the QP outputs (tau_c, tau, predicted contact forces) agree to QP_REL = 1e-6
  relative to the torque's size: the reference's interior-point solution is only
  as exact as its tolerance (both sides solved with piqp at TIGHT tolerances).
  When F_c = 0 satisfies the cones (no tangential cost) it is the exact optimum and
  both paths skip the solver (qp_status "skipped"): tau = tau_u exactly.
- when a slack is positive (a cone that cannot be met, e.g. the tick a foot lifts
  without a torso shift), the objective is dominated by the slack's cost and
  fixes tau_c only to the solver's tolerance relative to that cost (seen: tau_c
  1.9e-3 Nm apart while the objectives agree to 1e-12): the slacks and the
  objective values are compared instead, to QP_REL.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

import pidexp.control.controller as reference
from pidexp.config import load_config_dict
from pidexp.control.contact_qp import contact_frame
from pidexp.control.fast.controller import FastHierarchicalController
from pidexp.control.interface import ControlOutput
from pidexp.control.outputs import TIMING
from pidexp.control.qp_solvers import PiqpBackend
from pidexp.control.registry import controller_settings, make_controller
from pidexp.model.robot import FEET
from pidexp.orchestration.runner import Simulation

EXACT = 1e-9
QP_REL = 1e-6
SLACK_ACTIVE = 1e-6  # [N] a slack above this: the cones cannot all be met
TIGHT = dict(eps_abs=1e-12, eps_rel=1e-12, eps_duality_gap_abs=1e-12, eps_duality_gap_rel=1e-12)

FOUR = {}
THREE = {"stance": {"swing_leg": "LF", "swing_start": 0.0}}
PUSH = {"disturbances": [{"start": 0.0, "duration": 1.0, "force": [45.0, 45.0, 0.0]}]}


@pytest.fixture
def tight(monkeypatch):
    """Both paths' QPs (one `solve_contact_qp`) solved by piqp at TIGHT tolerances."""
    monkeypatch.setattr(PiqpBackend, "settings", TIGHT)


def _settings(sim):
    """The config's controller settings with piqp as the QP solver (see `tight`)."""
    return dataclasses.replace(controller_settings(sim.cfg), solver="piqp")


def _sim(data: dict, overrides=()) -> Simulation:
    return Simulation(load_config_dict(data, "bench", overrides))


class Fields:
    """A tick's output by field name, the stance feet's rows of the per-foot signals."""

    def __init__(self, out: ControlOutput, refs):
        rows = [FEET.index(leg) for leg in refs.stance]
        self.qp_status = out.label("qp_status")
        for signal in out.layout.signals:
            value = out.signal(signal.name)
            if signal.shape[:1] == (len(FEET),):
                value = value[rows].ravel()
            setattr(self, signal.name, value)
        self.contact_force = {leg: out.signal("contact_force")[FEET.index(leg)]
                              for leg in refs.stance}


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


def assert_same(a_out, b_out, settings, refs) -> None:
    """Reference output a and fast output b of one tick (settings and refs of both)."""
    assert type(b_out) is ControlOutput and b_out.layout.signals == a_out.layout.signals
    nan_a, nan_b = np.isnan(a_out.values), np.isnan(b_out.values)
    for name in TIMING:  # the fast path leaves blank what it does not time apart
        nan_a[a_out.layout.slices[name]] = nan_b[b_out.layout.slices[name]] = False
    np.testing.assert_array_equal(nan_b, nan_a)  # the same signals absent
    a, b = Fields(a_out, refs), Fields(b_out, refs)
    for name in ("tau_u", "eta", "F_2", "fext_hat", "gravity_norm", "F_1", "fext_hat_swing"):
        np.testing.assert_allclose(getattr(b, name), getattr(a, name), rtol=0, atol=EXACT,
                                   err_msg=name)
    assert a.qp_status == b.qp_status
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
    if b.qp_status == "skipped":  # F_c = 0 is the exact optimum: no solver in either path
        np.testing.assert_array_equal(b.tau, b.tau_u)
        np.testing.assert_array_equal(a.tau, a.tau_u)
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
    settings = _settings(sim)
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
    settings = _settings(sim)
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
    settings = _settings(sim)
    assert type(make_controller(sim.robot, settings, fast=True)) is FastHierarchicalController
    assert type(make_controller(sim.robot, settings, fast=False)) is reference.HierarchicalController
    assert type(sim.controller) is FastHierarchicalController
    assert type(_sim({**FOUR, "controller": {"fast": False}}).controller) is (
        reference.HierarchicalController)


@pytest.mark.parametrize("perturbed", [False, True], ids=["model", "perturbed_model"])
def test_fast_terms_match_pinocchio_frames(perturbed):
    """FastTerms (joint Jacobians and their time variation, compiled) against the
    reference TermsComputer (pinocchio's frame Jacobians and classical accelerations)."""
    from pidexp.control.dynamics import ModelErrors, TermsComputer, perturbed_model
    from pidexp.control.fast.terms import TermsComputer as FastTerms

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
    settings = _settings(sim)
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
    from pidexp.control.fast.projections import _nullspace_inverse, leg_columns
    from pidexp.control.fast.terms import TermsComputer as FastTerms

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
        cols, legs = leg_columns(terms.masks, rows)
        assert legs and sorted(cols.tolist()) == sorted(set(cols.tolist()))
        W, ok = _nullspace_inverse(t.M, J_c, cols)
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
    from pidexp.control.fast.linalg import inverse3

    B = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 1.0], [0.0, 1.0, 1.0 + 1e-9]])
    assert not inverse3(B)[1]
    Binv, ok = inverse3(np.array([[2.0, 1.0, 0.0], [0.0, 1.0, 3.0], [1.0, 0.0, 1.0]]))
    assert ok
    np.testing.assert_allclose(
        Binv, np.linalg.inv([[2.0, 1.0, 0.0], [0.0, 1.0, 3.0], [1.0, 0.0, 1.0]]), atol=1e-15
    )


def test_both_routes_give_the_same_tick(tight, monkeypatch):
    """The whole tick by the null-space route and by the M^-1 route (switched off by
    `nullspace_basis`) agree with the reference, with and without a QP to solve."""
    for data in (THREE, PUSH):
        sim = _sim(data)
        settings = _settings(sim)
        q0, _ = sim.world.state()
        refs = sim.scenario.references(0.0)
        rng = np.random.default_rng(5)
        for _ in range(4):
            q, v = _random_state(rng, q0)
            outs = {}
            for route in (True, False):
                monkeypatch.setattr(FastHierarchicalController, "nullspace_basis", route)
                outs[route] = FastHierarchicalController(sim.robot, settings).step(q, v, refs)
            ref_out = reference.HierarchicalController(sim.robot, settings).step(q, v, refs)
            for out in outs.values():
                assert_same(ref_out, out, settings, refs)
            np.testing.assert_allclose(outs[True].signal("tau_u"), outs[False].signal("tau_u"),
                                       rtol=0, atol=EXACT)


@pytest.mark.parametrize("data", [FOUR, THREE, PUSH], ids=["four_feet", "three_feet", "push"])
def test_fast_output_is_a_control_output_of_the_declared_signals(tight, data):
    """Both paths return a `ControlOutput` of the same layout; its tau_joints is the
    declared signal of that name (one assembly), the per-foot signals are NaN exactly off
    stance, and an undeclared name is a KeyError."""
    sim = _sim(data)
    settings = _settings(sim)
    q, v = sim.world.state()
    refs = sim.scenario.references(0.0)
    for cls in (reference.HierarchicalController, FastHierarchicalController):
        out = cls(sim.robot, settings).step(q, v, refs)
        assert type(out) is ControlOutput and out.layout.signals == sim.controller.layout.signals
        assert np.shares_memory(out.tau_joints, out.values)
        np.testing.assert_array_equal(out.tau_joints, out.signal("tau_joints"))
        np.testing.assert_array_equal(
            out.tau_joints,
            np.clip(out.signal("tau")[6:], -sim.robot.effort_limit, sim.robot.effort_limit))
        stance = np.array([leg in refs.stance for leg in FEET])
        for name in ("eta", "contact_force", "F_c"):
            assert np.isfinite(out.signal(name)[stance]).all(), name
            assert np.isnan(out.signal(name)[~stance]).all(), name
        assert np.isnan(out.signal("F_1")).all() == (refs.swing_leg is None)
        with pytest.raises(KeyError):
            out.signal("no_such_signal")


def test_a_new_pinocchio_data_is_read_where_it_is():
    """The compiled terms read pinocchio's arrays by address: replacing the terms'
    `data` takes the new one's addresses (the old one can be freed), and the terms and
    the tick stay those of the reference."""
    from pidexp.control.fast.terms import TermsComputer as FastTerms
    from pidexp.control.dynamics import TermsComputer

    sim = _sim(FOUR)
    fast = FastTerms(sim.robot)
    old = fast.addresses.copy()
    fast.data = sim.robot.model.createData()
    assert not np.array_equal(fast.addresses, old)
    q, v = sim.world.state()
    normals = sim.scenario.references(0.0).normals
    a, b = TermsComputer(sim.robot).compute(q, v, normals), fast.compute(q, v, normals)
    for name in ("M", "h", "J_base", "drift_base"):
        np.testing.assert_allclose(getattr(b, name), getattr(a, name), rtol=0, atol=1e-11)
    controller = FastHierarchicalController(sim.robot, _settings(sim))
    controller.fast_terms.data = sim.robot.model.createData()
    refs = sim.scenario.references(0.0)
    ref_out = reference.HierarchicalController(sim.robot, _settings(sim)).step(q, v, refs)
    np.testing.assert_allclose(controller.step(q, v, refs).signal("tau_u"),
                               ref_out.signal("tau_u"), rtol=0, atol=EXACT)
