"""Planarization: loose line segments to a planar straight-line graph.

Drawings (SVG, DXF, hand-made segment lists) hold segments that cross, end on
one another (T-junctions), overlap along a common line, or miss each other by
a rounding error. :func:`planarize` turns such a soup into the vertices and
edges of a planar straight-line graph that :class:`fabkit.model.CreasePattern`
accepts: no two vertices closer than the tolerance, no edge crossing another
except at a shared end vertex, no duplicate and no zero-length edge.

Tolerance. Two points closer than ``tolerance`` are one vertex; a vertex
closer than ``tolerance`` to the inside of a segment splits that segment (or,
within ``tolerance`` of one of its ends, joins that end). The default is
``1e-6`` times the diagonal of the bounding box of all segments, at least
``1e-6`` units (0.3 um on a 200 mm sheet): far below drawing precision, far
above rounding error.

Overlaps. Where collinear segments overlap, the common part keeps one
assignment by precedence ``B > C > M = V > U > F > J``: the paper's edge and
cuts are physical and win over any crease drawn along them; a driven crease
(M, V) wins over an undriven one (U), which wins over a facet line (F). Two
pieces of equal precedence must agree (same assignment, fold angles within
1e-9 rad); a mountain drawn over a valley, or one crease given two target
angles, is contradictory input and raises :class:`InvalidPattern`.

Algorithm: snap endpoints (exact duplicates by sorting, then clusters within
the tolerance from a k-d tree), then repeat a split pass until nothing
changes: candidate pairs from a shapely STRtree (bounding boxes grown by the
tolerance), vertex-on-segment and proper-crossing tests vectorised over all
pairs, new crossing points snapped to existing vertices and to each other,
vertices that end up within the tolerance of an edge's end merged with it,
every segment cut at its sorted split parameters, and duplicate edges merged
by precedence. Ordinary drawings take one pass and a second that confirms the
fixed point; clusters of features at the scale of the tolerance (lines
crossing at tiny angles, many lines through nearly one point) a few more.
About 1 s for 50,000 segments.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Sequence

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from fabkit.errors import InputError, InvalidPattern, index_list
from fabkit.model import ASSIGNMENTS, default_fold_angles

RELATIVE_TOLERANCE = 1e-6
"""Default snapping tolerance as a fraction of the bounding-box diagonal."""

PRECEDENCE = {"B": 0, "C": 1, "M": 2, "V": 2, "U": 3, "F": 4, "J": 5}
"""Which assignment an overlapping piece keeps: lower wins."""

ANGLE_AGREEMENT = 1e-9
"""Fold angles (radians) of overlapping creases closer than this agree."""

_CHUNK = 16384
_MAX_PASSES = 32

Planar = tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.str_], NDArray[np.float64]]


def default_tolerance(segments: ArrayLike) -> float:
    """``RELATIVE_TOLERANCE`` x the bounding-box diagonal of ``segments`` (S, 2, 2),
    the diagonal counted as at least 1 unit (so that drawings far smaller than
    a unit still merge points the model would call coincident)."""
    points = np.asarray(segments, dtype=np.float64).reshape(-1, 2)
    if len(points) == 0:
        return 0.0
    return RELATIVE_TOLERANCE * max(float(np.hypot(*np.ptp(points, axis=0))), 1.0)


def planarize(
    segments: ArrayLike,
    assignments: Sequence[str] | ArrayLike,
    fold_angles: ArrayLike | None = None,
    *,
    tolerance: float | None = None,
) -> Planar:
    """Snap, split and merge segments into a planar straight-line graph.

    Args:
        segments: (S, 2, 2) float, segment ``s`` from ``segments[s, 0]`` to
            ``segments[s, 1]`` (x, y).
        assignments: (S,) FOLD letters ``B M V F U C J``.
        fold_angles: (S,) target angles, radians, valley positive; default by
            assignment (V +pi, M -pi, others 0).
        tolerance: snapping distance in the units of ``segments``; default
            ``1e-6`` x the bounding-box diagonal (at least ``1e-6``).

    Returns:
        vertices (V, 2) float, edges (E, 2) int, assignments (E,) ``<U1`` and
        fold angles (E,) radians. Vertices come in order of first appearance
        among the segment ends and crossings, edges in input order (the
        pieces of one segment in order along it); every vertex is on an edge.

    Raises:
        InputError: arrays of the wrong shape, non-finite coordinates,
            unknown assignments, a tolerance that is not positive.
        InvalidPattern: overlapping pieces with conflicting assignments or
            fold angles (naming the segments and where they overlap).
    """
    segs, assign, angles = _validated(segments, assignments, fold_angles)
    if len(segs) == 0:
        return _empty()
    tol = default_tolerance(segs) if tolerance is None else float(tolerance)
    if not (np.isfinite(tol) and tol > 0):
        raise InputError(f"planarize tolerance must be a positive number, got {tolerance!r}")

    vertices, point_vertex = snap_points(segs.reshape(-1, 2), tol)
    edges = point_vertex.reshape(-1, 2)
    origin = np.arange(len(segs))
    rank = np.zeros(len(segs), dtype=np.int64)
    for letter, value in PRECEDENCE.items():
        rank[assign == letter] = value
    edges, origin = _merge_duplicates(vertices, edges, origin, assign, angles, rank)
    for _ in range(_MAX_PASSES):
        vertices, edges, origin, changed = _split_pass(vertices, edges, origin, tol)
        edges, origin = _merge_duplicates(vertices, edges, origin, assign, angles, rank)
        if not changed:
            break
    else:  # pragma: no cover - a safeguard: fuzzing needed at most 7 passes
        raise InvalidPattern(
            f"planarization did not settle after {_MAX_PASSES} passes (tolerance {tol:g}); "
            "the drawing has features near the tolerance: pass a smaller or larger tolerance"
        )
    used = np.zeros(len(vertices), dtype=bool)
    used[edges.ravel()] = True
    renumber = np.cumsum(used) - 1
    return (
        vertices[used],
        renumber[edges].astype(np.int64),
        assign[origin].astype("<U1"),
        angles[origin].astype(np.float64),
    )


def snap_points(
    points: NDArray[np.float64], tolerance: float
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Cluster points (N, 2) closer than ``tolerance`` (single linkage).

    Returns the representatives (V, 2), each the first member of its cluster
    in input order (its coordinates unchanged), ordered by first appearance,
    and the vertex of every point (N,).
    """
    if len(points) == 0:
        return np.zeros((0, 2)), np.zeros(0, dtype=np.int64)
    unique, first, inverse = np.unique(points, axis=0, return_index=True, return_inverse=True)
    labels = _cluster_labels(unique, tolerance)
    n_labels = int(labels.max()) + 1
    label_first = np.full(n_labels, len(points), dtype=np.int64)
    np.minimum.at(label_first, labels, first)
    order = np.argsort(label_first, kind="stable")
    rank = np.empty(n_labels, dtype=np.int64)
    rank[order] = np.arange(n_labels)
    return points[label_first[order]], rank[labels[inverse.ravel()]]


