"""Terrain: what the simulator collides with and what the controller assumes of it.

One object answers both: it adds its geoms to the MuJoCo spec and gives the
height and normal under any point, so the friction cones of the controller and
every cone-usage metric use the terrain's own normal.

- flat: the plane z = 0.
- slope: a plane through the origin rising along +x, z = x tan(theta).
- blocks: flat ground with seeded random boxes (documented ranges in the config).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from pidexp.model.robot import TERRAIN_CONAFFINITY, TERRAIN_CONTYPE

UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class Block:
    centre: tuple[float, float]  # [m] x, y
    size: tuple[float, float]  # [m] edge lengths along x, y
    height: float  # [m]


@dataclass(frozen=True)
class Terrain:
    kind: str = "flat"
    slope_deg: float = 0.0
    blocks: tuple[Block, ...] = field(default_factory=tuple)
    # (n, 5) the blocks as rows x, y, half size x, half size y, height: tested in one call
    _table: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        table = np.array([(b.centre[0], b.centre[1], b.size[0] / 2, b.size[1] / 2, b.height)
                          for b in self.blocks], dtype=float).reshape(-1, 5)
        table.setflags(write=False)
        object.__setattr__(self, "_table", table)

    @classmethod
    def from_config(cls, cfg) -> Terrain:
        """From the `terrain:` block of an experiment config."""
        if cfg.kind == "blocks":
            return cls(kind="blocks", blocks=random_blocks(cfg.blocks, cfg.seed))
        if cfg.kind == "slope":
            return cls(kind="slope", slope_deg=cfg.slope_deg)
        return cls(kind="flat")

    @property
    def slope_rad(self) -> float:
        return math.radians(self.slope_deg) if self.kind == "slope" else 0.0

    def height(self, x: float, y: float) -> float:
        """Ground height [m] under (x, y)."""
        if self.kind == "slope":
            return x * math.tan(self.slope_rad)
        if not self.blocks:  # flat ground (the block table's test costs ~15 µs a call)
            return 0.0
        cx, cy, hx, hy, h = self._table.T
        inside = np.flatnonzero((np.abs(x - cx) <= hx) & (np.abs(y - cy) <= hy))
        return float(h[inside[0]]) if inside.size else 0.0  # the first block that holds it

    def top(self) -> float:
        """[m] no point of the ground is higher (inf on a slope, which has no top)."""
        if self.kind == "slope":
            return math.inf
        return max([0.0, *(b.height for b in self.blocks)])

    def heights(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Ground heights [m] under the points (x, y) (arrays; NaN where x or y is not
        finite), as `height` gives them one by one."""
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        ground = np.where(np.isfinite(x + y), 0.0, np.nan)
        if self.kind == "slope":
            return ground + x * math.tan(self.slope_rad)
        if not self.blocks:
            return ground
        cx, cy, hx, hy, h = self._table.T
        inside = ((np.abs(x[:, None] - cx) <= hx) & (np.abs(y[:, None] - cy) <= hy))  # (k, n)
        first = np.argmax(inside, axis=1)
        held = inside[np.arange(len(x)), first]
        ground[held] = h[first[held]]
        return ground

    def normal(self, x: float, y: float) -> np.ndarray:
        """Unit normal of the ground under (x, y) (block tops are horizontal)."""
        if self.kind == "slope":
            a = self.slope_rad
            return np.array([-math.sin(a), 0.0, math.cos(a)])
        return UP.copy()

    def orientation(self) -> np.ndarray:
        """Rotation taking world z to the ground normal (about y; identity when flat)."""
        a = self.slope_rad
        c, s = math.cos(a), math.sin(a)
        return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])

    def add_to_spec(self, spec: mujoco.MjSpec, friction: float) -> None:
        """Add the ground (and blocks) as geoms of the world body."""
        world = spec.worldbody
        ground = world.add_geom(
            name="ground",
            type=mujoco.mjtGeom.mjGEOM_PLANE,
            size=np.array([0.0, 0.0, 0.05]),
        )
        R = self.orientation()
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, R.flatten())
        ground.quat = quat
        for i, block in enumerate(self.blocks):
            world.add_geom(
                name=f"block{i}",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=np.array([block.size[0] / 2, block.size[1] / 2, block.height / 2]),
                pos=np.array([block.centre[0], block.centre[1], block.height / 2]),
            )
        for geom in world.geoms:
            geom.contype = TERRAIN_CONTYPE
            geom.conaffinity = TERRAIN_CONAFFINITY
            geom.condim = 3
            geom.friction = np.array([friction, 0.005, 0.0001])


def random_blocks(cfg, seed: int) -> tuple[Block, ...]:
    """Seeded blocks in cfg.region = (x0, x1, y0, y1) with sizes and heights in cfg ranges."""
    rng = np.random.default_rng(seed)
    x0, x1, y0, y1 = cfg.region
    blocks = []
    for _ in range(cfg.count):
        size = tuple(float(v) for v in rng.uniform(cfg.size[0], cfg.size[1], size=2))
        centre = (float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1)))
        height = float(rng.uniform(cfg.height[0], cfg.height[1]))
        blocks.append(Block(centre=centre, size=size, height=height))
    return tuple(blocks)
