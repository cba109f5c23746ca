name: compare_hierarchy
description: 'the hierarchy: swing-foot error vs torso deflection under a torso push,
  per controller'
scenario: stand
figure: null
duration: 4.0
variant: null
sim:
  dt: 0.0005
  friction: 0.8
  noslip_iterations: 20
  impratio: 10.0
control:
  dt: 0.0025
terrain:
  kind: flat
  slope_deg: 0.0
  seed: 0
  blocks:
    count: 20
    height:
    - 0.02
    - 0.08
    size:
    - 0.15
    - 0.4
    region:
    - 0.5
    - 3.0
    - -0.6
    - 0.6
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
  swing_leg: RF
  swing_lift:
  - 0.05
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
  - 0.1
  - 0.0
  yaw_rate: 0.0
  sequence:
  - LH
  - LF
  - RH
  - RF
  start: 0.5
  stride: 0.45
  swing_acceleration: 12.0
  sway_acceleration: 1.5
  load_time: 0.1
  support_margin: 0.05
  knee_margin: 0.6
  height: null
  leash: 0.1
  apex_height: 0.08
  touchdown_speed: 0.15
  touchdown_threshold: 0.1
  touchdown_tolerance: 0.01
  search_depth: 0.1
disturbances:
- start: 2.5
  duration: 0.5
  force:
  - 0.0
  - 0.0
  - 0.0
  torque:
  - 0.0
  - 0.0
  - 0.0
  body: base
  offset:
  - 0.0
  - 0.0
  - 0.0
  rise: 0.0
  fall: 0.0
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
- metric: swing_dev_max_push
  variant: with_fx
  op: <
  value: 0.005
  other: null
  known_failure: null
  description: the swing foot keeps tracking its target during the push (within 5
    mm)
  after: null
  whole_run: false
- metric: fall
  variant: with_fx
  op: ==
  value: 0.0
  other: null
  known_failure: null
  description: the robot keeps standing
  after: null
  whole_run: false
- metric: swing_dev_max_push
  variant: without_fx
  op: <
  value: 0.005
  other: null
  known_failure: null
  description: the swing foot keeps tracking its target during the push (within 5
    mm)
  after: null
  whole_run: false
- metric: fall
  variant: without_fx
  op: ==
  value: 0.0
  other: null
  known_failure: null
  description: the robot keeps standing
  after: null
  whole_run: false
variants:
  with_fx:
    controller:
      use_fext_hat: true
  without_fx:
    controller:
      use_fext_hat: false
ci:
  duration: 2.7
render:
  enabled: false
  times: []
  width: 640
  height: 480
  camera:
    distance: 1.9
    azimuth: 135.0
    elevation: -18.0
    lookat:
    - 0.0
    - 0.0
    - -0.22
  video: none
  fps: 20.0
log:
  tf_rate: 100.0
  forces_rate: 25.0
  robot_rate: 1.0
  writer: process
sweep:
  grid:
    disturbances.0.force:
      magnitude:
      - 10.0
      - 20.0
      - 30.0
      - 42.4
      - 50.0
      - 60.0
      direction_deg:
      - 45.0
      z: 0.0
    controller.kind:
    - hierarchical
    - wbqp
    - joint_pd
  plot:
    kind: pairs
    x: disturbances.0.force
    y: null
    facet: controller.kind
    metrics:
    - torso_dev_max_push
    - swing_dev_max_push
  holds: claims
  slices: {}
  refine: false
  figure: null
  axes: {}
