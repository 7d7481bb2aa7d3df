"""Edge collapse of degenerate triangles, keeping Maekawa.

A design step may drive a triangle of the (triangulated) sheet towards zero area.
:func:`collapse_degenerate` finds the triangles whose folded area is below
``rel_area`` times the squared mean edge length and collapses the shortest edge
``(a, b)`` of each: ``b`` merges into ``a`` at the midpoint (folded and flat), the
edge disappears, and the two pairs of edges ``(a, c), (b, c)`` at its triangles'
apexes ``c`` become one edge each. A merged pair keeps its crease (an ``F`` or
``U`` edge gives way to ``M`` / ``V``); a mountain merged with a valley, or a
collapse that leaves an interior vertex with all-assigned creases off Maekawa
(``|M - V| != 2``) at the merged vertex or an apex, is refused with
:class:`fabkit.errors.InvalidPattern` naming the triangle, the edge and the vertex.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from fabkit.errors import InvalidPattern
from fabkit.model import INDEXED_KEYS, CreasePattern
from fabkit.rigid.linkage import START_KEY

CREASES = ("M", "V")


def folded_areas(X: NDArray, triangles: NDArray) -> NDArray[np.float64]:
    """Areas (T,) of ``triangles`` (T, 3) at positions ``X`` (N, 3)."""
    p = np.asarray(X, dtype=np.float64)[triangles]
    return 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)


def _merged_kind(k1: str, k2: str) -> str | None:
    """The assignment of two edges that become one; None for a mountain on a valley."""
    if k1 == k2:
        return k1
    if "B" in (k1, k2):
        return "B"
    if set((k1, k2)) == set(CREASES):
        return None
    for k in ("M", "V", "U", "F"):
        if k in (k1, k2):
            return k
    return k1


def maekawa_count(cp: CreasePattern, v: int) -> int | None:
    """``M - V`` at vertex ``v`` (its M/V creases), None if it has an unassigned crease."""
    kinds = cp.edges_assignment[(cp.edges_vertices == v).any(axis=1)]
    if (kinds == "U").any():
        return None
    return int((kinds == "M").sum() - (kinds == "V").sum())


def collapse_edge(
    cp: CreasePattern, X: NDArray, a: int, b: int, *, where: str | None = None
) -> tuple[CreasePattern, NDArray[np.float64]]:
    """Collapse the edge ``(a, b)`` of a triangle pattern ``cp`` with folded positions
    ``X`` (V, 3): ``b`` merged into ``a`` at the midpoint. Vertex ids above ``b`` shift
    down by one. Returns the new pattern and positions (V - 1, 3).

    Raises:
        InvalidPattern: a mountain and a valley would merge, or Maekawa would fail at
            an interior vertex whose creases are all assigned and held before.
    """
    a, b = int(a), int(b)
    ev = cp.edges_vertices
    kinds = cp.edges_assignment
    angles = cp.edges_foldAngle
    interior = set(int(v) for v in cp.interior_vertices)
    apexes = set(int(v) for v in ev[(ev == a).any(axis=1)].ravel()) & set(int(v) for v in ev[(ev == b).any(axis=1)].ravel())
    apexes -= {a, b}
    before = {v: maekawa_count(cp, v) for v in {a, b, *apexes}}

    keep = ~(((ev[:, 0] == a) & (ev[:, 1] == b)) | ((ev[:, 0] == b) & (ev[:, 1] == a)))
    new_ids = np.arange(cp.num_vertices)
    new_ids[b] = a
    new_ids = new_ids - (new_ids > b)
    edges = new_ids[ev[keep]]
    merged: dict[tuple[int, int], int] = {}
    out_edges, out_kinds, out_angles = [], [], []
    for (p, q), k, t in zip(edges, kinds[keep], angles[keep]):
        key = (min(p, q), max(p, q))
        if key in merged:
            i = merged[key]
            kind = _merged_kind(out_kinds[i], str(k))
            if kind is None:
                raise InvalidPattern(
                    f"collapsing edge {a}-{b} merges a mountain and a valley at vertex "
                    f"{[v for v in apexes if new_ids[v] in key][0]}: cannot keep Maekawa",
                    where=where,
                )
            if kind != out_kinds[i]:
                out_kinds[i], out_angles[i] = kind, float(t)
            continue
        merged[key] = len(out_edges)
        out_edges.append(key)
        out_kinds.append(str(k))
        out_angles.append(float(t))
    xy = np.delete(cp.vertices_coords, b, axis=0)
    Y = np.delete(np.asarray(X, dtype=np.float64), b, axis=0)
    m = int(new_ids[a])
    xy[m] = 0.5 * (cp.vertices_coords[a] + cp.vertices_coords[b])
    Y[m] = 0.5 * (np.asarray(X)[a] + np.asarray(X)[b])
    # metadata indexed by vertices or edges (a rest state, frames, orders) no longer applies
    meta = {k: v for k, v in cp.metadata.items() if k not in INDEXED_KEYS and k != START_KEY}
    out = CreasePattern(xy, np.asarray(out_edges), np.asarray(out_kinds), np.asarray(out_angles),
                        frame_unit=cp.frame_unit, metadata=meta)
    for v in sorted({a, *apexes}):
        nv = int(new_ids[v])
        if nv not in set(int(w) for w in out.interior_vertices):
            continue
        count = maekawa_count(out, nv)
        held = v == a and all(before[w] is not None and abs(before[w]) == 2 for w in (a, b) if w in interior)
        held = held or (v != a and v in interior and before[v] is not None and abs(before[v]) == 2)
        if held and count is not None and abs(count) != 2:
            raise InvalidPattern(
                f"collapsing edge {a}-{b} leaves vertex {v} with M - V = {count}: Maekawa |M - V| = 2 "
                "would fail there; stop the design before this step or drive it elsewhere",
                vertices=[v],
                where=where,
            )
    return out, Y


def collapse_degenerate(
    cp: CreasePattern, X: NDArray, *, rel_area: float = 1e-6, where: str | None = None
) -> tuple[CreasePattern, NDArray[np.float64], list[tuple[int, int]]]:
    """Collapse the shortest edge of every triangle of ``cp`` (a triangle pattern; use
    ``triangulated()``) whose folded area at ``X`` (V, 3) is below ``rel_area`` times the
    squared mean edge length, one at a time, smallest first.

    Returns the pattern, the positions and the collapsed edges ``(a, b)`` (ids of the
    pattern they were collapsed in). Raises InvalidPattern as :func:`collapse_edge`.
    """
    if cp.faces_vertices.shape[1] > 3 and (cp.faces_vertices[:, 3:] >= 0).any():
        raise InvalidPattern("collapse works on triangles: triangulate the pattern first", where=where)
    X = np.asarray(X, dtype=np.float64).reshape(-1, 3)
    done: list[tuple[int, int]] = []
    scale = float(np.mean(np.linalg.norm(X[cp.edges_vertices[:, 1]] - X[cp.edges_vertices[:, 0]], axis=1))) ** 2
    for _ in range(cp.num_faces):
        tris = cp.faces_vertices[:, :3]
        areas = folded_areas(X, tris)
        small = np.flatnonzero(areas < rel_area * scale)
        if not len(small):
            break
        t = tris[small[np.argmin(areas[small])]]
        sides = [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])]
        lengths = [np.linalg.norm(X[p] - X[q]) for p, q in sides]
        p, q = sides[int(np.argmin(lengths))]
        p, q = (min(p, q), max(p, q))
        cp, X = collapse_edge(cp, X, p, q, where=where)
        done.append((int(p), int(q)))
    return cp, X, done
