"""Where runs execute: inline, a local process pool, or a Dask cluster.

`open_executor` yields None (run inline, in this process) or a pool with
``submit(fn, *args) -> future``, ``first_done(futures, timeout)`` and ``stop(signum,
futures)`` (`_LocalPool`).
`execute_run` is what a worker runs; `run_metrics` reads its future (a worker's
exception fails that run only). `pidexp run --workers` and `pidexp sweep` share them.

The local pool forks its workers from this process (`start_method`): they begin with its
modules imported and numba's compiled code loaded (`load_compiled`), where a spawned
worker imports everything again (~4 s of CPU) and loads numba's cache (2-4 s) before its
first run. A fork copies the process, so it is used only where that is safe: on Linux,
with no other Python thread alive (a progress bar's, which could hold a lock) and no
config that renders (its OpenGL context was opened here to check it). Elsewhere the
pool spawns. Forked workers drop the parent's stop request and locks
(`pidexp.orchestration.interrupt`, `pidexp.orchestration.lock`); a run in either kind of
worker gives the same results as inline (tests/test_executor.py).

After a stop no run starts. The pool hands a few jobs ahead to its workers, and those can
no longer be cancelled; so the local pool shares a stop flag with its workers (shared
memory, inherited by a forked worker, handed to a spawned one at its start): the parent's
signal handler sets it (`open_executor`'s `stop`), and so does a stop signal a worker
receives between runs (`_start_worker`). `execute_run` reads it before it starts a run and,
when set, returns `not_started` without touching the run's folder. Dask's workers share no
memory with this process: there the stop is a Dask `Variable` of the pool's (0 until the
sweep's loop, which wakes every `POLL_S`, sets the signal number): `execute_run` reads it
before it starts a run (a run a worker had already taken does not start either) and, while
a run is in progress, every `POLL_S` (`interrupt.stop_from_outside`): that run ends as an
interrupted one. The local Dask cluster's processes ignore the stop signals (a Ctrl-C to
the process group used to kill them, and `pidexp sweep` then waited for their runs
forever); a stop while that cluster starts (a few seconds) is ignored.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any, Optional

from pidexp.analysis.metrics import load_metrics
from pidexp.config import ExperimentConfig, load_config_dict, parse_yaml
from pidexp.errors import ExperimentError
from pidexp.orchestration import runner
from pidexp.orchestration.interrupt import STOP_SIGNALS, StopRequest, stop_from_outside
from pidexp.sim.mjwarnings import mujoco_messages

BACKENDS = ("local", "dask")
SINGLE_THREAD = {k: "1" for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}
"""One BLAS thread per spawned worker: `--workers N` runs N processes, not N times the
cores. (A forked worker keeps this process's BLAS, as an inline run does; pidexp's
matrices are too small for BLAS to use its threads.)"""


POLL_S = 0.25  # [s] how often the sweep's loop and a Dask run look for a stop
NOT_STARTED = "not started"  # the status `execute_run` returns for a run a stop refused
_stop_flag: Any = None  # in a local pool's worker: the pool's shared stop flag (a signal number)


def _start_worker(flag: Any) -> None:
    """A local pool worker's start: keep the pool's stop flag, and make a stop signal that
    arrives between runs set it (a run catches the signals itself, `runner.run_variant`),
    rather than kill the worker."""
    global _stop_flag
    _stop_flag = flag

    def handler(signum: int, frame: object) -> None:
        flag.value = signum

    for s in STOP_SIGNALS:
        signal.signal(s, handler)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)  # blocked while it started


def _flag_value() -> int:
    """The stop flag as this worker sees it (0: no stop); for tests."""
    return _stop_flag.value if _stop_flag is not None else 0


def not_started(signum: int) -> dict[str, Any]:
    """What `execute_run` returns for a run it refused to start after the stop `signum`."""
    return {"status": NOT_STARTED,
            "reason": f"{signal.Signals(signum).name} before it started"}


def execute_run(config_text: str, run_dir: str,
                dask_stop: Optional[str] = None) -> dict[str, Any]:
    """Simulate one run in this process (a pool or Dask worker); returns its metrics, or
    `not_started` (nothing written) when the pool was stopped before it began. `dask_stop`:
    the name of a Dask pool's stop `Variable` (module docstring)."""
    if _stop_flag is not None and _stop_flag.value:
        return not_started(_stop_flag.value)
    poll = _dask_poll(dask_stop) if dask_stop else None
    signum = poll() if poll is not None else 0
    if signum:
        return not_started(signum)
    cfg = load_config_dict(parse_yaml(config_text, run_dir), run_dir)
    with stop_from_outside(poll, POLL_S) if poll else contextlib.nullcontext():
        result = runner.run_variant(cfg, Path(run_dir))
    return load_metrics(result.run_dir)


def _dask_poll(name: str) -> Callable[[], int]:
    """What reads a Dask pool's stop `Variable` `name` from a task (0: no stop, nor when
    the scheduler does not answer within a second)."""
    from distributed import Variable, get_client

    variable = Variable(name, client=get_client())

    def poll() -> int:
        try:
            return int(variable.get(timeout=1.0))
        except Exception:  # noqa: BLE001 (no answer: carry on, as without the variable)
            return 0

    return poll


def run_metrics(future: Any) -> dict[str, Any]:
    """The metrics of a finished `execute_run` future; a worker's exception (a crash, a
    lost Dask worker) is that run's failure, with the exception as its reason."""
    try:
        return future.result()
    except Exception as exc:  # noqa: BLE001 (a worker's error fails its run only)
        return {"status": "failed", "reason": " ".join(f"{exc!r}".split())}


