"""Identities of the projections (paper Sections II-III) on random states.

Four and three stance feet, J_c from TermsComputer. The null-space projector
P = I - J_c^+ J_c, the constraint-consistent inertia M_c = P M + I - P, the
task null spaces N_1 and N_u, the admissible-torque map M_g and the task
inertias Lambda; then the full controller's torque has zero base rows and its
contact part does not disturb the tasks.
"""

import numpy as np
import pinocchio as pin
import pytest

from experiments.standing import StandScenario, standing_configuration
from pidexp.config import load_config_dict
from pidexp.control import projections as pj
from pidexp.control.controller import HierarchicalController
from pidexp.control.dynamics import TermsComputer
from pidexp.model.robot import FEET, load_pinocchio
from pidexp.control.registry import controller_settings
from pidexp.sim.terrain import Terrain

IDENTITY_TOL = 1e-10  # algebraic identities on O(1..100) matrices
BASE_ROW_TOL = 1e-8  # [N, Nm] base rows of an admissible torque
COND_MAX = 1e8  # M_c must be comfortably invertible
FD_STEP = 1e-6  # [s] central difference of P(q(t))
FD_TOL = 1e-6  # central differences are good to ~1e-10 here
SEEDS = range(5)
UP = np.array([0.0, 0.0, 1.0])
STANCES = {
    "four": (FEET, None),
    **{f"three_no_{leg}": (tuple(f for f in FEET if f != leg), leg) for leg in FEET},
}


@pytest.fixture(scope="module")
def robot():
    return load_pinocchio()


@pytest.fixture(scope="module")
def computer(robot):
    return TermsComputer(robot)


def random_state(robot, seed: int):
    """The standing pose with every joint moved up to 0.3 rad, the torso tilted,
    and a random velocity."""
    rng = np.random.default_rng(seed)
    q = standing_configuration(robot, Terrain())
    q[:3] += rng.uniform(-0.05, 0.05, 3)
    q[3:7] = pin.Quaternion(pin.exp3(0.2 * rng.normal(size=3))).normalized().coeffs()
    q[7:] += rng.uniform(-0.3, 0.3, 12)
    return q, rng.normal(size=18)


def P_of(J_c: np.ndarray) -> np.ndarray:
    """P = I - J_c^+ J_c of a stacked contact Jacobian."""
    return pj.compute_P(J_c, pj.compute_contact_pinv(J_c))


class Setup:
    """Everything the identities are about, at one state and stance."""

    def __init__(self, computer, q, v, stance, swing):
        t = computer.compute(q, v, dict.fromkeys(FEET, UP))
        self.M, self.h = t.M.copy(), t.h.copy()
        self.J_c = np.vstack([t.J_foot[leg] for leg in stance])  # (k, n)
        self.drift_c = np.concatenate([t.drift_foot[leg] for leg in stance])
        self.J_2 = t.J_base.copy()  # (6, n)
        self.J_1 = t.J_foot[swing].copy() if swing else np.zeros((0, 18))  # (3, n) or (0, n)
        self.Jc_T_pinv = pj.compute_contact_pinv(self.J_c)
        self.P = pj.compute_P(self.J_c, self.Jc_T_pinv)
        self.Mc = pj.compute_Mc(self.M, self.P)
        self.Mc_inv = np.linalg.inv(self.Mc)
        self.Mc_inv_P = pj.compute_Mc_inv_P(self.Mc_inv, self.P)
        self.J_a = np.vstack([self.J_1, self.J_2])
        self.N_u = pj.compute_Nu(self.J_a, self.Mc_inv_P)
        self.M_g = pj.compute_Mg(self.N_u)


@pytest.fixture(params=list(STANCES), scope="module")
def stance(request):
    return STANCES[request.param]


@pytest.fixture(params=SEEDS, scope="module")
def setup(request, robot, computer, stance):
    q, v = random_state(robot, request.param)
    return Setup(computer, q, v, *stance)


def test_P_annihilates_constraint_forces(setup):
    assert np.abs(setup.P @ setup.J_c.T).max() < IDENTITY_TOL
    I = np.eye(18)
    assert np.abs((I - setup.P) @ setup.J_c.T - setup.J_c.T).max() < IDENTITY_TOL


def test_P_is_an_orthogonal_projector(setup):
    P = setup.P
    assert np.abs(P @ P - P).max() < IDENTITY_TOL
    assert np.abs(P - P.T).max() < IDENTITY_TOL
    k = setup.J_c.shape[0]
    assert round(float(np.trace(P))) == 18 - k  # rank n - k: the contacts are independent


