"""The loop's log in memory: the cyclic collector paused while a run's files are open and on
again after, and the tick's reference columns kept current at the references' events."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pidexp.config import load_config, select_variant, with_duration
from pidexp.orchestration.runner import run_variant

ROOT = Path(__file__).resolve().parents[1]


def _push_cfg(seconds: float):
    cfg = select_variant(load_config(ROOT / "configs" / "fig04_push.yaml"), "with_fx")
    return with_duration(cfg, seconds)


def test_a_run_leaves_the_cyclic_collector_as_it_found_it(tmp_path):
    """RunFiles pauses Python's cyclic collector while a run's files are open: on again
    after a run, and after a run whose files cannot be opened."""
    import gc

    from pidexp.log.recorder import RunFiles
    from pidexp.orchestration.runner import Simulation

    assert gc.isenabled()
    result = run_variant(_push_cfg(0.05), tmp_path / "short")
    assert result.status == "complete" and gc.isenabled()
    blocked = tmp_path / "file"
    blocked.write_text("not a folder")
    with pytest.raises(OSError):
        with RunFiles(Simulation(_push_cfg(0.05)), blocked / "run", ()):
            pass
    assert gc.isenabled()


def test_the_reference_columns_follow_every_change_of_the_references():
    """`ReferenceColumns` (the tick's reference values, updated at their events) gives, tick
    by tick, what writing each reference into the row gives: a swing's position and NaN
    after it, the swing leg's code, the stance flags, the gravity share, and the normals of
    a new dict or of a dict whose array was replaced."""
    from pidexp.control.interface import References
    from pidexp.control.tasks import TaskReference
    from pidexp.log.columns import TickLog
    from pidexp.log.runlog import SWING_LABELS, ReferenceColumns, run_groups
    from pidexp.model.robot import FEET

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