def _cluster_labels(points: NDArray[np.float64], tolerance: float) -> NDArray[np.int64]:
    """Connected components (N,) of the graph "closer than ``tolerance``"."""
    n = len(points)
    pairs = cKDTree(points).query_pairs(tolerance, output_type="ndarray")
    if len(pairs) == 0:
        return np.arange(n, dtype=np.int64)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    return connected_components(graph, directed=False)[1].astype(np.int64)


def _validated(
    segments: ArrayLike, assignments: Sequence[str] | ArrayLike, fold_angles: ArrayLike | None
) -> tuple[NDArray[np.float64], NDArray[np.str_], NDArray[np.float64]]:
    segs = np.asarray(segments, dtype=np.float64)
    if segs.size == 0:
        segs = segs.reshape(0, 2, 2)
    if segs.ndim == 2 and segs.shape[1] == 4:
        segs = segs.reshape(-1, 2, 2)
    if segs.ndim != 3 or segs.shape[1:] != (2, 2):
        raise InputError(f"segments must be (S, 2, 2), got shape {segs.shape}")
    n = len(segs)
    if isinstance(assignments, str):  # "MVB..." one letter per segment
        assignments = list(assignments)
    bad = np.flatnonzero(~np.isfinite(segs).all(axis=(1, 2)))
    if len(bad):
        raise InputError(f"segments {index_list(bad)} have non-finite coordinates")
    assign = np.char.upper(np.asarray(assignments, dtype=str)).reshape(-1) if n else np.zeros(0, "<U1")
    if assign.shape != (n,):
        raise InputError(f"{assign.size} assignments for {n} segments")
    bad = np.flatnonzero(~np.isin(assign, list(ASSIGNMENTS)))
    if len(bad):
        raise InputError(
            f"segments {index_list(bad)} have unknown assignment {str(assign[bad[0]])!r} "
            f"(FOLD knows {', '.join(ASSIGNMENTS)})"
        )
    assign = assign.astype("<U1")
    if fold_angles is None:
        angles = default_fold_angles(assign)
    else:
        angles = np.asarray(fold_angles, dtype=np.float64).reshape(-1)
        if angles.shape != (n,):
            raise InputError(f"{angles.size} fold angles for {n} segments")
        bad = np.flatnonzero(~np.isfinite(angles))
        if len(bad):
            raise InputError(f"segments {index_list(bad)} have non-finite fold angles")
    return segs, assign, angles


