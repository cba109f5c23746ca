"""The constrained-space contact QP, Eq. (25): frames, cones, known answers, stance.

Pure QP problems whose optimum is known in closed form, then the QP inside the
controller: a static four-foot stance carries the robot's weight, predicted
forces respect their cones, infeasible cones are absorbed by slack, and on a
15 degree slope the cones are those of the slope.
"""

import dataclasses
import math

import numpy as np
import pytest
import qpsolvers

from pidexp.config import load_config_dict
from pidexp.control.contact_qp import (
    ConeSpec,
    build_contact_qp,
    contact_frame,
    cone_rows,
    cone_usage,
    cone_usages,
    solve_contact_qp,
)
from pidexp.control.qp_solvers import QPTolerance
from pidexp.model.robot import FEET
from pidexp.orchestration.runner import Simulation
from pidexp.sim.terrain import Terrain

FRAME_TOL = 1e-12
QP_TOL = 1e-6  # [N] piqp's answer against the closed form
CONE_TOL = 1e-6  # [N] A lambda <= b + s + CONE_TOL
SLACK_ZERO = 1e-6  # slack that counts as none
RESIDUAL_TOL = 1e-7  # piqp's primal residual [N]; dual residual and gap relative to the cost
WEIGHT_TOL = 0.01  # sum f_z = m g within 1 %
GRAVITY = 9.81
QP_FINE = {"solved", "skipped"}  # skipped (fast path): the unconstrained optimum fits the cones
SLOPE_DEG = 15.0
UP = np.array([0.0, 0.0, 1.0])
SLOPE_NORMAL = Terrain(kind="slope", slope_deg=SLOPE_DEG).normal(0.0, 0.0)

NORMALS = {
    "up": UP,
    "slope15": SLOPE_NORMAL,
    "unnormalised": np.array([0.0, 0.0, 3.0]),
    "near_y": np.array([0.05, 0.95, 0.3]),
    "oblique": np.array([0.3, -0.4, 0.8]),
    "down": -UP,
}


@pytest.mark.parametrize("name", list(NORMALS))
def test_contact_frame_orthonormal_right_handed_z_along_normal(name):
    normal = NORMALS[name]
    F = contact_frame(normal)
    assert F.shape == (3, 3)
    assert np.abs(F @ F.T - np.eye(3)).max() < FRAME_TOL
    assert abs(np.linalg.det(F) - 1.0) < FRAME_TOL
    assert np.abs(np.cross(F[0], F[1]) - F[2]).max() < FRAME_TOL
    assert np.abs(F[2] - normal / np.linalg.norm(normal)).max() < FRAME_TOL


def test_slope_normal_is_tilted_15_degrees_about_y():
    assert math.degrees(math.acos(SLOPE_NORMAL @ UP)) == pytest.approx(SLOPE_DEG, abs=1e-9)
    assert SLOPE_NORMAL[1] == 0.0 and SLOPE_NORMAL[0] < 0.0  # rises along +x


def _edges(frame, slope, fn=100.0):
    t1, t2, n = frame
    return [fn * (n + slope * (s1 * t1 + s2 * t2)) for s1 in (1, -1) for s2 in (1, -1)]


@pytest.mark.parametrize("name", ["up", "slope15", "oblique"])
def test_inscribed_pyramid_edges_touch_the_true_cone(name):
    mu = 0.6
    frame = contact_frame(NORMALS[name])
    cone = ConeSpec(mu=mu)
    A, b = cone_rows(frame, cone)
    assert A.shape == (5, 3) and b.shape == (5,)
    assert cone.edge_slope == pytest.approx(mu / math.sqrt(2.0))
    for f in _edges(frame, cone.edge_slope):
        slack = A @ f - b
        assert slack.max() < 1e-9  # inside
        assert np.sum(np.abs(slack) < 1e-9) == 2  # on two faces: an edge
        assert cone_usage(f, frame, mu) == pytest.approx(1.0)  # on the true cone
        outside = f + 1e-3 * (f - (f @ frame[2]) * frame[2])
        assert (A @ outside - b).max() > 0.0


