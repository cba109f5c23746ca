"""The terrain's ground height: one point and many points at once, blocks and the slope."""

from __future__ import annotations

import math

import numpy as np

from pidexp.sim.terrain import Block, Terrain

# two overlapping blocks: where both stand, the first listed gives the height
BLOCKS = (Block(centre=(1.0, 0.0), size=(0.4, 0.2), height=0.05),
          Block(centre=(1.15, 0.05), size=(0.3, 0.3), height=0.08))


def test_height_under_blocks_edges_and_floor():
    terrain = Terrain(kind="blocks", blocks=BLOCKS)
    assert terrain.height(1.0, 0.0) == 0.05
    assert terrain.height(1.2, 0.05) == 0.05  # in both: the first block's
    assert terrain.height(1.25, 0.15) == 0.08  # in the second only
    assert terrain.height(1.2, 0.1) == 0.05  # on the first block's edge (inside)
    assert terrain.height(0.79, 0.0) == 0.0
    assert Terrain().height(3.0, -2.0) == 0.0


def test_heights_of_many_points_are_the_points_one_by_one():
    rng = np.random.default_rng(3)
    x, y = rng.uniform(0.6, 1.5, 500), rng.uniform(-0.3, 0.3, 500)
    x[:3], y[3] = np.nan, np.inf  # a point not finite has no ground
    for terrain in (Terrain(kind="blocks", blocks=BLOCKS), Terrain(),
                    Terrain(kind="slope", slope_deg=15.0)):
        one_by_one = [terrain.height(a, b) if np.isfinite(a + b) else np.nan
                      for a, b in zip(x, y)]
        np.testing.assert_array_equal(terrain.heights(x, y), one_by_one)
    blocks = Terrain(kind="blocks", blocks=BLOCKS).heights(x, y)
    assert {0.0, 0.05, 0.08} <= set(blocks[np.isfinite(blocks)].tolist())
    assert Terrain(kind="slope", slope_deg=15.0).height(2.0, 0.0) == 2.0 * math.tan(
        math.radians(15.0))