def _empty() -> Planar:
    return np.zeros((0, 2)), np.zeros((0, 2), dtype=np.int64), np.zeros(0, "<U1"), np.zeros(0)


# ------------------------------------------------------------------ split pass
def _split_pass(
    vertices: NDArray[np.float64], edges: NDArray[np.int64], origin: NDArray[np.int64], tol: float
) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.int64], bool]:
    """Cut every edge at the vertices near it and at its crossings with others.

    Returns the (possibly extended) vertices, the new edges with the input
    segment each came from, and whether anything changed.
    """
    start, end = vertices[edges[:, 0]], vertices[edges[:, 1]]
    lines = shapely.linestrings(np.stack([start, end], axis=1))
    tree = shapely.STRtree(lines)
    low, high = np.minimum(start, end) - tol, np.maximum(start, end) + tol
    boxes = shapely.box(low[:, 0], low[:, 1], high[:, 0], high[:, 1])
    found: list[_Events] = []
    for lo in range(0, len(boxes), _CHUNK):
        # candidates: bounding boxes grown by tol overlap; exact tests follow
        query, other = tree.query(boxes[lo : lo + _CHUNK])
        query = query + lo
        keep = query < other
        if keep.any():
            found.append(_pair_events(vertices, edges, lines, query[keep], other[keep], tol))
    events = _Events.concatenate(found)
    if events.empty:
        return vertices, edges, origin, False

    vertices, c_vertex = _add_points(vertices, events.cross_xy, tol)
    n_e = len(edges)
    seg = np.concatenate([np.arange(n_e), np.arange(n_e), events.cut_edge, events.cross_a, events.cross_b])
    t = np.concatenate([np.zeros(n_e), np.ones(n_e), events.cut_t, events.cross_ta, events.cross_tb])
    vid = np.concatenate([edges[:, 0], edges[:, 1], events.cut_vertex, c_vertex, c_vertex]).astype(np.int64)
    if len(events.merge):
        vid = _merged(len(vertices), events.merge)[vid]
    order = np.lexsort((t, seg))
    seg, vid = seg[order], vid[order]
    pieces = (seg[1:] == seg[:-1]) & (vid[1:] != vid[:-1])
    new_edges = np.column_stack([vid[:-1][pieces], vid[1:][pieces]])
    return vertices, new_edges, origin[seg[:-1][pieces]], True