def test_cone_usages_of_a_stack_are_those_of_each_force():
    """The stacked form gives each force's bits alone, the formula's value, inf for a
    normal force that is not positive."""
    rng = np.random.default_rng(4)
    normals = rng.normal([0.0, 0.0, 1.0], 0.3, (6, 3))
    frames = np.array([contact_frame(n / np.linalg.norm(n)) for n in normals])
    forces = rng.normal([0.0, 0.0, 100.0], 40.0, (6, 3))
    forces[2] = -frames[2, 2] * 5.0  # pulls: normal component -5 N
    stacked = cone_usages(forces, frames, 0.45)
    for f, R, u in zip(forces, frames, stacked):
        assert repr(cone_usage(f, R, 0.45)) == repr(u)
        local = R @ f
        if local[2] <= 0.0:
            assert u == math.inf
        else:
            assert u == pytest.approx(math.hypot(local[0], local[1]) / (0.45 * local[2]),
                                      rel=1e-14)
    assert stacked[2] == math.inf


def test_outer_pyramid_margin_and_min_normal():
    frame = contact_frame(UP)
    outer = ConeSpec(mu=0.5, inscribed=False)
    A, b = cone_rows(frame, outer)
    face = np.array([50.0, 0.0, 100.0])  # |f_x| = mu f_z: on a face of the outer pyramid
    assert (A @ face - b).max() == pytest.approx(0.0, abs=1e-9)
    corner = np.array([50.0, 50.0, 100.0])  # inside the outer pyramid, outside the true cone
    assert (A @ corner - b).max() <= 1e-9 and cone_usage(corner, frame, 0.5) > 1.0
    narrowed = ConeSpec(mu=0.5, margin=0.2, inscribed=False)
    assert narrowed.edge_slope == pytest.approx(0.4)
    assert (cone_rows(frame, narrowed)[0] @ face).max() > 0.0
    lifted = ConeSpec(mu=0.5, min_normal=20.0)
    A, b = cone_rows(frame, lifted)
    assert (A @ np.array([0.0, 0.0, 19.0]) - b).max() > 0.0
    assert (A @ np.array([0.0, 0.0, 21.0]) - b).max() <= 0.0


def _one_foot_qp(eta, R=None, tau_map=None, cone=ConeSpec(mu=0.6), normal=UP, **kw):
    args = dict(epsilon=0.0, tangential_weight=0.0, slack_weight=1e6)
    args.update(kw)
    R = np.eye(3) if R is None else R
    tau_map = np.eye(3) if tau_map is None else tau_map
    return build_contact_qp(np.asarray(eta, float), R, tau_map, [contact_frame(normal)], cone,
                            **args)


def _check_optimal(qp):
    """piqp's own optimality residuals on the built problem (the dual residual relative
    to the cost's coefficients, which the slack weight makes 1e6; the gap relative to
    the optimal cost)."""
    problem = qp.problem
    solution = qpsolvers.solve_problem(problem, solver="piqp")
    assert solution.found
    x = solution.x
    cost = 0.5 * x @ problem.P @ x + problem.q @ x
    cost_scale = max(1.0, np.abs(problem.P).max(), np.abs(problem.q).max())
    assert solution.primal_residual() < RESIDUAL_TOL
    assert solution.dual_residual() < RESIDUAL_TOL * cost_scale
    assert abs(solution.duality_gap()) < RESIDUAL_TOL * max(cost_scale, abs(cost))


def test_qp_problem_shape():
    qp = _one_foot_qp([0.0, 0.0, 100.0])
    problem = qp.problem
    assert problem.P.shape == (4, 4) and problem.G.shape == (5, 4) and problem.h.shape == (5,)
    assert np.abs(problem.P - problem.P.T).max() == 0.0
    assert np.linalg.eigvalsh(problem.P).min() >= 0.0
    assert np.array_equal(problem.lb, [-np.inf, -np.inf, -np.inf, 0.0])  # slack >= 0
    assert qp.k == 3 and qp.m == 1


def test_qp_force_inside_the_cone_needs_no_correction():
    qp = _one_foot_qp([10.0, -5.0, 100.0])
    sol = solve_contact_qp(qp)
    assert np.abs(sol.F_c).max() < QP_TOL
    assert np.abs(sol.contact_force - qp.eta).max() < QP_TOL
    assert sol.slack[0] < SLACK_ZERO
    assert sol.found and sol.solve_us > 0.0
    _check_optimal(qp)


