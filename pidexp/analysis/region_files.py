"""Region lines as files: a claim map's ``regions.json`` (written by
`pidexp.orchestration.claim_map`) and the ``regions`` of its figure's verdict.json.

Maps live in ``<results>/ablations/<map>/`` and figures in ``<results>/<figure>/`` (both
the default output folders), so a figure finds its maps' regions beside it and a map
finds its figure's verdict. Reading them needs neither MuJoCo nor matplotlib
(`pidexp check` stays light).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from pidexp.io import write_json_atomic

REGIONS_JSON = "regions.json"
MAPS_FOLDER = "ablations"


def regions_for(results: str | Path, figure: str) -> list[dict[str, Any]]:
    """The region lines of every map of `figure` under ``<results>/ablations/``: one entry
    per slice with its map, the map's plot (relative to `results`) and its commit."""
    results = Path(results)
    out = []
    for path in sorted((results / MAPS_FOLDER).glob(f"*/{REGIONS_JSON}")):
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        if not isinstance(data, dict) or data.get("figure") != figure:
            continue
        plot = data.get("plot")
        plot = (path.parent / plot).relative_to(results).as_posix() if plot else None
        for s in data.get("slices", []):
            out.append({"map": data.get("map"), "slice": s.get("slice"), "line": s.get("line"),
                        "plot": plot, "computed_on": data.get("computed_on")})
    return out


def attach_regions(verdict_path: str | Path, entries: list[dict[str, Any]]) -> Path:
    """Rewrite a figure's verdict.json with these region lines under ``regions``."""
    data = json.loads(Path(verdict_path).read_text(encoding="utf-8"))
    data.pop("regions", None)
    if entries:
        data["regions"] = entries
    return write_json_atomic(verdict_path, data)
