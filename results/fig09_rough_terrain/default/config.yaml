name: fig09_rough_terrain
description: 'Fig. 9: static walk through a field of random blocks up to 10 cm'
scenario: walk
figure: fig09
duration: 24.0
variant: null
sim:
  dt: 0.0005
  friction: 0.8
  noslip_iterations: 20
  impratio: 10.0
control:
  dt: 0.0025
terrain:
  kind: blocks
  slope_deg: 0.0
  seed: 0
  blocks:
    count: 20
    height:
    - 0.02
    - 0.1
    size:
    - 0.2
    - 0.4
    region:
    - 0.65
    - 3.2
    - -0.45
    - 0.45
controller:
  kind: hierarchical
  mu: 0.6
  mu_fraction: null
  friction_margin: 0.0
  pyramid: inscribed
  epsilon: 1.0e-10
  tangential_weight: 0.0
  slack_weight: 1000000.0
  min_normal_force: 0.0
  use_fext_hat: true
  constrained_space: true
  nullspace: consistent
  contact_prediction: consistent
  solver: daqp
  fast: true
  torso:
    stiffness:
    - 1500.0
    - 1500.0
    - 2000.0
    - 400.0
    - 400.0
    - 300.0
    damping:
    - 150.0
    - 150.0
    - 180.0
    - 40.0
    - 40.0
    - 30.0
  swing:
    stiffness:
    - 800.0
    - 800.0
    - 800.0
    damping:
    - 40.0
    - 40.0
    - 40.0
  gravity_comp:
    start: 1.0
    end: 1.0
    t_start: 0.0
    t_end: 0.0
  model:
    mass_scale: 1.0
    com_offset:
    - 0.0
    - 0.0
    - 0.0
  estimator:
    cutoff_hz: 30.0
    use_acceleration: true
stance:
  swing_leg: null
  swing_lift:
  - 0.0
  - 0.0
  - 0.1
  swing_start: 1.0
  swing_time: 1.0
  torso_offset:
  - 0.0
  - 0.0
  - 0.0
  torso_shift: 1.0
walk:
  velocity:
  - 0.11
  - 0.0
  yaw_rate: 0.0
  sequence:
  - LH
  - LF
  - RH
  - RF
  start: 0.5
  stride: 0.45
  swing_acceleration: 16.0
  sway_acceleration: 2.0
  load_time: 0.1
  support_margin: 0.05
  knee_margin: 0.6
  height: null
  leash: 0.1
  apex_height: 0.14
  touchdown_speed: 0.15
  touchdown_threshold: 0.1
  touchdown_tolerance: 0.01
  search_depth: 0.15
disturbances: []
random_pushes:
  seed: 0
  count: 0
  window:
  - 1.0
  - 5.0
  duration:
  - 0.3
  - 0.6
  force:
  - 20.0
  - 40.0
  vertical: 0.0
  targets:
  - body: base
    offset:
    - 0.0
    - 0.0
    - 0.0
    scale: 1.0
expect:
- metric: falls
  variant: null
  op: ==
  value: 0.0
  other: null
  known_failure: null
  description: the robot crosses the field without falling
  after: null
  whole_run: true
- metric: walk_distance
  variant: null
  op: '>='
  value: 2.0
  other: null
  known_failure: null
  description: it walks at least 2 m through the blocks
  after: null
  whole_run: true
- metric: walk_speed_mean
  variant: null
  op: '>='
  value: 0.1
  other: null
  known_failure: null
  description: at a measured 0.10 m/s or more (distance / time walking)
  after: null
  whole_run: true
- metric: touchdowns.early
  variant: null
  op: '>='
  value: 1.0
  other: null
  known_failure: null
  description: early touch-downs on blocks are detected
  after: null
  whole_run: false
- metric: block_strikes_missed
  variant: null
  op: ==
  value: 0.0
  other: null
  known_failure: null
  description: every strike of a swing foot on a block (MuJoCo's contacts) is detected
    within 25 ms
  after: null
  whole_run: false
- metric: touchdowns.none
  variant: null
  op: ==
  value: 0.0
  other: null
  known_failure: null
  description: every swing ends in a detected touch-down
  after: null
  whole_run: false
- metric: slipping_stance_phases
  variant: null
  op: ==
  value: 0.0
  other: null
  known_failure: '1 stance phase slides more than 1 cm: LF lands early (18.27 s) on
    the corner of a 9.5 cm block''s side edge (the sphere''s centre 0.55 cm beyond
    it) and slides 9.7 mm in its load, under the 1 cm re-step threshold, so it stays;
    when RH lifts off (18.8 s) it is RH''s diagonal foot at about 21 N, slides off
    the edge sideways and within 0.1 s drops 3 cm onto a lower neighbouring block
    (3.9 cm in the stance phase). The footholds are blind: a foot sphere landing within
    a radius of a block''s edge can slide off it; a foot that slides 1 cm while it
    takes its load swings again, one that slides off later, under another leg''s swing,
    cannot be lifted without the support it gives'
  description: no stance foot slides more than 1 cm within a stance phase
  after: null
  whole_run: true
- metric: knee_min
  variant: null
  op: '>='
  value: 0.5
  other: null
  known_failure: null
  description: no knee comes within 0.5 rad of straight (its singularity)
  after: null
  whole_run: false
- metric: tau_max
  variant: null
  op: <
  value: 80.0
  other: null
  known_failure: null
  description: stance-set changes need no torque beyond ANYmal's 80 Nm actuator limit
  after: null
  whole_run: false
variants: {}
ci:
  duration: 3.0
render:
  enabled: true
  times:
  - 6.0
  - 12.0
  - 18.0
  - 23.5
  width: 640
  height: 480
  camera:
    distance: 2.2
    azimuth: 120.0
    elevation: -20.0
    lookat:
    - 0.0
    - 0.0
    - -0.25
  video: none
  fps: 20.0
log:
  tf_rate: 100.0
  forces_rate: 25.0
  robot_rate: 1.0
  writer: process
sweep:
  grid: {}
  plot: null
  holds: standing
  slices: {}
  refine: false
  figure: null
  axes: {}
