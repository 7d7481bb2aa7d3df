"""Plane geometry for cut sheets: rings, rigid motions, shape keys, convex pieces.

Polygons are ``(N, 2)`` float arrays in mm without a repeated last vertex;
outer rings counter-clockwise, holes clockwise. Edge ``i`` runs from vertex
``i`` to vertex ``i + 1`` (cyclically).
"""

from __future__ import annotations

import hashlib

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray


EPS = 1e-9
"""Relative tolerance (times the polygon's size) for lengths and cross products."""

SNAP_GRID = 1e-9
"""Grid (mm) of snap-rounded overlays (``grid_size``).

GEOS's floating-point overlay can return a wrong result without raising when
edges coincide to within rounding (a polygon inside another along one of its
edges came back whole from a difference, empty from an intersection); snap
rounding is fully robust. 1e-9 mm is far below every tolerance here and far
above rounding at sheet sizes (10 m is 1e13 grid steps, within a double's
exact range).
"""


def signed_area(points: ArrayLike) -> float:
    """Shoelace area of a ring (N, 2): positive when counter-clockwise."""
    p = np.asarray(points, dtype=np.float64)
    q = np.roll(p, -1, axis=0)
    return 0.5 * float(np.sum(p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]))


def ring(points: ArrayLike, *, ccw: bool = True) -> NDArray[np.float64]:
    """A ring (N, 2) without a closing duplicate, oriented as asked."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(p) > 1 and np.array_equal(p[0], p[-1]):
        p = p[:-1]
    if (signed_area(p) > 0) != ccw:
        p = p[::-1]
    return np.ascontiguousarray(p)


def rotation(degrees: float) -> NDArray[np.float64]:
    """2x2 counter-clockwise rotation matrix."""
    t = np.radians(degrees)
    c, s = np.cos(t), np.sin(t)
    # exact quarter turns keep integer-looking coordinates exact
    c, s = (round(c) if abs(c - round(c)) < 1e-15 else c), (round(s) if abs(s - round(s)) < 1e-15 else s)
    return np.array([[c, -s], [s, c]])


def edge_frames(points: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """Unit directions (N, 2), left normals (N, 2) and lengths (N,) of a ring's edges."""
    d = np.roll(points, -1, axis=0) - points
    length = np.hypot(d[:, 0], d[:, 1])
    unit = d / np.where(length > 0, length, 1.0)[:, None]
    normal = np.column_stack([-unit[:, 1], unit[:, 0]])
    return unit, normal, length


def is_convex(points: NDArray, tol: float = EPS) -> bool:
    """True for a counter-clockwise ring with no reflex corner (collinear corners allowed)."""
    unit, _, _ = edge_frames(points)
    prev = np.roll(unit, 1, axis=0)
    return bool((prev[:, 0] * unit[:, 1] - prev[:, 1] * unit[:, 0] >= -tol).all())


def shape_key(points: NDArray, decimals: int = 6) -> bytes:
    """A key equal for rings that differ by a translation only (rounded to 10^-decimals mm)."""
    q = np.round(points - points.min(axis=0), decimals) + 0.0
    start = np.lexsort((q[:, 1], q[:, 0]))[0]
    return hashlib.blake2b(np.roll(q, -start, axis=0).tobytes(), digest_size=16).digest()


def convex_pieces(polygon: shapely.Polygon) -> list[NDArray[np.float64]]:
    """Convex counter-clockwise pieces (K, 2) that tile a polygon (holes ignored).

    Convex polygons are returned whole; others are triangulated (constrained
    Delaunay) and the triangles merged greedily while the union stays convex
    (Hertel-Mehlhorn: at most four times the optimal number of pieces).
    """
    shell = shapely.Polygon(polygon.exterior)
    ext = ring(np.asarray(shell.exterior.coords))
    if is_convex(ext):
        return [ext]
    tris = shapely.get_parts(shapely.constrained_delaunay_triangles(shell))
    pieces = [[tuple(v) for v in ring(np.asarray(t.exterior.coords))] for t in tris]
    merged = True
    while merged:
        merged = False
        edge_owner: dict[tuple, int] = {}
        for pi, piece in enumerate(pieces):
            for a, b in zip(piece, piece[1:] + piece[:1]):
                edge_owner[(a, b)] = pi
        for (a, b), pi in edge_owner.items():
            qi = edge_owner.get((b, a))
            if qi is None or qi == pi:
                continue
            union = _merge_on_edge(pieces[pi], pieces[qi], a, b)
            if is_convex(np.array(union), tol=1e-12):
                pieces[pi] = union
                del pieces[qi]
                merged = True
                break
    return [np.array(pc) for pc in pieces]


def _merge_on_edge(p: list, q: list, a: tuple, b: tuple) -> list:
    """Two CCW rings sharing edge a->b (in p) and b->a (in q), as one ring."""
    i = p.index(b)
    p = p[i:] + p[:i]  # b ... a
    j = q.index(a)
    q = q[j:] + q[:j]  # a ... b
    merged = p + q[1:-1]
    out = []  # drop collinear vertices left where the diagonal was
    n = len(merged)
    for k in range(n):
        o, v, w = np.array(merged[k - 1]), np.array(merged[k]), np.array(merged[(k + 1) % n])
        if abs((v[0] - o[0]) * (w[1] - o[1]) - (v[1] - o[1]) * (w[0] - o[0])) > 1e-12 * (1 + np.abs(v).max()) ** 2:
            out.append(merged[k])
    return out
