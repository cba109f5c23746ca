# Fig. 9 of Xin et al. (ICRA 2018): walking through an area of random blocks. The
# swing foot's impedance keeps an early strike on a block from disturbing the
# robot; the strike is detected from the swing foot's velocity error (no force
# sensing) and the foot becomes a stance foot at the next tick.
#
# Scenario (the paper gives no numbers; these are our choices, fixed before the run):
# - Flat ground, friction 0.8, QP mu = 0.6 (defaults); 20 random blocks (seed 0),
#   2-10 cm high (up to a fifth of the leg), 20-40 cm edges, in x 0.65-3.2 m (the
#   robot starts with its front feet at x = 0.36 m, off the blocks), y -0.45-0.45 m. The
#   controller knows no map: its footholds lie on the ground plane of its feet, its
#   torso follows the plane of its stance feet (docs/WALKING.md).
# - Static crawl (LH, LF, RH, RF) commanded at 0.11 m/s forward. The timing law
#   (docs/WALKING.md) gives a 4.05 s cycle with the swing foot's blends peaking at
#   16 m/s^2 and the torso crossing over at 2 m/s^2: strides of 0.445 m (at most 0.45),
#   the 0.11 m/s command itself; it ramps up over the first 3.2 s (the shortest start
#   ramp that keeps every foot's first step within a stride). Swing apex 14 cm above the higher of lift-off and plan (blocks up
#   to 10 cm stand above a plan made on the floor); the foot comes straight down at
#   0.15 m/s and keeps going for 15 cm to search for the floor when it steps down.
# - Touch-down threshold 0.1 m/s on |v - v_des| with the foot held up: the nominal
#   swing tracks within about 0.05 m/s; a foot stopped by the ground while moving down
#   at 0.15 m/s exceeds it within a few ticks. Planned within 1 cm of the planned
#   height, early above it, late below it.
# - Claims: the robot walks 2 m at >= 0.10 m/s (measured) without falling, no stance
#   phase slides more than 1 cm, every strike on a block that MuJoCo sees is detected
#   within 25 ms, no knee comes within 0.5 rad of straight. The same field on five
#   further seeds: configs/ablations/rough_terrain_seeds.yaml.
name: fig09_rough_terrain
description: "Fig. 9: static walk through a field of random blocks up to 10 cm"
scenario: walk
figure: fig09
duration: 24.0
terrain:
  kind: blocks
  seed: 0
  blocks:
    count: 20
    height: [0.02, 0.10]
    size: [0.2, 0.4]
    region: [0.65, 3.2, -0.45, 0.45]
walk:
  velocity: [0.11, 0.0]
  stride: 0.45
  swing_acceleration: 16.0
  sway_acceleration: 2.0
  apex_height: 0.14
  search_depth: 0.15
render:
  times: [6.0, 12.0, 18.0, 23.5]
  camera: {distance: 2.2, azimuth: 120.0, elevation: -20.0, lookat: [0, 0, -0.25]}
expect:
  - metric: falls
    op: "=="
    value: 0
    whole_run: true  # about the whole walk: a shorter run does not judge it
    description: "the robot crosses the field without falling"
  - metric: walk_distance
    op: ">="
    value: 2.0
    whole_run: true  # measured over the whole walk
    description: "it walks at least 2 m through the blocks"
  - metric: walk_speed_mean
    op: ">="
    value: 0.10
    whole_run: true
    description: "at a measured 0.10 m/s or more (distance / time walking)"
  - metric: touchdowns.early
    op: ">="
    value: 1
    description: "early touch-downs on blocks are detected"
  - metric: block_strikes_missed
    op: "=="
    value: 0
    description: "every strike of a swing foot on a block (MuJoCo's contacts) is detected within 25 ms"
  - metric: touchdowns.none
    op: "=="
    value: 0
    description: "every swing ends in a detected touch-down"
  - metric: slipping_stance_phases
    op: "=="
    value: 0
    whole_run: true  # over the whole walk (the known failure is at 18.3 s)
    description: "no stance foot slides more than 1 cm within a stance phase"
    known_failure: >-
      1 stance phase slides more than 1 cm: LF lands early (18.27 s) on the corner of a
      9.5 cm block's side edge (the sphere's centre 0.55 cm beyond it) and slides 9.7 mm
      in its load, under the 1 cm re-step threshold, so it stays; when RH lifts off
      (18.8 s) it is RH's diagonal foot at about 21 N, slides off the edge sideways and
      within 0.1 s drops 3 cm onto a lower neighbouring block (3.9 cm in the stance
      phase). The footholds are blind: a foot sphere landing within a radius of a block's
      edge can slide off it; a foot that slides 1 cm while it takes its load swings again,
      one that slides off later, under another leg's swing, cannot be lifted without the
      support it gives
  - metric: knee_min
    op: ">="
    value: 0.5
    description: "no knee comes within 0.5 rad of straight (its singularity)"
  - metric: tau_max
    op: "<"
    value: 80.0
    description: "stance-set changes need no torque beyond ANYmal's 80 Nm actuator limit"
ci:
  duration: 3.0
