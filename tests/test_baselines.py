"""The baseline controllers (`controller.kind` wbqp, joint_pd) on the real model and MuJoCo.

Standing still holds (the paper's controller's bounds of tests/test_physics.py); the
whole-body QP's answer satisfies its dynamics, contact and cone constraints (checked
from its own outputs against the model at the tick's state, not by solving again) and
carries the weight at rest; joint PD's feed-forward is the static gravity torque at the
nominal pose and it reaches its joint targets at rest; the one gain rule gives the torso
the paper's K exactly; each baseline's tick output is what it declares.
"""

from typing import NamedTuple

import numpy as np
import pinocchio as pin
import pytest

from pidexp.config import load_config_dict
from pidexp.control import projections as pj
from pidexp.control.baselines.gains import (
    achieved_torso_stiffness,
    compute_task_gains,
    leg_geometry,
    nominal_configuration,
    torso_joint_gain,
)
from pidexp.control.baselines.joint_pd import compute_weight_feedforward
from pidexp.control.baselines.wbqp_qp import compute_constrained_inverse_inertia
from pidexp.control.contact_qp import ConeSpec, cone_rows, contact_frame
from pidexp.control.dynamics import TermsComputer
from pidexp.control.interface import References
from pidexp.control.registry import build_controller
from pidexp.control.tasks import TaskReference
from pidexp.model.robot import FEET, load_pinocchio
from pidexp.log.csvfile import read_timeseries
from pidexp.log.mcapread import read_mcap
from pidexp.orchestration.runner import Simulation, run_variant

GRAVITY = 9.81
SETTLE = 0.1  # [s] as tests/test_physics.py
TORSO_DRIFT_TOL = 0.002  # [m] the paper's controller's bound (tests/test_physics.py)
SLIDE_TOL = 0.001  # [m]
QP_TOL = 1e-4  # [N, Nm, m/s^2] QPTolerance.primal: what the solver's answer is held to
WEIGHT_TOL = 0.01  # the QP's forces carry m g within 1 % at rest
JOINT_TOL = 1e-3  # [rad] joint PD at its targets at rest
KINDS = ("wbqp", "joint_pd")


class Tick(NamedTuple):
    t: float
    q: np.ndarray
    v: np.ndarray
    stance: tuple
    normals: dict
    base_des: np.ndarray
    values: dict  # the declared signals of the tick


class Run(NamedTuple):
    ticks: list
    slide: dict  # [m] integrated tangential travel of each stance foot's contact point
    fallen: bool


def simulate(kind: str, duration: float) -> Run:
    cfg = load_config_dict({"duration": duration, "controller": {"kind": kind}}, "baseline")
    sim = Simulation(cfg)
    ticks, slide = [], dict.fromkeys(FEET, 0.0)
    fallen = False
    for _ in range(sim.ticks):
        t, ref, out, contacts, _ = sim.tick()
        q, v = sim.state_at_tick
        values = {s.name: out.signal(s.name).copy() for s in out.layout.signals}
        ticks.append(Tick(t, q, v, ref.stance, ref.normals, np.asarray(ref.torso.pos[0]),
                          values))
        _, vel, _, _ = sim.kinematics.contact_kinematics(q, v, ref.normals)
        for i, leg in enumerate(FEET):
            n = ref.normals[leg]
            tangential = vel[i] - (vel[i] @ n) * n
            slide[leg] += float(np.linalg.norm(tangential)) * cfg.control.dt
        if sim.fallen():
            fallen = True
            break
    return Run(ticks, slide, fallen)


_STANDING: dict[str, Run] = {}


def standing_run(kind: str) -> Run:
    """One second of standing still under `kind`, simulated once per test session."""
    if kind not in _STANDING:
        _STANDING[kind] = simulate(kind, 1.0)
    return _STANDING[kind]


@pytest.fixture(params=KINDS)
def standing(request):
    return request.param, standing_run(request.param)


@pytest.fixture(scope="module")
def wbqp_standing():
    return simulate("wbqp", 0.5)


def test_standing_holds_still(standing):
    kind, run = standing
    assert not run.fallen, kind
    start = run.ticks[0].q[:3]
    assert max(float(np.linalg.norm(k.q[:3] - start)) for k in run.ticks) < TORSO_DRIFT_TOL
    assert max(float(np.linalg.norm(k.q[:3] - k.base_des)) for k in run.ticks) < TORSO_DRIFT_TOL
    for leg in FEET:
        assert run.slide[leg] < SLIDE_TOL, (kind, leg)
    for k in run.ticks:
        tau = k.values["tau"]
        assert np.all(tau[:6] == 0.0) and np.all(np.isfinite(tau)), kind  # joint torques only


