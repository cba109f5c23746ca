# Comparison study: walking over random blocks, the paper's controller and the two
# baselines (docs/BASELINES.md). Fig. 9's walk over 5 terrain seeds x controller:
# distance, falls, slip, touch-downs.
#
# Fixed as Fig. 9 (configs/fig09_rough_terrain.yaml, its values copied here): flat
# ground with 14 random blocks 2-5 cm high, 15-30 cm edges, in x 0.5-1.4 m, y -0.4-0.4 m
# (the seed is the grid), friction 0.8, QP mu 0.6; the static crawl (LH, LF, RH, RF)
# at 0.05 m/s, touch-downs detected from the swing foot's velocity error (0.1 m/s) as
# the scenario does for every controller. Run:
# pidexp sweep configs/ablations/compare_walk.yaml --workers 2
name: compare_walk
description: "walking over random blocks: 5 terrain seeds x controller (paper, wbqp, joint_pd), Fig. 9's walk"
scenario: walk
duration: 15.0
terrain:
  kind: blocks
  seed: 1
  blocks:
    count: 14
    height: [0.02, 0.05]
    size: [0.15, 0.3]
    region: [0.5, 1.4, -0.4, 0.4]
walk:
  velocity: [0.05, 0.0]
  sequence: [LH, LF, RH, RF]
  start: 0.5
  shift_time: 0.6
  swing_time: 0.6
  load_time: 0.2
  torso_shift: 1.0
  apex_height: 0.08
  touchdown_speed: 0.15
  touchdown_threshold: 0.1
  touchdown_tolerance: 0.01
  search_depth: 0.1
expect:
  - {metric: falls, op: "==", value: 0, description: "the robot crosses the field without falling"}
  - {metric: walk_distance, op: ">", value: 0.4, description: "it walks more than 0.4 m"}
  - {metric: slipping_stance_phases, op: "==", value: 0,
     description: "no stance foot slides more than 1 cm within a stance phase"}
sweep:
  grid:
    terrain.seed: [1, 2, 3, 4, 5]
    controller.kind: [hierarchical, wbqp, joint_pd]
  plot: {kind: bars, x: terrain.seed, facet: controller.kind,
         metrics: [walk_distance, falls, slip_max, slipping_stance_phases, touchdowns.early,
                   touchdowns.none]}
ci:
  duration: 1.5
