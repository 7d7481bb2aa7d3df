"""The freeform mesh: a crease pattern split into triangles, with the index arrays
of every constraint (Tachi, "Freeform Origami").

Faces with more than three vertices are split by facet diagonals
(:meth:`CreasePattern.triangulated`, new ``F`` edges appended, indices kept).
Everything the constraints need is precomputed here as flat index arrays, so that
residuals and Jacobians are vectorised gathers and scatters:

* corners (C,): every triangle corner ``v`` with its next and previous vertex
  (counter-clockwise in the flat sheet), the interior vertex row it sums into
  (developability), and the sign ``(-1)^k`` of the crease sector it lies in
  (flat-foldability, Kawasaki);
* planar hinges (P,): every ``F`` edge between two triangles (a facet diagonal or
  a drawn facet edge) with its two ends and its two apexes, and the flat
  normalisation of their triple product;
* creases (K,): every ``M``/``V``/``U`` edge between two triangles with ends and
  apexes, for fold angles and the fold driver.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from fabkit.errors import InvalidPattern, index_list
from fabkit.model import CREASE_ASSIGNMENTS, CreasePattern
from fabkit.rigid.linkage import START_KEY


@dataclass(frozen=True, eq=False)
class FreeformMesh:
    """Index arrays of the freeform constraints of one crease pattern.

    Attributes:
        pattern: the crease pattern as given (quads and all).
        triangulated: ``pattern.triangulated()``: same vertices, edges appended.
        triangles: (T, 3) vertex ids, counter-clockwise in the flat sheet.
        corner_vertex, corner_next, corner_prev: (C,) a corner's vertex and its
            neighbours in its triangle.
        corner_g_row: (C,) row of the corner's vertex among ``g_vertices``, -1 if none.
        corner_f_row: (C,) row among ``f_vertices``, -1 if none.
        corner_sign: (C,) +1 / -1, the parity of the crease sector holding the corner.
        g_vertices: (Ng,) interior vertices (developability rows).
        f_vertices: (Nf,) interior vertices with an even number (>= 2) of creases
            (flat-foldability rows).
        hinge_quads: (P, 4) [end0, end1, left apex, right apex] of planar hinges.
        hinge_edges: (P,) their edge ids in ``triangulated``.
        hinge_scale: (P,) ``4 A_left A_right / |e|`` in the flat sheet (length^3), so
            that triple product / scale is the sine of the hinge's fold angle.
        crease_quads: (K, 4) the same for creases; ``crease_edges`` (K,) their ids.
        size: the sheet's bounding-box diagonal (length).
        edge_scale: the mean length of the triangulated sheet's edges (length).
    """

    pattern: CreasePattern
    triangulated: CreasePattern
    triangles: NDArray[np.int64]
    corner_vertex: NDArray[np.int64]
    corner_next: NDArray[np.int64]
    corner_prev: NDArray[np.int64]
    corner_g_row: NDArray[np.int64]
    corner_f_row: NDArray[np.int64]
    corner_sign: NDArray[np.float64]
    g_vertices: NDArray[np.int64]
    f_vertices: NDArray[np.int64]
    odd_vertices: NDArray[np.int64]
    hinge_quads: NDArray[np.int64]
    hinge_edges: NDArray[np.int64]
    hinge_scale: NDArray[np.float64]
    crease_quads: NDArray[np.int64]
    crease_edges: NDArray[np.int64]
    size: float
    edge_scale: float

    @property
    def num_vertices(self) -> int:
        return self.pattern.num_vertices


def _hinge_quads(tri: CreasePattern, edge_ids: NDArray[np.int64]) -> NDArray[np.int64]:
    """(H, 4) [end0, end1, left apex, right apex] of edges with a triangle on each side."""
    ef = tri.edges_faces[edge_ids]
    faces = tri.faces_vertices
    ends = tri.edges_vertices[edge_ids]

    def apex(f: NDArray) -> NDArray:
        rows = faces[f]
        other = (rows != ends[:, :1]) & (rows != ends[:, 1:])
        return rows[other]

    return np.column_stack([ends, apex(ef[:, 0]), apex(ef[:, 1])])


def build_mesh(cp: CreasePattern, where: str | None = None) -> FreeformMesh:
    """The :class:`FreeformMesh` of ``cp``.

    Raises:
        InvalidPattern: a pattern without interior vertices, or with faces
            that cannot be split into triangles.
    """
    tri = cp.triangulated()
    start = cp.metadata.get(START_KEY)
    if start is not None and tri is not cp:  # a rest state: the new diagonals rest flat
        extra = np.zeros(tri.num_edges - cp.num_edges)
        meta = dict(tri.metadata)
        meta[START_KEY] = np.concatenate([np.asarray(start, dtype=np.float64).ravel(), extra]).tolist()
        tri = tri.with_changes(metadata=meta)
    triangles = np.asarray(tri.faces_vertices[:, :3], dtype=np.int64)
    n_v = tri.num_vertices
    v = triangles.ravel()
    nxt = np.roll(triangles, -1, axis=1).ravel()
    prv = np.roll(triangles, 1, axis=1).ravel()

    interior = tri.interior_vertices
    if len(interior) == 0:
        raise InvalidPattern("the pattern has no interior vertex: nothing to constrain", where=where)
    crease = np.isin(tri.edges_assignment, list(CREASE_ASSIGNMENTS))

    # fan position of every half-edge (v -> next): the corner starts there, counter-clockwise
    fans = tri.vertex_fans
    origin = np.repeat(np.arange(n_v), fans.degrees)
    key = origin * n_v + fans.neighbors
    order = np.argsort(key)
    pos = order[np.searchsorted(key, v * n_v + nxt, sorter=order)]
    is_crease = crease[fans.edges].astype(np.int64)
    cum = np.cumsum(is_crease)
    before = np.concatenate([[0], cum])[fans.offsets[origin]]
    cum_in_fan = cum - before  # creases at positions offset..h of h's vertex, inclusive
    sign = np.where((cum_in_fan[pos] - 1) % 2 == 0, 1.0, -1.0)

    crease_degree = np.bincount(origin, weights=is_crease, minlength=n_v).astype(np.int64)
    is_interior = np.zeros(n_v, dtype=bool)
    is_interior[interior] = True
    f_mask = is_interior & (crease_degree >= 2) & (crease_degree % 2 == 0)
    odd = np.flatnonzero(is_interior & (crease_degree % 2 == 1))
    g_row = np.full(n_v, -1, dtype=np.int64)
    g_row[interior] = np.arange(len(interior))
    f_vertices = np.flatnonzero(f_mask)
    f_row = np.full(n_v, -1, dtype=np.int64)
    f_row[f_vertices] = np.arange(len(f_vertices))

    two = (tri.edges_faces >= 0).all(axis=1) & ~tri.boundary_edges
    hinge_edges = np.flatnonzero(two & (tri.edges_assignment == "F"))
    crease_edges = np.flatnonzero(two & crease)
    hinge_quads = _hinge_quads(tri, hinge_edges)
    crease_quads = _hinge_quads(tri, crease_edges)
    xy = tri.vertices_coords
    p = np.column_stack([xy, np.zeros(n_v)])
    e = p[hinge_quads[:, 1]] - p[hinge_quads[:, 0]]
    left = np.cross(e, p[hinge_quads[:, 2]] - p[hinge_quads[:, 0]])[:, 2]
    right = np.cross(p[hinge_quads[:, 3]] - p[hinge_quads[:, 0]], e)[:, 2]
    scale = left * right / np.linalg.norm(e, axis=1)  # (2 A_l)(2 A_r)/|e|
    size = float(np.linalg.norm(np.ptp(xy, axis=0))) or 1.0
    return FreeformMesh(
        cp, tri, triangles, v, nxt, prv, g_row[v], f_row[v], sign, interior, f_vertices, odd,
        hinge_quads, hinge_edges, scale, crease_quads, crease_edges, size, float(tri.edges_length.mean()),
    )


def refuse_odd_vertices(mesh: FreeformMesh, where: str | None = None) -> None:
    """Raise where an interior vertex has an odd number of creases (it can never fold flat)."""
    if len(mesh.odd_vertices):
        bad = mesh.odd_vertices
        raise InvalidPattern(
            f"interior vertices {index_list(bad)} have an odd number of creases and can never fold flat; "
            "flat-foldability cannot be imposed (assign the missing crease, or design without --fix)",
            vertices=bad,
            where=where,
        )