def test_wbqp_answer_satisfies_its_constraints(wbqp_standing):
    """M qdd + h = S^T tau + J_c^T F + J_2^T F-hat (use_fext_hat, the default), J_c qdd +
    Jdot_c qdot = 0, A F <= b and the effort limits, from the logged qdd, F, tau and F-hat
    against the model at the tick's state."""
    robot = load_pinocchio()
    terms = TermsComputer(robot)
    cone = ConeSpec(mu=0.6)
    for k in wbqp_standing.ticks:
        s = k.values
        assert s["qp_status"] == 0.0  # solved
        assert s["qp_primal_residual"] <= QP_TOL
        rows = [FEET.index(leg) for leg in k.stance]
        F = s["contact_force"][rows].ravel()
        qdd, tau = s["qdd"], s["tau_joints"]
        m = terms.compute(k.q, k.v, k.normals)
        J_c = np.vstack([m.J_foot[leg] for leg in k.stance])
        drift = np.concatenate([m.drift_foot[leg] for leg in k.stance])
        S_tau = np.concatenate([np.zeros(6), tau])
        push = m.J_base.T @ s["fext_hat"]
        assert np.abs(m.M @ qdd + m.h - S_tau - J_c.T @ F - push).max() < QP_TOL
        assert np.abs(J_c @ qdd + drift).max() < QP_TOL
        assert np.all(np.abs(tau) <= robot.effort_limit + QP_TOL)
        for i, leg in enumerate(k.stance):
            A, b = cone_rows(contact_frame(k.normals[leg]), cone)
            assert np.all(A @ F[3 * i : 3 * i + 3] <= b + QP_TOL), (k.t, leg)
        assert np.all(np.isnan(s["contact_force"][[i for i in range(4) if i not in rows]]))


def test_wbqp_forces_carry_the_weight_at_rest(wbqp_standing):
    weight = load_pinocchio().total_mass * GRAVITY
    for k in wbqp_standing.ticks:
        if k.t >= SETTLE:
            total = float(np.nansum(k.values["contact_force"][:, 2]))
            assert total == pytest.approx(weight, rel=WEIGHT_TOL), k.t


def test_joint_pd_feedforward_is_the_gravity_torque_at_the_nominal_pose():
    robot = load_pinocchio()
    q = nominal_configuration(robot)
    v = np.zeros(robot.model.nv)
    data = robot.model.createData()
    g = pin.computeGeneralizedGravity(robot.model, data, q)
    normals = {leg: np.array([0.0, 0.0, 1.0]) for leg in FEET}
    terms = TermsComputer(robot).compute(q, v, normals)
    J_c = np.vstack([terms.J_foot[leg] for leg in FEET])
    tau_ff, F = compute_weight_feedforward(terms.g, J_c)
    S_tau = np.concatenate([np.zeros(6), tau_ff])
    assert np.abs(S_tau + J_c.T @ F - g).max() < 1e-9  # holds the robot still on its feet
    assert F.reshape(4, 3)[:, 2].sum() == pytest.approx(robot.total_mass * GRAVITY, rel=1e-9)
    cfg = load_config_dict({"controller": {"kind": "joint_pd"}}, "ff")
    ref = References(FEET, TaskReference((q[:3].copy(), np.eye(3)), np.zeros(6), np.zeros(6)),
                     None, None, normals)
    out = build_controller(cfg, robot).step(q, v, ref, 0.0)
    assert np.abs(out.signal("tau_ff") - tau_ff).max() < 1e-9
    # at the nominal pose the IK's targets are the pose itself: the PD adds nothing
    assert np.abs(out.signal("q_des") - q[7:]).max() < 1e-6
    assert np.abs(out.tau_joints - tau_ff).max() < 1e-3


def test_joint_pd_reaches_its_targets_at_rest():
    last = standing_run("joint_pd").ticks[-1]
    assert np.abs(last.values["q_des"] - last.q[7:]).max() < JOINT_TOL
    assert last.values["ik_error"] < 1e-5
    assert np.abs(last.v[6:]).max() < 1e-2


@pytest.mark.parametrize("legs", [FEET, ("LF", "LH", "RH")], ids=["4_feet", "3_feet"])
def test_joint_gains_give_the_torso_its_stiffness(legs):
    robot = load_pinocchio()
    geometry = leg_geometry(robot)
    K = np.diag([1500.0, 4500.0, 2000.0, 400.0, 400.0, 300.0])
    K_q = torso_joint_gain(geometry, legs, K)
    assert np.abs(achieved_torso_stiffness(geometry, legs, K_q) - K).max() < 1e-8 * K.max()
    assert np.linalg.eigvalsh(K_q).min() > -1e-9 * K.max()  # a passive (PSD) joint gain


def test_task_gains_keep_the_closed_loop():
    """Lambda (xdd - xdd_d) = -K x~ - D xd~ for xdd = xdd_d - K_p x~ - K_d xd~."""
    rng = np.random.default_rng(3)
    A = rng.standard_normal((6, 6))
    Lambda = A @ A.T + 6 * np.eye(6)
    K, D = np.diag([1500.0, 1500, 2000, 400, 400, 300]), np.diag([150.0, 150, 180, 40, 40, 30])
    K_p, K_d = compute_task_gains(K, D, Lambda)
    e, de = rng.standard_normal(6), rng.standard_normal(6)
    assert np.allclose(Lambda @ (-K_p @ e - K_d @ de), -K @ e - D @ de)


