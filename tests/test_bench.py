"""`pidexp bench --json` prints one JSON object with the keys benchmarks/README.md documents.

Real runs, a few ticks: structure and sanity only, never a time.
"""

import json
import math
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from typer.testing import CliRunner

from pidexp import bench, bench_placo, bench_qp
from pidexp.bench_format import format_bench
from pidexp.cli import app
from pidexp.control.fast import tick as kernel
from pidexp.model.robot import FEET, load_pinocchio

ROOT = Path(__file__).resolve().parents[1]
PATHS = ("reference", "fast")
PARTS = ("dynamics", "tasks", "estimate", "qp_build", "qp_solve", "other")
SHORT = ["--ticks", "20", "--loop-duration", "0.05",
         "--sweep-runs", "2", "--sweep-duration", "0.05"]


def _placo_python() -> str | None:
    """A python with placo: $PIDEXP_PLACO_PYTHON, else the venv benchmarks/README.md sets up."""
    for candidate in (os.environ.get(bench_placo.PLACO_ENV), "/opt/placo-venv/bin/python"):
        if candidate and shutil.which(candidate):
            return candidate
    return None


def _positive(x) -> bool:
    return isinstance(x, float) and math.isfinite(x) and x > 0


def test_bench_json_keys(monkeypatch):
    monkeypatch.delenv(bench_placo.PLACO_ENV, raising=False)
    result = CliRunner().invoke(app, ["bench", "--json", *SHORT])
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert set(data) == {"machine", "ticks", "tick", "placo", "scaling", "qp", "loop",
                         "runs_per_minute", "data_path"}
    assert data["ticks"] == 20
    assert set(data["tick"]) == {"four_feet", "three_feet_swing", "push"}
    for stance in data["tick"].values():
        assert {"stance_feet", "swing_task", "speedup", *PATHS} <= set(stance)
        assert "placo" not in stance
        for path in PATHS:
            assert {"median_us", "p90_us", "qp_status", "parts"} <= set(stance[path])
            assert _positive(stance[path]["median_us"])
            assert set(stance[path]["parts"]) == set(PARTS)
            for part in stance[path]["parts"].values():
                assert set(part) == {"median_us", "p90_us"}
    assert data["tick"]["three_feet_swing"]["stance_feet"] == 3
    for stance in data["tick"].values():  # the tick less its timed parts: a number, the
        assert math.isfinite(stance["fast"]["parts"]["other"]["median_us"])  # NaN parts as 0
    for stance in data["tick"].values():  # the baselines' ticks at the same states
        baselines = stance["baselines"]
        assert set(baselines) == {"wbqp", "joint_pd"}
        assert all(_positive(r["median_us"]) for r in baselines.values())
        assert baselines["wbqp"]["qp_status"] == "solved"
        assert set(baselines["wbqp"]["parts"]) == set(PARTS) - {"other"}
        assert baselines["joint_pd"]["parts"] == {} and baselines["joint_pd"]["qp_status"] == "no QP"
    for stance in data["tick"].values():  # the compiled tick's stages, in order
        stages = stance["fast"]["kernel_us"]
        assert list(stages) == list(kernel.STAGES)
        assert all(np.isfinite(x) for x in stages.values())
        assert stages["call"] > 0 and sum(stages.values()) > 0
    # no placo python: skipped, with the note saying how to enable it
    assert set(data["placo"]) == {"skipped"}
    note = data["placo"]["skipped"]
    assert "--placo-python" in note and bench_placo.PLACO_ENV in note
    assert set(data["loop"]) == {"standing_2s", "raised_foot_2s", "walking_3s"}
    for paths in data["loop"].values():
        for path in PATHS:
            assert {"realtime_factor", "wall_s", "simulated_s", "status"} <= set(paths[path])
            assert paths[path]["warmup_s"] == 0.05  # the whole (short) run, untimed, first
    assert {"runs_per_minute", "wall_s", "experiment"} <= set(data["runs_per_minute"])
    qp = data["qp"]  # the contact QP's solvers on the controller's own QPs
    assert set(qp["runs"]) == {*bench_qp.QP_RUNS, "3_feet_swing (one state)"}
    for run in qp["runs"].values():
        assert run["qps"] == 20 and run["reference_accepted"] == 1.0
        assert {"daqp", "piqp", "qpsolvers:daqp"} <= set(run["solvers"])
        for r in run["solvers"].values():
            assert set(r) == {"error"} or {"median_us", "p90_us", "accepted", "tau_err_max",
                                          "force_err_max", "primal_residual_max",
                                          "iterations_median"} == set(r)
        assert run["solvers"]["piqp"]["accepted"] == 1.0
    assert qp["fastest_accepted"] in qp["runs"]["walk"]["solvers"]
    assert set(data["data_path"]) == {"standing", "raised_foot", "walking"}
    for case in data["data_path"].values():  # the data path's numbers, measured in one run
        for key in ("loop_us", "logging_us", "physics_us", "physics_controller_alone_us",
                    "bare_mj_step_us", "loop_over_alone", "physics_over_bare",
                    "loop_realtime_factor", "alone_realtime_factor", "mcap_mb_per_s",
                    "writer_cpu_us", "inline_loop_us", "inline_logging_us"):
            assert _positive(case[key]), key
        assert case["writer"] == "process" and case["writer_wait_us"] >= 0


