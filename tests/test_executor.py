"""The local process pool (`pidexp.orchestration.executor`): when it forks, and what a
forked worker starts with.

Real runs: a standing push and a walk, each inline, in a forked worker (after the
parent loaded the compiled code) and in a spawned one; their metrics and timeseries
agree exactly apart from the wall-clock timings (every run is deterministic).
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from pathlib import Path

import pandas as pd
import pytest

from pidexp.analysis.metrics import TIMING_COLUMN_SUFFIX, without_timing
from pidexp.config import dump_config, load_config, variant_configs, with_duration
from pidexp.orchestration import executor, interrupt
from pidexp.orchestration.executor import execute_run, open_executor, start_method
from pidexp.orchestration.lock import lock_output

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def forking():
    """Skip where the pool would not fork: not Linux, or a thread an earlier test left
    alive in this process (Dask's offload thread)."""
    if not sys.platform.startswith("linux"):
        pytest.skip("the pool forks on Linux only")
    if threading.active_count() > 1:
        pytest.skip(f"threads alive in this process: {threading.enumerate()}")


def _config(name: str, duration: float):
    cfg = load_config(ROOT / "configs" / name)
    return with_duration(next(iter(variant_configs(cfg).values())), duration)


RUNS = {"push": ("fig04_push.yaml", 0.3), "walk": ("walk_lateral.yaml", 0.6)}


def _result(run_dir: Path) -> tuple[dict, pd.DataFrame]:
    import json

    metrics = without_timing(json.loads((run_dir / "metrics.json").read_text()))
    # the config's digest; not the code's commit, which each process reads for itself
    metrics["identity"] = metrics["identity"]["config_sha256"]
    frame = pd.read_csv(run_dir / "timeseries.csv")
    return metrics, frame[[c for c in frame if not c.endswith(TIMING_COLUMN_SUFFIX)]]


def test_start_method_forks_only_a_single_threaded_process_that_renders_nothing(forking):
    cfg = _config("fig04_push.yaml", 0.1)
    assert start_method([cfg]) == "fork"
    rendering = cfg.model_copy(update={"render": cfg.render.model_copy(update={"enabled": True})})
    assert start_method([cfg, rendering]) == "spawn"  # its OpenGL context was opened here
    done = threading.Event()
    thread = threading.Thread(target=done.wait)
    thread.start()
    try:
        assert start_method([cfg]) == "spawn"  # a thread could hold a lock the child needs
    finally:
        done.set()
        thread.join()


def test_forked_and_spawned_workers_give_the_inline_results(tmp_path, monkeypatch, forking):
    configs = {name: _config(*spec) for name, spec in RUNS.items()}
    assert start_method(list(configs.values())) == "fork"
    for name, cfg in configs.items():
        execute_run(dump_config(cfg), str(tmp_path / "inline" / name))
    with open_executor("local", 2, None, list(configs.values())) as pool:
        futures = [pool.submit(execute_run, dump_config(cfg), str(tmp_path / "fork" / name))
                   for name, cfg in configs.items()]
        statuses = [f.result()["status"] for f in futures]
        pids = {f.result() for f in [pool.submit(os.getpid) for _ in range(4)]}
    assert statuses == ["complete", "complete"]
    assert os.getpid() not in pids
    monkeypatch.setattr(executor, "start_method", lambda configs: "spawn")
    with open_executor("local", 2, None, list(configs.values())) as pool:
        for f in [pool.submit(execute_run, dump_config(cfg), str(tmp_path / "spawn" / name))
                  for name, cfg in configs.items()]:
            f.result()
    for name in configs:
        metrics, frame = _result(tmp_path / "inline" / name)
        assert metrics["status"] == "complete" and len(frame) > 100
        for kind in ("fork", "spawn"):
            other_metrics, other_frame = _result(tmp_path / kind / name)
            assert other_metrics == metrics, (kind, name)
            pd.testing.assert_frame_equal(other_frame, frame, check_exact=True)


def _worker_state(lock_fd: int, lock_path: Path) -> dict:
    try:  # the descriptor's number may be reused by the child (multiprocessing's devnull)
        lock_open = os.fstat(lock_fd).st_ino == os.stat(lock_path).st_ino
    except OSError:
        lock_open = False
    return {"stop": interrupt._active is not None, "lock_open": lock_open,
            "sigint": signal.getsignal(signal.SIGINT) is signal.default_int_handler,
            "sigterm": signal.getsignal(signal.SIGTERM) == signal.SIG_DFL}


def test_a_forked_worker_drops_the_parents_stop_request_handlers_and_lock(tmp_path, forking):
    from pidexp.orchestration import lock

    with lock_output(tmp_path) as path, interrupt.catch_stop_signals():
        (fd,) = lock._held
        assert signal.getsignal(signal.SIGINT) is not signal.default_int_handler
        with open_executor("local", 2, None, [_config("fig04_push.yaml", 0.05)]) as pool:
            state = pool.submit(_worker_state, fd, path).result()
        assert os.fstat(fd).st_ino == os.stat(path).st_ino  # the parent still holds it
    assert state == {"stop": False, "lock_open": False, "sigint": True, "sigterm": True}
