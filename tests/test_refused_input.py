"""Bad input is refused cleanly: one line, exit 2, nothing written; mutated configs run or
are refused, never a traceback. Short runs (0.05-0.5 s simulated), figures stubbed."""

from __future__ import annotations

import copy
import json
import tempfile
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from _trees import mutate
from _run_checks import invoke, assert_clean_refusal, all_paths, assert_logs_agree


# ----------------------------------------------------------------------------- bad input

GOOD_VARIANTS = "duration: 0.5\nvariants: {a: {}, b: {controller: {mu: 0.5}}}\n"

BAD_INPUT = [
    # (file text or None for no file, extra args, fragments of the one error line)
    ("controler: {mu: 1}\n", [], ["controler", "unknown key", "did you mean 'controller'?"]),
    ("duration: fast\n", [], ["duration", "'fast'", "must be a number"]),
    ("controller: {use_fext_hat: 1}\n", [], ["controller.use_fext_hat", "true or false"]),
    ("disturbances: [{duration: 1.0}]\n", [], ["disturbances.0.start", "missing: required key"]),
    ("sim: {dt: 0}\n", [], ["sim.dt", "0", "must be > 0"]),
    ("control: {dt: -0.0025}\n", [], ["control.dt", "-0.0025", "must be > 0"]),
    ("control: {dt: 0.0012}\n", [], ["control.dt", "0.0012", "whole multiple of sim.dt"]),
    ("sim: {dt: 1.0e-12}\n", [], ["sim.dt", "1e-12", "must be >= control.dt / 10000"]),
    ("duration: 0.001\n", [], ["duration", "0.001", "at least one control period"]),
    ("sim: {friction: 0}\n", [], ["sim.friction", "0", "must be > 0"]),
    ("sim: {friction: -0.5}\n", [], ["sim.friction", "-0.5", "must be > 0"]),
    ("controller: {swing: {stiffness: [[1, 2, 0], [2, 1, 0], [0, 0, 1]]}}\n", [],
     ["controller.swing.stiffness", "negative eigenvalue"]),
    ("controller: {swing: {damping: [[1, 0, 0], [0.5, 1, 0], [0, 0, 1]]}}\n", [],
     ["controller.swing.damping", "not symmetric"]),
    ("controller: {torso: {damping: [1, 1, -1, 1, 1, 1]}}\n", [],
     ["controller.torso.damping", "non-negative"]),
    ("duration: 1.0\ndisturbances: [{start: 1.5, duration: 0.1}]\n", [],
     ["disturbances.0.start", "1.5", "must be < duration (1.0)"]),
    ("terrain: {kind: slope, slope_deg: 90}\n", [], ["terrain.slope_deg", "90", "must be < 90"]),
    ("controller: {gravity_comp: {start: 1.2}}\n", [],
     ["controller.gravity_comp.start", "1.2", "must be <= 1"]),
    ("controller: {gravity_comp: {end: -0.1}}\n", [],
     ["controller.gravity_comp.end", "-0.1", "must be >= 0"]),
    (None, [], ["bad.yaml", "no such file"]),
    ("", [], ["empty"]),
    ("sim: {dt: [\n", [], ["not valid YAML"]),
    ("- 1\n- 2\n", [], ["top level is list"]),
    ("just text\n", [], ["top level is str"]),
    ("sim: {dt: .nan}\n", [], ["sim.dt", "nan", "finite"]),
    ("controller: {mu: .inf}\n", [], ["controller.mu", "inf", "finite"]),
    ("scenario: fly\n", [], ["scenario", "'fly'", "must be one of ['stand', 'walk']"]),
    ("disturbances: [{start: 0.1, duration: 0.1, body: head}]\n", [],
     ["disturbances.0.body", "'head'", "must be a robot body", "LF_SHANK"]),
    ("controller: {solver: no_such_solver}\n", [], ["controller.solver", "'no_such_solver'", "daqp"]),
    (GOOD_VARIANTS, ["--variant", "c"], ["no variant 'c'", "available: a, b"]),
    (GOOD_VARIANTS, ["--set", "controller.muu=1"], ["controller.muu", "did you mean 'mu'?"]),
    (GOOD_VARIANTS, ["--set", "contrller.mu=1"], ["contrller", "did you mean 'controller'?"]),
    (GOOD_VARIANTS, ["--set", "controller.mu=[1,"], ["--set controller.mu", "not valid YAML"]),
    (GOOD_VARIANTS, ["--set", "controller.mu=fast"], ["controller.mu", "'fast'", "a number"]),
    (GOOD_VARIANTS, ["--set", "variants.b.sim.dt=-1"], ["variants.b.sim.dt", "must be > 0"]),
]


