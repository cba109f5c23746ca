# Study: Fig. 9's walk through random blocks on further terrains. The block field
# (count, heights, sizes, region) and the walk are Fig. 9's; only the seed changes.
# The five seeds below were chosen before the first run of the new walk (issue 18)
# and are never changed: a seed is not tuned after seeing its result. (The field's
# region then started at x = 0.5 m, where a 40 cm block could reach under the front
# feet of the standing pose; it starts at 0.65 m since, for every seed.)
# Run: pidexp sweep configs/ablations/rough_terrain_seeds.yaml --workers 2
name: rough_terrain_seeds
description: "Fig. 9's walk on five further block fields"
scenario: walk
figure: fig09
duration: 24.0
walk:
  velocity: [0.11, 0.0]
  stride: 0.45
  swing_acceleration: 16.0
  sway_acceleration: 2.0
  apex_height: 0.14
  search_depth: 0.15
terrain:
  kind: blocks
  seed: 0
  blocks:
    count: 20
    height: [0.02, 0.10]
    size: [0.2, 0.4]
    region: [0.65, 3.2, -0.45, 0.45]
sweep:
  grid:
    terrain.seed: [1, 2, 3, 4, 5]
  # a seed holds when it does not fall and every claim below holds (the standing
  # studies' slip < 3 mm is no claim of a walk over blocks)
  holds: claims
  plot: {kind: lines, x: terrain.seed,
         metrics: [walk_distance, walk_speed_mean, slipping_stance_phases,
                   block_strikes_missed, knee_min]}
expect:
  - {metric: falls, op: "==", value: 0, description: "the robot crosses the field without falling"}
  - {metric: walk_distance, op: ">=", value: 2.0, description: "it walks at least 2 m through the blocks"}
  - {metric: walk_speed_mean, op: ">=", value: 0.10, description: "at a measured 0.10 m/s or more"}
  - {metric: block_strikes_missed, op: "==", value: 0, description: "every strike on a block is detected within 25 ms"}
  - {metric: slipping_stance_phases, op: "==", value: 0, description: "no stance phase slides more than 1 cm"}
  - {metric: knee_min, op: ">=", value: 0.5, description: "no knee within 0.5 rad of straight"}
ci:
  duration: 3.0
