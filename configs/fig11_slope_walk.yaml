# Fig. 11(b) of Xin et al. (ICRA 2018): walking up the 15 deg slope.
#
# Scenario (the paper gives no numbers; these are our choices, fixed before the run):
# - The slope of Figs. 10 and 11(a): 15 deg, friction 0.5, QP mu = 0.45, the full
#   controller. The walk goes uphill (+x). The torso stands parallel to the plane of its
#   feet, its centre of mass vertically above a point of each support triangle at least
#   5 cm from its edges (seen along gravity), its height 0.49 m vertically above the
#   feet's plane; footholds under the hips (along gravity) at mid-stance, on that plane
#   (docs/WALKING.md).
# - The friction budget sets the pace. The inscribed pyramid allows |f_t| <= 0.318 f_n
#   per axis, the slope alone takes tan 15 deg = 0.268, so the robot may accelerate
#   along the slope by about g (0.318 cos 15 - sin 15) = 0.48 m/s^2 inside the QP's
#   cones; the swing leg's acceleration pushes back on the body too. The timing law's
#   budgets: swing-foot blends peak at 6 m/s^2 (a 2 kg leg: 12 N), the torso's
#   crossing at 1 m/s^2. Commanded 0.06 m/s uphill: a 5.6 s cycle, strides of 0.34 m.
# - The torso moves into each support triangle all the way (the old rule's
#   `torso_shift: 1`), with the support margin of 5 cm.
# - Claims: 1.5 m up at >= 0.05 m/s (measured), no fall, no slip, the measured forces
#   inside their cones (also outside the 10 ticks after each touch-down, the issue's
#   target), no knee within 0.5 rad of straight, torques within the actuators. The
#   distance, the speed and the every-tick cone claim (its known failure happens at
#   11.28 s) state when their event is (`after`): the quick horizon (4 s) does not judge
#   them.
name: fig11_slope_walk
description: "Fig. 11(b): static walk up the 15° slope"
scenario: walk
figure: fig11b
duration: 32.0
sim:
  friction: 0.5
terrain:
  kind: slope
  slope_deg: 15.0
controller:
  mu: 0.45
walk:
  velocity: [0.06, 0.0]
  start: 1.5
  swing_acceleration: 6.0
  sway_acceleration: 1.0
render:
  times: [8.0, 16.0, 24.0, 31.5]
  camera: {distance: 2.2, azimuth: 120.0, elevation: -15.0, lookat: [0, 0, -0.25]}
expect:
  - metric: falls
    op: "=="
    value: 0
    whole_run: true  # about the whole walk: a shorter run does not judge it
    description: "the robot walks up the slope without falling"
  - metric: walk_distance
    op: ">="
    value: 1.5
    whole_run: true  # measured over the whole walk
    description: "it climbs at least 1.5 m along the slope's x (horizontal)"
  - metric: walk_speed_mean
    op: ">="
    value: 0.05
    whole_run: true
    description: "at a measured 0.05 m/s or more (distance / time walking)"
  - metric: slip_max
    op: "<"
    value: 0.003
    description: "no stance foot slides more than 3 mm (as in Fig. 11(a))"
  - metric: cone_max_measured_settled
    op: "<"
    value: 1.0
    description: "the stance feet's measured contact forces stay inside their cones outside the 10 ticks (25 ms) after each touch-down's impact"
  - metric: cone_max_measured
    op: "<"
    value: 1.0
    description: "... and at every tick"
    after: 11.28  # [s] the known failure's event: LF's first strike on the slope
    known_failure: >-
      when a front foot strikes the slope (LF at 11.29 s and 18.16 s) the hind stance foot
      RH reaches its cone edge (1 - 1e-16, 1.0) for a tick: the swing foot meets the
      ground 5 ticks before its touch-down is detected, while the controller still takes it
      for a swing foot; within round-off of 1 is at the edge, where "<" does not hold.
      Outside those ticks the hind feet use up to 0.98 of their cones while a front leg
      swings (the slope's friction budget)
  - metric: knee_min
    op: ">="
    value: 0.5
    description: "no knee comes within 0.5 rad of straight (its singularity)"
  - metric: tau_max
    op: "<"
    value: 80.0
    description: "no joint torque reaches ANYmal's 80 Nm actuator limit"
ci:
  duration: 4.0