@dataclass(frozen=True)
class _Events:
    """What a split pass found: cuts of edges at vertices (edge, parameter,
    vertex), proper crossings (edges a and b, parameters, point) and vertex
    pairs to merge (M, 2)."""

    cut_edge: NDArray[np.int64]
    cut_t: NDArray[np.float64]
    cut_vertex: NDArray[np.int64]
    cross_a: NDArray[np.int64]
    cross_b: NDArray[np.int64]
    cross_ta: NDArray[np.float64]
    cross_tb: NDArray[np.float64]
    cross_xy: NDArray[np.float64]
    merge: NDArray[np.int64]

    @property
    def empty(self) -> bool:
        return len(self.cut_edge) == 0 and len(self.cross_a) == 0 and len(self.merge) == 0

    @classmethod
    def concatenate(cls, parts: Sequence["_Events"]) -> "_Events":
        if not parts:
            i, f = np.zeros(0, dtype=np.int64), np.zeros(0)
            return cls(i, f, i, i, i, f, f, np.zeros((0, 2)), np.zeros((0, 2), dtype=np.int64))
        return cls(*(np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(cls)))


def _pair_events(
    vertices: NDArray[np.float64],
    edges: NDArray[np.int64],
    lines: NDArray[np.object_],
    i: NDArray[np.int64],
    j: NDArray[np.int64],
    tol: float,
) -> _Events:
    """Events of the candidate edge pairs ``(i[k], j[k])`` (N,).

    A vertex within ``tol`` of an edge cuts it if its foot is more than
    ``tol`` from both ends, and is merged with the nearer end otherwise. A
    proper crossing cuts both edges at a new point. A pair that touches or
    comes within ``tol`` without sharing a vertex, and where neither test
    fires (its ends all lie within a few ``tol`` of each other), has its
    nearest ends merged.
    """
    n = len(i)
    start, end = vertices[edges[:, 0]], vertices[edges[:, 1]]
    # four end-on-edge tests per pair: ends of j on i, then ends of i on j
    seg = np.concatenate([i, i, j, j])
    vid = np.concatenate([edges[j, 0], edges[j, 1], edges[i, 0], edges[i, 1]])
    t, near, inside = _vertex_on_edge(vertices[vid], start[seg], end[seg], tol)
    near &= (vid != edges[seg, 0]) & (vid != edges[seg, 1])
    cut = near & inside
    at_end = np.flatnonzero(near & ~inside)
    merges = [np.column_stack([vid[at_end], edges[seg[at_end], (t[at_end] >= 0.5).astype(np.int64)]])]

    ta, tb, proper = _proper_crossings(start[i], end[i], start[j], end[j], tol)
    xy = start[i[proper]] + ta[proper, None] * (end[i[proper]] - start[i[proper]])

    shared = (edges[i][:, :, None] == edges[j][:, None, :]).any(axis=(1, 2))
    quiet = np.flatnonzero(~near.reshape(4, n).any(axis=0) & ~proper & ~shared)
    if len(quiet):
        combos = np.arange(4)[:, None] * n + quiet[None, :]  # (4, m) test indices
        clamped = np.clip(t[combos], 0.0, 1.0)
        foot = start[seg[combos]] + clamped[..., None] * (end[seg[combos]] - start[seg[combos]])
        gap = np.linalg.norm(vertices[vid[combos]] - foot, axis=-1)
        best = np.argmin(gap, axis=0)
        columns = np.arange(len(quiet))
        touching = (gap[best, columns] <= tol) | shapely.intersects(lines[i[quiet]], lines[j[quiet]])
        k = combos[best, columns][touching]
        nearer_end = (clamped[best, columns][touching] >= 0.5).astype(np.int64)
        merges.append(np.column_stack([vid[k], edges[seg[k], nearer_end]]))
    return _Events(
        seg[cut], t[cut], vid[cut], i[proper], j[proper], ta[proper], tb[proper], xy, np.concatenate(merges)
    )


