"""The support polygon seen along gravity, and points kept inside it with a margin.

A static crawl is stable while the centre of mass, projected along gravity, lies in
the polygon of the stance feet. Along gravity means in the horizontal (x, y) plane
of the world: on a slope the polygon is the feet's horizontal footprint, not their
shape on the slope, and the centre of mass must sit vertically above it.

- `support_polygon(points)`: the convex hull (counter-clockwise) of the feet's x, y.
- `SupportRegion(polygon, margin, *others)`: the polygon shrunk by `margin` [m]
  (every edge moved inwards), intersected with the others shrunk alike, as
  half-planes A x <= b with unit rows.
- `.project(p)`: the point of the region nearest to p (a 2-D QP solved exactly by its
  active sets; when the margin leaves no region, the point of largest margin, the
  Chebyshev centre).
- `margin_of(polygon, p)`: signed distance [m] from p to the polygon's nearest edge
  (> 0 inside).
"""

from __future__ import annotations

from itertools import combinations

import numpy as np
from scipy.spatial import ConvexHull

TOL = 1e-12


def support_polygon(points) -> np.ndarray:
    """(m, 2) counter-clockwise convex hull of the points' x, y (3 or 4 feet)."""
    xy = np.asarray([np.asarray(p, dtype=float)[:2] for p in points])
    if len(xy) == 3:
        (ax, ay), (bx, by) = xy[1] - xy[0], xy[2] - xy[0]
        area = ax * by - ay * bx
        return xy if area >= 0 else xy[::-1].copy()
    hull = ConvexHull(xy)
    return xy[hull.vertices]  # counter-clockwise in 2-D


def half_planes(polygon: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A, b with A x <= b inside the counter-clockwise polygon, rows of A unit outward
    normals."""
    edges = np.roll(polygon, -1, axis=0) - polygon
    normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return normals, np.einsum("ij,ij->i", normals, polygon)


def margin_of(polygon: np.ndarray, point) -> float:
    """[m] signed distance of the point's x, y to the nearest edge line (> 0 inside)."""
    A, b = half_planes(polygon)
    return float(np.min(b - A @ np.asarray(point, dtype=float)[:2]))


def chebyshev_centre(A: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, float]:
    """The point of largest margin in {x: A x <= b} (unit rows) and that margin [m]: the
    vertex of max t s.t. A x + t <= b, among the intersections of three constraints
    (negative when the half-planes do not meet)."""
    rows = np.hstack([A, np.ones((len(A), 1))])
    best, best_t = None, -np.inf
    for idx in combinations(range(len(A)), 3):
        M = rows[list(idx)]
        if abs(np.linalg.det(M)) < TOL:
            continue
        x, y, t = np.linalg.solve(M, b[list(idx)])
        if t > best_t and np.all(rows @ [x, y, t] <= b + 1e-9):
            best, best_t = np.array([x, y]), t
    return best, float(best_t)


class SupportRegion:
    """The intersection of support polygons, each shrunk by a margin [m]."""

    def __init__(self, polygon: np.ndarray, margin: float, *others: np.ndarray):
        planes = [half_planes(np.asarray(p, dtype=float)) for p in (polygon, *others)]
        self.margin = float(margin)
        self.A = np.vstack([A for A, _ in planes])
        self.b = np.concatenate([b for _, b in planes])
        self.centre, self.largest_margin = chebyshev_centre(self.A, self.b)
        self.b = self.b - self.margin

    @property
    def empty(self) -> bool:
        return self.largest_margin < self.margin

    def contains(self, p, tol: float = 1e-9) -> bool:
        return bool(np.all(self.A @ np.asarray(p, dtype=float)[:2] <= self.b + tol))

    def project(self, p) -> np.ndarray:
        """(2,) the region's point nearest to p's x, y (the Chebyshev centre if empty)."""
        p = np.asarray(p, dtype=float)[:2]
        if self.empty:
            return self.centre.copy()
        if self.contains(p):
            return p.copy()
        A, b = self.A, self.b
        candidates = []
        for i in range(len(A)):  # one active edge: the foot of the perpendicular
            candidates.append(p - (A[i] @ p - b[i]) * A[i])
        for i, j in combinations(range(len(A)), 2):  # two active edges: their corner
            M = A[[i, j]]
            if abs(np.linalg.det(M)) > TOL:
                candidates.append(np.linalg.solve(M, b[[i, j]]))
        feasible = [c for c in candidates if self.contains(c)]
        return min(feasible, key=lambda c: float(np.sum((c - p) ** 2))).copy()