def test_Mc_is_invertible_and_consistent(setup):
    assert np.linalg.cond(setup.Mc) < COND_MAX
    assert np.abs(setup.Mc_inv @ setup.Mc - np.eye(18)).max() < IDENTITY_TOL
    # M_c^-1 P maps torques to accelerations that keep the contacts: J_c M_c^-1 P = 0,
    # and it is symmetric positive semi-definite (so task inertias are SPD)
    McP = setup.Mc_inv_P
    assert np.abs(setup.J_c @ McP).max() < IDENTITY_TOL * max(1.0, np.abs(McP).max())
    assert np.abs(McP - McP.T).max() < IDENTITY_TOL * max(1.0, np.abs(McP).max())
    assert np.linalg.eigvalsh(0.5 * (McP + McP.T)).min() > -IDENTITY_TOL


def test_task_inertias_are_symmetric_positive_definite(setup):
    for J in (setup.J_2, setup.J_1, setup.J_a):
        if J.shape[0] == 0:
            continue
        Lam = pj.compute_task_inertia(J, setup.Mc_inv_P)
        assert np.abs(Lam - Lam.T).max() < IDENTITY_TOL * np.abs(Lam).max()
        assert np.linalg.eigvalsh(0.5 * (Lam + Lam.T)).min() > 0.0


def test_N1_consistent_and_printed(setup):
    """The consistent N_1 keeps secondary torques out of the primary task's acceleration;
    the printed kinematic N_1 = I - J_1^+ J_1 only satisfies J_1 N_1 = 0."""
    J_1 = setup.J_1
    if J_1.shape[0] == 0:
        assert np.array_equal(pj.compute_N1(J_1, setup.Mc_inv_P), np.eye(18))
        return
    N_1 = pj.compute_N1(J_1, setup.Mc_inv_P, consistent=True)
    scale = np.abs(J_1 @ setup.Mc_inv_P).max()
    assert np.abs(J_1 @ setup.Mc_inv_P @ N_1).max() < IDENTITY_TOL * scale
    assert np.abs(N_1 @ N_1 - N_1).max() < IDENTITY_TOL * np.abs(N_1).max()
    printed = pj.compute_N1(J_1, setup.Mc_inv_P, consistent=False)
    assert np.abs(J_1 @ printed).max() < IDENTITY_TOL
    assert np.abs(printed - printed.T).max() < IDENTITY_TOL
    assert np.abs(printed @ J_1.T).max() < IDENTITY_TOL
    # ... and is not dynamically consistent: torques through it move the swing foot
    assert np.abs(J_1 @ setup.Mc_inv_P @ printed).max() > 1e-3 * scale


def test_Nu_annihilates_every_task(setup):
    scale = np.abs(setup.J_a @ setup.Mc_inv_P).max()
    assert np.abs(setup.J_a @ setup.Mc_inv_P @ setup.N_u).max() < IDENTITY_TOL * scale


def test_Mg_makes_any_torque_admissible(setup):
    rng = np.random.default_rng(7)
    x = rng.normal(size=(18, 20)) * 50.0
    assert np.abs((setup.M_g @ x)[:6]).max() < BASE_ROW_TOL
    B = pj.selection_B(18)
    assert np.abs((np.eye(18) - B) @ setup.M_g).max() < IDENTITY_TOL
    # ... without changing what the torque does to the tasks
    JaMcP = setup.J_a @ setup.Mc_inv_P
    assert np.abs(JaMcP @ setup.M_g - JaMcP).max() < IDENTITY_TOL * np.abs(JaMcP).max()


