name: fig08_random_interaction
description: 'Fig. 8: random pushes on the raised swing leg and on the torso'
scenario: stand
figure: fig08
duration: 10.0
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
disturbances: []
random_pushes:
  seed: 8
  count: 8
  window:
  - 2.5
  - 9.5
  duration:
  - 0.3
  - 0.6
  force:
  - 15.0
  - 30.0
  vertical: 0.3
  targets:
  - body: base
    offset:
    - 0.0
    - 0.0
    - 0.0
    scale: 1.0
  - body: RF_SHANK
    offset:
    - 0.1
    - 0.02
    - -0.298
    scale: 1.0
expect:
- metric: fall
  variant: null
  op: ==
  value: 0.0
  other: null
  known_failure: null
  description: the robot keeps its stance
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
- metric: cone_max_measured
  variant: null
  op: <
  value: 1.0
  other: null
  known_failure: null
  description: the stance feet's measured contact forces stay inside their cones
  after: null
  whole_run: false
- metric: swing_scrape_ticks
  variant: null
  op: ==
  value: 0.0
  other: null
  known_failure: null
  description: the raised foot is not pushed into the ground
  after: null
  whole_run: false
- metric: fext_hat_rel_error_torso
  variant: null
  op: <
  value: 0.5
  other: null
  known_failure: null
  description: the torso estimate F-hat_x follows the pushes on the torso (relative
    rms error < 0.5)
  after: null
  whole_run: false
- metric: fext_hat_rel_error_swing
  variant: null
  op: <
  value: 0.5
  other: null
  known_failure: null
  description: the swing-foot estimate follows the pushes on the swing foot (relative
    rms error < 0.5)
  after: null
  whole_run: false
variants: {}
ci:
  duration: 3.0
render:
  enabled: true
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
sweep:
  grid: {}
  plot: null
  holds: standing
  slices: {}
  refine: false
  figure: null
  axes: {}
