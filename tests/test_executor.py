"""The local process pool (`pidexp.orchestration.executor`): when it forks, and what a
forked worker starts with; after a stop no run starts there, nor on a Dask worker.

Real runs: a standing push and a walk, each inline, in a forked worker (after the
parent loaded the compiled code) and in a spawned one; their metrics and timeseries
agree exactly apart from the wall-clock timings (every run is deterministic).
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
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
    handlers = {signal.getsignal(s) for s in interrupt.STOP_SIGNALS}
    return {"stop": interrupt._active is not None, "lock_open": lock_open,
            "handlers": sorted(getattr(h, "__qualname__", repr(h)) for h in handlers)}


def test_a_forked_worker_drops_the_parents_stop_request_handlers_and_lock(tmp_path, forking):
    from pidexp.orchestration import lock

    with lock_output(tmp_path) as path, interrupt.catch_stop_signals():
        (fd,) = lock._held
        assert signal.getsignal(signal.SIGINT) is not signal.default_int_handler
        with open_executor("local", 2, None, [_config("fig04_push.yaml", 0.05)]) as pool:
            state = pool.submit(_worker_state, fd, path).result()
        assert os.fstat(fd).st_ino == os.stat(path).st_ino  # the parent still holds it
    # not the parent's handlers: the worker's own, which record a stop between runs
    assert state == {"stop": False, "lock_open": False,
                     "handlers": ["_start_worker.<locals>.handler"]}


@pytest.mark.parametrize("method", ["fork", "spawn"])
def test_after_a_stop_a_worker_starts_no_run(tmp_path, monkeypatch, method, forking):
    """A stop in the parent sets the pool's shared flag at once (from its signal handler);
    a job a worker takes after it (one already handed to it, which cannot be cancelled)
    starts no run: `not started`, its folder never made. So does a stop signal a worker
    receives between runs. Both kinds of worker share the flag."""
    monkeypatch.setattr(executor, "start_method", lambda configs: method)
    cfg = _config("fig04_push.yaml", 0.05)
    text = dump_config(cfg)
    with interrupt.catch_stop_signals() as stop:
        with open_executor("local", 1, None, [cfg], stop) as pool:  # 1: the local pool
            assert pool is None  # runs inline: no pool, nothing to refuse
        with open_executor("local", 2, None, [cfg], stop) as pool:
            assert pool.submit(execute_run, text, str(tmp_path / "before")).result()[
                "status"] == "complete"
            worker = pool.submit(os.getpid).result()
            os.kill(worker, signal.SIGINT)  # a worker between runs: recorded, not killed
            deadline = time.monotonic() + 30
            while pool.submit(executor._flag_value).result() != signal.SIGINT:
                assert time.monotonic() < deadline
            assert not stop.requested  # the worker's signal is not the parent's
        with open_executor("local", 2, None, [cfg], stop) as pool:
            assert pool.submit(os.getpid).result()
            os.kill(os.getpid(), signal.SIGTERM)  # the parent's stop
            assert stop.signum == signal.SIGTERM
            assert pool.submit(execute_run, text, str(tmp_path / "after")).result() == {
                "status": "not started", "reason": "SIGTERM before it started"}
    assert (tmp_path / "before" / "metrics.json").is_file()
    assert not (tmp_path / "after").exists()


def test_the_pool_starts_no_more_workers_than_runs(forking):
    """`--workers 1000` for two runs forked 1000 processes (23 s of system time)."""
    configs = [_config("fig04_push.yaml", 0.05)] * 2
    with open_executor("local", 1000, None, configs) as pool:
        pids = {f.result() for f in [pool.submit(os.getpid) for _ in range(40)]}
        started = len(pool.pool._processes)
    assert started == 2 and len(pids) <= 2, (started, pids)


def test_after_a_stop_a_dask_worker_starts_no_run_and_ends_the_one_running(tmp_path):
    """Dask's workers share no memory: once the pool's stop (its Dask Variable) is set, a
    job a worker already holds starts no run (`not started`, its folder never made), and
    the run in progress reads it within `POLL_S` and ends interrupted."""
    distributed = pytest.importorskip("distributed")
    from pidexp.orchestration.executor import run_metrics

    text = dump_config(_config("fig04_push.yaml", 6.0))
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        with open_executor("dask", 1, cluster.scheduler_address) as pool:
            running = pool.submit(execute_run, text, str(tmp_path / "running"))
            taken = pool.submit(execute_run, text, str(tmp_path / "taken"))
            csv = tmp_path / "running" / "timeseries.csv"
            deadline = time.monotonic() + 60
            while not (csv.is_file() and csv.stat().st_size > 0):
                assert time.monotonic() < deadline and not running.done()
                time.sleep(0.02)
            pool.stop(signal.SIGINT, [running, taken])
            stopped, refused = run_metrics(running), run_metrics(taken)
    assert stopped["status"] == "interrupted", stopped
    assert stopped["reason"].startswith("SIGINT at t = ") and stopped["t_end"] < 6.0
    assert refused == {"status": "not started", "reason": "SIGINT before it started"}
    assert not (tmp_path / "taken").exists()