def test_constrained_inverse_inertia_is_the_papers():
    robot = load_pinocchio()
    rng = np.random.default_rng(4)
    q = nominal_configuration(robot)
    q[7:] += 0.2 * rng.standard_normal(12)
    normals = {leg: np.array([0.0, 0.0, 1.0]) for leg in FEET}
    terms = TermsComputer(robot).compute(q, np.zeros(robot.model.nv), normals)
    for stance in (FEET, ("LF", "LH", "RH")):
        J_c = np.vstack([terms.J_foot[leg] for leg in stance])
        P = pj.compute_P(J_c, pj.compute_contact_pinv(J_c))
        W = pj.compute_Mc_inv_P(np.linalg.inv(pj.compute_Mc(terms.M, P)), P)
        W2 = compute_constrained_inverse_inertia(terms.M, J_c)
        assert np.abs(W - W2).max() < 1e-9 * np.abs(W).max()


@pytest.mark.parametrize("kind", KINDS)
def test_output_is_what_the_layout_declares(kind):
    cfg = load_config_dict({"duration": 0.05, "controller": {"kind": kind},
                            "stance": {"swing_leg": "LF", "swing_start": 0.0, "swing_time": 0.5}},
                           "layout")
    sim = Simulation(cfg)
    _, ref, out, _, _ = sim.tick()
    assert out.values.shape == (out.layout.width,)
    assert out.tau_joints.base is out.values or np.shares_memory(out.tau_joints, out.values)
    assert np.all(np.isfinite(out.tau_joints))
    assert ref.swing_leg == "LF"
    names = set(out.layout.slices)
    assert {"tau_joints", "tau", "tick_us"} <= names
    absent = {"tau_u", "tau_c", "eta", "F_c", "slack", "gravity_norm", "F_1", "F_2"}
    assert not names & absent  # the paper's controller's quantities: no meaning here
    if kind == "wbqp":
        assert np.isnan(out.signal("contact_force")[FEET.index("LF")]).all()
        assert np.isfinite(out.signal("swing_acc_des")).all()


# /tick's keys that are not the controller's (docs/LOGS.md): the state, each foot, the
# references and the disturbances of a standing run without pushes
RUN_KEYS = {"t", "q", "v", "base_rpy", "torso_error", "torso_des", "gravity_comp", "wrench"} | {
    f"{name}_{leg}" for name in ("stance", "contact", "foot", "slidevel", "grf", "cone",
                                 "cone_pred", "normal") for leg in FEET}


@pytest.mark.parametrize("kind", KINDS)
def test_the_run_logs_what_the_kind_declares(kind, tmp_path):
    """timeseries.csv keeps every documented column, NaN where the kind has no such
    quantity (joint_pd: no predicted contact force, no F-hat); run.mcap's /tick
    carries exactly the declared signals (docs/BASELINES.md, docs/LOGS.md)."""
    cfg = load_config_dict({"duration": 0.3, "controller": {"kind": kind}}, "logged")
    result = run_variant(cfg, tmp_path / kind)
    assert result.status == "complete", result.metrics.get("reason")
    df = read_timeseries(result.run_dir / "timeseries.csv")
    predicted = df[[f"grf_pred_{leg}_{a}" for leg in FEET for a in "xyz"]
                   + [f"cone_pred_{leg}" for leg in FEET]].to_numpy()
    estimate = df[[f"fext_hat_{a}" for a in "xyz"]].to_numpy()
    if kind == "wbqp":  # the QP's F on four stance feet, its estimate and residuals
        assert np.isfinite(predicted).all() and np.isfinite(estimate).all()
        assert (df["qp_status"] == "solved").all() and (df["qp_primal_residual"] < QP_TOL).all()
    else:
        assert np.isnan(predicted).all() and np.isnan(estimate).all()
        assert (df["qp_status"] == "off").all() and (df["ik_error"] < 1e-3).all()
    declared = set()  # the message keys of the declared signals (per foot: name_LF, ...)
    for s in build_controller(cfg, load_pinocchio()).layout.signals:
        per_foot = bool(s.shape) and s.shape[0] == len(FEET)
        declared |= {f"{s.name}_{leg}" for leg in FEET} if per_foot else {s.name}
    messages = read_mcap(result.run_dir / "run.mcap")["/tick"]
    keys = set().union(*(m.keys() for _, m in messages))
    own = keys - declared  # the rest of /tick: the run's own, the same for every kind
    assert own <= RUN_KEYS and {k for k in RUN_KEYS if not k.startswith("cone_pred")} <= own
    fields = keys & declared
    assert {"tau_joints", "tau", "tick_us"} <= fields
    if kind == "joint_pd":
        assert not fields & {"contact_force_LF", "fext_hat", "qp_status", "qp_primal_residual"}