@pytest.mark.parametrize("name", ["up", "slope15"])
def test_qp_known_answer_projection_onto_a_cone_face(name):
    """min |F|^2 s.t. eta - F in the pyramid, with eta outside one face a.f <= 0:
    F* = (a.eta / |a|^2) a, the projection of eta onto that face."""
    frame = contact_frame(NORMALS[name])
    cone = ConeSpec(mu=0.6)
    mu = cone.edge_slope
    eta = frame.T @ np.array([50.0, 0.0, 100.0])  # 50 > 42.4 = mu_edge * 100 along t1
    a = frame[0] - mu * frame[2]
    expected = (a @ eta) / (a @ a) * a
    qp = _one_foot_qp(eta, cone=cone, normal=NORMALS[name])
    sol = solve_contact_qp(qp)
    assert np.abs(sol.F_c - expected).max() < QP_TOL
    assert abs(a @ sol.contact_force) < QP_TOL  # lands on the face
    assert sol.slack[0] < SLACK_ZERO
    _check_optimal(qp)


def test_qp_known_answer_tangential_weight():
    """Without a torque cost (tau_map = 0): min w |eta_t - F_t|^2 + eps |F|^2 gives
    F_n = 0 and lambda_t = eps / (w + eps) eta_t."""
    eta = np.array([20.0, -10.0, 100.0])
    w, eps = 1.0, 1e-2
    qp = _one_foot_qp(eta, tau_map=np.zeros((3, 3)), epsilon=eps, tangential_weight=w)
    sol = solve_contact_qp(qp)
    expected = np.array([eps / (w + eps) * eta[0], eps / (w + eps) * eta[1], eta[2]])
    assert np.abs(sol.contact_force - expected).max() < QP_TOL
    _check_optimal(qp)


def test_qp_two_feet_share_a_load_under_a_torque_cost():
    """tau_map = I, R = I, two feet: each foot's eta is projected separately."""
    etas = [np.array([0.0, 0.0, 100.0]), np.array([0.0, 60.0, 100.0])]
    frames = [contact_frame(UP), contact_frame(UP)]
    cone = ConeSpec(mu=0.6)
    qp = build_contact_qp(np.concatenate(etas), np.eye(6), np.eye(6), frames, cone, 0.0, 0.0, 1e6)
    sol = solve_contact_qp(qp)
    a = frames[1][1] - cone.edge_slope * frames[1][2]
    expected = np.concatenate([np.zeros(3), (a @ etas[1]) / (a @ a) * a])
    assert np.abs(sol.F_c - expected).max() < QP_TOL
    assert np.abs(sol.slack).max() < SLACK_ZERO


@pytest.mark.parametrize(
    "eta", [[80.0, 0.0, 100.0], [0.0, 0.0, -30.0], [50.0, -70.0, 10.0]],
    ids=["sliding", "pulling", "both"],
)
def test_qp_infeasible_cones_are_solved_with_slack(eta):
    """R = 0: F_c cannot change the contact force, so no F_c satisfies the cone; the
    QP still returns, with the smallest slack s* = max(A eta - b) and F_c = 0."""
    eta = np.asarray(eta, float)
    cone = ConeSpec(mu=0.6)
    qp = _one_foot_qp(eta, R=np.zeros((3, 3)), cone=cone, epsilon=1e-10)
    sol = solve_contact_qp(qp)
    A, b = cone_rows(contact_frame(UP), cone)
    violation = float((A @ eta - b).max())
    assert violation > 1.0
    assert sol.slack[0] == pytest.approx(violation, rel=1e-6, abs=1e-6)
    assert np.abs(sol.F_c).max() < QP_TOL
    _check_optimal(qp)


SOLVERS = ["daqp", "piqp", "proxqp", "quadprog", "clarabel"]  # kept back ends, one through qpsolvers


