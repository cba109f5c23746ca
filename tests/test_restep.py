"""A new stance foot that slides off where it landed (pidexp.gait.restep): the watch's slide
and its rules on synthetic slides (the feet from the walk's start through pinocchio's real
kinematics: past 1 cm, at once when it slides fast, else once the other three hold the
torso; on the way it slid), and the walk stepping a foot again that slides in its load."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from pidexp.config import load_config_dict
from pidexp.gait.restep import RESTEP_SLIP, RestepWatch
from pidexp.gait.schedule import GaitPhase
from pidexp.orchestration.runner import Simulation

DT = 0.0025  # [s] a control tick
THRESHOLD = 0.1  # [m/s] the walk's touch-down threshold (its default)
MARGIN = 0.05  # [m] the walk's support margin (its default)


@pytest.fixture(scope="module")
def sim() -> Simulation:
    cfg = load_config_dict({"name": "restep_test", "scenario": "walk", "duration": 1.0},
                           "restep_test.yaml")
    return Simulation(cfg)


@pytest.fixture(scope="module")
def standing(sim):
    """(q, feet, com): the walk's start, its four contact points [m] (FeetKinematics) and its
    centre of mass [m] (pinocchio)."""
    scenario = sim.scenario
    q = scenario.q0.copy()
    feet, _ = scenario._feet(q, np.zeros(sim.robot.model.nv))
    com = pin.centerOfMass(sim.robot.model, sim.robot.model.createData(), q)
    return q, feet, com


T0 = 3.0  # [s] the touch-down's time in the synthetic slides


def landed(feet, leg="LF", step=1) -> RestepWatch:
    watch = RestepWatch(THRESHOLD, MARGIN)
    watch.land(leg, feet[leg], step)
    return watch


def test_defaults_are_the_ones_the_tests_assume(sim):
    assert sim.scenario.walk.touchdown_threshold == THRESHOLD
    assert sim.scenario.walk.support_margin == MARGIN


def test_the_slide_is_the_integral_of_the_sliding_velocity_since_the_touch_down(standing):
    _, feet, _ = standing
    watch = landed(feet)
    slip = np.array([0.03, -0.04, 0.0])  # 0.05 m/s
    ticks = 0
    while not watch.slid():
        watch.track(DT, slip)
        ticks += 1
    np.testing.assert_allclose(watch.slide, ticks * DT * slip, atol=1e-15)
    # slid off once past RESTEP_SLIP, not a tick before
    assert RESTEP_SLIP < ticks * DT * 0.05 <= RESTEP_SLIP + DT * 0.05 + 1e-12
    assert watch.speed == pytest.approx(0.05)
    watch.land("LF", feet["LF"], 2)  # a new touch-down starts it again
    assert not watch.slid() and watch.speed == 0.0 and not watch.slide.any()


def test_a_slide_under_1_cm_stays_however_fast_or_late(standing):
    """9 mm still sliding at 0.2 m/s after the strike's skid (the early re-step taken out in
    session 9) is not a slide off; 1 cm is, at once or later."""
    _, feet, _ = standing
    watch = landed(feet)
    watch.track(0.045, np.array([0.2, 0.0, 0.0]))  # 9 mm over 45 ms, at 0.2 m/s
    assert watch.sliding_off() and 0.0089 < watch.slide[0] < RESTEP_SLIP
    assert not watch.slid()
    watch.track(0.01, np.array([0.2, 0.0, 0.0]))  # 11 mm
    assert watch.slid()
    early = landed(feet)
    early.track(DT, np.array([1.1 * RESTEP_SLIP / DT, 0.0, 0.0]))
    assert early.slid()  # past 1 cm within a tick of its landing


def test_a_foot_sliding_faster_than_the_threshold_slides_off(standing):
    _, feet, _ = standing
    watch = landed(feet)
    watch.track(DT, np.array([0.0, 1.01 * THRESHOLD, 0.0]))
    assert watch.sliding_off()
    watch.track(DT, np.array([0.0, 0.99 * THRESHOLD, 0.0]))
    assert not watch.sliding_off()


def test_the_other_three_hold_the_torso_only_with_the_margin(standing):
    """Standing centred, the centre of mass lies on the RF-LH diagonal, the edge of LF's and
    RH's other-three triangles (no margin); moved 0.1 m back and 0.05 m right it stands
    about 9 cm inside RF-LH-RH's triangle and outside LF-RF-LH's."""
    _, feet, com = standing
    moved = com + [-0.1, -0.05, 0.0]
    lf = landed(feet, "LF")
    assert not lf.held_by_the_others(feet, com)
    assert lf.held_by_the_others(feet, moved)
    rh = landed(feet, "RH")  # the same point, RH's own corner
    assert not rh.held_by_the_others(feet, moved)


def test_a_slid_foot_is_due_when_it_slides_off_or_the_others_hold_the_torso(standing):
    _, feet, com = standing
    held = com + [-0.1, -0.05, 0.0]
    asked = []

    def com_of(point):
        def ask():
            asked.append(point)
            return point
        return ask

    watch = landed(feet, "LF")
    watch.track(0.9 * RESTEP_SLIP / 0.02, np.array([0.02, 0.0, 0.0]))  # 9 mm
    assert not watch.due(feet, com_of(held)) and not asked  # not slid: nothing asked
    watch.track(0.2 * RESTEP_SLIP / 0.02, np.array([0.02, 0.0, 0.0]))  # slid, slowly
    assert not watch.due(feet, com_of(com))  # the torso on the diagonal
    assert watch.due(feet, com_of(held))
    watch.track(DT, np.array([0.2, 0.0, 0.0]))  # fast: due wherever the torso stands
    asked.clear()
    assert watch.due(feet, com_of(com)) and not asked


def test_stepping_again_goes_on_the_way_it_slid_and_only_once(standing):
    """A foot stepping again steps on the way it slid, fast or slowly (away from the edge),
    and a foot placed again is not placed a third time."""
    _, feet, _ = standing
    watch = landed(feet, "LF", step=5)
    watch.track(0.05, np.array([0.18, 0.24, 0.01]))  # 1.5 cm at 0.3 m/s, partly along n
    assert watch.slid() and watch.sliding_off()
    restep = watch.step_again(7.25)
    assert (restep.leg, restep.step) == ("LF", 5)
    np.testing.assert_allclose(restep.direction, [0.6, 0.8], atol=1e-12)
    assert watch.resteps == [("LF", 7.25)] and watch.newest is None
    watch.land("LF", feet["LF"] + [0.05, 0.0, 0.0], 5)  # placed again: not newest
    watch.track(0.5, np.array([0.5, 0.0, 0.0]))
    assert watch.newest is None and not watch.slid()
    assert not watch.due(feet, lambda: None)
    watch.land("RH", feet["RH"], 6)  # the next step's foot is watched again
    assert watch.newest[0] == "RH" and not watch.again
    watch.track(0.11, np.array([-0.06, 0.08, 0.0]))  # 1.1 cm at 0.1 m/s: slowly
    assert watch.slid() and not watch.sliding_off()
    np.testing.assert_allclose(watch.step_again(9.1).direction, [-0.6, 0.8], atol=1e-12)


@pytest.mark.parametrize("speed", [0.3, 0.05])
def test_a_foot_sliding_off_fast_steps_again_wherever_the_torso_stands(speed):
    """The newest foot (LF) slides during its load with the centre of mass standing centred
    (on the RF-LH diagonal: the other three do not hold it). Sliding faster than the
    touch-down threshold (0.1 m/s) it holds nothing and swings again at once; sliding
    slowly it stays until the others hold the torso. Its slide is the material point's,
    integrated over the load's ticks from its touch-down."""
    sim = Simulation(load_config_dict({"name": "restep_test", "scenario": "walk",
                                       "duration": 1.0}, "restep_test.yaml"))
    scenario, nv = sim.scenario, sim.robot.model.nv
    q = scenario.q0.copy()
    feet, _ = scenario._feet(q, np.zeros(nv))
    R = pin.Quaternion(q[3:7]).toRotationMatrix()
    v = np.zeros(nv)
    v[:3] = R.T @ np.array([speed, 0.0, 0.0])  # the whole robot slides forward
    t0 = 2.0
    scenario.phase = GaitPhase("load", 1, "LF", t0, 0.5)
    scenario._resteps.land("LF", feet["LF"], 1)
    scenario._t_last = t0
    scenario._q, scenario._v = q, v
    # the feet where they stand (their centres at rest), sliding at v
    still = scenario._kinematics.feet(q, np.zeros(nv), scenario.normals)
    now = still._replace(slip=scenario._kinematics.feet(q, v, scenario.normals).slip)
    ticks = 0
    for k in range(1, 101):  # 2.5 ms ticks
        scenario._advance(t0 + k * DT, now)
        ticks = k
        if scenario.phase.kind != "load":
            break
    resteps = scenario._resteps.resteps
    if speed > scenario.walk.touchdown_threshold:
        assert scenario.phase.kind == "swing" and scenario.phase.leg == "LF"
        assert resteps == [("LF", pytest.approx(t0 + ticks * DT))]
        assert speed * ticks * DT > RESTEP_SLIP >= speed * (ticks - 1) * DT
        step = scenario.foothold.point - feet["LF"]  # on from where it stood, forward
        assert step[0] > 0.03 and abs(step[1]) < 0.01
        assert scenario._tick_restep == "LF"
    else:
        assert scenario.phase.kind == "load" and not resteps
        assert np.linalg.norm(scenario._resteps.slide) > RESTEP_SLIP  # slid, but held back
