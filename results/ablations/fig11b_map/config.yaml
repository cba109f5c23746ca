name: fig11b_map
description: Fig. 11(b)'s claims over support margin (torso shift) x floor friction
  on the 15° slope
scenario: walk
figure: fig11b
duration: 32.0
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
  description: the robot walks up the slope without falling
  after: null
  whole_run: true
- metric: walk_distance
  variant: null
  op: '>='
  value: 1.5
  other: null
  known_failure: null
  description: it climbs at least 1.5 m along the slope's x (horizontal)
  after: null
  whole_run: true
- metric: walk_speed_mean
  variant: null
  op: '>='
  value: 0.05
  other: null
  known_failure: null
  description: at a measured 0.05 m/s or more (distance / time walking)
  after: null
  whole_run: true
- metric: slip_max
  variant: null
  op: <
  value: 0.003
  other: null
  known_failure: null
  description: no stance foot slides more than 3 mm (as in Fig. 11(a))
  after: null
  whole_run: false
- metric: cone_max_measured_settled
  variant: null
  op: <
  value: 1.0
  other: null
  known_failure: null
  description: the stance feet's measured contact forces stay inside their cones outside
    the 10 ticks (25 ms) after each touch-down's impact
  after: null
  whole_run: false
- metric: cone_max_measured
  variant: null
  op: <
  value: 1.0
  other: null
  known_failure: 'when a front foot strikes the slope (LF at 11.29 s and 18.16 s)
    the hind stance foot RH reaches its cone edge (1 - 1e-16, 1.0) for a tick: the
    swing foot meets the ground 5 ticks before its touch-down is detected, while the
    controller still takes it for a swing foot; within round-off of 1 is at the edge,
    where "<" does not hold. Outside those ticks the hind feet use up to 0.98 of their
    cones while a front leg swings (the slope''s friction budget)'
  description: '... and at every tick'
  after: 11.28
  whole_run: false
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
  description: no joint torque reaches ANYmal's 80 Nm actuator limit
  after: null
  whole_run: false
variants: {}
ci:
  duration: 4.0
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
    margin_friction:
      title: support margin of the torso's shift into each support triangle x floor
        friction
      grid:
        walk.support_margin:
          start: 0.0
          stop: 0.1
          step: 0.05
        sim.friction:
          start: 0.4
          stop: 0.7
          step: 0.1
      set: {}
      x: walk.support_margin
      y: sim.friction
  refine: true
  figure: fig11_slope_walk
  axes:
    walk.support_margin:
      label: support margin
      unit: m
    sim.friction:
      label: floor friction
      unit: ''