@pytest.mark.parametrize("text, args, fragments", BAD_INPUT,
                         ids=[f"{i}-{c[2][0][:30]}" for i, c in enumerate(BAD_INPUT)])
def test_bad_input_is_one_line_exit_2_and_writes_nothing(tmp_path, monkeypatch, text, args,
                                                         fragments):
    monkeypatch.chdir(tmp_path)
    if text is not None:
        (tmp_path / "bad.yaml").write_text(text)
    before = all_paths(tmp_path)
    result = invoke("run", "bad.yaml", "--out", tmp_path / "out", *args)
    file_named = [] if args else ["bad.yaml"]  # --set / --variant errors name the option
    assert_clean_refusal(result, *file_named, *fragments)
    assert all_paths(tmp_path) == before  # no result folder, not even an empty one


# Mutations keep numbers small so that a config that is valid also runs quickly.
small_junk = st.one_of(
    st.none(), st.booleans(), st.integers(-3, 30), st.floats(-1e3, 1e3),
    st.sampled_from([0.0, -1.0, 1e-9, 1e9, float("nan"), float("inf"), 90.0, 0.0005]),
    st.text(max_size=6), st.lists(st.floats(-100, 100), max_size=7),
    st.lists(st.lists(st.integers(-3, 3), min_size=3, max_size=3), min_size=3, max_size=3),
    st.dictionaries(st.text(max_size=4), st.integers(0, 3), max_size=2),
)

MUTATED_BASE = {
    "description": "mutated",
    "duration": 0.05,
    "terrain": {"kind": "blocks", "seed": 1,
                "blocks": {"count": 2, "height": [0.01, 0.02], "size": [0.1, 0.2],
                           "region": [1.0, 2.0, -0.5, 0.5]}},
    "controller": {"mu": 0.6, "friction_margin": 0.1, "pyramid": "outer",
                   "torso": {"stiffness": [1500, 1500, 2000, 400, 400, 300],
                             "damping": [150, 150, 180, 40, 40, 30]},
                   "gravity_comp": {"start": 0.5, "end": 1.0, "t_start": 0.0, "t_end": 0.04},
                   "model": {"mass_scale": 1.1, "com_offset": [0.01, 0, 0]}},
    "stance": {"swing_leg": "LF", "swing_start": 1.0, "swing_time": 0.5},
    "disturbances": [{"start": 0.0, "duration": 0.03, "force": [0, 30, 0], "body": "base"}],
    "expect": [{"metric": "fall", "variant": "a", "op": "==", "value": 0.0}],
    "variants": {"a": {}, "b": {"controller": {"use_fext_hat": False}}},
}


@settings(max_examples=40, deadline=None, database=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(st.data())
def test_mutated_configs_run_or_are_refused_never_a_traceback(no_figures, data):
    config = copy.deepcopy(MUTATED_BASE)
    mutate(config, data, small_junk, steps=3, key_size=6)
    with tempfile.TemporaryDirectory() as tmp:
        path, out = Path(tmp) / "mutated.yaml", Path(tmp) / "out"
        path.write_text(yaml.safe_dump(config))
        result = invoke("run", path, "--out", out, "--duration", "0.05")
        assert result.exception is None or isinstance(result.exception, SystemExit), (
            f"traceback for {config}: {result.exception!r}"
        )
        event(f"exit {result.exit_code}")
        if result.exit_code == 2:
            assert_clean_refusal(result)
            assert not out.exists()
            return
        assert result.exit_code in (0, 1), result.output
        variant_dirs = [d for d in out.iterdir() if d.is_dir()]
        assert variant_dirs
        for d in variant_dirs:
            metrics = json.loads((d / "metrics.json").read_text())
            assert metrics["status"] in ("complete", "failed"), metrics["status"]
            assert_logs_agree(d, metrics["ticks"])
