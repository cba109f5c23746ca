name: walk_slope_pushes
description: Fig. 11(b)'s walk up the 15° slope under seeded pushes on the torso and
  the swing foot
scenario: walk
figure: walk_pushes
duration: 32.0
variant: x3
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
  - 0.06
  - 0.0
  yaw_rate: 0.0
  sequence:
  - LH
  - LF
  - RH
  - RF
  start: 1.5
  stride: 0.45
  swing_acceleration: 6.0
  sway_acceleration: 1.0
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
  seed: 11
  count: 24
  window:
  - 3.0
  - 30.6
  duration:
  - 0.3
  - 0.6
  force:
  - 45.0
  - 45.0
  vertical: 0.3
  targets:
  - body: base
    offset:
    - 0.0
    - 0.0
    - 0.0
    scale: 1.0
  - body: swing
    offset:
    - 0.0
    - 0.0
    - 0.0
    scale: 0.6667
expect:
- metric: falls
  variant: x1
  op: ==
  value: 0.0
  other: null
  known_failure: null
  description: '15 N on the torso, 10 N on the swing foot: the robot walks up without
    falling'
  after: null
  whole_run: true
- metric: walk_distance
  variant: x1
  op: '>='
  value: 1.2
  other: null
  known_failure: null
  description: and climbs at least 1.2 m (1.5 m without pushes)
  after: null
  whole_run: true
- metric: fext_hat_rel_error_torso
  variant: x1
  op: <
  value: 0.5
  other: null
  known_failure: null
  description: the torso estimate F-hat_x follows the pushes on the torso (relative
    rms error < 0.5, as Fig. 8)
  after: null
  whole_run: false
- metric: fext_hat_rel_error_swing_walk
  variant: x1
  op: <
  value: 0.5
  other: null
  known_failure: null
  description: the swing-foot estimate follows the pushes on the swing foot (relative
    rms error < 0.5, as Fig. 8)
  after: null
  whole_run: false
- metric: knee_min
  variant: x1
  op: '>='
  value: 0.5
  other: null
  known_failure: null
  description: no knee within 0.5 rad of straight
  after: null
  whole_run: false
variants: {}
ci:
  duration: 3.3
render:
  enabled: true
  times:
  - 10.0
  - 20.0
  width: 640
  height: 480
  camera:
    distance: 2.2
    azimuth: 120.0
    elevation: -15.0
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
sweep:
  grid: {}
  plot: null
  holds: standing
  slices: {}
  refine: false
  figure: null
  axes: {}
