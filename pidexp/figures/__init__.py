"""Paper-style figures, re-drawn from each variant's ``timeseries.csv``.

`registry` holds `FIGURES` (filled by the ``@figure(name)`` decorator) and
`plot_experiment`; `panels` the shared panels and styles; one module per family of
figures: `timeseries` (Fig. 4 and the generic one), `standing` (Figs. 5-8), `slope`
(Figs. 10, 11a), `walking` (Figs. 9, 11b); `sweep` draws a study's plot. The imports
below load every figure module, so `FIGURES` is complete once this package is imported.
"""

import matplotlib

matplotlib.use("Agg")  # headless, before any figure module imports pyplot

from pidexp.figures import (  # noqa: E402,F401 (each module registers its figures)
    slope,
    standing,
    sweep,
    timeseries,
    walking,
)
from pidexp.figures.registry import FIGURES, SNAPSHOT_FIGURES, figure, plot_experiment  # noqa: E402

__all__ = ["FIGURES", "SNAPSHOT_FIGURES", "figure", "plot_experiment"]
