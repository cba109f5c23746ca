"""The crawl planner's rules (pidexp.gait): the posture on terrain (stance plane, torso
orientation and position on flat ground, the 15° slope and blocks), the support region,
the leg's workspace and the reach correction, and the timing law (the commanded path and
the torso's segments are in test_torso_path.py). No simulation: the model's geometry
from pinocchio, the rules on known inputs."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from pidexp.config import load_config_dict
from pidexp.gait.command import BodyCommand, NominalPath
from pidexp.gait.crawl import MIN_HEIGHT_SHARE, CrawlPlanner, nominal_sway
from pidexp.gait.footholds import plan_foothold
from pidexp.gait.posture import (
    coplanar,
    fit_plane,
    ground_height,
    lowest_plane,
    torso_orientation,
    torso_position,
    yaw_of,
)
from pidexp.gait.support import SupportRegion, margin_of, support_polygon
from pidexp.gait.timing import GaitTiming, start_ramp, timing_law, transfer_time, transfers
from pidexp.gait.swing import duration_for
from pidexp.gait.workspace import KNEE_MARGIN, leg_geometries, pull_back, reachable
from pidexp.model.robot import FEET, STANDING_JOINTS
from pidexp.orchestration.runner import robot_model
from _gait_inputs import NOMINAL, SLOPE, feet_on

TOL = 1e-9


# ----------------------------------------------------------------------------- posture


def test_stance_plane_on_flat_ground_the_slope_and_blocks():
    flat = fit_plane(feet_on(lambda x, y: 0.0).values())
    np.testing.assert_allclose(flat.normal, [0, 0, 1], atol=TOL)
    slope = fit_plane(feet_on(lambda x, y: x * math.tan(SLOPE)).values())
    np.testing.assert_allclose(slope.normal, [-math.sin(SLOPE), 0, math.cos(SLOPE)], atol=TOL)
    assert slope.height([1.0, 0.3]) == pytest.approx(math.tan(SLOPE))
    # LF on a 10 cm block: the least-squares plane tilts, the lowest plane is under every
    # foot, the ground plane is the floor the other three stand on
    feet = feet_on(lambda x, y: 0.0)
    feet["LF"][2] = 0.10
    ls, low = fit_plane(list(feet.values())), lowest_plane(list(feet.values()))
    assert ls.normal[2] < 1 - 1e-3
    np.testing.assert_allclose(low.normal, ls.normal, atol=TOL)  # parallel, moved down
    assert min(p[2] - low.height(p) for p in feet.values()) == pytest.approx(0.0, abs=TOL)
    assert ground_height(feet.values(), [0.7, 0.0]) == pytest.approx(0.0, abs=TOL)  # the floor
    feet["RF"][2] = 0.08  # both front feet on blocks: no plane leaves both out; the lowest
    xy = [0.7, 0.3]  # is still lower than the feet's least-squares plane
    assert ground_height(feet.values(), xy) < fit_plane(list(feet.values())).height(xy)
    on_slope = feet_on(lambda x, y: x * math.tan(SLOPE))
    assert ground_height(on_slope.values(), [0.9, 0.1]) == pytest.approx(0.9 * math.tan(SLOPE))


def test_ground_ahead_of_feet_on_blocks_is_not_carried_up_with_them():
    """Front feet on blocks of different heights (8 and 4 cm), hind feet on the floor:
    every plane through three feet rises forward and, carried half a stride ahead of the
    front feet, lies above every foot; the feet are on no one plane, so the ground there is
    taken no higher than the lowest foot (the plan errs low). On the slope (the feet on one
    plane) the ground ahead is the slope, above every foot."""
    feet = feet_on(lambda x, y: 0.0)
    feet["LF"][2], feet["RF"][2] = 0.08, 0.04
    points = list(feet.values())
    ahead = [0.8, -0.2]
    planes = [fit_plane([p for j, p in enumerate(points) if j != i]).height(ahead)
              for i in range(4)]
    assert min(planes) > 0.04  # what the planes alone would plan
    assert not coplanar(points)
    assert ground_height(points, ahead) == pytest.approx(0.0, abs=TOL)
    on_slope = list(feet_on(lambda x, y: x * math.tan(SLOPE)).values())
    assert coplanar(on_slope)
    assert ground_height(on_slope, ahead) == pytest.approx(0.8 * math.tan(SLOPE))
    assert ground_height(on_slope, ahead) > max(p[2] for p in on_slope)


@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.0])
def test_torso_orientation_follows_the_plane_and_the_heading(yaw):
    for normal in ([0, 0, 1.0], [-math.sin(SLOPE), 0, math.cos(SLOPE)], [0.1, -0.2, 0.97]):
        n = np.asarray(normal) / np.linalg.norm(normal)
        R = torso_orientation(n, yaw)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=TOL)
        np.testing.assert_allclose(R[:, 2], n, atol=TOL)  # z along the plane's normal
        assert R[:, 0] @ n == pytest.approx(0.0, abs=TOL)  # x on the plane
        assert yaw_of(R) == pytest.approx(yaw)
    R = torso_orientation([0, 0, 1.0], yaw)  # flat: a pure yaw
    np.testing.assert_allclose(R[:2, 0], [math.cos(yaw), math.sin(yaw)], atol=TOL)


def test_torso_position_puts_the_centre_of_mass_above_the_support_point():
    plane = fit_plane(feet_on(lambda x, y: x * math.tan(SLOPE)).values())
    com_offset = np.array([0.01, -0.002, -0.02])
    support = np.array([0.1, 0.05])
    base = torso_position(support, plane, 0.48, com_offset)
    np.testing.assert_allclose((base + com_offset)[:2], support, atol=TOL)  # along gravity
    assert base[2] - plane.height(base[:2]) == pytest.approx(0.48)  # height counted vertically


# ----------------------------------------------------------------------------- support


def test_support_region_keeps_a_point_the_margin_inside_the_triangle():
    square = {"LF": (0.36, 0.2), "RF": (0.36, -0.2), "RH": (-0.36, -0.2)}
    triangle = support_polygon([np.array(xy) for xy in square.values()])
    region = SupportRegion(triangle, 0.05)
    inside = np.array([0.2, -0.1])
    np.testing.assert_allclose(region.project(inside), inside)  # already in: unchanged
    p = region.project([0.0, 0.0])  # the centre lies on the diagonal LF-RH
    assert margin_of(triangle, p) == pytest.approx(0.05, abs=1e-9)
    # the nearest such point: the perpendicular step from the diagonal
    diagonal = np.array(square["RH"]) - np.array(square["LF"])
    assert diagonal @ p == pytest.approx(0.0, abs=1e-9)
    assert np.linalg.norm(p) == pytest.approx(0.05, abs=1e-9)
    crowded = SupportRegion(triangle, 0.5)  # no room for that margin: the point of most room
    assert crowded.empty
    np.testing.assert_allclose(crowded.project([5.0, 5.0]), crowded.centre)
    assert margin_of(triangle, crowded.centre) == pytest.approx(crowded.largest_margin)


def test_support_region_of_two_triangles_is_their_intersection():
    a = support_polygon([np.array(NOMINAL[leg]) for leg in ("LF", "RF", "RH")])
    b = support_polygon([np.array(NOMINAL[leg]) for leg in ("RF", "LH", "RH")])
    p = SupportRegion(a, 0.05, b).project([0.0, 0.0])
    assert margin_of(a, p) >= 0.05 - 1e-9 and margin_of(b, p) >= 0.05 - 1e-9
    assert p[1] < -0.05  # both left legs' triangles: the torso stays right of both diagonals


def test_nominal_sway_crosses_the_diagonal_twice_the_margin():
    offsets = {leg: np.array(xy) for leg, xy in NOMINAL.items()}
    assert nominal_sway(offsets, 0.05, ("LH", "LF", "RH", "RF")) == pytest.approx(0.1)


# ----------------------------------------------------------------------------- workspace


@pytest.fixture(scope="module")
def robot():
    return robot_model()


def test_knee_bend_and_reach_match_pinocchio(robot):
    """The closed forms (bend = |q_KFE - knee_straight|, reach from the bend, the HFE-foot
    distance in the leg's plane from a base-frame foot) against pinocchio's frames."""
    legs = leg_geometries(robot)
    model, data = robot.model, robot.model.createData()
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = pin.neutral(model)
        q[7:] = rng.uniform(-1.5, 1.5, 12)
        q[3:7] = pin.Quaternion(pin.exp3(rng.normal(0, 0.3, 3))).coeffs()
        pin.framesForwardKinematics(model, data, q)
        base = data.oMi[1]
        for leg, g in legs.items():
            hfe = data.oMi[model.getJointId(f"{leg}_HFE")]
            kfe = data.oMi[model.getJointId(f"{leg}_KFE")].translation
            foot = data.oMf[robot.foot_frames[leg]].translation
            axis = hfe.rotation[:, 1]
            thigh, shank = kfe - hfe.translation, foot - kfe
            thigh, shank = thigh - thigh @ axis * axis, shank - shank @ axis * axis
            bend = math.acos(thigh @ shank / np.linalg.norm(thigh) / np.linalg.norm(shank))
            assert g.bend(q[g.knee_index]) == pytest.approx(bend, abs=1e-9)
            in_plane = foot - hfe.translation
            in_plane = in_plane - in_plane @ axis * axis
            assert g.reach(bend) == pytest.approx(np.linalg.norm(in_plane), abs=1e-9)
            foot_base = base.rotation.T @ (foot - base.translation)
            assert g.distance(foot_base) == pytest.approx(np.linalg.norm(in_plane), abs=1e-9)
    standing = pin.neutral(model)
    for name, angle in STANDING_JOINTS.items():
        standing[model.joints[model.getJointId(name)].idx_q] = angle
    for g in legs.values():  # ANYmal B stands with its knees bent 1.32 rad from straight
        assert g.bend(standing[g.knee_index]) == pytest.approx(1.324, abs=1e-3)


def test_a_foothold_beyond_reach_is_pulled_back_into_it(robot):
    legs = leg_geometries(robot)
    g, r, up = legs["LF"], robot.foot_radius, np.array([0.0, 0.0, 1.0])
    pose = (np.array([0.0, 0.0, 0.48]), np.eye(3))
    anchor = np.array([0.36, 0.2, 0.0])
    assert reachable(g, anchor, [pose], r, up)
    far = np.array([0.75, 0.2, 0.0])  # 0.4 m ahead of the hip: the leg would be straight
    assert not reachable(g, far, [pose], r, up, margin=0.0)
    point, pulled = pull_back(g, far, anchor, [pose], r, up)
    assert pulled and reachable(g, point, [pose], r, up)
    # on the line to the anchor, at the reach limit: the knee bent exactly KNEE_MARGIN
    direction = (far - anchor) / np.linalg.norm(far - anchor)
    np.testing.assert_allclose(np.cross(point - anchor, direction), 0.0, atol=1e-9)
    foot_base = point + r * up - pose[0]
    assert g.distance(foot_base) == pytest.approx(g.reach(KNEE_MARGIN), abs=1e-6)
    same, moved = pull_back(g, anchor, anchor, [pose], r, up)
    assert not moved and np.array_equal(same, anchor)


def test_a_torso_target_never_asks_for_a_straight_knee(robot):
    """A torso target at the front of the feet's polygon on flat ground (the hind legs
    would reach back past their margin): the planner lowers the torso until every stance
    leg keeps its knee bent at least the margin."""
    cfg = load_config_dict({"scenario": "walk"}, "x.yaml")
    feet = feet_on(lambda x, y: 0.0)
    planner = CrawlPlanner(cfg.walk, robot, feet, np.zeros(3), 0.49)
    planner.start_path(0.0, [0.35, 0.0], 0.0)
    plane = fit_plane(feet.values())
    big = [list(feet.values())]
    far = planner.torso_target(0.0, big, feet, plane, np.zeros(3), moving=False)
    assert far.height < 0.49
    R = torso_orientation(plane.normal, far.yaw)
    for leg, contact in feet.items():
        g = planner.legs[leg]
        distance = g.distance(R.T @ (contact + robot.foot_radius * plane.normal - far.pos))
        assert distance <= g.reach(planner.knee_margin) + 1e-6
    planner.start_path(0.0, [0.0, 0.0], 0.0)
    centred = planner.torso_target(0.0, big, feet, plane, np.zeros(3), moving=False)
    assert centred.height == 0.49  # in reach: the nominal height


def test_a_torso_target_beyond_the_lowered_reach_moves_back_to_its_anchor(robot):
    """The hind feet far behind (0.6 m) and the nominal path at the front of the polygon:
    no torso height down to MIN_HEIGHT_SHARE lets the hind legs reach; with the centre of
    mass's present point as its anchor, the target moves back along the line to it until
    they do, with their knees bent at least the margin. Without an anchor it stays."""
    cfg = load_config_dict({"scenario": "walk"}, "x.yaml")
    feet = feet_on(lambda x, y: 0.0)
    feet["LH"][0] = feet["RH"][0] = -0.6
    planner = CrawlPlanner(cfg.walk, robot, feet, np.zeros(3), 0.49)
    planner.start_path(0.0, [0.3, 0.0], 0.0)
    plane = fit_plane(feet.values())
    support = [list(feet.values())]
    stay = planner.torso_target(0.0, support, feet, plane, np.zeros(3), moving=False)
    anchor = np.array([-0.05, 0.0])
    back = planner.torso_target(0.0, support, feet, plane, np.zeros(3), moving=False,
                                anchor=anchor)
    assert stay.height == pytest.approx(MIN_HEIGHT_SHARE * 0.49)  # lowered, still short
    R = torso_orientation(plane.normal, 0.0)

    def longest(target):  # the hind legs' reach beyond what the knee margin allows [m]
        return max(planner.legs[leg].distance(R.T @ (feet[leg] + robot.foot_radius
                                                     * plane.normal - target.pos))
                   - planner.legs[leg].reach(planner.knee_margin) for leg in ("LH", "RH"))

    assert longest(stay) > 0.0 and longest(back) <= 1e-6
    assert anchor[0] < back.support[0] < stay.support[0]
    np.testing.assert_allclose(back.support[1], 0.0, atol=1e-9)  # on the line to the anchor


def test_footholds_lie_on_the_ground_plane_under_the_hips(robot):
    """On the slope the foothold is the hip's mid-stance point, on the plane; with no command
    it is the nominal stance."""
    legs = leg_geometries(robot)
    feet = feet_on(lambda x, y: x * math.tan(SLOPE))
    timing = GaitTiming(cycle=4.0, swing=0.6, load=0.1, shift_side=0.05, shift_transfer=0.5,
                        stride=0.3)
    path = NominalPath(BodyCommand(np.array([0.05, 0.0]), 0.0), 0.0, [0.0, 0.0], 0.0, 0.1)
    f = plan_foothold(legs["LH"], np.array(NOMINAL["LH"]), 1.0, 0.6, timing, path,
                      list(feet.values()), 0.48, np.zeros(3), robot.foot_radius, KNEE_MARGIN)
    t_mid = 1.0 + 0.6 + (4.0 - 0.6) / 2
    assert f.point[0] == pytest.approx(NOMINAL["LH"][0] + 0.05 * t_mid)
    assert f.point[2] == pytest.approx(f.point[0] * math.tan(SLOPE))
    still = NominalPath(BodyCommand(np.zeros(2), 0.0), 0.0, [0.0, 0.0], 0.0, 0.1)
    g = plan_foothold(legs["RF"], np.array(NOMINAL["RF"]), 1.0, 0.6, timing, still,
                      list(feet.values()), 0.48, np.zeros(3), robot.foot_radius, KNEE_MARGIN)
    np.testing.assert_allclose(g.point, feet["RF"], atol=1e-9)


def test_a_restep_foothold_is_corrected_for_reach(robot):
    """A foot stepping again goes RESTEP_DISTANCE from where it is along its direction, and
    like every foothold it is pulled back into the leg's reach (a slide towards the leg's
    limit does not straighten the knee at the next touch-down)."""
    cfg = load_config_dict({"scenario": "walk"}, "x.yaml")
    feet = feet_on(lambda x, y: 0.0)
    planner = CrawlPlanner(cfg.walk, robot, feet, np.zeros(3), 0.49)
    planner.start_path(0.0, [0.0, 0.0], 0.0)
    near, _ = planner.restep("LF", 0.0, feet, np.array([0.0, 1.0]), np.zeros(3))
    np.testing.assert_allclose(near.point, feet["LF"] + [0.0, 0.06, 0.0], atol=1e-9)
    assert not near.pulled
    slid = dict(feet, LF=feet["LF"] + [0.25, 0.0, 0.0])  # slid far forward: out of reach
    far, _ = planner.restep("LF", 0.0, slid, np.array([1.0, 0.0]), np.zeros(3))
    assert far.pulled and far.point[0] < slid["LF"][0] + 0.06
    assert far.nominal[0] == pytest.approx(slid["LF"][0] + 0.06)


# ----------------------------------------------------------------------------- timing law


def test_timing_law_is_its_own_fixed_point():
    walk = load_config_dict({"scenario": "walk"}, "x.yaml").walk
    sway = 0.1
    for speed in (0.02, 0.06, 0.1):
        law = timing_law(speed, sway, walk)
        transfer = transfer_time(sway, walk.sway_acceleration)
        assert law.shift_transfer == pytest.approx(transfer - walk.load_time)
        assert law.stride == pytest.approx(min(speed * law.cycle, walk.stride))
        assert law.swing == pytest.approx(duration_for(law.stride, walk.apex_height,
                                                       walk.apex_height,
                                                       walk.swing_acceleration))
        assert law.cycle == pytest.approx(4 * (law.swing + law.load) + 2 * law.shift_side
                                          + 2 * law.shift_transfer)
    slow, fast = timing_law(0.02, sway, walk), timing_law(0.1, sway, walk)
    assert slow.cycle < fast.cycle and slow.stride < fast.stride  # longer steps take longer
    capped = timing_law(1.0, sway, walk)  # far faster than a crawl: the stride is capped
    assert capped.stride == walk.stride
    assert transfers(("LH", "LF", "RH", "RF")) == (True, False, True, False)


def test_start_ramp_keeps_every_first_step_within_a_stride():
    """The start ramp is the shortest for which no foot's first step (from its standing
    offset to the nominal path's point at its first mid-stance) is longer than a stride:
    the last foot of the sequence steps exactly one stride, the others less."""
    walk = load_config_dict({"scenario": "walk"}, "x.yaml").walk
    sequence = ("LH", "LF", "RH", "RF")
    law = timing_law(0.09, 0.1, walk)
    ramp = start_ramp(law, sequence)
    assert 0.0 < ramp < law.cycle  # shorter than the whole cycle it once was
    v = law.stride / law.cycle
    path = NominalPath(BodyCommand(np.array([v, 0.0]), 0.0), 0.0, [0.0, 0.0], 0.0, 1.0,
                       ramp=ramp)
    t, steps = 0.0, []
    for crossing in transfers(sequence):
        liftoff = t + law.shift(crossing)
        mid = liftoff + law.swing + (law.cycle - law.swing) / 2
        steps.append(path.pose(mid)[0][0])
        t = liftoff + law.swing + law.load
    assert max(steps) == pytest.approx(law.stride)
    assert steps == sorted(steps)  # each later foot's first step is longer
    assert start_ramp(law._replace(cycle=100.0), sequence) == 0.0  # a slow cycle needs none


def test_command_outside_the_crawls_pace_is_capped(robot):
    cfg = load_config_dict({"scenario": "walk", "walk": {"velocity": [0.5, 0.0]}}, "x.yaml")
    feet = feet_on(lambda x, y: 0.0)
    planner = CrawlPlanner(cfg.walk, robot, feet, np.zeros(3), 0.49)
    timing = planner.timing
    speed = np.linalg.norm(planner.command.velocity)
    assert speed * timing.cycle == pytest.approx(timing.stride)  # one stride per cycle
    assert planner.speed_share < 1.0
