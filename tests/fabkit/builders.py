"""Small patterns built by hand for tests."""

from __future__ import annotations

import math

import numpy as np

from fabkit.model import CreasePattern
from fabkit.softfold import FoldHint, FoldMap


def grid(nx: int = 2, ny: int = 2, size: float = 1.0, interior: str = "M") -> CreasePattern:
    """An nx x ny grid of squares: boundary B, interior lines ``interior``."""
    v = [(x * size, y * size) for y in range(ny + 1) for x in range(nx + 1)]
    idx = lambda x, y: y * (nx + 1) + x
    edges, assign = [], []
    for y in range(ny + 1):
        for x in range(nx):
            edges.append((idx(x, y), idx(x + 1, y)))
            assign.append("B" if y in (0, ny) else interior)
    for y in range(ny):
        for x in range(nx + 1):
            edges.append((idx(x, y), idx(x, y + 1)))
            assign.append("B" if x in (0, nx) else interior)
    return CreasePattern(v, edges, assign)


def delaunay_sheet(points: np.ndarray, assignments: np.ndarray | None = None) -> CreasePattern:
    """A triangulated sheet over points (Delaunay), hull edges B, others from ``assignments``."""
    from scipy.spatial import Delaunay

    tri = Delaunay(points)
    simplices = tri.simplices.copy()
    p = points[simplices]
    area = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    simplices[area < 0] = simplices[area < 0][:, ::-1]
    sides = np.sort(np.concatenate([simplices[:, [0, 1]], simplices[:, [1, 2]], simplices[:, [2, 0]]]), axis=1)
    edges, counts = np.unique(sides, axis=0, return_counts=True)
    if assignments is None:
        assignments = np.full(len(edges), "M")
    assign = np.where(counts == 1, "B", np.asarray(assignments)[: len(edges)])
    return CreasePattern(points, edges, assign, None, simplices)


def valley_fold_square(size: float = 2.0, angle: float = np.pi / 2):
    """A square folded along x = size/2 by ``angle`` (valley): exact positions.

    Returns (crease pattern, folded vertex positions (6, 3)).
    """
    h = size / 2
    v = np.array([(0, 0), (h, 0), (size, 0), (size, size), (h, size), (0, size)], dtype=float)
    edges = [(0, 1), (1, 2), (2, 3), (3, 4), (4, 5), (5, 0), (1, 4)]
    assign = ["B"] * 6 + ["V"]
    cp = CreasePattern(v, edges, assign)
    folded = np.column_stack([v, np.zeros(6)])
    # rotate the right half (x > h) about the crease line x = h (the y axis shifted) by angle:
    # a valley fold lifts the right half up (towards +z).
    for i in (2, 3):
        dx = v[i, 0] - h
        folded[i] = (h + dx * np.cos(angle), v[i, 1], dx * np.sin(angle))
    return cp, folded


# ------------------------------------------------------------ soft folding
RECT = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]])
"""A 2 x 1 sheet."""


def straight(magnitude_deg: float, sharpness: float, h: float = 0.05, width: float = 0.3) -> FoldMap:
    return FoldMap(RECT, folds=(FoldHint([[1, 0], [1, 1]], math.radians(magnitude_deg), sharpness),),
                   resolution=h, max_width=width)


def plane_normal(points: np.ndarray) -> np.ndarray:
    n = np.linalg.svd(points - points.mean(axis=0))[2][-1]
    return n if n[2] >= 0 else -n


def end_normal_angle(result, left: float = 0.1, right: float = 1.9) -> float:
    flat, x = result.state.crease_pattern.vertices_coords, result.state.vertices_coords
    a, b = plane_normal(x[flat[:, 0] < left]), plane_normal(x[flat[:, 0] > right])
    return math.degrees(math.acos(min(1.0, abs(float(a @ b)))))
