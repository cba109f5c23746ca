name: fig10_map
description: Fig. 10's claims over floor friction x slope (QP mu = 0.9 x floor friction)
scenario: stand
figure: fig10
duration: 6.0
variant: null
sim:
  dt: 0.0005
  friction: 0.38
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
  mu_fraction: 0.9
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
- metric: cone_max_measured
  variant: without_constrained
  op: '>='
  value: 1.0
  other: null
  known_failure: null
  description: without tau_c a foot's measured contact force reaches its friction
    cone's edge (MuJoCo's force cannot leave it)
  after: null
  whole_run: false
- metric: slip_max
  variant: without_constrained
  op: '>'
  value: 0.003
  other: null
  known_failure: null
  description: without tau_c the feet slide on the slope (more than 3 mm) or the robot
    falls
  after: null
  whole_run: false
- metric: cone_max_measured
  variant: without_constrained
  op: '>'
  value: null
  other: with_constrained
  known_failure: null
  description: without tau_c the most loaded foot uses more of its cone than with
    it
  after: null
  whole_run: false
- metric: cone_max_measured
  variant: with_constrained
  op: <
  value: 1.0
  other: null
  known_failure: null
  description: with tau_c every stance foot's measured force stays inside its cone
  after: null
  whole_run: false
- metric: slip_max
  variant: with_constrained
  op: <
  value: 0.003
  other: null
  known_failure: null
  description: with tau_c no stance foot slides more than 3 mm
  after: null
  whole_run: false
- metric: fall
  variant: with_constrained
  op: ==
  value: 0.0
  other: null
  known_failure: null
  description: with tau_c the robot keeps standing
  after: null
  whole_run: false
variants:
  without_constrained:
    controller:
      constrained_space: false
  with_constrained:
    controller:
      constrained_space: true
ci:
  duration: 1.0
render:
  enabled: false
  times:
  - 3.0
  width: 640
  height: 480
  camera:
    distance: 2.2
    azimuth: 60.0
    elevation: -15.0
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
  grid: {}
  plot: null
  holds: claims
  slices:
    friction_slope:
      title: floor friction x slope (QP mu = 0.9 x floor friction)
      grid:
        sim.friction:
          start: 0.3
          stop: 0.6
          step: 0.02
        terrain.slope_deg:
          start: 10.0
          stop: 20.0
          step: 2.0
      set: {}
      x: sim.friction
      y: terrain.slope_deg
    friction_at_15:
      title: floor friction at the figure's 15° slope
      grid:
        sim.friction:
          start: 0.3
          stop: 0.6
          step: 0.02
        terrain.slope_deg:
        - 15.0
      set: {}
      x: sim.friction
      y: null
  refine: true
  figure: fig10_slope_stand
  axes:
    sim.friction:
      label: floor friction
      unit: ''
    terrain.slope_deg:
      label: slope
      unit: °