def start_method(configs: Sequence[ExperimentConfig]) -> str:
    """``fork`` where forking this process is safe (module docstring), else ``spawn``."""
    if not sys.platform.startswith("linux") or threading.active_count() > 1:
        return "spawn"
    return "spawn" if any(cfg.render.enabled for cfg in configs) else "fork"


def load_compiled(configs: Sequence[ExperimentConfig]) -> None:
    """Load numba's compiled code for these runs into this process, before it forks its
    workers: one control tick of a throwaway `runner.Simulation` for each kind of run
    (controller kind and scenario). What a run loads later (the log's block writes) each
    worker loads itself. A config that cannot tick is left to fail in its run, with the
    reason there."""
    kinds: dict[tuple[str, str], ExperimentConfig] = {}
    for cfg in configs:
        kinds.setdefault((cfg.controller.kind, cfg.scenario), cfg)
    for cfg in kinds.values():
        with contextlib.suppress(Exception), mujoco_messages():
            runner.Simulation(cfg).tick()


@contextlib.contextmanager
def open_executor(backend: str, workers: int, scheduler: Optional[str],
                  configs: Sequence[ExperimentConfig] = (),
                  stop: Optional[StopRequest] = None) -> Iterator[Any]:
    """A pool for `backend` (`--workers` processes, or a Dask client), or None for one local
    worker (run inline). `configs`: the runs the pool is for (the local pool's
    `start_method` and `load_compiled`); `stop`: the caller's stop request, which sets the
    local pool's stop flag (module docstring). No more workers than `configs`, when given
    (a fork pool forks them all at its first job: ``--workers 1000`` forked 1000)."""
    if configs:
        workers = min(workers, max(len(configs), 2))  # (2: a pool for one run is asked for)
    if backend == "dask":
        try:
            from distributed import Client
        except ImportError:
            raise ExperimentError(
                "--backend dask needs the dask extra: python -m pip install -e '.[dask]'"
            ) from None
        try:
            if scheduler:
                client = Client(scheduler, timeout=30)
            else:  # its processes start ignoring the stop signals: a Ctrl-C to the group
                # killed them (and this process then waited for their runs forever)
                handlers = {s: signal.signal(s, signal.SIG_IGN) for s in STOP_SIGNALS}
                try:
                    client = Client(n_workers=workers, threads_per_worker=1,
                                    silence_logs=logging.ERROR)  # not a cancelled run's
                finally:
                    for s, handler in handlers.items():
                        signal.signal(s, handler)
        except (OSError, TimeoutError) as exc:
            raise ExperimentError(f"--scheduler {scheduler}: cannot connect: {exc}") from None
        with client:
            yield _DaskPool(client)
        return
    if workers <= 1:
        yield None
        return
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    method = start_method(configs)
    if method == "fork":
        load_compiled(configs)
    context = multiprocessing.get_context(method)
    flag = context.Value("i", 0, lock=False)  # a signal number once stopped; set in a handler
    forget = stop.on_stop(lambda signum: setattr(flag, "value", signum)) if stop else None
    saved = {k: os.environ.get(k) for k in SINGLE_THREAD}
    os.environ.update(SINGLE_THREAD)  # read by each spawned worker's BLAS at import
    pool = ProcessPoolExecutor(workers, mp_context=context, initializer=_start_worker,
                               initargs=(flag,))
    # every worker starts now (a fork pool forks them all at its first job, while this
    # process has one thread: the pool's own starts after the forks; a spawn pool one per
    # job while none is idle), with the stop signals blocked: one that arrives while a
    # worker imports waits for `_start_worker`'s handlers (and this process gets it after)
    blocked = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
    try:
        for _ in range(1 if method == "fork" else workers):
            pool.submit(os.getpid)
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
    try:
        yield _LocalPool(pool)
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
        if forget is not None:
            forget()
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


class _LocalPool:
    """``submit(fn, *args)``; ``first_done(futures, timeout)``: a finished one, or None
    after `timeout` [s]; ``stop(signum, futures)``: no run of them starts (the stop flag
    did it already: the jobs not handed to a worker are cancelled)."""

    def __init__(self, pool: Any):
        self.pool = pool

    def submit(self, fn: Callable, *args: Any) -> Any:
        return self.pool.submit(fn, *args)

    def first_done(self, futures: Sequence, timeout: float) -> Any:
        from concurrent.futures import FIRST_COMPLETED, wait

        return next(iter(wait(futures, timeout, FIRST_COMPLETED).done), None)

    def stop(self, signum: int, futures: Sequence) -> None:
        for f in futures:
            f.cancel()


class _DaskPool:
    """As `_LocalPool`; `submit`'s `fn` takes ``dask_stop`` (`execute_run`): the name of
    the pool's stop `Variable`, which `stop` sets (the runs return at once or end
    interrupted: none is cancelled, each says what it did)."""

    def __init__(self, client: Any):
        import uuid

        from distributed import Variable

        self.client, self.name = client, f"pidexp-stop-{uuid.uuid4().hex}"
        self._stop = Variable(self.name, client=client)
        self._stop.set(0)
        self._stopped = False

    def submit(self, fn: Callable, *args: Any) -> Any:
        return self.client.submit(fn, *args, dask_stop=self.name, pure=False)

    def first_done(self, futures: Sequence, timeout: float) -> Any:
        from distributed import wait

        try:
            return next(iter(wait(list(futures), timeout, "FIRST_COMPLETED").done), None)
        except TimeoutError:
            return None

    def stop(self, signum: int, futures: Sequence) -> None:
        if not self._stopped:
            self._stop.set(signum)
            self._stopped = True
