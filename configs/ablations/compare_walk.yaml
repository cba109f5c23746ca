# Comparison study: walking over random blocks, the paper's controller and the two
# baselines (docs/BASELINES.md). Fig. 9's walk over 5 terrain seeds x controller:
# distance, falls, slip, touch-downs.
#
# Fixed as Fig. 9 (configs/fig09_rough_terrain.yaml, its values copied here): flat
# ground with 20 random blocks 2-10 cm high, 20-40 cm edges, in x 0.65-3.2 m, y -0.45-0.45 m
# (the seed is the grid), friction 0.8, QP mu 0.6; the crawl (LH, LF, RH, RF) commanded
# at 0.11 m/s with 0.45 m strides, swing blends of 16 m/s^2, the torso crossing over at
# 2 m/s^2, 14 cm apexes, searching 15 cm below a foothold; touch-downs detected from the
# swing foot's velocity error as the scenario does for every controller. Run:
# pidexp sweep configs/ablations/compare_walk.yaml --workers 2
name: compare_walk
description: "walking over random blocks: 5 terrain seeds x controller (paper, wbqp, joint_pd), Fig. 9's walk"
scenario: walk
duration: 24.0
terrain:
  kind: blocks
  seed: 1
  blocks:
    count: 20
    height: [0.02, 0.10]
    size: [0.2, 0.4]
    region: [0.65, 3.2, -0.45, 0.45]
walk:
  velocity: [0.11, 0.0]
  stride: 0.45
  swing_acceleration: 16.0
  sway_acceleration: 2.0
  apex_height: 0.14
  search_depth: 0.15
expect:
  - {metric: falls, op: "==", value: 0, description: "the robot crosses the field without falling"}
  - {metric: walk_distance, op: ">=", value: 2.0, description: "it walks at least 2 m through the blocks"}
  - {metric: slipping_stance_phases, op: "==", value: 0,
     description: "no stance foot slides more than 1 cm within a stance phase"}
sweep:
  grid:
    terrain.seed: [1, 2, 3, 4, 5]
    controller.kind: [hierarchical, wbqp, joint_pd]
  # a run holds when it does not fall and every claim below holds: the standing studies'
  # slip < 3 mm is no claim of a walk over blocks (its stance feet slide 1-13 cm by design)
  holds: claims
  plot: {kind: bars, x: terrain.seed, facet: controller.kind,
         metrics: [walk_distance, falls, slip_max, slipping_stance_phases, touchdowns.early,
                   touchdowns.none]}
ci:
  duration: 1.5
