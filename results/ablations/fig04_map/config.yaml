name: fig04_map
description: Fig. 4's claims over push magnitude x direction and x time profile, consistent
  and printed prediction
scenario: stand
figure: fig04
duration: 5.0
variant: null
sim:
  dt: 0.0005
  friction: 0.5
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
  duration: 3.0
  force:
  - 45.0
  - 45.0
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
  variant: with_fx
  op: <
  value: 0.95
  other: null
  known_failure: during the push RH is held at 0.90 of its cone (the QP's mu = 0.45
    of 0.5), but when the step push ends at t = 4 s the estimate still holds the push
    for a few ticks and RH reaches 0.98
  description: with F-hat_x every stance foot stays inside its cone, with margin (MuJoCo's
    measured forces)
  after: 4.0
  whole_run: false
- metric: cone_max_measured
  variant: without_fx
  op: '>='
  value: 0.99
  other: null
  known_failure: with the consistent prediction the torso impedance force that balances
    the push is already in tau_u, so leaving F-hat_x out changes eta little; here
    it errs on the safe side (max 0.86)
  description: without F-hat_x a foot's force reaches the edge of its cone
  after: 4.0
  whole_run: false
- metric: cone_max_measured
  variant: without_fx
  op: '>'
  value: null
  other: with_fx
  known_failure: 'same cause: without F-hat_x the max is 0.86, with it 0.98 (at the
    push''s release)'
  description: leaving F-hat_x out of the QP uses more of the friction cone
  after: 4.0
  whole_run: false
- metric: slip_max
  variant: with_fx
  op: <
  value: 0.003
  other: null
  known_failure: null
  description: with F-hat_x no stance foot slides more than 3 mm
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
variants:
  without_fx:
    controller:
      use_fext_hat: false
  with_fx:
    controller:
      use_fext_hat: true
ci:
  duration: 2.0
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
    direction_consistent:
      title: 'consistent prediction: step push 1-4 s, magnitude x direction'
      grid:
        disturbances.0.force:
          magnitude:
            start: 20.0
            stop: 120.0
            step: 20.0
          direction_deg:
            start: 0.0
            stop: 180.0
            step: 45.0
          z: 0.0
      set:
        controller.contact_prediction: consistent
      x: disturbances.0.force@magnitude
      y: disturbances.0.force@direction
    direction_printed:
      title: 'printed Eq. (24): step push 1-4 s, magnitude x direction'
      grid:
        disturbances.0.force:
          magnitude:
            start: 20.0
            stop: 120.0
            step: 20.0
          direction_deg:
            start: 0.0
            stop: 180.0
            step: 45.0
          z: 0.0
      set:
        controller.contact_prediction: printed
      x: disturbances.0.force@magnitude
      y: disturbances.0.force@direction
    profile_consistent:
      title: 'consistent prediction: push at 45°, magnitude x time profile'
      grid:
        disturbances.0.force:
          magnitude:
            start: 20.0
            stop: 120.0
            step: 20.0
          direction_deg:
          - 45.0
          z: 0.0
        profile:
          cases:
            step 3 s:
              disturbances.0.duration: 3.0
            ramp 1+1+1 s:
              disturbances.0.duration: 3.0
              disturbances.0.rise: 1.0
              disturbances.0.fall: 1.0
            impulse 0.2 s:
              disturbances.0.duration: 0.2
            impulse 0.05 s:
              disturbances.0.duration: 0.05
      set:
        controller.contact_prediction: consistent
      x: disturbances.0.force@magnitude
      y: profile
    profile_printed:
      title: 'printed Eq. (24): push at 45°, magnitude x time profile'
      grid:
        disturbances.0.force:
          magnitude:
            start: 20.0
            stop: 120.0
            step: 20.0
          direction_deg:
          - 45.0
          z: 0.0
        profile:
          cases:
            step 3 s:
              disturbances.0.duration: 3.0
            ramp 1+1+1 s:
              disturbances.0.duration: 3.0
              disturbances.0.rise: 1.0
              disturbances.0.fall: 1.0
            impulse 0.2 s:
              disturbances.0.duration: 0.2
            impulse 0.05 s:
              disturbances.0.duration: 0.05
      set:
        controller.contact_prediction: printed
      x: disturbances.0.force@magnitude
      y: profile
  refine: true
  figure: fig04_push
  axes:
    disturbances.0.force@magnitude:
      label: push
      unit: N
    disturbances.0.force@direction:
      label: direction
      unit: °
    profile:
      label: time profile
      unit: ''