def _merged(n_vertices: int, pairs: NDArray[np.int64]) -> NDArray[np.int64]:
    """Map (V,) sending each vertex to the smallest vertex it is merged with."""
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n_vertices, n_vertices))
    labels = connected_components(graph, directed=False)[1]
    smallest = np.full(labels.max() + 1, n_vertices, dtype=np.int64)
    np.minimum.at(smallest, labels, np.arange(n_vertices))
    return smallest[labels]


def _vertex_on_edge(
    points: NDArray, start: NDArray, end: NDArray, tol: float
) -> tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_]]:
    """Each point (N,) against its edge: the parameter of its foot on the edge's
    line, whether it is near (within ``tol`` of the edge, foot strictly inside,
    0 < t < 1), and whether the foot is also more than ``tol`` from both ends."""
    d = end - start
    length2 = np.einsum("ij,ij->i", d, d)
    length = np.sqrt(length2)
    t = np.einsum("ij,ij->i", points - start, d) / length2
    dist = np.linalg.norm(points - (start + t[:, None] * d), axis=1)
    near = (dist <= tol) & (t > 0.0) & (t < 1.0)
    return t, near, (t * length > tol) & ((1.0 - t) * length > tol)


def _proper_crossings(
    a0: NDArray, a1: NDArray, b0: NDArray, b1: NDArray, tol: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
    """Crossing parameters on a and b (N,) and whether each pair crosses properly:
    each segment's ends lie on opposite sides of the other's line, farther than
    ``tol`` from it (anything closer is a vertex-on-edge case)."""
    da, db = a1 - a0, b1 - b0
    la, lb = np.linalg.norm(da, axis=1), np.linalg.norm(db, axis=1)
    cross = lambda u, v: u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]  # noqa: E731
    s0, s1 = cross(db, a0 - b0) / lb, cross(db, a1 - b0) / lb  # a's ends from line b
    r0, r1 = cross(da, b0 - a0) / la, cross(da, b1 - a0) / la  # b's ends from line a
    proper = (
        (s0 * s1 < 0)
        & (np.minimum(np.abs(s0), np.abs(s1)) > tol)
        & (r0 * r1 < 0)
        & (np.minimum(np.abs(r0), np.abs(r1)) > tol)
    )
    with np.errstate(divide="ignore", invalid="ignore"):
        ta, tb = s0 / (s0 - s1), r0 / (r0 - r1)
    return ta, tb, proper


