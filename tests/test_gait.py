"""The static walk (pidexp.gait, experiments.walking): gait schedule, swing trajectory,
foothold rule, touch-down detection (unit and with a scripted block under a swing
foot), and a short walk on flat ground. Full walks are `slow`."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pidexp.config import WalkConfig, load_config_dict
from pidexp.gait.footholds import LEAD, compute_foothold, plane_height, stance_centre
from pidexp.gait.schedule import GaitPhase, GaitSchedule
from pidexp.gait.swing import SwingTrajectory
from pidexp.gait.touchdown import TouchdownDetector, classify
from pidexp.model.robot import FEET
from pidexp.orchestration.runner import Simulation, run_variant

POS_TOL = 1e-9  # [m]
FD_DT = 1e-5  # [s] finite-difference step
FD_TOL = 1e-4  # relative to the largest rate on the path


# ----------------------------------------------------------------------------- schedule


def schedule() -> GaitSchedule:
    return GaitSchedule(("LH", "LF", "RH", "RF"), start=0.5, shift_time=0.6, swing_time=0.6,
                        load_time=0.2)


def test_schedule_cycles_shift_swing_load_through_the_sequence():
    s = schedule()
    phases = s.planned_phases(until=s.start + 2 * s.cycle_time)
    assert phases[0] == GaitPhase("stand", -1, None, 0.0, 0.5)
    kinds = [p.kind for p in phases[1:]]
    assert kinds[:6] == ["shift", "swing", "load", "shift", "swing", "load"]
    swings = [p for p in phases if p.kind == "swing"]
    assert [p.leg for p in swings[:8]] == ["LH", "LF", "RH", "RF"] * 2
    assert [p.step for p in swings[:5]] == [0, 1, 2, 3, 4]
    for before, after in zip(phases, phases[1:]):
        assert after.t_start == pytest.approx(before.t_end)
    assert s.step_time == pytest.approx(1.4) and s.cycle_time == pytest.approx(5.6)


def test_schedule_moves_on_when_a_swing_ends_early():
    s = schedule()
    swing = GaitPhase("swing", 3, "RF", 10.0, 0.6)
    load = s.next_phase(swing, 10.25)  # touch-down 0.35 s early
    assert (load.kind, load.step, load.leg, load.t_start) == ("load", 3, "RF", 10.25)
    shift = s.next_phase(load, load.t_end)
    assert (shift.kind, shift.step, shift.leg) == ("shift", 4, "LH")
    assert GaitPhase("shift", 0, "LH", 1.0, 0.6).progress(1.3) == pytest.approx(0.5)


def test_walk_config_names_every_leg_once():
    with pytest.raises(Exception, match="each of LF, RF, LH, RH once"):
        load_config_dict({"walk": {"sequence": ["LH", "LF", "RH", "RH"]}}, "x.yaml")


# ----------------------------------------------------------------------------- swing


def swing(start=(0.0, 0.2, 0.0), foothold=(0.25, 0.22, 0.03)) -> SwingTrajectory:
    return SwingTrajectory(start=np.array(start), foothold=np.array(foothold),
                           apex_height=0.08, duration=0.6, touchdown_speed=0.15)


def test_swing_endpoints_and_apex():
    traj = swing()
    r0, rT = traj.reference(0.0), traj.reference(traj.duration)
    np.testing.assert_allclose(r0.pos, traj.start, atol=POS_TOL)
    np.testing.assert_allclose(r0.vel, 0.0, atol=POS_TOL)
    np.testing.assert_allclose(r0.acc, 0.0, atol=POS_TOL)
    np.testing.assert_allclose(rT.pos, traj.foothold, atol=POS_TOL)
    np.testing.assert_allclose(rT.vel, [0.0, 0.0, -0.15], atol=1e-9)  # straight down
    np.testing.assert_allclose(rT.acc, 0.0, atol=1e-9)
    apex = traj.reference(traj.duration / 2)
    assert apex.pos[2] == pytest.approx(0.03 + 0.08)  # above the higher end
    assert apex.vel[2] == pytest.approx(0.0, abs=1e-12)
    taus = np.linspace(0, traj.duration, 601)
    z = np.array([traj.reference(t).pos[2] for t in taus])
    assert z.max() == pytest.approx(0.11, abs=1e-9)
    assert z[1:-1].min() > min(traj.start[2], traj.foothold[2]) - POS_TOL  # no dip below the ends


def test_swing_is_continuous_to_acceleration_and_consistent_with_its_rates():
    traj = swing()
    taus = np.linspace(0.0, 1.2 * traj.duration, 2401)  # on into the downward search
    refs = [traj.reference(t) for t in taus]
    vmax = max(np.abs(r.vel).max() for r in refs)
    amax = max(np.abs(r.acc).max() for r in refs)
    for t in taus[1:-1]:
        lo, hi = traj.reference(t - FD_DT), traj.reference(t + FD_DT)
        r = traj.reference(t)
        np.testing.assert_allclose((hi.pos - lo.pos) / (2 * FD_DT), r.vel, atol=FD_TOL * vmax)
        np.testing.assert_allclose((hi.vel - lo.vel) / (2 * FD_DT), r.acc, atol=1e-2 * amax)
    for t in (traj.duration / 2, traj.duration):  # the joints of the pieces
        a, b = traj.reference(t - 1e-9), traj.reference(t + 1e-9)
        np.testing.assert_allclose(a.pos, b.pos, atol=1e-8)
        np.testing.assert_allclose(a.vel, b.vel, atol=1e-6)
        np.testing.assert_allclose(a.acc, b.acc, atol=1e-4)


def test_swing_searches_down_after_its_end():
    traj = swing()
    r = traj.reference(traj.duration + 0.2)
    np.testing.assert_allclose(r.pos, traj.foothold - [0, 0, 0.15 * 0.2], atol=1e-12)
    np.testing.assert_allclose(r.vel, [0, 0, -0.15])


# ----------------------------------------------------------------------------- footholds


OFFSETS = {"LF": np.array([0.35, 0.2, 0.0]), "RF": np.array([0.35, -0.2, 0.0]),
           "LH": np.array([-0.35, 0.2, 0.0]), "RH": np.array([-0.35, -0.2, 0.0])}


def test_foothold_without_command_is_the_nominal_stance():
    feet = {leg: o + [1.0, 0.5, 0.0] for leg, o in OFFSETS.items()}
    for leg in FEET:
        np.testing.assert_allclose(compute_foothold(leg, feet, OFFSETS, np.zeros(2), 5.6),
                                   feet[leg], atol=1e-12)


def test_foothold_leads_the_stance_centre_by_the_command():
    feet = {leg: o.copy() for leg, o in OFFSETS.items()}
    v, T = np.array([0.05, -0.02]), 5.6
    f = compute_foothold("LH", feet, OFFSETS, v, T)
    np.testing.assert_allclose(f[:2], OFFSETS["LH"][:2] + LEAD * T * v, atol=1e-12)


def test_foothold_steps_converge_to_the_commanded_stride():
    """Stepping the crawl by the rule alone: every step settles to v T."""
    feet = {leg: o.copy() for leg, o in OFFSETS.items()}
    v, T = np.array([0.05, 0.0]), 5.6
    strides = []
    for step in range(80):
        leg = ("LH", "LF", "RH", "RF")[step % 4]
        new = compute_foothold(leg, feet, OFFSETS, v, T)
        strides.append(new[0] - feet[leg][0])
        feet[leg] = new
    assert strides[0] == pytest.approx(LEAD * v[0] * T)
    np.testing.assert_allclose(strides[-8:], v[0] * T, rtol=1e-6)  # a decaying oscillation
    centre = stance_centre(feet, OFFSETS)
    assert centre[1] == pytest.approx(0.0)


def test_foothold_height_lies_on_the_stance_feet_plane():
    slope = np.tan(np.radians(15))
    feet = {leg: o + [0, 0, slope * o[0]] for leg, o in OFFSETS.items()}
    f = compute_foothold("LH", feet, OFFSETS, np.array([0.05, 0.0]), 5.6)
    assert f[2] == pytest.approx(slope * f[0])
    assert plane_height([feet["LF"], feet["RF"], feet["RH"]], np.array([0.0, 0.0])) == (
        pytest.approx(0.0))


# ----------------------------------------------------------------------------- touch-down


def test_touchdown_kinds_and_arming():
    det = TouchdownDetector(threshold=0.1, tolerance=0.01, search_depth=0.1)
    hit = dict(v_actual=np.zeros(3), v_desired=np.array([0.0, 0.0, -0.15]))
    args = dict(leg="LF", t=1.0, z_desired=0.0, planned_z=0.0)
    assert det.check(armed=True, pos=np.array([0, 0, 0.04]), **hit, **args).kind == "early"
    assert det.check(armed=True, pos=np.array([0, 0, 0.005]), **hit, **args).kind == "planned"
    assert det.check(armed=True, pos=np.array([0, 0, -0.03]), **hit, **args).kind == "late"
    assert det.check(armed=False, pos=np.array([0, 0, 0.04]), **hit, **args) is None
    tracking = dict(v_actual=np.array([0, 0, -0.1]), v_desired=np.array([0, 0, -0.15]))
    assert det.check(armed=True, pos=np.zeros(3), **tracking, **args) is None
    deep = det.check(armed=True, pos=np.array([0, 0, -0.09]), leg="LF", t=2.0,
                     z_desired=-0.11, planned_z=0.0, searching=True, **tracking)
    assert deep.kind == "none"
    assert classify(0.02, 0.01) == "early" and classify(-0.02, 0.01) == "late"


def walk_config(duration: float, **terrain) -> object:
    data = {"name": "walk_test", "scenario": "walk", "duration": duration}
    if terrain:
        data["terrain"] = terrain
    return load_config_dict(data, "walk_test.yaml")


def test_scripted_block_under_the_swing_foot_is_an_early_touchdown():
    """A 4 cm block under LH's first foothold: the foot strikes it before the end of its
    trajectory; the velocity error flags it and LH is a stance foot at that tick."""
    walk = WalkConfig()
    schedule = GaitSchedule.from_config(walk)
    foothold_x = -0.351 + LEAD * walk.velocity[0] * schedule.cycle_time  # LH from standing
    c = (foothold_x, 0.2)
    cfg = walk_config(2.3, kind="blocks", seed=0, blocks={
        "count": 1, "height": [0.04, 0.04], "size": [0.16, 0.16],
        "region": [c[0] - 1e-6, c[0] + 1e-6, c[1] - 1e-6, c[1] + 1e-6]})
    sim = Simulation(cfg)
    scenario = sim.scenario
    for _ in range(sim.ticks):
        t, ref, out, contacts, _ = sim.tick()
        if scenario.touchdowns:
            break
    (td,) = scenario.touchdowns
    assert (td.leg, td.kind) == ("LH", "early")
    assert td.height_error == pytest.approx(0.04, abs=0.01)
    assert td.t < schedule.start + schedule.shift_time + schedule.swing_time  # before the plan
    assert "LH" in ref.stance and ref.swing_leg is None  # a stance foot from the detecting tick
    assert scenario.tick_columns()["touchdown_LH"] == "early"
    for _ in range(int(0.5 / cfg.control.dt)):  # it carries weight on the block
        _, ref, _, contacts, _ = sim.tick()
    assert contacts["LH"].in_contact and contacts["LH"].force[2] > 30.0
    assert not sim.fallen()


def test_short_walk_on_flat_ground(tmp_path):
    """The first step (LH) and LF's lift-off: a planned touch-down, no fall, torques
    inside the actuator limits, walking columns and metrics present."""
    cfg = walk_config(3.0)
    result = run_variant(cfg, tmp_path)
    m = result.metrics
    assert result.status == "complete" and m["completed"] and not m["fall"]
    assert m["touchdowns"] == {"planned": 1, "early": 0, "late": 0, "none": 0}
    assert m["steps_completed"] == 1 and m["falls"] == 0
    assert m["walk_scrape_ticks"] <= 5
    assert m["slipping_stance_phases"] == 0 and m["slip_stance_max"] < 0.005
    assert m["tau_max"] < 80.0  # ANYmal's effort limit
    assert m["qp_failures"] == 0
    df = pd.read_csv(tmp_path / "timeseries.csv")
    walk = WalkConfig()
    first_stride = LEAD * walk.velocity[0] * GaitSchedule.from_config(walk).cycle_time
    lh_x = df["foot_LH_x"]
    assert lh_x.iloc[-1] - lh_x.iloc[0] == pytest.approx(first_stride, abs=0.01)
    assert {"gait_phase", "gait_step", "swing_verr", "foothold_z",
            *(f"touchdown_{f}" for f in FEET)} <= set(df.columns)
    assert set(df["gait_phase"]) == {"stand", "shift", "swing", "load"}


def test_references_take_the_velocity_in_both_scenarios():
    for scenario in ("stand", "walk"):
        sim = Simulation(load_config_dict({"scenario": scenario, "duration": 0.1}, "x.yaml"))
        q, v = sim.world.state()
        ref = sim.scenario.references(0.0, q, v)
        assert ref.stance == FEET


@pytest.mark.slow
def test_full_flat_walk(tmp_path):
    """14 s on flat ground: nine steps, every touch-down planned, no slip."""
    result = run_variant(walk_config(14.0), tmp_path)
    m = result.metrics
    assert not m["fall"] and m["steps_completed"] >= 9
    assert m["touchdowns"]["planned"] == m["steps_completed"]
    assert m["walk_speed_mean"] > 0.03 and m["slipping_stance_phases"] == 0


def test_printed_nullspace_loses_the_walk_at_the_first_lift_off(tmp_path):
    """With the printed kinematic N_1 = I - J_1^+ J_1 the torso task's force leaks into the
    swing foot: the robot falls within a second of LH's lift-off (at 1.1 s); the
    consistent N_1 (the default, test above) walks on. When exactly it falls is chaotic in
    round-off: 1.31 s with the reference controller, 1.51 s and 1.70 s with two builds of
    the fast path that agree with it to 1e-12 per tick."""
    data = {"name": "walk_printed", "scenario": "walk", "duration": 2.0,
            "controller": {"nullspace": "printed"}}
    m = run_variant(load_config_dict(data, "walk_printed.yaml"), tmp_path).metrics
    assert m["fall"] and 1.1 < m["fall_time"] < 2.0


def test_walk_feet_match_pinocchio_frames():
    """The walk's contact points and foot velocities (one computeJointJacobians and a
    compiled call) against pinocchio's frame placements and LOCAL_WORLD_ALIGNED frame
    velocities, on random states and tilted normals."""
    import pinocchio as pin

    sim = Simulation(walk_config(1.0))
    scenario, robot = sim.scenario, sim.robot
    model, data = robot.model, robot.model.createData()
    rng = np.random.default_rng(2)
    for _ in range(10):
        q = scenario.q0.copy()
        q[7:] += rng.normal(0.0, 0.3, 12)
        q[3:7] = pin.Quaternion(pin.exp3(rng.normal(0.0, 0.3, 3))).coeffs()
        v = rng.normal(0.0, 2.0, model.nv)
        n = rng.normal([0.0, 0.0, 1.0], 0.2)
        scenario.normals = {leg: n / np.linalg.norm(n) for leg in FEET}
        pos, vel = scenario._feet(q, v)
        pin.forwardKinematics(model, data, q, v)
        pin.updateFramePlacements(model, data)
        for leg in FEET:
            fid = robot.foot_frames[leg]
            expected = data.oMf[fid].translation - robot.foot_radius * scenario.normals[leg]
            twist = pin.getFrameVelocity(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            np.testing.assert_allclose(pos[leg], expected, rtol=0, atol=1e-13)
            np.testing.assert_allclose(vel[leg], twist.linear, rtol=0, atol=1e-12)