def test_bench_scaling(monkeypatch):
    monkeypatch.delenv(bench_placo.PLACO_ENV, raising=False)
    result = CliRunner().invoke(app, ["bench", "--json", "--no-loops", "--no-qp", *SHORT])
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert "loop" not in data and "qp" not in data
    tick = data["scaling"]["tick"]
    assert set(tick) == set(bench.SCALING_CASES)
    feet = {name: len(stance) for name, (stance, _) in bench.SCALING_CASES.items()}
    for name, r in tick.items():
        assert r["stance_feet"] == feet[name]
        assert r["tasks"] == 1 + r["swing_task"]
        for path in PATHS:
            assert {"median_us", "p90_us", "qp_status", "parts"} == set(r[path])
            assert set(r[path]["parts"]) == set(PARTS)
            assert _positive(r[path]["median_us"]) and r[path]["p90_us"] >= r[path]["median_us"]
    assert {r["stance_feet"] for r in tick.values()} == {4, 3, 2}
    sweep = data["scaling"]["sweep"]
    assert sweep["runs"] == 2 and sweep["simulated_s"] == 0.05
    assert set(sweep["workers"]) == {"1", "2"}
    for r in sweep["workers"].values():
        assert {"wall_s", "runs_per_minute", "run_wall_s_sum", "statuses", "speedup",
                "load_average_1m"} == set(r)
        assert _positive(r["wall_s"]) and _positive(r["speedup"])
        assert r["statuses"] == ["complete"]
    assert sweep["workers"]["1"]["speedup"] == 1.0


def test_bench_text_notes_placo_skipped(monkeypatch):
    monkeypatch.delenv(bench_placo.PLACO_ENV, raising=False)
    result = CliRunner().invoke(app, ["bench", "--no-loops", "--no-scaling", "--no-qp",
                                      "--ticks", "5"])
    assert result.exit_code == 0, result.output
    assert bench_placo.PLACO_HINT in result.output.splitlines()
    assert "scaling" not in result.output


def test_placo_urdf_is_pidexps_model():
    """The URDF the peer reads builds pidexp's model: same dofs, mass and foot frames."""
    robot = load_pinocchio()
    model = pin.buildModelFromXML(bench_placo.placo_urdf_text(), pin.JointModelFreeFlyer())
    assert (model.nq, model.nv) == (robot.model.nq, robot.model.nv)
    assert [model.names[j] for j in range(model.njoints)] == list(robot.model.names)
    assert math.isclose(sum(i.mass for i in model.inertias), robot.total_mass)
    data, ref = model.createData(), robot.model.createData()
    q = pin.neutral(model)
    pin.framesForwardKinematics(model, data, q)
    pin.framesForwardKinematics(robot.model, ref, q)
    for leg in FEET:
        mine = data.oMf[model.getFrameId(f"{leg}_FOOT_CENTRE")].translation
        theirs = ref.oMf[robot.foot_frames[leg]].translation
        assert max(abs(mine - theirs)) < 1e-12
    assert "<visual>" not in bench_placo.placo_urdf_text()


def test_placo_bad_python_is_an_error_not_a_crash(tmp_path):
    missing = str(tmp_path / "no-python")
    peer = bench_placo.run_placo(missing, {}, 1, 0.6, 0.0025)
    assert set(peer) == {"error"} and missing in peer["error"]
    assert bench_placo._placo_summary(missing, peer) == {"python": missing, "error": peer["error"]}


