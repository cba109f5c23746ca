"""Fixtures shared by the test modules."""

from pathlib import Path

import pytest

from pidexp import figures


@pytest.fixture
def no_figures(monkeypatch):
    """plot_experiment writes a placeholder instead of drawing (seconds per run)."""

    def placeholder(exp_dir, cfg, variant_dirs, verdict=None):
        path = Path(exp_dir) / f"{cfg.name}.png"
        path.write_bytes(b"")
        return path

    monkeypatch.setattr(figures, "plot_experiment", placeholder)
