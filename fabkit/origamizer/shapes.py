"""Small test surfaces for Origamizer: grids, cube pieces, saddles, height fields.

Each returns a :class:`~fabkit.origamizer.mesh.Surface` with CCW faces seen from the
front (+z for height fields, outward for cube pieces).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from fabkit.origamizer.mesh import Surface


def _surface(vertices, faces) -> Surface:
    v = np.asarray(vertices, dtype=np.float64)
    return Surface(v, tuple(tuple(int(i) for i in f) for f in faces), np.arange(len(v)))


def grid(n: int = 2, m: int | None = None, size: float = 1.0, triangles: bool = False) -> Surface:
    """A flat n x m grid of squares of side ``size`` in z = 0 (quads, or each split in two)."""
    m = n if m is None else m
    ys, xs = np.mgrid[0 : m + 1, 0 : n + 1]
    v = np.column_stack([xs.ravel() * size, ys.ravel() * size, np.zeros(xs.size)])
    idx = lambda i, j: j * (n + 1) + i  # noqa: E731
    faces = []
    for j in range(m):
        for i in range(n):
            a, b, c, d = idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)
            faces += [(a, b, c), (a, c, d)] if triangles else [(a, b, c, d)]
    return _surface(v, faces)


def height_field(fn: Callable[[np.ndarray, np.ndarray], np.ndarray], n: int, half: float = 1.0) -> Surface:
    """Triangulated height field z = fn(x, y) over [-half, half]^2, n x n cells, 2 n^2 triangles."""
    ys, xs = np.mgrid[0 : n + 1, 0 : n + 1]
    x = -half + 2 * half * xs.ravel() / n
    y = -half + 2 * half * ys.ravel() / n
    v = np.column_stack([x, y, fn(x, y)])
    idx = lambda i, j: j * (n + 1) + i  # noqa: E731
    faces = []
    for j in range(n):
        for i in range(n):
            a, b, c, d = idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)
            faces += [(a, b, c), (a, c, d)] if (i + j) % 2 == 0 else [(a, b, d), (b, c, d)]
    return _surface(v, faces)


def dome(n: int = 14, radius: float = 2.0) -> Surface:
    """A spherical cap z = sqrt(R^2 - x^2 - y^2) over [-1, 1]^2: 2 n^2 triangles (n=14: 392)."""
    return height_field(lambda x, y: np.sqrt(radius**2 - x**2 - y**2), n)


def mask(n: int = 8) -> Surface:
    """A face-like open surface: a brow bump, a nose, two eye hollows (2 n^2 triangles)."""

    def z(x, y):
        return (
            0.45 * np.exp(-1.5 * (x**2 + y**2))
            + 0.25 * np.exp(-12 * (x**2 + (y + 0.05) ** 2))
            - 0.12 * np.exp(-25 * ((x - 0.4) ** 2 + (y - 0.3) ** 2))
            - 0.12 * np.exp(-25 * ((x + 0.4) ** 2 + (y - 0.3) ** 2))
        )

    return height_field(z, n)


def cube(size: float = 1.0) -> Surface:
    """The closed unit cube, six outward quads."""
    v = np.array([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1)], dtype=float) * size
    faces = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
    return _surface(v, faces)


def cube_corner(size: float = 1.0) -> Surface:
    """Three squares around the corner (1, 1, 1) of the unit cube: sum of angles 3 pi / 2."""
    c = cube(size)
    keep = [f for f in c.faces if 7 in f]
    used = sorted({i for f in keep for i in f})
    new = {o: k for k, o in enumerate(used)}
    return _surface(c.vertices[used], [tuple(new[i] for i in f) for f in keep])


def qbert(size: float = 1.0) -> Surface:
    """The "Q*bert" vertex: six squares around the origin, sum of angles 3 pi (a staircase saddle).

    The boundary of {at least two of x, y, z <= 0} near the origin, normals pointing out of it.
    """
    e = np.eye(3)
    verts: list[tuple[float, ...]] = [(0.0, 0.0, 0.0)]
    lookup: dict[tuple[float, ...], int] = {(0.0, 0.0, 0.0): 0}

    def vid(p) -> int:
        key = tuple(float(t) for t in np.round(p, 12))
        if key not in lookup:
            lookup[key] = len(verts)
            verts.append(key)
        return lookup[key]

    faces = []
    for k in range(3):  # the plane x_k = 0, quadrants (a <= 0, b > 0) and (a > 0, b <= 0)
        a, b = e[(k + 1) % 3], e[(k + 2) % 3]
        for sa, sb in ((-1, 1), (1, -1)):
            p = [np.zeros(3), sa * a, sa * a + sb * b, sb * b]
            f = [vid(size * q) for q in p]
            # outward: from T = {two coords <= 0} toward x_k > 0 (T holds x_k <= 0 where the other two differ)
            normal = np.cross(p[1] - p[0], p[3] - p[0])
            if normal[k] < 0:
                f = f[::-1]
            faces.append(tuple(f))
    return _surface(np.array(verts), faces)


def torus(n: int = 12, m: int = 8, major: float = 2.0, minor: float = 0.7, triangles: bool = True) -> Surface:
    """A closed torus (genus 1) of n x m quads (each split in two when ``triangles``), outward."""
    u = 2 * np.pi * np.arange(n)[:, None] / n
    w = 2 * np.pi * np.arange(m)[None, :] / m
    ring = np.broadcast_to(major + minor * np.cos(w), (n, m))
    v = np.stack([ring * np.cos(u), ring * np.sin(u), np.broadcast_to(minor * np.sin(w), ring.shape)], axis=-1)
    idx = lambda i, j: (i % n) * m + (j % m)  # noqa: E731
    faces = []
    for i in range(n):
        for j in range(m):
            a, b, c, d = idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)
            faces += [(a, b, c), (a, c, d)] if triangles else [(a, b, c, d)]
    return _surface(v.reshape(-1, 3), faces)
