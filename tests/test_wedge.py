"""A stance foot wedged against a block's face (pidexp.gait.wedge): the watch tells a foot
that turns in place from one that rolls or slides (from the robot's own kinematics), the
planner holds the torso back over it inside its support region, and on Fig. 9's seed 3
(slow) the wedged LF of main's walk (14.2 mm) stays under the slip claim's 1 cm."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pinocchio as pin
import pytest

from pidexp.analysis.metrics import runs, stance_mask, stance_slide
from pidexp.config import load_config, load_config_dict
from pidexp.gait.command import NominalPath
from pidexp.gait.crawl import CrawlPlanner
from pidexp.gait.metrics import SLIP_EVENT
from pidexp.gait.posture import fit_plane
from pidexp.gait.support import margin_of, support_polygon
from pidexp.gait.wedge import WEDGE_SLIDE, WedgeWatch, held_point
from pidexp.model.robot import FEET
from pidexp.orchestration.runner import Simulation, run_variant, robot_model

ROOT = Path(__file__).resolve().parents[1]
DT = 0.0025  # [s] a control tick
OMEGA = 0.8  # [rad/s] the shank's turn, forward (about +y)
FORWARD = np.array([0.1, 0.0])  # [m/s] the walk's motion
LF = FEET.index("LF")


@pytest.fixture(scope="module")
def walk():
    cfg = load_config_dict({"name": "wedge_test", "scenario": "walk", "duration": 1.0},
                           "wedge_test.yaml")
    return Simulation(cfg).scenario


def turning(scenario, about: np.ndarray, omega=(0.0, OMEGA, 0.0), shift=(0.0, 0.0, 0.0)):
    """(slips, centres) (4, 3) of the feet when the whole robot turns at `omega` [rad/s] about the
    world point `about` and translates at `shift` [m/s] (pinocchio's real kinematics)."""
    q = scenario.q0.copy()
    R = pin.Quaternion(q[3:7]).toRotationMatrix()
    omega, shift = np.asarray(omega), np.asarray(shift)
    v = np.zeros(scenario.robot.model.nv)
    v[:3] = R.T @ (np.cross(omega, q[:3] - about) + shift)  # base-frame twist
    v[3:6] = R.T @ omega
    now = scenario._kinematics.feet(q, v, scenario.normals)  # (4, 3) each, FEET order
    return now.slip, now.vel


def watched(slips, centres, seconds: float, loading=None) -> WedgeWatch:
    watch = WedgeWatch()
    for _ in range(round(seconds / DT)):
        watch.update(DT, slips, centres, None, loading)
    return watch


def test_a_foot_turning_in_place_is_wedged_a_rolling_or_sliding_one_is_not(walk):
    """Turning about LF's sphere centre (held, as by a block's face) its lowest material
    point slides back at r omega: wedged once that passes WEDGE_SLIDE, and the torso must
    not move forward. Turning about its contact point (rolling) it slides not at all;
    translated back, its centre moves with its slide: neither is wedged."""
    feet, _ = walk._feet(walk.q0, np.zeros(walk.robot.model.nv))
    n = walk.normals["LF"]
    centre = feet["LF"] + walk.robot.foot_radius * n
    slips, centres = turning(walk, centre)
    rate = OMEGA * walk.robot.foot_radius  # [m/s] the material point's slide
    np.testing.assert_allclose(slips[LF][:2], [-rate, 0.0], atol=1e-12)
    np.testing.assert_allclose(centres[LF], 0.0, atol=1e-12)
    # the whole robot turns: every foot's centre moves vertically and each turns in place;
    # LF's own slide alone below
    slips = np.where((np.arange(len(FEET)) == LF)[:, None], slips, 0.0)
    early = 0.9 * WEDGE_SLIDE / rate  # [s] before it has slid WEDGE_SLIDE
    assert watched(slips, centres, early).wedged(FORWARD) is None
    late = watched(slips, centres, 1.2 * WEDGE_SLIDE / rate)
    np.testing.assert_allclose(late.wedged(FORWARD), [1.0, 0.0], atol=1e-9)
    assert late.wedged(-FORWARD) is None  # walking back, the slide goes with the motion
    assert late.wedged(FORWARD, legs=("RF", "LH", "RH")) is None  # LF is not among them
    # in its load (a landing's settling) it is not counted; the stance slide is
    ticks = round(1.2 * WEDGE_SLIDE / rate / DT)
    loading = watched(slips, centres, ticks * DT, loading="LF")
    assert loading.wedged(FORWARD) is None
    assert np.linalg.norm(loading.stance[LF]) == pytest.approx(ticks * DT * rate)
    # past the slip claim's limit nothing is left to save: no hold
    assert watched(slips, centres, 1.1 * SLIP_EVENT / rate).wedged(FORWARD) is None
    late.update(DT, slips, centres, "LF", None)  # it lifts: its watch starts again
    assert late.wedged(FORWARD) is None
    rolling = turning(walk, feet["LF"])
    np.testing.assert_allclose(rolling[0][LF], 0.0, atol=1e-12)
    assert watched(*rolling, 1.0).wedged(FORWARD) is None
    sliding = turning(walk, centre, omega=(0.0, 0.0, 0.0), shift=(-rate, 0.0, 0.0))
    assert watched(*sliding, 1.0).wedged(FORWARD) is None


def test_held_point_gives_up_only_the_lead_along_the_held_direction():
    held = np.array([1.0, 0.0])
    np.testing.assert_allclose(held_point([0.3, 0.1], [0.2, 0.0], held, 0.5), [0.2, 0.1])
    np.testing.assert_allclose(held_point([0.3, 0.1], [0.0, 0.0], held, 0.1), [0.2, 0.1])
    np.testing.assert_allclose(held_point([0.1, 0.1], [0.2, 0.0], held, 0.5), [0.1, 0.1])


def test_a_held_torso_target_stays_in_its_support_region_at_rest_along_it():
    """LH swings, the path runs ahead at 0.1 m/s (no ramp): held along x from where the
    centre of mass stands, the support point is further back than the free one, still the support
    margin inside the triangle of the three stance feet, and ends with no x velocity."""
    robot = robot_model()
    cfg = load_config_dict({"scenario": "walk", "walk": {"velocity": [0.1, 0.0]}}, "x.yaml")
    feet = {leg: np.array([x, y, 0.0]) for leg, (x, y) in
            {"LF": (0.36, 0.2), "RF": (0.36, -0.2), "LH": (-0.36, 0.2),
             "RH": (-0.36, -0.2)}.items()}
    planner = CrawlPlanner(cfg.walk, robot, feet, np.zeros(3), 0.49)
    planner.path = NominalPath(planner.command, 0.0, [0.0, 0.0], 0.0, cfg.walk.leash)
    stance = {leg: feet[leg] for leg in ("LF", "RF", "RH")}
    support = [list(stance.values())]
    plane = fit_plane(feet.values())
    anchor = np.array([0.0, -0.06])
    free = planner.torso_target(0.6, support, stance, plane, np.zeros(3), anchor=anchor)
    held = planner.torso_target(0.6, support, stance, plane, np.zeros(3), anchor=anchor,
                                held=np.array([1.0, 0.0]))
    triangle = support_polygon(support[0])
    assert margin_of(triangle, held.support) >= cfg.walk.support_margin - 1e-9
    assert held.support[0] < free.support[0] - 0.02
    assert free.vel[0] > 0.09 and held.vel[0] == 0.0


@pytest.mark.slow
def test_seed_3s_wedged_front_foot_stays_under_the_slip_limit(tmp_path: Path) -> None:
    """Fig. 9's field on seed 3 (configs/ablations/rough_terrain_seeds.yaml): on main LF
    landed 11.25 s on the floor short of a block and, wedged against its face, slid
    14.2 mm by its lift-off (15.57 s). Held back over it, the torso turns it less."""
    cfg = load_config(ROOT / "configs" / "fig09_rough_terrain.yaml",
                      ["terrain.seed=3", "duration=16.0"])
    result = run_variant(cfg, tmp_path)
    assert result.status == "complete"
    df = pd.read_csv(tmp_path / "timeseries.csv", low_memory=False)
    t = df["t"].to_numpy()
    slide = stance_slide(df, "LF")
    phases = [(a, b) for a, b in runs(stance_mask(df, "LF")) if abs(t[a] - 11.25) < 0.05]
    assert len(phases) == 1
    a, b = phases[0]
    assert t[b - 1] > 15.0  # the same stance, to its lift-off
    assert float(np.nanmax(slide[a:b])) < SLIP_EVENT