def test_task_force_gives_the_desired_task_acceleration(setup):
    """Eq. (5): with F = h_c + Lambda_c xdd_d, the constrained dynamics
    M_c qdd = P (tau - h) + Pdot qdot give J qdd + Jdot qdot = xdd_d."""
    rng = np.random.default_rng(11)
    P, J = setup.P, setup.J_2
    Pdq = pj.compute_Pdot_qdot(setup.Jc_T_pinv, setup.drift_c)
    Lam = pj.compute_task_inertia(J, setup.Mc_inv_P)
    drift_task = rng.normal(size=6)  # any J-dot q-dot: Eq. (5) is linear in it
    h_c = pj.compute_task_bias(J, drift_task, Lam, setup.Mc_inv, P, setup.h, Pdq)
    xdd_d = rng.normal(size=6)
    tau = J.T @ (h_c + Lam @ xdd_d)
    qdd = setup.Mc_inv @ (P @ (tau - setup.h) + Pdq)
    assert np.abs(J @ qdd + drift_task - xdd_d).max() < 1e-8


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("name", list(STANCES))
def test_Pdot_qdot_matches_finite_difference(robot, computer, seed, name):
    """Pdot qdot = -J_c^+ Jdot_c qdot for a velocity that keeps the contacts
    (J_c qdot = 0), against a central difference of P(q(t)) along q (+) t qdot."""
    stance, _ = STANCES[name]
    q, v = random_state(robot, seed)
    normals = dict.fromkeys(FEET, UP)
    t = computer.compute(q, v, normals)
    J_c = np.vstack([t.J_foot[leg] for leg in stance])
    v = P_of(J_c) @ v  # J_c v = 0
    t = computer.compute(q, v, normals)
    drift = np.concatenate([t.drift_foot[leg] for leg in stance])
    Pdq = pj.compute_Pdot_qdot(pj.compute_contact_pinv(J_c), drift)
    ends = []
    for sign in (1.0, -1.0):
        tt = computer.compute(pin.integrate(robot.model, q, sign * FD_STEP * v), v, normals)
        ends.append(P_of(np.vstack([tt.J_foot[leg] for leg in stance])))
    fd = (ends[0] - ends[1]) / (2 * FD_STEP) @ v
    assert np.abs(fd - Pdq).max() < FD_TOL
    assert np.abs(Pdq).max() > 1e3 * FD_TOL


CONTROLLER_VARIANTS = {
    "default": {},
    "printed_nullspace": {"controller": {"nullspace": "printed"}},
    "printed_prediction": {"controller": {"contact_prediction": "printed"}},
    "no_fext_hat": {"controller": {"use_fext_hat": False}},
    "no_qp": {"controller": {"constrained_space": False}},
}


@pytest.mark.parametrize("variant", list(CONTROLLER_VARIANTS))
@pytest.mark.parametrize("swing_leg", [None, "LF", "RH"])
def test_controller_torque_is_admissible_and_contacts_leave_tasks_alone(robot, variant, swing_leg):
    data = {"name": "t", **CONTROLLER_VARIANTS[variant]}
    t_ref = 0.0
    if swing_leg is not None:
        data["stance"] = {"swing_leg": swing_leg, "swing_start": 0.5, "swing_time": 0.5}
        t_ref = 0.75
    cfg = load_config_dict(data, "t")
    scenario = StandScenario(cfg, robot, Terrain())
    controller = HierarchicalController(robot, controller_settings(cfg))
    ref = scenario.references(t_ref)
    assert len(ref.stance) == (4 if swing_leg is None else 3)
    for seed in range(3):
        q, v = random_state(robot, seed)
        v *= 0.2
        for _ in range(2):  # the second tick has a non-zero estimator acceleration
            out = controller.step(q, v, ref)
        tau, tau_u, tau_c = (out.signal(name) for name in ("tau", "tau_u", "tau_c"))
        assert np.abs(tau[:6]).max() < BASE_ROW_TOL
        assert np.abs(tau_u[:6]).max() < BASE_ROW_TOL
        assert np.abs(tau_c[:6]).max() < BASE_ROW_TOL
        assert np.abs(tau[6:]).max() > 1.0  # not trivially zero
        assert np.array_equal(
            out.tau_joints, np.clip(tau[6:], -robot.effort_limit, robot.effort_limit)
        )
        terms = controller.terms.compute(q, v, ref.normals, ref.gravity_scale)
        J_c = np.vstack([terms.J_foot[leg] for leg in ref.stance])
        P = P_of(J_c)
        McP = np.linalg.inv(pj.compute_Mc(terms.M, P)) @ P
        tasks = [terms.J_base] + ([terms.J_foot[swing_leg]] if swing_leg else [])
        J_a = np.vstack(tasks)
        # tau_c = M_g J_c^T F_c changes the contact forces, not the task accelerations:
        # the controller's tau_c, and any F_c through the map M_g J_c^T
        assert np.abs(J_a @ McP @ tau_c).max() < 1e-8 * max(1.0, np.abs(tau_c).max())
        tau_c_map = pj.compute_tau_c_map(pj.compute_Mg(pj.compute_Nu(J_a, McP)), J_c)
        assert np.abs(J_a @ McP @ tau_c_map).max() < 1e-8 * np.abs(tau_c_map).max()
        if variant != "no_qp":  # skipped: F_c = 0 already satisfies the cones
            assert out.label("qp_status") in ("solved", "skipped")
        else:
            assert out.label("qp_status") == "off" and not tau_c.any()
