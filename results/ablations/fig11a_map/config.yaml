name: fig11a_map
description: Fig. 11(a)'s claims over push magnitude x floor friction on the 15° slope,
  one push per run
scenario: stand
figure: fig11
duration: 3.0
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
disturbances:
- start: 1.0
  duration: 1.0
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
- metric: cone_max_measured
  variant: null
  op: <
  value: 1.0
  other: null
  known_failure: null
  description: every stance foot's measured contact force stays inside its cone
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
- metric: fall
  variant: null
  op: ==
  value: 0.0
  other: null
  known_failure: null
  description: the robot keeps standing
  after: null
  whole_run: false
variants: {}
ci:
  duration: 1.5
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
  grid: {}
  plot: null
  holds: claims
  slices:
    uphill:
      title: push up the slope (+x)
      grid:
        disturbances.0.force:
          magnitude:
            start: 10.0
            stop: 80.0
            step: 10.0
          direction_deg:
          - 0.0
          z: 0.0
        sim.friction:
          start: 0.3
          stop: 0.6
          step: 0.05
      set: {}
      x: disturbances.0.force@magnitude
      y: sim.friction
    downhill:
      title: push down the slope (-x)
      grid:
        disturbances.0.force:
          magnitude:
            start: 10.0
            stop: 80.0
            step: 10.0
          direction_deg:
          - 180.0
          z: 0.0
        sim.friction:
          start: 0.3
          stop: 0.6
          step: 0.05
      set: {}
      x: disturbances.0.force@magnitude
      y: sim.friction
    across:
      title: push across the slope (+y)
      grid:
        disturbances.0.force:
          magnitude:
            start: 10.0
            stop: 80.0
            step: 10.0
          direction_deg:
          - 90.0
          z: 0.0
        sim.friction:
          start: 0.3
          stop: 0.6
          step: 0.05
      set: {}
      x: disturbances.0.force@magnitude
      y: sim.friction
  refine: true
  figure: fig11_slope_interaction
  axes:
    disturbances.0.force@magnitude:
      label: push
      unit: N
    sim.friction:
      label: floor friction
      unit: ''