def _add_points(
    vertices: NDArray[np.float64], points: NDArray[np.float64], tol: float
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Vertex of each new point (N,): an existing vertex within ``tol``, else a
    new vertex shared by the new points clustered within ``tol``."""
    if len(points) == 0:
        return vertices, np.zeros(0, dtype=np.int64)
    dist, nearest = cKDTree(vertices).query(points, distance_upper_bound=tol)
    found = np.isfinite(dist)
    out = np.where(found, nearest, -1).astype(np.int64)
    fresh = np.flatnonzero(~found)
    if len(fresh):
        reps, which = snap_points(points[fresh], tol)
        out[fresh] = len(vertices) + which
        vertices = np.vstack([vertices, reps])
    return vertices, out


# --------------------------------------------------------------- duplicates
def _merge_duplicates(
    vertices: NDArray[np.float64],
    edges: NDArray[np.int64],
    origin: NDArray[np.int64],
    assign: NDArray[np.str_],
    angles: NDArray[np.float64],
    segment_rank: NDArray[np.int64],
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Drop zero-length edges; keep one edge per vertex pair by precedence.

    ``origin`` (E,) is the input segment of each edge, ``assign``, ``angles``
    and ``segment_rank`` (S,) belong to the input segments. Edges stay in the
    order of each pair's first occurrence.
    """
    keep = edges[:, 0] != edges[:, 1]
    edges, origin = edges[keep], origin[keep]
    if len(edges) == 0:
        return edges, origin
    n_v = len(vertices)
    key = np.minimum(edges[:, 0], edges[:, 1]) * n_v + np.maximum(edges[:, 0], edges[:, 1])
    rank = segment_rank[origin]
    position = np.arange(len(edges))
    order = np.lexsort((position, rank, key))
    key_sorted = key[order]
    starts = np.ones(len(order), dtype=bool)
    starts[1:] = key_sorted[1:] != key_sorted[:-1]
    group = np.cumsum(starts) - 1
    winner = order[starts]
    if not starts.all():
        _check_agreement(vertices, edges, origin, assign, angles, order, winner[group], rank)
    first_position = np.minimum.reduceat(order, np.flatnonzero(starts))
    chosen = winner[np.argsort(first_position, kind="stable")]
    return edges[chosen], origin[chosen]


def _check_agreement(
    vertices: NDArray,
    edges: NDArray,
    origin: NDArray,
    assign: NDArray,
    angles: NDArray,
    members: NDArray,
    winners: NDArray,
    rank: NDArray,
) -> None:
    """Raise if a duplicate of equal precedence disagrees with the kept edge."""
    a, w = origin[members], origin[winners]
    conflict = (rank[members] == rank[winners]) & (
        (assign[a] != assign[w]) | (np.abs(angles[a] - angles[w]) > ANGLE_AGREEMENT)
    )
    if not conflict.any():
        return
    k = int(np.flatnonzero(conflict)[0])
    s, t = sorted((int(a[k]), int(w[k])))
    p, q = vertices[edges[members[k]]]
    raise InvalidPattern(
        f"segments {s} ({assign[s]} {np.degrees(angles[s]):g} deg) and {t} "
        f"({assign[t]} {np.degrees(angles[t]):g} deg) overlap from ({p[0]:g}, {p[1]:g}) "
        f"to ({q[0]:g}, {q[1]:g}) with conflicting assignments or fold angles "
        f"({int(conflict.sum())} such overlap{'s' if conflict.sum() > 1 else ''})"
    )


# ------------------------------------------------------------ drawings in
def crease_pattern_from_strokes(
    segments: ArrayLike,
    assignments: Sequence[str] | ArrayLike,
    fold_angles: ArrayLike | None = None,
    *,
    tolerance: float | None = None,
    curved: ArrayLike | None = None,
    where: str | None = None,
    frame_unit: str = "mm",
) -> "CreasePattern":
    """A crease pattern from the strokes of a drawing (SVG, ORIPA, DXF ...).

    Args:
        segments: (S, 2, 2) float, in ``frame_unit``.
        assignments: (S,) FOLD letters.
        fold_angles: (S,) radians, valley positive; default by assignment.
        tolerance: the drawing tolerance in ``frame_unit``; default
            :func:`default_tolerance`.
        curved: (S,) bool, the segments that are chords of a sampled curve;
            faces they bound are triangulated with F edges.
        where: the file name, for error messages.

    Returns:
        The pattern; ``metadata["fabkit:import"]`` says what snapping did
        (``tolerance``, ``merged_vertices``, ``largest_move``, ``curved_creases``).

    Raises:
        InvalidPattern: conflicting overlaps, faces that are not the planar
            arrangement's faces; the message names ``where``.
    """
    from fabkit.model import CreasePattern

    try:
        vertices, edges, assign, angles = planarize(segments, assignments, fold_angles, tolerance=tolerance)
        if len(edges) == 0:
            raise InvalidPattern("every stroke has zero length")
        return CreasePattern(vertices, edges, assign, angles, frame_unit=frame_unit)
    except InvalidPattern as err:
        raise InvalidPattern(
            err.args[0], vertices=err.vertices, edges=err.edges, faces=err.faces, where=where
        ) from None
