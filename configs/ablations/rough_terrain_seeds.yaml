# Study: Fig. 9's walk through random blocks on further terrains. The block field
# (count, heights, sizes, region) is Fig. 9's; only the seed changes. The five seeds
# below were chosen before the first run of the new walk (issue 18) and are never
# changed: a seed is not tuned after seeing its result.
# Run: pidexp sweep configs/ablations/rough_terrain_seeds.yaml --workers 2
name: rough_terrain_seeds
description: "Fig. 9's walk through random blocks on five further terrain seeds"
scenario: walk
figure: fig09
duration: 24.0
terrain:
  kind: blocks
  seed: 0
  blocks:
    count: 20
    height: [0.02, 0.10]
    size: [0.2, 0.4]
    region: [0.5, 3.2, -0.45, 0.45]
sweep:
  grid:
    terrain.seed: [1, 2, 3, 4, 5]
ci:
  duration: 3.0
