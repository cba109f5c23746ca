"""The walk's log, tick by tick, gives the floats of the per-state calls it stands in for:
`ReferenceColumns` (the reference group, updated only at its events),
`LegState.bends_and_margins` (the knee / reach block columns, one numpy pass per leg) and
the feet the walk computed (`tick_feet`), copied only when they are of the logged state."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from pidexp.control.interface import References
from pidexp.control.tasks import TaskReference
from pidexp.gait.workspace import LegState, leg_geometries
from pidexp.config import load_config_dict
from pidexp.log.columns import TickLog
from pidexp.log.recorder import RunFiles
from pidexp.log.runlog import SWING_LABELS, ReferenceColumns, run_groups
from pidexp.model.robot import FEET
from pidexp.orchestration.runner import Simulation, robot_model


@pytest.fixture(scope="module")
def robot():
    return robot_model()


def test_the_reference_columns_follow_every_change_of_the_references():
    """`ReferenceColumns` (the tick's reference values, updated at their events) gives, tick
    by tick, what writing each reference into the row gives: a swing's position and NaN
    after it, the swing leg's code, the stance flags, the gravity share, and the normals of
    a new dict or of a dict whose array was replaced."""
    log = TickLog(run_groups([f"j{i}" for i in range(12)], [], ()))
    columns = ReferenceColumns(log)
    rng = np.random.default_rng(3)
    flat = {leg: np.array([0.0, 0.0, 1.0]) for leg in FEET}
    tilted = {leg: n / np.linalg.norm(n) for leg, n in
              ((leg, rng.normal([0.0, 0.0, 1.0], 0.2)) for leg in FEET)}
    replaced = dict(tilted, LF=np.array([0.0, 0.6, 0.8]))
    three = tuple(leg for leg in FEET if leg != "LH")
    cases = [(FEET, None, flat, 1.0), (three, "LH", flat, 1.0), (three, "LH", flat, 0.9),
             (FEET, None, tilted, 0.9), (FEET, None, replaced, 0.9), (FEET, "LH", replaced, 0.8),
             (three, "LH", replaced, 0.8), (FEET, None, flat, 1.0)]
    for stance, leg, normals, gravity in cases:
        torso = TaskReference(pos=(rng.normal(size=3), np.eye(3)), vel=np.zeros(6),
                              acc=np.zeros(6))
        swing = (TaskReference(pos=rng.normal(size=3), vel=np.zeros(3), acc=np.zeros(3))
                 if leg is not None and stance == three else None)
        ref = References(stance=stance, torso=torso, swing_leg=leg, swing=swing,
                         normals=normals, gravity_scale=gravity)
        row = np.full(log.width, np.nan)
        row[columns.columns] = columns.now(ref)
        view = lambda name: log.view(row, "reference", name)  # noqa: E731
        assert view("torso_pos").tolist() == torso.pos[0].tolist()
        assert view("swing_leg") == (SWING_LABELS.index(leg) if leg else 0)
        expected_swing = swing.pos if swing is not None else np.full(3, np.nan)
        np.testing.assert_array_equal(view("swing_pos"), expected_swing)
        assert view("stance").tolist() == [float(x in stance) for x in FEET]
        assert view("gravity_comp") == gravity
        assert view("normal").tolist() == [normals[x].tolist() for x in FEET]
    # the same dict, one of its arrays replaced between two ticks (not a new dict)
    same = dict(flat)
    torso = TaskReference(pos=(np.zeros(3), np.eye(3)), vel=np.zeros(6), acc=np.zeros(6))
    for normal in (np.array([0.0, 0.0, 1.0]), np.array([0.6, 0.0, 0.8])):
        same["RH"] = normal
        ref = References(stance=FEET, torso=torso, swing_leg=None, swing=None,
                         normals=same, gravity_scale=1.0)
        row = np.full(log.width, np.nan)
        row[columns.columns] = columns.now(ref)
        assert log.view(row, "reference", "normal").tolist() == [same[x].tolist() for x in FEET]


def test_a_blocks_bends_and_margins_are_the_per_state_floats(robot):
    """`LegState.bends_and_margins` of many states (the walk's log, a block at a time) gives
    exactly the floats of `bends` and `reach_margins` state by state."""
    legs = LegState(leg_geometries(robot))
    rng = np.random.default_rng(4)
    q = np.tile(pin.neutral(robot.model), (200, 1))
    q[:, 7:] = rng.uniform(-3.0, 3.0, (200, 12))
    expected = []
    for qi in q:
        bends = legs.bends(qi)
        margins = legs.reach_margins(bends)
        expected.append([x for leg in FEET for x in (bends[leg], margins[leg])])
    assert legs.bends_and_margins(q).tolist() == expected


def test_the_walks_feet_are_copied_only_when_they_are_of_the_logged_state(tmp_path):
    """A tick whose walk computed its feet last at another velocity than the state logged
    (the same q, another v) leaves the row's feet to the block's computation (it used to
    copy those of the other v); the next tick's, at the logged state, is copied. Both
    equal what the block computes from the rows."""
    cfg = load_config_dict({"scenario": "walk", "duration": 0.1, "log": {"writer": "inline"}},
                           "walk_log_feet")
    sim = Simulation(cfg)
    with RunFiles(sim, tmp_path, sim.controller.layout.signals) as files:
        pos = None
        for i in range(2):
            t, ref, out, _, wrench = sim.tick(contacts=False)
            if i == 0:
                q, v = sim.state_at_tick
                sim.scenario.references(t, q, v + 0.1)  # its feet at another v
            files.record(t, ref, out.values, out.tau_joints, wrench)
            pos = files.log.log.slot("feet", "pos").columns
        block = files.log.log._block
        assert np.isnan(block[0, pos]).all() and np.isfinite(block[1, pos]).all()
        files.flush()
        rows, _, _ = files.log.all_rows()
    files.close()
    view = files.log.view
    pos, vel = sim.kinematics.contact_kinematics_of(
        view(rows, "state", "q"), view(rows, "state", "v"), view(rows, "reference", "normal"))
    assert view(rows, "feet", "pos").tolist() == pos.tolist()
    assert view(rows, "feet", "vel").tolist() == vel.tolist()
