"""Short closed-loop MuJoCo runs through pidexp.orchestration.runner.Simulation.

Standing still, a steady push on the torso (the Eq. 21 estimate of the push),
and a three-foot stance with a raised foot. Each run is simulated once per
module and its ticks are checked afterwards.
"""

from typing import NamedTuple

import numpy as np
import pytest

from pidexp.config import load_config_dict
from pidexp.errors import SimulationDiverged
from pidexp.model.robot import FEET
from pidexp.orchestration.runner import Simulation

GRAVITY = 9.81
SETTLE = 0.1  # [s] the initial 0.5 mm foot penetration settles within this
TORSO_DRIFT_TOL = 0.002  # [m]
SLIDE_TOL = 0.001  # [m] integrated tangential velocity of a stance foot's material point
WEIGHT_TOL = 0.02  # measured normal forces sum to m g within 2 %
GRF_PRED_TOL = 1.0  # [N] predicted vs measured contact force, per foot
FEXT_TOL = 0.10  # F-hat_x within 10 % of the applied push
SWING_TOL = 0.01  # [m] swing foot from its target
BASE_ROW_TOL = 1e-8  # [N, Nm]
QP_FINE = {"solved", "skipped"}  # skipped (fast path): the unconstrained optimum fits the cones

PUSH = np.array([30.0, 0.0, 0.0])  # [N] on the torso
PUSH_START, PUSH_DURATION = 0.5, 2.0  # [s]
PUSH_TRANSIENT = 0.5  # [s] after the push starts, the estimate has settled
SWING = {"swing_leg": "LF", "swing_start": 0.5, "swing_time": 0.5}
SWING_LIFT = 0.10  # [m] default stance.swing_lift z


class Tick(NamedTuple):
    t: float
    stance: tuple
    base: np.ndarray
    base_des: np.ndarray
    pred: dict
    measured: dict
    in_contact: dict
    fext_hat: np.ndarray
    applied: np.ndarray
    swing_pos: np.ndarray | None
    swing_des: np.ndarray | None
    tau_base: float
    qp_status: str


class Run(NamedTuple):
    ticks: list
    slide: dict  # [m] largest integrated slide per foot over its stance
    fallen: bool
    weight: float  # [N]
    foot0: dict  # [m] initial contact points


def simulate(data: dict, duration: float) -> Run:
    cfg = load_config_dict({"name": "t", "duration": duration, **data}, "t")
    sim = Simulation(cfg)
    dt = cfg.control.dt
    slide = {leg: np.zeros(3) for leg in FEET}
    worst = dict.fromkeys(FEET, 0.0)
    ticks, fallen = [], False
    for _ in range(sim.ticks):
        t, ref, out, contacts, wrench = sim.tick()
        q, v = sim.state_at_tick
        terms = sim.controller.terms.compute(q, v, ref.normals, ref.gravity_scale)
        for leg in FEET:
            if leg not in ref.stance:
                slide[leg] = np.zeros(3)
                continue
            n = ref.normals[leg]
            vel = terms.J_foot[leg] @ v
            slide[leg] = slide[leg] + (vel - (vel @ n) * n) * dt
            worst[leg] = max(worst[leg], float(np.linalg.norm(slide[leg])))
        leg = ref.swing_leg
        ticks.append(Tick(
            t=t, stance=ref.stance, base=terms.base_pos.copy(), base_des=ref.torso.pos[0].copy(),
            pred={k: out.signal("contact_force")[FEET.index(k)].copy() for k in ref.stance},
            measured={k: c.force.copy() for k, c in contacts.items()},
            in_contact={k: c.in_contact for k, c in contacts.items()},
            fext_hat=out.signal("fext_hat")[:3].copy(), applied=wrench[:3].copy(),
            swing_pos=terms.foot_pos[leg].copy() if leg else None,
            swing_des=np.array(ref.swing.pos) if leg else None,
            tau_base=float(np.abs(out.signal("tau")[:6]).max()),
            qp_status=out.label("qp_status"),
        ))
        if sim.fallen():
            fallen = True
            break
    foot0 = dict(sim.scenario.foot0)
    return Run(ticks, worst, fallen, sim.robot.total_mass * GRAVITY, foot0)


@pytest.fixture(scope="module")
def standing():
    return simulate({}, 1.0)


@pytest.fixture(scope="module")
def pushed():
    push = {"start": PUSH_START, "duration": PUSH_DURATION, "force": PUSH.tolist()}
    return simulate({"disturbances": [push]}, PUSH_START + PUSH_DURATION)


@pytest.fixture(scope="module")
def three_feet():
    return simulate({"stance": SWING}, 1.5)


def settled(run: Run):
    return [k for k in run.ticks if k.t >= SETTLE]


def assert_controller_sane(run: Run, duration: float):
    assert not run.fallen
    assert run.ticks[-1].t == pytest.approx(duration - 0.0025)
    assert all(k.qp_status in QP_FINE for k in run.ticks)
    assert max(k.tau_base for k in run.ticks) < BASE_ROW_TOL


