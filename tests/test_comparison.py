"""Reading a comparison study from its sweep.csv rows: a study whose runs have not all
ended (a sweep stopped midway) is read from the runs that ended and says it is incomplete
(the report's reading and the plot's title); a run not ended is no failure to hold."""

import csv
import json

from pidexp.analysis import comparison as C
from pidexp.tools.comparison_report import comparison_studies, summary_table

PUSH_SWEEP = {"grid": {"disturbances.0.force": {"magnitude": [20.0, 40.0],
                                                "direction_deg": [0, 90]},
                       "controller.kind": ["hierarchical", "wbqp"]},
              "plot": {"kind": "held_polar", "x": "disturbances.0.force",
                       "facet": "controller.kind", "metrics": ["cone_max_measured"]}}


def _row(kind: str, force: list, status: str, holds: bool = True) -> dict:
    done = status == "complete"
    return {"point": f"{kind}-{force}", "variant": "default",
            "disturbances.0.force": json.dumps(force), "controller.kind": json.dumps(kind),
            "status": status, "holds": int(holds) if done else "",
            "fall": int(not holds) if done else "", "cone_max_measured": 0.5 if done else ""}


def _rows() -> list[dict]:
    rows = []
    for kind in ("hierarchical", "wbqp"):
        rows += [_row(kind, [20.0, 0.0, 0.0], "complete"), _row(kind, [0.0, 20.0, 0.0], "complete"),
                 _row(kind, [0.0, 40.0, 0.0], "complete", holds=kind == "hierarchical")]
    # the paper's 40 N at 0 deg and wbqp's have not run yet
    return rows + [_row(k, [40.0, 0.0, 0.0], "pending") for k in ("hierarchical", "wbqp")]


def test_a_run_not_ended_is_left_out_not_counted_as_a_fall():
    rows = _rows()
    assert C.incomplete(rows) == "incomplete: 6 of 8 runs"
    assert C.incomplete(C.ran(rows)) == ""
    held = {h.direction_deg: h for h in C.held_by_direction(
        C.ran([r for r in rows if "hierarchical" in r["controller.kind"]]),
        "disturbances.0.force")}
    assert held[0.0].held_up_to == 20.0 and held[0.0].first_failure == ""  # 40 N not run
    assert held[90.0].held_up_to == 40.0
    wbqp = {h.direction_deg: h for h in C.held_by_direction(
        C.ran([r for r in rows if "wbqp" in r["controller.kind"]]), "disturbances.0.force")}
    assert wbqp[90.0].held_up_to == 20.0 and wbqp[90.0].first_failure == "falls"
    slid = {**_row("wbqp", [20.0, 0.0, 0.0], "complete", holds=False), "fall": 0,
            "slip_max": 0.0047}
    assert C.why_not(slid) == "a stance foot slides 4.7 mm"
    assert C.why_not(_row("wbqp", [20.0, 0.0, 0.0], "failed")) == "the run failed"


def test_the_report_reads_an_incomplete_study_from_its_runs_done(tmp_path):
    study = tmp_path / "ablations" / "compare_push"
    study.mkdir(parents=True)
    (study / "config.yaml").write_text(json.dumps({"sweep": PUSH_SWEEP}), encoding="utf-8")
    with open(study / "sweep.csv", "w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=list(_rows()[0]))
        writer.writeheader()
        writer.writerows(_rows())
    (found,) = comparison_studies(tmp_path, [study])
    assert found.reading.startswith("The study is incomplete: 6 of 8 runs")
    assert "paper (hierarchical) holds 30 N on average" in found.reading  # (20 + 40) / 2
    assert "wbqp holds 20 N on average" in found.reading
    header, body = found.table
    assert header[1:3] == ["0° [N]", "90° [N]"]
    assert body[0][1:3] == ["20", "40"] and body[1][1:3] == ["20", "20"]


def _walk_row(kind: str, seed: int, phases: int, fall_time: float | None) -> dict:
    return {"point": f"{kind}-{seed}", "variant": "default", "terrain.seed": json.dumps(seed),
            "controller.kind": json.dumps(kind), "status": "complete",
            "holds": int(fall_time is None), "fall": int(fall_time is not None),
            "fall_time": "" if fall_time is None else fall_time, "walk_distance": 2.4,
            "slipping_stance_phases": phases, "slip_max": 0.0132}


def test_a_count_reads_as_a_count_and_one_fall_time_once():
    rows = [_walk_row("hierarchical", 1, 3, None), _walk_row("hierarchical", 2, 2, None),
            _walk_row("joint_pd", 1, 3, 2.3), _walk_row("joint_pd", 2, 3, 2.3)]
    header, body = summary_table("pairs", rows, "terrain.seed", None,
                                 ("walk_distance", "slipping_stance_phases", "slip_max"))
    assert header[2:5] == ["walk_distance [m]", "slipping_stance_phases", "slip_max [mm]"]
    assert body[0][2:5] == ["2.400", "3", "13.200"]  # metres and mm keep 3 decimals
    text = C.read_bars(rows, ("slipping_stance_phases",), "terrain.seed")
    assert "2 of 2 fall at 2.3 s" in text and "2.3-2.3" not in text
    assert "no fall" in text  # the paper's two seeds