@pytest.mark.parametrize("solver", SOLVERS)
def test_every_solver_finds_the_projection_with_small_residuals(solver):
    """The projection onto a cone face (known answer) by each back end, twice on the same
    kept problem (the second solve warm-started), its residuals within QPTolerance."""
    frame = contact_frame(NORMALS["oblique"])
    cone = ConeSpec(mu=0.6)
    eta = frame.T @ np.array([50.0, 0.0, 100.0])
    a = frame[0] - cone.edge_slope * frame[2]
    expected = (a @ eta) / (a @ a) * a
    qp = _one_foot_qp(eta, cone=cone, normal=NORMALS["oblique"], epsilon=1e-10)
    for _ in range(2):
        sol = solve_contact_qp(qp, solver)
        assert sol.found and sol.solver == solver, sol.status
        assert np.abs(sol.F_c - expected).max() < QP_TOL
        assert sol.primal_residual < QPTolerance().primal
        assert sol.dual_residual < QPTolerance().dual and sol.duality_gap < QPTolerance().gap
    assert qp.backend.name == solver


def test_an_answer_with_a_residual_above_tolerance_is_not_found():
    """`found` means the residuals are within tolerance: a tolerance no answer meets
    makes the same solved problem not found."""
    qp = _one_foot_qp([50.0, 0.0, 100.0])
    assert solve_contact_qp(qp, "daqp").found
    strict = QPTolerance(primal=-1.0)
    sol = solve_contact_qp(qp, "daqp", strict)
    assert not sol.found and sol.primal_residual >= 0.0


def test_the_controller_falls_back_when_the_answer_is_not_accepted():
    """In the loop, a QP whose answer fails its tolerance is a fallback (the last F_c,
    counted in qp_failures), in both paths."""
    data = {"name": "t", "controller": {"mu": 0.3},
            "terrain": {"kind": "slope", "slope_deg": SLOPE_DEG}}
    for fast in (True, False):
        sim = Simulation(load_config_dict({**data, "controller": {"mu": 0.3, "fast": fast}}, "t"))
        settings = sim.controller.settings
        sim.controller.settings = dataclasses.replace(settings,
                                                      qp_tolerance=QPTolerance(primal=-1.0))
        statuses = [sim.tick()[2].label("qp_status") for _ in range(3)]
        assert statuses == ["fallback"] * 3
        assert sim.controller.run_metrics()["qp_failures_controller"] == 3


# ----------------------------------------------------------------------------- in the loop


def run_ticks(data: dict, ticks: int):
    """Simulation from a config mapping; yields (sim, ref, out, contacts) every tick."""
    sim = Simulation(load_config_dict(data, "t"))
    for _ in range(ticks):
        _, ref, out, contacts, _ = sim.tick()
        yield sim, ref, out, contacts


def weight(sim) -> float:
    return sim.robot.total_mass * GRAVITY


def forces(out, ref) -> dict[str, np.ndarray]:
    """The predicted contact force of each stance foot (the `contact_force` signal)."""
    return {leg: out.signal("contact_force")[FEET.index(leg)] for leg in ref.stance}


def stance_slack(out, ref) -> np.ndarray:
    """The cone slack of each stance foot, in stance order."""
    return out.signal("slack")[[FEET.index(leg) for leg in ref.stance]]


def assert_in_cones(sim, ref, out):
    """Predicted forces satisfy the QP's own (slackened) cones, in the terrain's frames."""
    c = sim.cfg.controller
    cone = ConeSpec(c.mu, c.friction_margin, c.pyramid == "inscribed", c.min_normal_force)
    slack = stance_slack(out, ref)
    for i, (leg, force) in enumerate(forces(out, ref).items()):
        A, b = cone_rows(contact_frame(ref.normals[leg]), cone)
        assert (A @ force - b).max() < slack[i] + CONE_TOL, leg


IMPLEMENTATIONS = pytest.mark.parametrize("fast", [True, False], ids=["fast", "reference"])


@IMPLEMENTATIONS
def test_static_stance_carries_the_weight(fast):
    seen = 0
    for sim, ref, out, _ in run_ticks({"name": "t", "controller": {"fast": fast}}, 100):
        assert ref.stance == FEET and out.label("qp_status") in QP_FINE
        total = sum(forces(out, ref).values())
        assert abs(total[2] - weight(sim)) < WEIGHT_TOL * weight(sim)
        assert np.abs(total[:2]).max() < WEIGHT_TOL * weight(sim)
        for leg in FEET:  # every foot carries a share
            assert forces(out, ref)[leg][2] > 0.15 * weight(sim), leg
        assert np.abs(stance_slack(out, ref)).max() < SLACK_ZERO
        assert_in_cones(sim, ref, out)
        seen += 1
    assert seen == 100


