"""`pidexp bench --json` prints one JSON object with the keys README.md documents."""

import json

from typer.testing import CliRunner

from pidexp.cli import app

PATHS = ("reference", "fast")
PARTS = ("dynamics", "tasks", "estimate", "qp_build", "qp_solve", "other")


def test_bench_json_keys():
    result = CliRunner().invoke(app, ["bench", "--json", "--ticks", "20", "--loop-duration", "0.05"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert set(data) == {"machine", "ticks", "tick", "loop", "runs_per_minute"}
    assert data["ticks"] == 20
    assert set(data["tick"]) == {"four_feet", "three_feet_swing", "push"}
    for stance in data["tick"].values():
        assert {"stance_feet", "swing_task", "speedup", *PATHS} <= set(stance)
        for path in PATHS:
            assert {"median_us", "p90_us", "qp_status", "parts"} <= set(stance[path])
            assert set(stance[path]["parts"]) == set(PARTS)
            for part in stance[path]["parts"].values():
                assert set(part) == {"median_us", "p90_us"}
    assert data["tick"]["three_feet_swing"]["stance_feet"] == 3
    assert set(data["loop"]) == {"standing_2s", "raised_foot_2s"}
    for paths in data["loop"].values():
        for path in PATHS:
            assert {"realtime_factor", "wall_s", "simulated_s", "status"} <= set(paths[path])
    assert {"runs_per_minute", "wall_s", "experiment"} <= set(data["runs_per_minute"])
