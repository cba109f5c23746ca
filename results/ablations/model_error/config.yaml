name: model_error
description: controller model mass scale x gravity compensation, standing on the 15°
  slope
scenario: stand
figure: null
duration: 2.5
variant: null
sim:
  dt: 0.0005
  friction: 0.5
  noslip_iterations: 20
  impratio: 10.0
control:
  dt: 0.0025
terrain:
  kind: slope
  slope_deg: 15.0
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
  mu: 0.45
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
    - 15000.0
    - 15000.0
    - 20000.0
    - 4000.0
    - 4000.0
    - 3000.0
    damping:
    - 870.0
    - 870.0
    - 1000.0
    - 126.0
    - 126.0
    - 95.0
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
    t_start: 0.5
    t_end: 1.0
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
- metric: fall
  variant: null
  op: ==
  value: 0.0
  other: null
  known_failure: null
  description: the robot keeps standing
  after: null
  whole_run: false
- metric: cone_max_measured
  variant: null
  op: <
  value: 1.0
  other: null
  known_failure: null
  description: every stance foot stays inside its friction cone
  after: null
  whole_run: false
- metric: slip_max
  variant: null
  op: <
  value: 0.003
  other: null
  known_failure: null
  description: no stance foot slides more than 3 mm
  after: null
  whole_run: false
variants: {}
ci:
  duration: 1.0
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
    controller.model.mass_scale:
    - 0.8
    - 0.9
    - 1.0
    - 1.1
    - 1.2
    controller.gravity_comp.end:
    - 1.0
    - 0.5
    - 0.0
  plot:
    kind: lines
    x: controller.model.mass_scale
    y: controller.gravity_comp.end
    facet: null
    metrics:
    - cone_max_measured
    - slip_max
  holds: claims
  slices: {}
  refine: false
  figure: null
  axes: {}