def test_standing_holds_still(standing):
    assert_controller_sane(standing, 1.0)
    start = standing.ticks[0].base
    drift = max(float(np.linalg.norm(k.base - start)) for k in standing.ticks)
    assert drift < TORSO_DRIFT_TOL
    assert max(float(np.linalg.norm(k.base - k.base_des)) for k in standing.ticks) < TORSO_DRIFT_TOL


def test_standing_feet_do_not_slide(standing):
    for leg in FEET:
        assert standing.slide[leg] < SLIDE_TOL, leg


def test_standing_measured_forces_carry_the_weight(standing):
    for k in settled(standing):
        assert all(k.in_contact.values())
        total = sum(k.measured.values())
        assert abs(total[2] - standing.weight) < WEIGHT_TOL * standing.weight, k.t
        assert np.abs(total[:2]).max() < WEIGHT_TOL * standing.weight, k.t


def test_standing_predicted_forces_match_mujoco(standing):
    for k in settled(standing):
        for leg in FEET:
            assert np.linalg.norm(k.pred[leg] - k.measured[leg]) < GRF_PRED_TOL, (k.t, leg)


def test_push_is_estimated_by_eq21(pushed):
    assert_controller_sane(pushed, PUSH_START + PUSH_DURATION)
    before = [k for k in pushed.ticks if SETTLE <= k.t < PUSH_START]
    after = [k for k in pushed.ticks if k.t >= PUSH_START + PUSH_TRANSIENT]
    assert before and after
    assert all(np.array_equal(k.applied, np.zeros(3)) for k in before)
    assert all(np.array_equal(k.applied, PUSH) for k in after)
    # no push: the estimate is small; pushed: within 10 % of the push
    assert max(float(np.linalg.norm(k.fext_hat)) for k in before) < FEXT_TOL * np.linalg.norm(PUSH)
    for k in after:
        assert np.linalg.norm(k.fext_hat - PUSH) < FEXT_TOL * np.linalg.norm(PUSH), k.t


def test_push_deflects_the_torso_by_F_over_K(pushed):
    """Torso impedance K_x = 1500 N/m (default): a 30 N push holds it 2 cm off."""
    last = pushed.ticks[-1]
    deflection = last.base - last.base_des
    assert deflection[0] == pytest.approx(PUSH[0] / 1500.0, rel=0.1)
    assert abs(deflection[1]) < 1e-3 and abs(deflection[2]) < 1e-3


def test_push_forces_predicted_and_feet_hold(pushed):
    for leg in FEET:
        assert pushed.slide[leg] < SLIDE_TOL, leg
    for k in settled(pushed):
        if k.t >= PUSH_START + PUSH_TRANSIENT:
            # held still, the ground takes the push: the contact forces sum to -push sideways
            total = sum(k.measured.values())
            assert np.abs(total[:2] + k.applied[:2]).max() < WEIGHT_TOL * pushed.weight, k.t
        for leg in FEET:
            assert np.linalg.norm(k.pred[leg] - k.measured[leg]) < GRF_PRED_TOL, (k.t, leg)


def test_three_foot_stance_holds_the_raised_foot(three_feet):
    assert_controller_sane(three_feet, 1.5)
    swing = [k for k in three_feet.ticks if k.swing_pos is not None]
    assert swing and swing[0].t == pytest.approx(SWING["swing_start"])
    assert all(k.stance == ("RF", "LH", "RH") for k in swing)
    for k in swing:
        assert np.linalg.norm(k.swing_pos - k.swing_des) < SWING_TOL, k.t
    held = [k for k in swing if k.t >= SWING["swing_start"] + SWING["swing_time"]]
    lift = held[-1].swing_pos[2] - three_feet.foot0["LF"][2]
    assert lift == pytest.approx(SWING_LIFT, abs=SWING_TOL)
    for k in held:
        assert not k.in_contact["LF"]
        assert all(k.in_contact[leg] for leg in ("RF", "LH", "RH"))
        total = sum(k.measured.values())
        assert abs(total[2] - three_feet.weight) < WEIGHT_TOL * three_feet.weight, k.t


def test_three_foot_stance_torso_and_stance_feet_hold(three_feet):
    for k in three_feet.ticks:
        assert np.linalg.norm(k.base - k.base_des) < SWING_TOL, k.t
    for leg in ("RF", "LH", "RH"):
        assert three_feet.slide[leg] < SLIDE_TOL, leg


def test_printed_nullspace_loses_the_robot_when_a_foot_lifts(three_feet):
    """docs/DERIVATIONS.md §3: with the printed kinematic N_1 = I - J_1^+ J_1 the torso task
    leaks into the swing foot and the robot is lost once the foot lifts; the
    consistent N_1 (the fixture above) holds it."""
    data = {"stance": SWING, "controller": {"nullspace": "printed"}}
    try:
        run = simulate(data, 1.0)
    except SimulationDiverged:
        return
    worst = max(float(np.linalg.norm(k.base - k.base_des)) for k in run.ticks)
    assert run.fallen or worst > 5 * SWING_TOL
