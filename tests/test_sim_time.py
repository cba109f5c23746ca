"""The run's time is its count of physics steps over the rate (`pidexp.sim.world`), not
MuJoCo's running sum of the step: the logged t is exactly k control periods, and a push
declared at a time acts from the physics step that starts then."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pandas as pd
from typer.testing import CliRunner

from pidexp.cli import app
from pidexp.config import load_config_dict
from pidexp.orchestration.runner import Simulation

ONSET = 0.505  # [s] the first tick time at which 0.5 ms steps summed in floats fall short
PUSH = {"start": ONSET, "duration": 0.05, "force": [30.0, -10.0, 0.0]}


def test_mujocos_own_sum_of_the_step_falls_short_of_the_onset():
    """Why the test's onset: MuJoCo's time after the 1010 steps before it is under 0.505 s,
    so a push read from it would start a step late."""
    model = mujoco.MjModel.from_xml_string(
        "<mujoco><option timestep='0.0005'/><worldbody/></mujoco>")
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, nstep=1010)
    assert data.time < ONSET


def test_a_push_acts_from_the_physics_step_starting_at_its_onset():
    cfg = load_config_dict({"duration": 0.6, "disturbances": [PUSH]}, "onset")
    sim = Simulation(cfg)
    world = sim.world
    base = world._body_id("base")
    while world.time < ONSET - 0.01:
        sim.tick()
    applied = {}  # start of each physics step [s] -> the force MuJoCo applied in it
    tau = np.zeros(12)
    while world.time < ONSET + 0.06:
        t = world.time
        world.step(tau, 1, sim.pushes)
        applied[t] = world.data.xfrc_applied[base, :3].copy()
        assert world.data.time == world.time
    steps = sorted(applied)
    assert steps == [k / 2000 for k in range(round(steps[0] * 2000), round(steps[-1] * 2000) + 1)]
    pushed = [t for t in steps if np.any(applied[t] != 0.0)]
    assert pushed[0] == ONSET and pushed[-1] == (1110 - 1) / 2000  # [0.505, 0.555)
    assert len(pushed) == 100
    np.testing.assert_array_equal(applied[ONSET], PUSH["force"])


def test_the_logged_time_is_whole_control_periods_and_the_push_starts_on_its_tick(
        tmp_path: Path, no_figures):
    (tmp_path / "onset.yaml").write_text(
        f"duration: 0.6\ndisturbances: [{{start: {ONSET}, duration: 0.05, "
        "force: [30.0, -10.0, 0.0]}]\n")
    result = CliRunner().invoke(app, ["run", str(tmp_path / "onset.yaml"), "--out",
                                      str(tmp_path / "out")])
    assert result.exit_code == 0, result.output
    rows = pd.read_csv(tmp_path / "out" / "default" / "timeseries.csv")
    t = rows["t"].tolist()
    assert len(t) == 240
    assert t == [k / 400 for k in range(240)]  # control.dt = 2.5 ms: 400 ticks per second
    assert t == [5 * k / 2000 for k in range(240)]  # 5 physics steps per tick
    fx = rows["fext_x"].tolist()
    assert t[202] == ONSET and fx[201] == 0.0 and fx[202] == 30.0  # from its tick on
    assert t[222] == 0.555 and fx[221] == 30.0 and fx[222] == 0.0  # up to its end
    assert rows.loc[rows["t"] >= ONSET, "t"].iloc[0] == ONSET
