"""A run whose tick log would not fit: refused before it starts, in one line naming
--duration / --workers; the estimate follows the run's ticks and row width."""

from __future__ import annotations

import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from pidexp.config import load_config
from pidexp.log.columns import Group, Signal, TickLog
from pidexp.config.variants import with_duration
from pidexp.orchestration.memory import ROW_FACTOR, available_bytes, peak_bytes, row_width
from pidexp.orchestration.runner import Simulation

ROOT = Path(__file__).resolve().parents[1]
FIG07 = ROOT / "configs" / "fig07_hierarchical_push.yaml"
LONGEST = 3600.0  # [s] the longest --duration a config accepts


def test_estimate_grows_with_the_ticks_by_the_row():
    cfg = load_config(FIG07)
    sim = Simulation(cfg)
    width = row_width(sim, sim.controller.layout.signals)
    assert width > 200  # (287 on fig07: q, v, feet, contacts, references, controller)
    longer = Simulation(with_duration(cfg, 2 * cfg.duration))
    assert longer.ticks == 2 * sim.ticks
    grown = peak_bytes(longer) - peak_bytes(sim)
    assert abs(grown - ROW_FACTOR * 8 * width * sim.ticks) <= 1


def runs_too_many() -> int:
    """More runs of the longest stand than fit in the available memory at once."""
    available = available_bytes()
    assert available is not None
    sim = Simulation(with_duration(load_config(FIG07), LONGEST))
    return math.ceil(available / peak_bytes(sim)) + 1


def assert_refused(done, out: Path) -> None:
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), done.stderr
    assert "--duration" in lines[0] and "--workers" in lines[0] and "GB" in lines[0]
    assert not out.exists()  # nothing started, nothing written


def test_cli_refuses_runs_that_do_not_fit_at_once(tmp_path):
    runs = runs_too_many()
    variants = "".join(f"  m{i}: {{controller: {{mu: {0.5 + 0.01 * i}}}}}\n"
                       for i in range(runs))
    config = tmp_path / "long.yaml"
    config.write_text("description: a long stand\nduration: 5.0\nexpect:\n"
                      "  - {metric: fall, variant: m0, op: '==', value: 0}\n"
                      f"variants:\n{variants}")
    out = tmp_path / "out"
    t0 = time.monotonic()
    done = subprocess.run(
        [sys.executable, "-m", "pidexp.cli", "run", str(config), "--duration", str(LONGEST),
         "--workers", str(runs), "--out", str(out)],
        cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert_refused(done, out)
    assert time.monotonic() - t0 < 30 + 5 * runs  # the plan's checks only, no simulation


def test_cli_refuses_a_sweep_that_does_not_fit_at_once(tmp_path):
    runs = runs_too_many()
    out = tmp_path / "sweep"
    values = ",".join(f"{0.5 + 0.01 * i:g}" for i in range(runs))
    done = subprocess.run(
        [sys.executable, "-m", "pidexp.cli", "sweep", str(FIG07), "--grid",
         f"controller.mu={values}", "--duration", str(LONGEST), "--workers", str(runs),
         "--out", str(out)], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert_refused(done, out)


def test_tick_log_in_one_array_keeps_what_blocks_kept():
    """The run's rows in one preallocated array (no copy at the end) are the rows the
    block copies held, also past its capacity, and the sinks saw the same blocks."""
    groups = [Group("g", (Signal("x", (3,), "", "a vector"), Signal("y", (), "", "a number")))]
    seen = {0: [], 10: [], 25: []}
    logs = {c: TickLog(groups, block_ticks=4, capacity=c,
                       sinks=[lambda rows, first, c=c: seen[c].append((first, rows.copy()))])
            for c in seen}
    rng = np.random.default_rng(3)
    for tick in range(17):
        values = rng.normal(size=4)
        for log in logs.values():
            log.next_row()[:] = values
        if tick == 9:  # the log read mid-run, then filled on
            for log in logs.values():
                log.flush()
                assert log.columns().shape == (10, 4)
    for log in logs.values():
        log.flush()
    full = logs[0].columns()
    assert full.shape == (17, 4) and np.isfinite(full).all()
    for c in (10, 25):
        np.testing.assert_array_equal(logs[c].columns(), full)
        assert [f for f, _ in seen[c]] == [f for f, _ in seen[0]]
        for (_, a), (_, b) in zip(seen[c], seen[0]):
            np.testing.assert_array_equal(a, b)