@IMPLEMENTATIONS
def test_prediction_is_the_rigid_contact_force_of_the_commanded_torque(fast):
    """Consistent prediction: lambda solves M qdd + h = tau + J_x^T F-hat + J_c^T lambda
    with J_c qdd + J-dot_c qdot = 0, for the torque the controller commands."""
    push = {"start": 0.05, "duration": 0.2, "force": [40.0, 40.0, 0.0]}
    data = {"name": "t", "controller": {"fast": fast}, "disturbances": [push]}
    worst = 0.0
    for sim, ref, out, _ in run_ticks(data, 80):
        terms = sim.controller.terms.compute(*sim.state_at_tick, ref.normals, ref.gravity_scale)
        J_c = np.vstack([terms.J_foot[leg] for leg in ref.stance])
        drift = np.concatenate([terms.drift_foot[leg] for leg in ref.stance])
        M_inv = np.linalg.inv(terms.M)
        tau = out.signal("tau") + terms.J_base.T @ out.signal("fext_hat")
        lam = np.linalg.solve(J_c @ M_inv @ J_c.T, -(J_c @ M_inv @ (tau - terms.h) + drift))
        pred = np.concatenate(list(forces(out, ref).values()))
        worst = max(worst, float(np.abs(lam - pred).max()))
    assert worst < 1e-8


def test_pushed_stance_forces_stay_in_their_cones():
    """A diagonal push that loads the cones: every tick's prediction is inside."""
    data = {"name": "t", "controller": {"mu": 0.45},
            "disturbances": [{"start": 0.05, "duration": 0.3, "force": [45.0, 45.0, 0.0]}]}
    usage = 0.0
    for sim, ref, out, _ in run_ticks(data, 140):
        assert out.label("qp_status") in QP_FINE
        assert np.abs(stance_slack(out, ref)).max() < SLACK_ZERO
        assert_in_cones(sim, ref, out)
        usage = max(usage, max(cone_usage(f, contact_frame(UP), 0.45)
                               for f in forces(out, ref).values()))
    assert usage > 0.2  # the push did load the cones


def test_slope_stance_uses_the_slope_frame():
    data = {"name": "t", "terrain": {"kind": "slope", "slope_deg": SLOPE_DEG}}
    for sim, ref, out, contacts in run_ticks(data, 60):
        for leg in FEET:
            assert np.abs(ref.normals[leg] - SLOPE_NORMAL).max() < FRAME_TOL
            # MuJoCo's contact normal is the controller's: the simulated plane is the slope
            assert contacts[leg].in_contact
            assert np.abs(contacts[leg].frame[2] - SLOPE_NORMAL).max() < 1e-9
        assert np.abs(stance_slack(out, ref)).max() < SLACK_ZERO
        assert_in_cones(sim, ref, out)
        total = sum(forces(out, ref).values())
        assert abs(total[2] - weight(sim)) < WEIGHT_TOL * weight(sim)
    # in the slope's frame the feet push along the slope: tan(15 deg) of the normal force
    local = contact_frame(SLOPE_NORMAL) @ total
    assert abs(local[0]) / local[2] == pytest.approx(math.tan(math.radians(SLOPE_DEG)), rel=0.02)


@IMPLEMENTATIONS
@pytest.mark.parametrize("kind", ["flat", "slope"])
def test_slope_cones_bind_where_world_cones_would_not(kind, fast):
    """mu = 0.3 (inscribed edge 0.21) is below tan 15 deg = 0.27: on the slope no force
    distribution fits the slope-frame cones, so the QP needs slack; world-frame
    cones (vertical forces) would fit. On flat ground the same QP needs none."""
    data = {"name": "t", "controller": {"mu": 0.3, "fast": fast}}
    if kind == "slope":
        data["terrain"] = {"kind": "slope", "slope_deg": SLOPE_DEG}
    for sim, ref, out, _ in run_ticks(data, 4):
        assert out.label("qp_status") in QP_FINE
        assert_in_cones(sim, ref, out)
    if kind == "slope":
        assert stance_slack(out, ref).min() > 1.0
    else:
        assert np.abs(stance_slack(out, ref)).max() < SLACK_ZERO