@pytest.mark.skipif(_placo_python() is None, reason="no python with placo (benchmarks/README.md)")
def test_bench_with_placo_peer(monkeypatch):
    monkeypatch.delenv(bench_placo.PLACO_ENV, raising=False)
    result = CliRunner().invoke(app, ["bench", "--json", "--no-loops", "--no-qp", "--placo-python",
                                      _placo_python(), *SHORT])
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    placo = data["placo"]
    assert "error" not in placo, placo
    assert {"python", "placo_version", "pinocchio_version", "ticks", "cases"} <= set(placo)
    assert set(placo["cases"]) == set(bench_placo.PLACO_STANCES) | {
        f"scaling_{n}" for n in bench.SCALING_CASES}
    for name in bench_placo.PLACO_STANCES:
        r = data["tick"][name]["placo"]
        assert r["success"] is True and _positive(r["median_us"])
    for r in data["scaling"]["tick"].values():
        assert r["placo"]["success"] is True and _positive(r["placo"]["median_us"])
    four = placo["cases"]["four_feet"]
    # the same model and state, and a solve that carries the robot: Newton holds, and
    # standing still on four feet the contact forces carry the weight (~30 kg x 9.81)
    assert four["contacts"] == 4 and four["frame_error_m"] < 1e-9
    assert math.isclose(four["mass_kg"], load_pinocchio().total_mass)
    assert abs(four["weight_carried"] - 1.0) < 0.05
    for r in placo["cases"].values():
        assert r["newton_residual_N"] < 1e-6 and r["tau_base_max_abs"] < 1e-6
    assert placo["cases"]["three_feet_swing"]["contacts"] == 3
    assert placo["cases"]["three_feet_swing"]["swing_task"] is True


def test_peer_script_is_standalone():
    """benchmarks/placo_peer.py runs in a venv of its own: it never imports pidexp."""
    text = Path(bench_placo.PEER_SCRIPT).read_text()
    assert not re.search(r"^\s*(import|from)\s+pidexp", text, re.M)


FIRST_LOOP = """
import json
from pidexp import bench
row = bench.bench_loop(bench.LOOPS["standing_2s"], False, 0.3, warm={warm})
print(json.dumps(row["first_use_while_timed"]))
"""


@pytest.mark.parametrize("warm", [False, True])
def test_a_process_first_loop_is_timed_after_its_first_use_costs(warm):
    """In a fresh process (as `pidexp bench`'s first loop row: reference path, standing),
    the timed run imports no module and loads no compiled code once the untimed warm-up
    ran; without it, the first run does both (what the lead saw as 3212 us of logging
    per tick against 155-190 in the other rows)."""
    out = subprocess.run([sys.executable, "-c", FIRST_LOOP.format(warm=warm)],
                         capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    late = json.loads(out.stdout.splitlines()[-1])
    if warm:
        assert late == {"modules": [], "compiled": []}
    else:
        assert "pidexp.sim.contacts.gather_foot_contacts" in late["compiled"]
        assert any(m.startswith("experiments") for m in late["modules"])


def test_other_below_zero_prints_as_noise_like_a_stage(monkeypatch):
    """`other` is the tick less its timed parts (a difference): below zero it is noise."""
    monkeypatch.delenv(bench_placo.PLACO_ENV, raising=False)
    result = CliRunner().invoke(app, ["bench", "--json", "--no-loops", "--no-scaling",
                                      "--no-qp", "--ticks", "5"])
    data = json.loads(result.output)
    data["tick"]["four_feet"]["fast"]["parts"]["other"]["median_us"] = -1.5
    line = next(x for x in format_bench(data).splitlines()
                if x.split()[:2] == ["four_feet", "fast"])
    assert line.split()[-3:] == ["~0", "(noise)", "skipped"], line


def test_a_timing_difference_reads_as_noise_only_just_below_zero():
    """A part's difference of medians a few us below zero is the timers' noise; one far
    below zero (a part timed twice) is printed as the number it is, not hidden."""
    from pidexp.bench_format import NOISE, NOISE_US, _us

    assert _us(-0.5 * NOISE_US, 12).strip() == NOISE
    assert _us(-10 * NOISE_US, 12).strip() == f"{-10 * NOISE_US:.1f}"
    assert _us(float("nan"), 12).strip() == "in tasks"
    assert _us(3.25, 12).strip() == "3.2"
