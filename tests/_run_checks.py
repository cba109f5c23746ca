"""Helpers of the run reliability tests (test_refused_input, test_run_faults, test_run_signals,
test_reproducibility): the CLI, a clean refusal, the logs agreeing."""

from __future__ import annotations

import csv
import json
from pathlib import Path

from mcap.reader import make_reader
from typer.testing import CliRunner

from pidexp.cli import app


RUNNER = CliRunner()


def invoke(*args):
    return RUNNER.invoke(app, [str(a) for a in args])




def assert_clean_refusal(result, *fragments):
    """Exit 2, one line ``error: ...`` on stderr containing every fragment, no traceback."""
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    assert result.exit_code == 2, (result.exit_code, result.output)
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert "Traceback" not in result.output
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])


def all_paths(root: Path) -> set[Path]:
    return set(root.rglob("*"))


def csv_rows(path: Path) -> list[list[str]]:
    with open(path, newline="") as f:
        return list(csv.reader(f))


def state_messages(mcap_path: Path) -> list[dict]:
    """The /tick messages' time and state, read with mcap's own reader (which needs the
    summary)."""
    with open(mcap_path, "rb") as f:
        reader = make_reader(f)
        assert reader.get_summary() is not None, "MCAP not finalised"
        ticks = [json.loads(m.data) for _, ch, m in reader.iter_messages() if ch.topic == "/tick"]
    return [{"t": tick["t"], "q": tick["q"], "v": tick["v"]} for tick in ticks]


def assert_logs_agree(run_dir: Path, ticks: int) -> None:
    """CSV rows = MCAP /tick messages = metrics ticks, every logged state finite (a
    non-finite value would be left out of the message)."""
    rows = csv_rows(run_dir / "timeseries.csv")
    states = state_messages(run_dir / "run.mcap")
    assert len(rows) - 1 == len(states) == ticks > 0
    t_col = rows[0].index("t")
    assert [float(r[t_col]) for r in rows[1:]] == [s["t"] for s in states]
    for s in states:
        assert len(s["q"]) == 19 and len(s["v"]) == 18
