# Walking up the 15° slope under pushes (issue 18; the paper: "the robot is able to walk up
# the slope and is robust to disturbances"): Fig. 11(b)'s walk while seeded pushes hit the
# torso and the swing leg's foot, as Fig. 8's person does to the standing robot.
#
# - The walk, slope, friction and QP of configs/fig11_slope_walk.yaml.
# - 24 pushes, one per 1.15 s slot from 3 s to 30.5 s, each 0.3-0.6 s long, in a
#   horizontal direction drawn uniformly (up to 30 % vertical), alternating between the
#   torso and the swing foot (`body: swing`: the foot of the leg that swings at the tick;
#   while four feet stand such a push acts on nothing). Magnitudes: 15 N on the torso,
#   10 N on the swing foot (what Figs. 8 and 11(a) hold standing; `scale` 2/3).
# - Variants: the same pushes at 1.5x, 2x and 3x (the largest that holds is in the README).
# - Claims at 1x: no fall, 1.2 m climbed, the estimates follow the pushes as in Fig. 8,
#   knees clear of straight. Slip is reported, not claimed: on this slope the QP's cones
#   leave about 14 N of tangential force for everything the robot does; a 15 N push
#   takes it all (Fig. 11(a) holds 15 N standing, on four feet).
name: walk_slope_pushes
description: "Fig. 11(b)'s walk up the 15° slope under seeded pushes on the torso and the swing foot"
scenario: walk
figure: walk_pushes
duration: 32.0
sim:
  friction: 0.5
terrain:
  kind: slope
  slope_deg: 15.0
controller:
  mu: 0.45
walk:
  velocity: [0.06, 0.0]
  start: 1.5
  swing_acceleration: 6.0
  sway_acceleration: 1.0
random_pushes:
  seed: 11
  count: 24
  window: [3.0, 30.6]
  duration: [0.3, 0.6]
  force: [15.0, 15.0]
  vertical: 0.3
  targets:
    - {body: base}
    - {body: swing, scale: 0.6667}
variants:
  x1: {}
  x1_5: {random_pushes: {force: [22.5, 22.5]}}
  x2: {random_pushes: {force: [30.0, 30.0]}}
  x3: {random_pushes: {force: [45.0, 45.0]}}
render:
  times: [10.0, 20.0]
  camera: {distance: 2.2, azimuth: 120.0, elevation: -15.0, lookat: [0, 0, -0.25]}
expect:
  - {metric: falls, variant: x1, op: "==", value: 0, whole_run: true, description: "15 N on the torso, 10 N on the swing foot: the robot walks up without falling"}
  - {metric: walk_distance, variant: x1, op: ">=", value: 1.2, whole_run: true, description: "and climbs at least 1.2 m (1.5 m without pushes)"}
  - {metric: fext_hat_rel_error_torso, variant: x1, op: "<", value: 0.5, description: "the torso estimate F-hat_x follows the pushes on the torso (relative rms error < 0.5, as Fig. 8)"}
  - {metric: fext_hat_rel_error_swing_walk, variant: x1, op: "<", value: 0.5, description: "the swing-foot estimate follows the pushes on the swing foot (relative rms error < 0.5, as Fig. 8)"}
  - {metric: knee_min, variant: x1, op: ">=", value: 0.5, description: "no knee within 0.5 rad of straight"}
ci:
  duration: 3.3  # before the first push ends: every variant's quick run completes
