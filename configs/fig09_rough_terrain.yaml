# Fig. 9 of Xin et al. (ICRA 2018): walking through an area of random blocks. The
# swing foot's impedance keeps an early strike on a block from disturbing the
# robot; the strike is detected from the swing foot's velocity error (no force
# sensing) and the foot becomes a stance foot at the next tick.
#
# Scenario (the paper gives no numbers; these are our choices, fixed before the run):
# - Flat ground, friction 0.8, QP mu = 0.6 (defaults); 14 random blocks (seed 0),
#   2-5 cm high (about a third of the 8 cm swing apex, low enough for a 45 cm leg
#   to stand on without re-planning its posture), 15-30 cm edges (one to two foot
#   lengths), in x 0.5-1.4 m, y -0.4-0.4 m: the robot's path (it starts with its
#   front feet at x = 0.35 m, off the blocks). The controller knows no map: its footholds lie on
#   the plane of its stance feet.
# - Static crawl (LH, LF, RH, RF) commanded at 0.05 m/s forward: shift 0.6 s,
#   swing 0.6 s, load 0.2 s, a 5.6 s cycle, so steps of 0.05 * 5.6 = 0.28 m (the
#   stride of a 0.7 m long robot at a crawl). Torso over the centroid of each
#   support triangle (torso_shift 1): 11 cm from its edges.
# - Swing apex 8 cm above the higher of lift-off and foothold; the foot arrives at
#   0.15 m/s downwards and keeps moving down at that speed to search for ground.
# - Touch-down threshold 0.1 m/s on |v - v_des|: the nominal swing tracks within
#   about 0.05 m/s (default swing impedance 800 N/m, 40 Ns/m), a foot stopped by
#   the ground while moving down at 0.15 m/s exceeds it within a few ticks.
#   Planned within 1 cm of the planned height, early above it, late below it;
#   a search gives up 10 cm below the plan.
# - Cone usage is plotted and in metrics.json but is not the paper's claim for this
#   figure: no expectation on it (README: a foot that strikes a block early still
#   moves forward and slides for a few ticks at the friction limit).
name: fig09_rough_terrain
description: "Fig. 9: static walk through a field of random blocks"
scenario: walk
figure: fig09
duration: 15.0
terrain:
  kind: blocks
  seed: 0
  blocks:
    count: 14
    height: [0.02, 0.05]
    size: [0.15, 0.3]
    region: [0.5, 1.4, -0.4, 0.4]
walk:
  velocity: [0.05, 0.0]
  sequence: [LH, LF, RH, RF]
  start: 0.5
  shift_time: 0.6
  swing_time: 0.6
  load_time: 0.2
  torso_shift: 1.0
  apex_height: 0.08
  touchdown_speed: 0.15
  touchdown_threshold: 0.1
  touchdown_tolerance: 0.01
  search_depth: 0.1
expect:
  - metric: falls
    op: "=="
    value: 0
    description: "the robot crosses the field without falling"
  - metric: walk_distance
    op: ">"
    value: 0.4
    description: "it walks more than 0.4 m (commanded: 0.05 m/s for 14.5 s = 0.73 m)"
  - metric: touchdowns.early
    op: ">="
    value: 1
    description: "early touch-downs on blocks are detected"
  - metric: touchdowns.none
    op: "=="
    value: 0
    description: "every swing ends in a detected touch-down"
  - metric: slipping_stance_phases
    op: "=="
    value: 0
    description: "no stance foot slides more than 1 cm within a stance phase"
  - metric: tau_max
    op: "<"
    value: 80.0
    description: "stance-set changes need no torque beyond ANYmal's 80 Nm actuator limit"
ci:
  duration: 3.0
