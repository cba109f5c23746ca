"""The scenario registry: a config's ``scenario:`` key -> the class that drives a run.

A scenario is a class built as ``Scenario(cfg, robot, terrain)`` that gives the
initial state (``q0``, ``initial_state()``) and the controller's references each
tick (``references(t, q, v)``); optionally ``columns``, a
`pidexp.log.columns.ScenarioColumns` the scenario keeps current (extra logged columns of
a tick, declared once: the log copies their values each tick), ``BLOCK_COLUMNS`` with ``block_columns(q)`` (extra numeric columns that
are functions of the state: an (n, len(BLOCK_COLUMNS)) array for a block of the log's
states q (n, nq), logged after the tick columns) and ``metrics``: a sequence of ``metric(df, cfg, fell) -> dict`` that
`pidexp.analysis.metrics.compute_metrics` adds to the run's metrics.json (the
walk declares `pidexp.gait.metrics.walking_metrics`), and ``run_metrics()``: what the
scenario itself knows of the run (the walk: the speed its gait planned of the command),
added to metrics.json as the controller's ``run_metrics()`` is, and ``plan_notes()``:
lines the reader should see before the run (`pidexp run` prints them as ``note:``; the
walk: that its gait plans less than the command), and ``tick_feet``: ``(q, v, normals,
pos, vel)`` of its last ``references(t, q, v)`` call, the feet's contact points and their
material points' velocities (4, 3) at that state with those normals (the walk computes
them for its gait): the log copies them when ``q`` and ``v`` are the state it logs
(the same arrays) and ``normals`` the references' (`pidexp.log.recorder.RunFiles.record`),
instead of computing them again.

A scenario registers itself with the decorator::

    @register_scenario("stand")
    class StandScenario: ...

The built-in scenarios live in the top-level ``experiments`` package. `get_scenario`
imports that package on first use (the plugin load), so pidexp's core never
imports ``experiments`` at module level and ``experiments`` may import any of pidexp.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

from pidexp.errors import ExperimentError

BUILTIN_PACKAGE = "experiments"
SCENARIOS: dict[str, type] = {}
"""name -> scenario class, filled by @register_scenario."""

ScenarioMetric = Callable[[Any, Any, bool], dict]
"""``metric(df, cfg, fell) -> {name: value}``: metrics a scenario adds to every run."""

T = TypeVar("T", bound=type)


def register_scenario(name: str) -> Callable[[T], T]:
    """Class decorator: the class runs configs whose ``scenario:`` is `name`."""

    def register(cls: T) -> T:
        if SCENARIOS.get(name, cls) is not cls:
            raise ValueError(f"scenario {name!r} registered twice ({SCENARIOS[name]}, {cls})")
        SCENARIOS[name] = cls
        return cls

    return register


def load_builtin_scenarios() -> None:
    """Import the ``experiments`` package once: its modules register the built-in scenarios."""
    importlib.import_module(BUILTIN_PACKAGE)


def get_scenario(name: str) -> type:
    """The scenario class of `name`; ExperimentError naming the registered ones otherwise."""
    load_builtin_scenarios()
    if name not in SCENARIOS:
        raise ExperimentError(f"scenario: {name!r}: must be one of {sorted(SCENARIOS)}")
    return SCENARIOS[name]


def scenario_metrics(name: str) -> Sequence[ScenarioMetric]:
    """The extra metrics the scenario `name` declares (none for most)."""
    return tuple(getattr(get_scenario(name), "metrics", ()))
