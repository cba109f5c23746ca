"""The static walk (pidexp.gait, experiments.walking): gait schedule, swing trajectory,
touch-down detection (unit and with a scripted block under a swing foot), and a short
walk on flat ground. The planner's rules (posture, support, reach, timing law,
footholds) are in test_gait_planning.py, the commanded path and the torso's segments in
test_torso_path.py, the feet's kinematics and slip velocity in test_foot_kinematics.py,
a foot stepping again in test_restep.py; the shipped walks in test_walks.py."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pidexp.config import load_config_dict
from pidexp.gait.metrics import text_column
from pidexp.gait.schedule import GaitPhase, GaitSchedule
from pidexp.gait.swing import ACROSS, DOWN, UP, SwingTrajectory, duration_for, quintic
from pidexp.gait.touchdown import TouchdownDetector, classify
from pidexp.model.robot import FEET
from pidexp.orchestration.runner import Simulation, run_variant
from _gait_inputs import walk_config

POS_TOL = 1e-9  # [m]
FD_DT = 1e-5  # [s] finite-difference step
FD_TOL = 1e-4  # relative to the largest rate on the path


# ----------------------------------------------------------------------------- schedule


def schedule() -> GaitSchedule:
    return GaitSchedule(("LH", "LF", "RH", "RF"), start=0.5, shift_times=(0.5, 0.1, 0.5, 0.1),
                        swing_time=0.6, load_time=0.2)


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
    shifts = [p.duration for p in phases if p.kind == "shift"]
    assert shifts[:4] == [0.5, 0.1, 0.5, 0.1]  # LH and RH change sides: their shifts are long
    assert [s.transfer(k) for k in range(4)] == [True, False, True, False]
    assert s.cycle_time == pytest.approx(1.2 + 4 * 0.8)


def test_schedule_moves_on_when_a_swing_ends_early():
    s = schedule()
    swing = GaitPhase("swing", 3, "RF", 10.0, 0.6)
    load = s.next_phase(swing, 10.25)  # touch-down 0.35 s early
    assert (load.kind, load.step, load.leg, load.t_start) == ("load", 3, "RF", 10.25)
    shift = s.next_phase(load, load.t_end)
    assert (shift.kind, shift.step, shift.leg, shift.duration) == ("shift", 4, "LH", 0.5)
    assert s.next_phase(load, load.t_end, shift=0.8).duration == 0.8  # the walk's own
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
    taus = np.linspace(0, traj.duration, 601)
    z = np.array([traj.reference(t).pos[2] for t in taus])
    assert z.max() == pytest.approx(0.03 + 0.08, abs=1e-9)  # the apex above the higher end
    assert z[1:-1].min() > min(traj.start[2], traj.foothold[2]) - POS_TOL  # no dip below the ends


def test_swing_rises_before_it_moves_across_and_comes_straight_down():
    """Up, across, down in overlapping windows: no horizontal motion before ACROSS starts
    or after it ends (the foot comes straight down onto whatever is below its foothold)."""
    traj = swing()
    T = traj.duration
    for tau in np.linspace(0.0, ACROSS[0] * T, 20):
        np.testing.assert_allclose(traj.reference(tau).pos[:2], traj.start[:2], atol=POS_TOL)
    for tau in np.linspace(ACROSS[1] * T, T, 20):
        ref = traj.reference(tau)
        np.testing.assert_allclose(ref.pos[:2], traj.foothold[:2], atol=POS_TOL)
        np.testing.assert_allclose(ref.vel[:2], 0.0, atol=POS_TOL)
    top = traj.reference(ACROSS[1] * T).pos[2]  # done moving across, still well up
    assert top > traj.foothold[2] + 0.8 * (traj.apex_z - traj.foothold[2])
    assert UP[1] < DOWN[0]  # at the apex height in between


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
    T = traj.duration
    for t in (UP[1] * T, ACROSS[0] * T, ACROSS[1] * T, DOWN[0] * T, T):  # the blends' joints
        a, b = traj.reference(t - 1e-9), traj.reference(t + 1e-9)
        np.testing.assert_allclose(a.pos, b.pos, atol=1e-8)
        np.testing.assert_allclose(a.vel, b.vel, atol=1e-6)
        np.testing.assert_allclose(a.acc, b.acc, atol=1e-4)


def test_swing_duration_keeps_the_blends_within_the_acceleration():
    """`duration_for` is the shortest swing whose blends peak at the budget: at it the
    sampled peak acceleration meets the budget (the descent's touch-down speed adds a
    little), 10 % shorter exceeds it."""
    start, foothold = np.array([0.0, 0.2, 0.0]), np.array([0.4, 0.2, 0.0])
    budget = 12.0
    T = SwingTrajectory.duration_between(start, foothold, 0.14, budget)
    assert T == pytest.approx(duration_for(0.4, 0.14, 0.14, budget))

    def peak(duration: float) -> float:
        traj = SwingTrajectory(start, foothold, 0.14, duration, touchdown_speed=0.0)
        return max(np.abs(traj.reference(t).acc).max() for t in np.linspace(0, duration, 2001))

    assert peak(T) == pytest.approx(budget, rel=0.02)
    assert peak(0.9 * T) > 1.1 * budget


def test_swing_reference_is_the_vector_formulas_to_the_bit():
    """The swing's per-tick form (its points and quintics made once, each component in
    floats) gives the bits of the plain form: start + blend (foothold - start) in numpy
    and the two vertical quintics of `quintic`."""
    rng = np.random.default_rng(5)
    for _ in range(100):
        start = rng.normal(size=3)
        traj = swing(tuple(start), tuple(start + 0.2 * rng.normal(size=3)))
        T = traj.duration
        for tau in np.append(rng.uniform(-0.1, 1.2 * T, size=10), [0.0, T]):
            tau = float(tau)
            ref = traj.reference(tau)
            if tau >= T:
                assert ref.pos.tolist() == [traj.foothold[0], traj.foothold[1],
                                            traj.foothold[2] - traj.touchdown_speed * (tau - T)]
                continue
            t = max(tau, 0.0)
            a, b = ACROSS[0] * T, ACROSS[1] * T
            s = min(max((t - a) / (b - a), 0.0), 1.0)
            step = traj.foothold[:2] - traj.start[:2]
            up = quintic(0.0, 0.0, traj.apex_z - traj.start[2], 0.0, (UP[1] - UP[0]) * T,
                         t - UP[0] * T)
            down = quintic(0.0, 0.0, traj.foothold[2] - traj.apex_z, -traj.touchdown_speed,
                           (DOWN[1] - DOWN[0]) * T, t - DOWN[0] * T)
            np.testing.assert_array_equal(ref.pos[:2], traj.start[:2] + (
                10 * s**3 - 15 * s**4 + 6 * s**5) * step)
            np.testing.assert_array_equal(ref.vel[:2], (
                30 * s**2 - 60 * s**3 + 30 * s**4) / (b - a) * step)
            assert ref.pos[2] == traj.start[2] + up[0] + down[0]
            assert (ref.vel[2], ref.acc[2]) == (up[1] + down[1], up[2] + down[2])


def test_swing_searches_down_after_its_end():
    traj = swing()
    r = traj.reference(traj.duration + 0.2)
    np.testing.assert_allclose(r.pos, traj.foothold - [0, 0, 0.15 * 0.2], atol=1e-12)
    np.testing.assert_allclose(r.vel, [0, 0, -0.15])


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
    lagging = dict(v_actual=np.array([0.2, 0, -0.15]), v_desired=np.array([0.35, 0, -0.15]))
    assert det.check(armed=True, pos=np.zeros(3), **lagging, **args) is None  # not held up
    deep = det.check(armed=True, pos=np.array([0, 0, -0.09]), leg="LF", t=2.0,
                     z_desired=-0.11, planned_z=0.0, searching=True, **tracking)
    assert deep.kind == "none"
    assert classify(0.02, 0.01) == "early" and classify(-0.02, 0.01) == "late"


def first_swing(cfg) -> tuple[Simulation, SwingTrajectory, float]:
    """Step a walk until its first swing starts: (simulation, the swing's trajectory, its
    lift-off time [s])."""
    sim = Simulation(cfg)
    for _ in range(sim.ticks):
        t, ref, *_ = sim.tick()
        if ref.swing_leg is not None:
            return sim, sim.scenario.swing, t
    raise AssertionError("no swing")


def test_scripted_block_under_the_swing_foot_is_an_early_touchdown():
    """A 4 cm block under LH's first foothold: the foot strikes it before the end of its
    trajectory; the velocity error flags it and LH is a stance foot at that tick."""
    _, planned, liftoff = first_swing(walk_config(2.0))
    c = planned.foothold[:2]
    cfg = walk_config(2.6, kind="blocks", seed=0, blocks={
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
    assert td.t < liftoff + planned.duration  # before the plan
    assert "LH" in ref.stance and ref.swing_leg is None  # a stance foot from the detecting tick
    assert scenario.columns.value("touchdown_LH") == "early"
    assert scenario.columns.value("gait_phase") == scenario.phase.kind
    sim.tick()
    assert scenario.columns.value("touchdown_LH") == ""  # on its own tick only
    for _ in range(int(0.5 / cfg.control.dt)):  # it carries weight on the block
        _, ref, _, contacts, _ = sim.tick()
    assert contacts["LH"].in_contact and contacts["LH"].force[2] > 30.0
    assert not sim.fallen()


def test_short_walk_on_flat_ground(tmp_path):
    """The first steps at the default 0.1 m/s: planned touch-downs where the footholds were
    planned, no fall, no slip, torques inside the actuator limits, knees clear of straight,
    walking columns and metrics present."""
    cfg = walk_config(3.0)
    result = run_variant(cfg, tmp_path)
    m = result.metrics
    assert result.status == "complete" and m["completed"] and not m["fall"]
    assert m["steps_completed"] >= 1 and m["touchdowns"]["planned"] == m["steps_completed"]
    assert m["falls"] == 0 and m["walk_scrape_ticks"] == 0
    assert m["slipping_stance_phases"] == 0 and m["slip_stance_max"] < 0.005
    assert m["tau_max"] < 80.0  # ANYmal's effort limit
    assert m["qp_failures"] == 0
    assert m["knee_min"] > cfg.walk.knee_margin - 0.1 and m["reach_margin_min"] > 0.0
    df = pd.read_csv(tmp_path / "timeseries.csv", low_memory=False)
    legs = text_column(df, "swing_leg")
    first = np.flatnonzero(legs == "LH")
    after = first[-1] + 1  # the touch-down tick: LH where its foothold was planned
    planned = df.loc[first[0], ["foothold_x", "foothold_y"]].to_numpy(dtype=float)
    landed = df.loc[after, ["foot_LH_x", "foot_LH_y"]].to_numpy(dtype=float)
    np.testing.assert_allclose(landed, planned, atol=0.01)
    assert df.loc[after, "touchdown_LH"] == "planned"
    assert {"gait_phase", "gait_step", "swing_verr", "foothold_z", "torso_des_yaw",
            *(f"touchdown_{f}" for f in FEET), *(f"knee_{f}" for f in FEET),
            *(f"reach_{f}" for f in FEET)} <= set(df.columns)
    assert set(df["gait_phase"]) == {"stand", "shift", "swing", "load"}


def test_a_command_beyond_the_stride_cap_is_scaled_and_reported(tmp_path):
    """The crawl's stride is capped (`walk.stride`): a command faster than the gait can
    plan is scaled down, and metrics.json says by how much beside the command; the walk
    that follows keeps to the plan, not to the command."""
    cfg = load_config_dict({"name": "fast_walk", "scenario": "walk", "duration": 0.05,
                            "walk": {"velocity": [0.3, 0.0]}}, "fast_walk.yaml")
    m = run_variant(cfg, tmp_path).metrics
    assert m["walk_speed_cmd"] == pytest.approx(0.3)
    assert 0.0 < m["walk_speed_share"] < 0.5  # the stride cap binds
    assert m["walk_speed_planned"] == pytest.approx(m["walk_speed_share"] * 0.3)
    slow = load_config_dict({"scenario": "walk", "duration": 0.05,
                             "walk": {"velocity": [0.05, 0.0]}}, "slow_walk.yaml")
    planned = Simulation(slow).scenario.run_metrics()
    assert planned["walk_speed_share"] == 1.0 and planned["walk_speed_planned"] == 0.05


def test_references_take_the_velocity_in_both_scenarios():
    for scenario in ("stand", "walk"):
        sim = Simulation(load_config_dict({"scenario": scenario, "duration": 0.1}, "x.yaml"))
        q, v = sim.world.state()
        ref = sim.scenario.references(0.0, q, v)
        assert ref.stance == FEET


def test_printed_nullspace_loses_the_walk_at_the_first_lift_off(tmp_path):
    """With the printed kinematic N_1 = I - J_1^+ J_1 the torso task's force leaks into the
    swing foot: the robot falls within a second of LH's lift-off (at 1.0 s); the
    consistent N_1 (the default, test above) walks on. When exactly it falls is chaotic in
    round-off: 1.31 s with the reference controller, 1.51 s and 1.70 s with two builds of
    the fast path that agree with it to 1e-12 per tick."""
    data = {"name": "walk_printed", "scenario": "walk", "duration": 2.0,
            "controller": {"nullspace": "printed"}}
    m = run_variant(load_config_dict(data, "walk_printed.yaml"), tmp_path).metrics
    assert m["fall"] and 1.1 < m["fall_time"] < 2.0
