name: fig11_slope_walk
description: 'Fig. 11(b): static walk up the 15° slope'
scenario: walk
figure: fig11b
duration: 14.0
variant: shift_100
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
  mu: 0.45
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
  solver: piqp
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
  - 0.02
  - 0.0
  sequence:
  - LH
  - LF
  - RH
  - RF
  start: 1.5
  shift_time: 1.2
  swing_time: 0.8
  load_time: 0.2
  torso_shift: 1.0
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
expect:
- metric: falls
  variant: shift_60
  op: ==
  value: 0.0
  other: null
  known_failure: null
  description: the robot walks up the slope without falling
- metric: walk_distance
  variant: shift_60
  op: '>'
  value: 0.15
  other: null
  known_failure: null
  description: 'it climbs more than 0.15 m (commanded: 0.02 m/s for 12.5 s = 0.25
    m)'
- metric: slip_max
  variant: shift_60
  op: <
  value: 0.003
  other: null
  known_failure: null
  description: no stance foot slides more than 3 mm (as in Fig. 11(a))
- metric: cone_max_measured
  variant: shift_60
  op: <
  value: 1.0
  other: null
  known_failure: null
  description: the stance feet's measured contact forces stay inside their cones
- metric: tau_max
  variant: shift_60
  op: <
  value: 80.0
  other: null
  known_failure: null
  description: no joint torque reaches ANYmal's 80 Nm actuator limit
- metric: falls
  variant: shift_100
  op: ==
  value: 0.0
  other: null
  known_failure: 'the third shift (before RH lifts) moves the torso over the LF-RF-LH
    triangle, to x = 0.15 m while the RH foot stands at x = -0.35 m and 0.13 m lower
    on the slope: the RH leg stretches to its full length (hip to foot 0.60 m, knee
    1.0 -> 0.19 rad at t = 6.73 s, straight at 6.78 s), passes through its singularity,
    the feet slide (0.75 m) and the robot falls at t = 6.99 s (after the singularity
    the run is chaotic: builds that agree to 1e-12 per tick fall 0.3 s apart). With
    the torso 60 % of the way (shift_60) the leg keeps its reach'
  description: 'torso over the triangle''s centroid: the robot walks up without falling'
variants: {}
ci:
  duration: 3.0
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
sweep:
  grid: {}
  plot: null
