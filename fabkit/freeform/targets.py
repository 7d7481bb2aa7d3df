"""Target surfaces for freeform design, and the attraction driver.

A surface is an implicit function ``f(p) = 0`` with its gradient; a point's foot on
it is found by a few steps ``p <- p - f(p) grad f / |grad f|^2`` (exact in one step
for the sphere and the cylinder, whose ``f`` is a signed distance). The driver asks
every attracted vertex to move to its foot: ``dX0 = -grad E``, ``E = 1/2 sum d_v^2``.

Placement: each surface is placed relative to the folded sheet it attracts, by
``centre`` (3,), normally the sheet's centroid: the sphere and the cylinder (axis
along y) touch the centre from below, their tops at it; the hypar is
``z - c_z = k ((x - c_x)^2 - (y - c_y)^2)``; the hyperboloid of one sheet has its
axis along y below the centre, throat radius ``a`` and ``(x'^2 + z'^2)/a^2 - y'^2/c^2 = 1``.
Lengths are the pattern's units; ``k`` is 1/length.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from fabkit.errors import InputError

KINDS = ("sphere", "cylinder", "hypar", "hyperboloid")


@dataclass(frozen=True)
class Surface:
    """An analytic target surface.

    Attributes:
        kind: one of :data:`KINDS`.
        params: (R,) for sphere and cylinder, (k,) for the hypar, (a, c) for the hyperboloid.
        centre: (3,) the placement point (see the module's docstring).
    """

    kind: str
    params: tuple[float, ...]
    centre: NDArray[np.float64]

    def implicit(self, p: NDArray) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``f`` (N,) and ``grad f`` (N, 3) at points ``p`` (N, 3)."""
        q = np.asarray(p, dtype=np.float64) - self.centre
        x, y, z = q[:, 0], q[:, 1], q[:, 2]
        if self.kind == "sphere":
            (R,) = self.params
            d = q - np.array([0.0, 0.0, -R])
            n = np.linalg.norm(d, axis=1)
            return n - R, d / np.where(n > 0, n, 1.0)[:, None]
        if self.kind == "cylinder":
            (R,) = self.params
            d = np.column_stack([x, np.zeros_like(y), z + R])
            n = np.linalg.norm(d, axis=1)
            return n - R, d / np.where(n > 0, n, 1.0)[:, None]
        if self.kind == "hypar":
            (k,) = self.params
            f = z - k * (x * x - y * y)
            return f, np.column_stack([-2 * k * x, 2 * k * y, np.ones_like(z)])
        a, c = self.params
        zz = z + a
        rho = np.sqrt(x * x + zz * zz)
        s = np.sqrt(1 + (y / c) ** 2)
        f = rho - a * s
        g = np.column_stack([x / np.where(rho > 0, rho, 1.0), -a * y / (c * c * s), zz / np.where(rho > 0, rho, 1.0)])
        return f, g

    def foot(self, p: NDArray, iterations: int = 8) -> NDArray[np.float64]:
        """Points (N, 3) on the surface near ``p`` (N, 3): its feet along the gradient."""
        q = np.array(p, dtype=np.float64)
        for _ in range(iterations):
            f, g = self.implicit(q)
            q = q - (f / np.maximum(np.einsum("ij,ij->i", g, g), 1e-300))[:, None] * g
        return q

    def distances(self, p: NDArray) -> NDArray[np.float64]:
        """Unsigned distances (N,) of ``p`` (N, 3) to their feet."""
        return np.linalg.norm(np.asarray(p, dtype=np.float64) - self.foot(p), axis=1)


def parse_surface(text: str, centre: ArrayLike, where: str = "--target") -> "Surface | MeshSurface":
    """``sphere:R``, ``cylinder:R``, ``hypar:k`` or ``hyperboloid:a,c`` as a :class:`Surface`;
    a path ending ``.obj`` as a :class:`MeshSurface` (its own coordinates, not placed).

    Raises:
        InputError: an unknown kind or a parameter that is not a positive number
            (``k`` may be any non-zero number).
    """
    if text.strip().lower().endswith(".obj"):
        return read_obj_mesh(text.strip())
    kind, _, rest = text.partition(":")
    kind = kind.strip().lower()
    if kind not in KINDS:
        raise InputError(
            f"unknown surface {text!r}: use sphere:R, cylinder:R, hypar:k, hyperboloid:a,c or a mesh.obj", where=where
        )
    try:
        params = tuple(float(t) for t in rest.split(",")) if rest.strip() else ()
    except ValueError:
        raise InputError(f"{text!r}: parameters must be numbers", where=where) from None
    want = 2 if kind == "hyperboloid" else 1
    if len(params) != want or not all(np.isfinite(params)):
        raise InputError(f"{text!r}: {kind} takes {want} number{'s' if want > 1 else ''}", where=where)
    if kind == "hypar":
        if params[0] == 0:
            raise InputError(f"{text!r}: hypar curvature k must not be 0", where=where)
    elif min(params) <= 0:
        raise InputError(f"{text!r}: {kind} parameters must be positive", where=where)
    return Surface(kind, params, np.asarray(centre, dtype=np.float64))


def surface_driver(surface: Surface, vertices: ArrayLike | None = None):
    """Driver ``X -> dX0``: each attracted vertex (default all) toward its foot on ``surface``."""
    chosen = None if vertices is None else np.asarray(vertices, dtype=np.int64)

    def drive(X: NDArray) -> NDArray:
        d = np.zeros_like(X)
        idx = np.arange(len(X)) if chosen is None else chosen
        d[idx] = surface.foot(X[idx]) - X[idx]
        return d

    return drive


def surface_energy(surface: Surface, vertices: ArrayLike | None = None):
    """``X -> 1/2 sum d_v^2`` over the attracted vertices."""
    chosen = None if vertices is None else np.asarray(vertices, dtype=np.int64)

    def energy(X: NDArray) -> float:
        idx = np.arange(len(X)) if chosen is None else chosen
        return 0.5 * float((surface.distances(X[idx]) ** 2).sum())

    return energy


# ---------------------------------------------------------------- mesh target
def closest_on_triangles(p: NDArray, a: NDArray, b: NDArray, c: NDArray) -> NDArray[np.float64]:
    """Closest points (N, 3) to ``p`` (N, 3) on triangles ``a, b, c`` (N, 3) each
    (Ericson, "Real-Time Collision Detection", 5.1.5: Voronoi regions of the corners,
    the sides and the face), vectorised."""
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = np.einsum("ij,ij->i", ab, ap), np.einsum("ij,ij->i", ac, ap)
    bp = p - b
    d3, d4 = np.einsum("ij,ij->i", ab, bp), np.einsum("ij,ij->i", ac, bp)
    cp = p - c
    d5, d6 = np.einsum("ij,ij->i", ab, cp), np.einsum("ij,ij->i", ac, cp)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    denom = va + vb + vc
    safe = lambda x: np.where(np.abs(x) > 1e-300, x, 1e-300)  # noqa: E731
    v = vb / safe(denom)
    w = vc / safe(denom)
    out = a + ab * v[:, None] + ac * w[:, None]  # inside the face
    # sides (assigned in reverse priority so that corners win)
    m = (va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0)
    t = (d4 - d3) / safe((d4 - d3) + (d5 - d6))
    out[m] = (b + (c - b) * t[:, None])[m]
    m = (vb <= 0) & (d2 >= 0) & (d6 <= 0)
    t = d2 / safe(d2 - d6)
    out[m] = (a + ac * t[:, None])[m]
    m = (vc <= 0) & (d1 >= 0) & (d3 <= 0)
    t = d1 / safe(d1 - d3)
    out[m] = (a + ab * t[:, None])[m]
    m = (d6 >= 0) & (d5 <= d6)
    out[m] = c[m]
    m = (d3 >= 0) & (d4 <= d3)
    out[m] = b[m]
    m = (d1 <= 0) & (d2 <= 0)
    out[m] = a[m]
    return out


@dataclass(frozen=True, eq=False)
class MeshSurface:
    """A triangle mesh target: ``vertices`` (V, 3), ``triangles`` (T, 3), in the pattern's
    units and frame (not re-placed). Feet are the closest points among the triangles
    whose centroids are the ``candidates`` nearest (exact for meshes of even-sized
    triangles; a foot may miss a far larger neighbour)."""

    vertices: NDArray[np.float64]
    triangles: NDArray[np.int64]
    candidates: int = 12

    def foot(self, p: NDArray) -> NDArray[np.float64]:
        from scipy.spatial import cKDTree

        p = np.asarray(p, dtype=np.float64)
        tri = self.vertices[self.triangles]  # (T, 3, 3)
        k = min(self.candidates, len(tri))
        _, idx = cKDTree(tri.mean(axis=1)).query(p, k=k)
        idx = np.asarray(idx).reshape(len(p), k)
        q = np.repeat(p, k, axis=0)
        t = tri[idx.ravel()]
        feet = closest_on_triangles(q, t[:, 0], t[:, 1], t[:, 2]).reshape(len(p), k, 3)
        d = np.linalg.norm(feet - p[:, None, :], axis=2)
        return feet[np.arange(len(p)), np.argmin(d, axis=1)]

    def distances(self, p: NDArray) -> NDArray[np.float64]:
        return np.linalg.norm(np.asarray(p, dtype=np.float64) - self.foot(p), axis=1)


def read_obj_mesh(path: str) -> MeshSurface:
    """The triangles of a Wavefront OBJ file (``v`` and ``f`` lines; polygons fanned).

    Raises:
        FileFormatError: naming the file and the line, for anything unreadable.
    """
    from fabkit.errors import FileFormatError

    vertices: list[list[float]] = []
    triangles: list[list[int]] = []
    try:
        text = open(path, encoding="utf-8", errors="replace").read()
    except OSError as err:
        raise InputError(f"cannot read the target mesh: {err.strerror}", where=path) from None
    for number, line in enumerate(text.splitlines(), 1):
        parts = line.split()
        if not parts or parts[0] not in ("v", "f"):
            continue
        try:
            if parts[0] == "v":
                vertices.append([float(t) for t in parts[1:4]])
                if len(vertices[-1]) != 3 or not np.isfinite(vertices[-1]).all():
                    raise ValueError
            else:
                ids = [int(t.split("/")[0]) for t in parts[1:]]
                ids = [i - 1 if i > 0 else len(vertices) + i for i in ids]
                if len(ids) < 3 or min(ids) < 0 or max(ids) >= len(vertices):
                    raise ValueError
                triangles.extend([ids[0], ids[j], ids[j + 1]] for j in range(1, len(ids) - 1))
        except ValueError:
            raise FileFormatError(f"line {number} is not a valid {parts[0]!r} line: {line.strip()[:60]!r}", where=path) from None
    if not triangles:
        raise FileFormatError("no faces: a target mesh needs triangles", where=path)
    return MeshSurface(np.asarray(vertices, dtype=np.float64), np.asarray(triangles, dtype=np.int64))
