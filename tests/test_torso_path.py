"""The torso's path in time (pidexp.gait.command, pidexp.gait.torso): the commanded path
(the body twist integrated, the start ramp, the leash to the feet, the feet's footprint)
and the torso's segments between targets (ends, rates, the per-tick forms to the bit)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from pidexp.gait.command import BodyCommand, NominalPath, footprint
from pidexp.gait.posture import torso_orientation
from pidexp.gait.torso import _POWERS, TorsoSegment, TorsoState, evaluate_all
from pidexp.model.robot import FEET
from _gait_inputs import NOMINAL, SLOPE


# ----------------------------------------------------------------------------- command


def test_command_path_integrates_the_body_twist():
    cmd = BodyCommand(np.array([0.1, 0.03]), 0.2)
    d, dyaw = cmd.displacement(0.5, 3.0)
    steps = 30000  # midpoint integration of the world velocity
    h = 3.0 / steps
    xy = sum(cmd.world_velocity(0.5 + 0.2 * (k + 0.5) * h) * h for k in range(steps))
    np.testing.assert_allclose(d, xy, atol=1e-8)
    assert dyaw == pytest.approx(0.6)
    turn = BodyCommand(np.zeros(2), 0.1)
    assert turn.foot_speed([np.array(v) for v in NOMINAL.values()]) == pytest.approx(
        0.1 * math.hypot(0.364, 0.2))


def test_nominal_path_ramps_up_and_is_leashed_to_the_feet():
    path = NominalPath(BodyCommand(np.array([0.1, 0.0]), 0.0), 1.0, [0.0, 0.0], 0.0, 0.1,
                       ramp=2.0)
    assert path.velocity(0.5)[0][0] == 0.0
    assert path.velocity(2.0)[0][0] == pytest.approx(0.05)  # half way up the ramp
    assert path.pose(3.0)[0][0] == pytest.approx(0.1)  # 0.1 m/s for 2 s, ramped: half of it
    assert path.pose(5.0)[0][0] == pytest.approx(0.1 + 0.2)
    assert not path.follow(5.0, [0.25, 0.0], 0.0)  # within the leash: unchanged
    assert path.follow(5.0, [0.0, 0.0], 0.0)  # 0.3 m ahead of the feet: pulled back
    assert path.pose(5.0)[0][0] == pytest.approx(0.1)


def test_footprint_fits_the_feet_pose():
    offsets = [np.array(NOMINAL[leg]) for leg in FEET]
    R = np.array([[math.cos(0.4), -math.sin(0.4)], [math.sin(0.4), math.cos(0.4)]])
    feet = [R @ o + [1.0, -0.5] for o in offsets]
    xy, yaw = footprint(feet, offsets)
    assert yaw == pytest.approx(0.4)
    np.testing.assert_allclose(xy, [1.0, -0.5], atol=1e-12)  # feet = xy + R(yaw) offsets


# ----------------------------------------------------------------------------- torso segment


def test_torso_segment_meets_its_ends_and_its_rates_agree():
    start = TorsoState(np.array([0.0, 0.0, 0.48]), np.array([0.05, 0.0, 0.0]),
                       np.array([0.2, 0.1, 0.0]), 0.1, 0.05, 0.0,
                       torso_orientation([0, 0, 1.0], 0.0))
    tilt1 = torso_orientation([-math.sin(SLOPE), 0, math.cos(SLOPE)], 0.0)
    seg = TorsoSegment.plan(2.0, 0.8, start, np.array([0.1, -0.05, 0.5]),
                            np.array([0.06, 0.0, 0.0]), 0.3, 0.1, tilt1)
    s0, s1 = seg.state(2.0), seg.state(2.8)
    for a, b in ((s0.pos, start.pos), (s0.vel, start.vel), (s0.acc, start.acc),
                 (s1.pos, [0.1, -0.05, 0.5]), (s1.vel, [0.06, 0, 0]), (s1.acc, np.zeros(3))):
        np.testing.assert_allclose(a, b, atol=1e-9)
    assert (s0.yaw, s0.yaw_rate, s1.yaw, s1.yaw_rate) == pytest.approx((0.1, 0.05, 0.3, 0.1))
    np.testing.assert_allclose(s1.tilt, tilt1, atol=1e-9)
    h = 1e-6
    for t in (2.1, 2.4, 2.75, 2.9):  # also coasting past the end
        lo, mid, hi = seg.reference(t - h), seg.reference(t), seg.reference(t + h)
        np.testing.assert_allclose((hi.pos[0] - lo.pos[0]) / (2 * h), mid.vel[:3], atol=1e-6)
        np.testing.assert_allclose((hi.vel - lo.vel) / (2 * h), mid.acc, atol=1e-4)
        omega = pin.log3(hi.pos[1] @ lo.pos[1].T) / (2 * h)  # world-frame angular velocity
        np.testing.assert_allclose(omega, mid.vel[3:], atol=1e-6)
        state, ref = seg.sample(t)  # one evaluation gives both, to the bit
        for a, b in zip(state, seg.state(t)):
            np.testing.assert_array_equal(a, b)
        for a, b in ((ref.pos[0], mid.pos[0]), (ref.pos[1], mid.pos[1]), (ref.vel, mid.vel),
                     (ref.acc, mid.acc)):
            np.testing.assert_array_equal(a, b)


def test_torso_sample_is_the_vector_formulas_to_the_bit():
    """The per-tick forms (powers shared by the quintics, ndarray.dot) give the bits of
    the plain vector formulas: tau^i @ c per quintic, and
    omega = w + psi' z, alpha = dds / T^2 phi + psi' (w x z) + psi'' z in numpy."""
    rng = np.random.default_rng(7)
    for _ in range(200):
        start = TorsoState(rng.normal(size=3), rng.normal(size=3), rng.normal(size=3),
                           float(rng.normal()), float(rng.normal()), float(rng.normal()),
                           pin.exp3(0.2 * rng.normal(size=3)))
        seg = TorsoSegment.plan(1.0, float(rng.uniform(0.2, 2.0)), start, rng.normal(size=3),
                                rng.normal(size=3), float(rng.normal()), float(rng.normal()),
                                pin.exp3(0.2 * rng.normal(size=3)))
        for t in rng.uniform(0.9, 1.2 + seg.T, size=4):  # before, inside and past the end
            tau = float(t) - seg.t0
            powers = min(max(tau, 0.0), seg.T) ** _POWERS
            for c, (p, v, a) in zip((seg.c_pos, seg.c_yaw),
                                    evaluate_all((seg.c_pos, seg.c_yaw), seg.T, tau)):
                p0, v0 = powers @ c, (np.arange(1, 6) * powers[:5]) @ c[1:]
                a0 = (np.arange(2, 6) * np.arange(1, 5) * powers[:4]) @ c[2:]
                if tau > seg.T:
                    decay = np.exp(-(tau - seg.T) / 0.1)
                    p0, v0, a0 = p0 + v0 * 0.1 * (1 - decay), v0 * decay, -v0 * decay / 0.1
                for x, y in ((p, p0), (v, v0), (a, a0)):
                    np.testing.assert_array_equal(x, y)
            st, (_, ds, dds) = seg._state(float(t))
            w = ds / seg.T * seg.phi
            z = st.tilt @ np.array([0.0, 0.0, 1.0])
            omega = w + st.yaw_rate * z
            alpha = dds / seg.T**2 * seg.phi + st.yaw_rate * np.cross(w, z) + st.yaw_acc * z
            ref = seg.reference(float(t))
            np.testing.assert_array_equal(ref.vel, np.concatenate([st.vel, omega]))
            np.testing.assert_array_equal(ref.acc, np.concatenate([st.acc, alpha]))
