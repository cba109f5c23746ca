# A turn on the spot: the crawl commanded to turn at 0.1 rad/s on flat ground, no forward
# or lateral velocity (issue 18: 90° within 10° in at most 30 s).
#
# The timing law turns the command into the feet's speed (|w x r| = 0.041 m/s at the
# feet, 0.41 m from the centre): a 4.7 s cycle, strides of 0.2 m along the circle. The
# command ramps up over the first cycle (half a cycle's turn lost: 0.24 rad), so the
# nominal heading reaches 90° at t = 0.5 + 2.36 + 15.71 = 18.6 s, the run's end. The
# claims: the torso and the feet's footprint have turned 90° +- 10°, no fall, no slip.
name: walk_turn
description: "a static crawl turning on the spot by 90° at 0.1 rad/s"
scenario: walk
figure: walk_turn
duration: 18.6
walk:
  velocity: [0.0, 0.0]
  yaw_rate: 0.1
  swing_acceleration: 6.0  # a gentle swing: turning and sideways steps make thin triangles
render:
  times: [4.0, 10.0, 18.5]
  camera: {distance: 2.0, azimuth: 150.0, elevation: -35.0, lookat: [0, 0, -0.3]}
expect:
  - {metric: falls, op: "==", value: 0, whole_run: true, description: "the robot turns without falling"}
  - {metric: walk_yaw_deg, op: ">=", value: 80.0, whole_run: true, description: "the torso turns 90° (at least 80°) ..."}
  - {metric: walk_yaw_deg, op: "<=", value: 100.0, whole_run: true, description: "... and at most 100°"}
  - {metric: walk_feet_yaw_deg, op: ">=", value: 80.0, whole_run: true, description: "the feet turn with it (at least 80°) ..."}
  - {metric: walk_feet_yaw_deg, op: "<=", value: 100.0, whole_run: true, description: "... and at most 100°"}
  - {metric: slipping_stance_phases, op: "==", value: 0, description: "no stance phase slides more than 1 cm"}
  - {metric: knee_min, op: ">=", value: 0.5, description: "no knee within 0.5 rad of straight"}
ci:
  duration: 3.0
