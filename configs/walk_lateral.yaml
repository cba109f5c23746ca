# A lateral walk: the crawl commanded at 0.04 m/s to its left on flat ground (issue 18:
# 0.5 m in at most 20 s).
#
# The timing law: a 4.7 s cycle, strides of 0.19 m sideways (the same law as forward; a
# sideways stride is short: the legs abduct, the stance is 0.4 m wide). The command ramps
# up over the first cycle, so the nominal path covers 0.04 (20 - 0.5 - 2.36) = 0.69 m.
# Claims: at least 0.5 m to the left in 20 s, no fall, no slip, knees clear of straight.
name: walk_lateral
description: "a static crawl walking sideways (left) at 0.04 m/s"
scenario: walk
figure: fig09
duration: 20.0
walk:
  velocity: [0.0, 0.04]
  swing_acceleration: 6.0  # a gentle swing: turning and sideways steps make thin triangles
render:
  times: [5.0, 12.0, 19.5]
  camera: {distance: 2.2, azimuth: 200.0, elevation: -20.0, lookat: [0, 0, -0.25]}
expect:
  - {metric: falls, op: "==", value: 0, whole_run: true, description: "the robot walks sideways without falling"}
  - {metric: walk_distance, op: ">=", value: 0.5, whole_run: true, description: "it walks at least 0.5 m to its left in 20 s"}
  - {metric: slipping_stance_phases, op: "==", value: 0, description: "no stance phase slides more than 1 cm"}
  - {metric: knee_min, op: ">=", value: 0.5, description: "no knee within 0.5 rad of straight"}
ci:
  duration: 3.0
