"""Planarization: loose line segments to a planar straight-line graph.

Drawings (SVG, DXF, hand-made segment lists) hold segments that cross, end on
one another (T-junctions), overlap along a common line, or miss each other by
a rounding error. :func:`planarize` turns such a soup into the vertices and
edges of a planar straight-line graph that :class:`fabkit.model.CreasePattern`
accepts: no two vertices closer than the tolerance, no edge crossing another
except at a shared end vertex, no duplicate and no zero-length edge.

Tolerance. One drawing tolerance decides what is one point: endpoints closer
than ``tolerance`` are one vertex, and a vertex closer than ``tolerance`` to
the inside of a segment splits it (within ``tolerance`` of one of its ends, it
joins that end). The default (:func:`default_tolerance`) is ``1e-4`` times the
bounding-box diagonal (0.03 mm on a 200 mm sheet: above the rounding and
jitter of hand-drawn or exported files, far below any crease spacing), and
never more than 1/8 of the shortest segment longer than that. Clusters never
chain across the sheet: a cluster wider than the tolerance is split around its
densest points. A collinear overlap shorter than the tolerance is a touching,
not a conflict.

Never silently wrong (:func:`crease_pattern_from_strokes`, the entry for
drawings): features left closer than ``AMBIGUITY`` x the tolerance but not
joined, and creases that end inside the paper joined to nothing, are refused
with the distance and the ``--tol`` that would join or separate them; after
import, the faces are checked against the planar arrangement computed by
shapely (``polygonize``), and a mismatch is refused.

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
from typing import TYPE_CHECKING, Any, Mapping, Sequence

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from fabkit.errors import InputError, InvalidPattern, index_list
from fabkit.model import ASSIGNMENTS, default_fold_angles

if TYPE_CHECKING:
    from fabkit.model import CreasePattern

RELATIVE_TOLERANCE = 1e-3
"""Default drawing tolerance as a fraction of the bounding-box diagonal."""

SHORTEST_SEGMENT_FRACTION = 1 / 8
"""The default tolerance is at most this fraction of the shortest real segment."""

FLOOR = 1e-6
"""The least default tolerance, relative to the diagonal counted as at least 1 unit."""

NOISE = 1e-6
"""Moves below this fraction of the drawing's size are rounding noise, not worth a word."""

AMBIGUITY = 4.0
"""Unjoined features closer than this many tolerances are refused as ambiguous."""

PRECEDENCE = {"B": 0, "C": 1, "M": 2, "V": 2, "U": 3, "F": 4, "J": 5}
"""Which assignment an overlapping piece keeps: lower wins."""

ANGLE_AGREEMENT = 1e-9
"""Fold angles (radians) of overlapping creases closer than this agree."""

_CHUNK = 16384
_MAX_PASSES = 32

Planar = tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.str_], NDArray[np.float64]]


def default_tolerance(segments: ArrayLike) -> float:
    """The default drawing tolerance of ``segments`` (S, 2, 2), in their units.

    ``RELATIVE_TOLERANCE`` x the bounding-box diagonal, but at most
    ``SHORTEST_SEGMENT_FRACTION`` of the shortest segment longer than that
    (segments shorter are rounding debris, which the tolerance is there to
    remove); never below ``FLOOR`` x the diagonal counted as at least one unit,
    so that points the model would call coincident are always merged.
    """
    segs = np.asarray(segments, dtype=np.float64).reshape(-1, 2, 2)
    if len(segs) == 0:
        return 0.0
    with np.errstate(over="ignore", invalid="ignore"):
        diagonal = float(np.hypot(*np.ptp(segs.reshape(-1, 2), axis=0)))
        tolerance = RELATIVE_TOLERANCE * diagonal
        lengths = np.hypot(*(segs[:, 1] - segs[:, 0]).T)
    real = lengths[lengths > tolerance]
    if len(real):
        tolerance = min(tolerance, SHORTEST_SEGMENT_FRACTION * float(real.min()))
    tolerance = max(tolerance, FLOOR * max(diagonal, 1.0))
    return tolerance if np.isfinite(tolerance) else FLOOR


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
            :func:`default_tolerance`.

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
    graph = planarize_strokes(segments, assignments, fold_angles, tolerance=tolerance)
    return graph.vertices, graph.edges, graph.assignments, graph.fold_angles


@dataclass(frozen=True)
class Planarized:
    """A planar straight-line graph made from strokes, with where each edge came from.

    Attributes:
        vertices: (V, 2) float; edges: (E, 2) int; assignments: (E,) ``<U1``;
        fold_angles: (E,) radians.
        stroke_of_edge: (E,) int, the input segment each edge is a piece of.
        tolerance: the snapping distance used, in the units of the input.
    """

    vertices: NDArray[np.float64]
    edges: NDArray[np.int64]
    assignments: NDArray[np.str_]
    fold_angles: NDArray[np.float64]
    stroke_of_edge: NDArray[np.int64]
    tolerance: float


def planarize_strokes(
    segments: ArrayLike,
    assignments: Sequence[str] | ArrayLike,
    fold_angles: ArrayLike | None = None,
    *,
    tolerance: float | None = None,
    curved: ArrayLike | None = None,
) -> Planarized:
    """:func:`planarize`, keeping the stroke each edge came from and the tolerance.

    ``curved`` (S,) bool marks chords of sampled curves: a curve that leaves
    a line tangentially from their shared end stays within the tolerance of
    the line for a while, and is not cut into it there (they touch, they do
    not overlap).
    """
    segs, assign, angles = _validated(segments, assignments, fold_angles)
    if len(segs) == 0:
        v, e, a, f = _empty()
        return Planarized(v, e, a, f, np.zeros(0, dtype=np.int64), 0.0)
    tol = default_tolerance(segs) if tolerance is None else float(tolerance)
    if not (np.isfinite(tol) and tol > 0):
        raise InputError(f"planarize tolerance must be a positive number, got {tolerance!r}")

    chord_of_stroke = np.zeros(len(segs), dtype=bool) if curved is None else np.asarray(curved, bool).reshape(-1)
    vertices, point_vertex = snap_points(segs.reshape(-1, 2), tol)
    edges = point_vertex.reshape(-1, 2)
    origin = np.arange(len(segs))
    rank = np.zeros(len(segs), dtype=np.int64)
    for letter, value in PRECEDENCE.items():
        rank[assign == letter] = value
    edges, origin = _merge_duplicates(vertices, edges, origin, assign, angles, rank, tol)
    for _ in range(_MAX_PASSES):
        vertices, edges, origin, changed = _split_pass(vertices, edges, origin, tol, chord_of_stroke)
        edges, origin = _merge_duplicates(vertices, edges, origin, assign, angles, rank, tol)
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
    return Planarized(
        vertices[used],
        renumber[edges].astype(np.int64),
        assign[origin].astype("<U1"),
        angles[origin].astype(np.float64),
        origin.astype(np.int64),
        tol,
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


def _kdtree(points: NDArray[np.float64]) -> Any:
    """scipy's cKDTree of ``points`` (N, 2), imported on first use: reading a FOLD file needs none."""
    from scipy.spatial import cKDTree

    return cKDTree(points)


def _cluster_labels(points: NDArray[np.float64], tolerance: float) -> NDArray[np.int64]:
    """Cluster labels (N,) of distinct points: closer than ``tolerance`` is one point.

    Connected components of the graph "closer than ``tolerance``", except that
    a component reaching farther than ``tolerance`` from its centroid (a chain
    of near points walking across the sheet) is split by leader clustering:
    its points with the most near neighbours first, each claiming the
    unclaimed points within ``tolerance``.
    """
    n = len(points)
    pairs = _kdtree(points).query_pairs(tolerance, output_type="ndarray")
    if len(pairs) == 0:
        return np.arange(n, dtype=np.int64)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    labels = connected_components(graph, directed=False)[1].astype(np.int64)
    size = np.bincount(labels)
    centroid = np.column_stack([np.bincount(labels, weights=points[:, k]) for k in range(2)]) / size[:, None]
    reach = np.zeros(len(size))
    np.maximum.at(reach, labels, np.linalg.norm(points - centroid[labels], axis=1))
    degree = np.bincount(pairs.ravel(), minlength=n)
    next_label = int(labels.max()) + 1
    for chain in np.flatnonzero(reach > tolerance):
        members = np.flatnonzero(labels == chain)
        near = _kdtree(points[members]).query_ball_point(points[members], tolerance)
        claimed = np.zeros(len(members), dtype=bool)
        for k in np.lexsort((members, -degree[members])):
            if claimed[k]:
                continue
            group = [j for j in near[k] if not claimed[j]]
            claimed[group] = True
            labels[members[group]] = next_label
            next_label += 1
    return np.unique(labels, return_inverse=True)[1].astype(np.int64)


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
        raise InvalidPattern(  # (the reader names the file) a coordinate, or a transform, overflowed
            f"segments {index_list(bad)} have non-finite coordinates", edges=bad
        )
    from fabkit import limits

    limits.SEGMENTS.check(n, what="stroke segments")
    bound = limits.COORDINATE.value
    bad = np.flatnonzero((np.abs(segs) > bound).any(axis=(1, 2)))
    if len(bad):  # beyond it cKDTree overflows and GEOS fails: refuse here, naming the limit
        raise InvalidPattern(
            f"segments {index_list(bad)} have coordinates beyond +-{bound:g} (e.g. "
            f"{np.abs(segs[bad[0]]).max():g}; {limits.COORDINATE.how_to_raise})",
            edges=bad,
        )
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
def _check_candidates(total: int) -> None:
    """Refuse a drawing whose candidate crossing pairs exceed :data:`fabkit.limits.CROSSING_CANDIDATES`."""
    from fabkit import limits

    if total > limits.CROSSING_CANDIDATES.value:
        raise InvalidPattern(
            limits.CROSSING_CANDIDATES.message(total, what="candidate crossing pairs (at least)")
            + ": the strokes cross too often to planarize"
        )


def _split_pass(
    vertices: NDArray[np.float64],
    edges: NDArray[np.int64],
    origin: NDArray[np.int64],
    tol: float,
    chord_of_stroke: NDArray[np.bool_],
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
    candidates, total = [], 0
    for lo in range(0, len(boxes), _CHUNK):
        # candidates: bounding boxes grown by tol overlap; exact tests follow, once all are counted
        query, other = tree.query(boxes[lo : lo + _CHUNK])
        query = query + lo
        keep = query < other
        total += int(keep.sum())
        _check_candidates(total)
        if keep.any():
            candidates.append((query[keep], other[keep]))
    for query, other in candidates:
        found.append(_pair_events(vertices, edges, lines, query, other, tol, chord_of_stroke[origin]))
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
    chord: NDArray[np.bool_],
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
    shared = (edges[i][:, :, None] == edges[j][:, None, :]).any(axis=(1, 2))
    # a curve leaving a line from a common end: its vertex, joined by a chord to an end of the
    # edge, is not cut into the edge
    n_v = len(vertices)
    chord_keys = np.sort(np.minimum(*edges[chord].T) * n_v + np.maximum(*edges[chord].T))
    tangent = np.zeros(len(vid), dtype=bool)
    if len(chord_keys):
        for side in (0, 1):
            other = edges[seg, side]
            key = np.minimum(vid, other) * n_v + np.maximum(vid, other)
            spot = np.minimum(np.searchsorted(chord_keys, key), len(chord_keys) - 1)
            tangent |= chord_keys[spot] == key
    cut = near & inside & ~tangent
    at_end = np.flatnonzero(near & ~inside)
    merges = [np.column_stack([vid[at_end], edges[seg[at_end], (t[at_end] >= 0.5).astype(np.int64)]])]

    ta, tb, proper = _proper_crossings(start[i], end[i], start[j], end[j], tol)
    xy = start[i[proper]] + ta[proper, None] * (end[i[proper]] - start[i[proper]])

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
    dist, nearest = _kdtree(vertices).query(points, distance_upper_bound=tol)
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
    tolerance: float,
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
        _check_agreement(tolerance, vertices, edges, origin, assign, angles, order, winner[group], rank)
    first_position = np.minimum.reduceat(order, np.flatnonzero(starts))
    chosen = winner[np.argsort(first_position, kind="stable")]
    return edges[chosen], origin[chosen]


def _check_agreement(
    tolerance: float,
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
    length = float(np.hypot(*(q - p)))
    hint = (
        f"; the overlap is only {length:.3g} long ({length / tolerance:.2g} x the drawing tolerance "
        f"{tolerance:.3g}): if the strokes only touch, pass --tol {1.5 * length:.2g}"
        if length <= AMBIGUITY * tolerance
        else ""
    )
    raise InvalidPattern(
        f"segments {s} ({assign[s]} {np.degrees(angles[s]):g} deg) and {t} "
        f"({assign[t]} {np.degrees(angles[t]):g} deg) overlap from ({p[0]:g}, {p[1]:g}) "
        f"to ({q[0]:g}, {q[1]:g}) with conflicting assignments or fold angles "
        f"({int(conflict.sum())} such overlap{'s' if conflict.sum() > 1 else ''}){hint}"
    )


# ------------------------------------------------------------ drawings in
class SnapWarning(UserWarning):
    """Snapping within the drawing tolerance changed the drawing (merged points, dropped strokes)."""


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

    Planarizes within the drawing tolerance, then refuses what it cannot be
    sure of: creases that end inside the paper joined to nothing, features
    left closer than ``AMBIGUITY`` tolerances without being joined, and faces
    that differ from the planar arrangement of the edges computed by shapely.
    What snapping changed is recorded and, where it changed anything, said in
    one :class:`SnapWarning`.

    Args:
        segments: (S, 2, 2) float, in ``frame_unit``.
        assignments: (S,) FOLD letters.
        fold_angles: (S,) radians, valley positive; default by assignment.
        tolerance: the drawing tolerance in ``frame_unit``; default
            :func:`default_tolerance`.
        curved: (S,) bool, the segments that are chords of a sampled curve;
            the faces they bound are triangulated with F edges.
        where: the file name, for messages.

    Returns:
        The pattern; ``metadata["fabkit:import"]`` holds ``tolerance``,
        ``size`` (the drawing's diagonal), ``strokes``, ``merged_points`` (moved
        by more than rounding noise), ``largest_move``, ``duplicate_strokes``
        (drawn over others), ``debris_strokes`` (shorter than the tolerance) and
        ``dropped_facet_lines`` (F lines ending inside the paper).

    Raises:
        InvalidPattern: conflicting overlaps, loose crease ends, ambiguous
            near misses, faces that are not the arrangement's; the message
            names ``where``, the place, and the ``--tol`` to try.
    """
    from fabkit.model import CreasePattern

    try:
        segs, assign, angles = _validated(segments, assignments, fold_angles)
        graph = planarize_strokes(segs, assign, angles, tolerance=tolerance, curved=curved)
        if len(graph.edges) == 0:
            raise InvalidPattern("every stroke has zero length")
        before = graph.stroke_of_edge
        graph, dropped_facets = _drop_loose_facet_lines(graph)
        facet_strokes = np.setdiff1d(before, graph.stroke_of_edge)
        chords = None if curved is None else np.asarray(curved, dtype=bool).reshape(-1)
        report = _snap_report(np.delete(segs, facet_strokes, axis=0), graph, dropped_facets)
        graph, report["inline_points"] = _join_inline_pieces(graph, chords)
        _refuse_loose_ends(graph)
        _refuse_near_misses(graph, chords)
        cp = CreasePattern(
            graph.vertices, graph.edges, graph.assignments, graph.fold_angles,
            frame_unit=frame_unit, metadata={"fabkit:import": report},
        )
        if curved is not None:
            curved_edges = np.asarray(curved, dtype=bool).reshape(-1)[graph.stroke_of_edge]
            if curved_edges.any():
                from fabkit.curves import triangulate_curved_faces

                cp = triangulate_curved_faces(cp, curved_edges)
        check_faces_against_arrangement(cp)
    except InvalidPattern as err:
        raise InvalidPattern(
            err.args[0], vertices=err.vertices, edges=err.edges, faces=err.faces, where=where
        ) from None
    if snap_changed_the_drawing(report):
        import warnings

        warnings.warn(f"{where + ': ' if where else ''}{snap_summary(report)}", SnapWarning, stacklevel=2)
    return cp


def snap_summary(report: Mapping[str, Any]) -> str:
    """The one line that says what snapping did (from ``metadata["fabkit:import"]``)."""
    parts = [
        f"snapped within the drawing tolerance {report['tolerance']:.3g}: {report['merged_points']} "
        f"point(s) merged (largest move {report['largest_move']:.3g})"
    ]
    if report.get("debris_strokes"):
        parts.append(f"{report['debris_strokes']} stroke(s) shorter than the tolerance dropped")
    if report.get("duplicate_strokes"):
        parts.append(f"{report['duplicate_strokes']} stroke(s) drawn over others merged")
    if report.get("dropped_facet_lines"):
        parts.append(f"{report['dropped_facet_lines']} facet line(s) ending inside the paper dropped")
    return ", ".join(parts)


def snap_changed_the_drawing(report: Mapping[str, Any]) -> bool:
    """Whether snapping changed more than rounding noise: points moved by more than
    ``NOISE`` of the drawing's size, debris or loose facet lines dropped (strokes drawn
    twice merge silently)."""
    return bool(
        report["largest_move"] > NOISE * report.get("size", 1.0)
        or report.get("debris_strokes")
        or report.get("dropped_facet_lines")
    )


def _snap_report(segs: NDArray[np.float64], graph: Planarized, dropped_facets: int) -> dict[str, Any]:
    ends = np.unique(segs.reshape(-1, 2), axis=0)
    moves = _kdtree(graph.vertices).query(ends)[0] if len(graph.vertices) else np.zeros(0)
    kept = np.zeros(len(segs), dtype=bool)
    kept[graph.stroke_of_edge] = True
    short = np.hypot(*(segs[:, 1] - segs[:, 0]).T) <= 2 * graph.tolerance
    return {
        "tolerance": float(graph.tolerance),
        "size": float(np.hypot(*np.ptp(ends, axis=0))),
        "strokes": int(len(segs) + dropped_facets),
        "merged_points": int((moves > NOISE * float(np.hypot(*np.ptp(ends, axis=0)))).sum()),
        "largest_move": float(moves.max(initial=0.0)),
        "duplicate_strokes": int((~kept & ~short).sum()),
        "debris_strokes": int((~kept & short).sum()),
        "dropped_facet_lines": int(dropped_facets),
    }


def _degrees(graph: Planarized) -> NDArray[np.int64]:
    return np.bincount(graph.edges.ravel(), minlength=len(graph.vertices))


def _drop_loose_facet_lines(graph: Planarized) -> tuple[Planarized, int]:
    """Remove F lines that end inside the paper (flat: they change nothing folded), repeatedly."""
    dropped = 0
    while True:
        loose = (_degrees(graph) == 1)[graph.edges].any(axis=1) & (graph.assignments == "F")
        if not loose.any():
            return graph, dropped
        dropped += int(loose.sum())
        keep = ~loose
        used = np.zeros(len(graph.vertices), dtype=bool)
        used[graph.edges[keep].ravel()] = True
        renumber = np.cumsum(used) - 1
        graph = Planarized(
            graph.vertices[used], renumber[graph.edges[keep]], graph.assignments[keep],
            graph.fold_angles[keep], graph.stroke_of_edge[keep], graph.tolerance,
        )


def _join_inline_pieces(graph: Planarized, curved: NDArray[np.bool_] | None) -> tuple[Planarized, int]:
    """Remove the points where a straight line was drawn in pieces.

    A vertex with exactly two edges, of one assignment and fold angle, neither
    a chord of a curve, lying within the tolerance of the segment joining its
    two neighbours, is not a vertex of the pattern: its two edges become one.
    Chains of such points go in rounds (never two neighbours in one round).
    Returns the graph and how many points were removed.
    """
    removed = 0
    chord_of_stroke = np.zeros(0, dtype=bool) if curved is None else curved
    while True:
        v, e, n_v = graph.vertices, graph.edges, len(graph.vertices)
        degree = _degrees(graph)
        chord = chord_of_stroke[graph.stroke_of_edge] if len(chord_of_stroke) else np.zeros(len(e), dtype=bool)
        # the two edges of each degree-2 vertex
        ends = np.concatenate([e[:, 0], e[:, 1]])
        order = np.argsort(ends, kind="stable")
        edge_at = np.concatenate([np.arange(len(e)), np.arange(len(e))])[order]
        start = np.r_[0, np.cumsum(degree)[:-1]]
        middle = np.flatnonzero(degree == 2)
        a, b = edge_at[start[middle]], edge_at[start[middle] + 1]
        other = lambda edge, vid: np.where(e[edge, 0] == vid, e[edge, 1], e[edge, 0])  # noqa: E731
        p, q = other(a, middle), other(b, middle)
        same = (
            (graph.assignments[a] == graph.assignments[b])
            & (np.abs(graph.fold_angles[a] - graph.fold_angles[b]) <= ANGLE_AGREEMENT)
            & ~chord[a] & ~chord[b] & (p != q)
        )
        d = v[q] - v[p]
        length2 = np.einsum("ij,ij->i", d, d)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.einsum("ij,ij->i", v[middle] - v[p], d) / length2
        off = np.abs(d[:, 0] * (v[middle, 1] - v[p, 1]) - d[:, 1] * (v[middle, 0] - v[p, 0])) / np.sqrt(length2)
        candidate = same & (t > 0) & (t < 1) & (off <= graph.tolerance)
        if not candidate.any():
            return graph, removed
        # an independent set: no candidate beside a candidate of smaller index
        is_candidate = np.zeros(n_v, dtype=bool)
        is_candidate[middle[candidate]] = True
        rank = np.where(is_candidate, np.arange(n_v), n_v)
        go = candidate & ~((rank[p] < middle) | (rank[q] < middle))
        gone_v, keep_edge, drop_edge = middle[go], a[go], b[go]
        new_edges = e.copy()
        new_edges[keep_edge] = np.column_stack([p[go], q[go]])
        alive = np.ones(len(e), dtype=bool)
        alive[drop_edge] = False
        used = np.ones(n_v, dtype=bool)
        used[gone_v] = False
        renumber = np.cumsum(used) - 1
        graph = Planarized(
            v[used], renumber[new_edges[alive]], graph.assignments[alive], graph.fold_angles[alive],
            graph.stroke_of_edge[alive], graph.tolerance,
        )
        removed += len(gone_v)


def _nearest_features(
    graph: Planarized, vertex_ids: NDArray[np.int64], radius: float
) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.bool_]]:
    """For each vertex, the nearest vertex or edge within ``radius`` that it is not joined to.

    Not joined: a vertex other than itself and its neighbours; an edge with
    neither end at the vertex or at one of its neighbours (a short edge, a thin
    triangle's apex beside its base, a curve tangent to a line it starts on are
    drawn that way on purpose). Returns the distance (inf where none), the
    feature's index and whether it is an edge (else a vertex), each (N,).
    """
    v, e = graph.vertices, graph.edges
    n, n_v = len(vertex_ids), len(v)
    best = np.full(n, np.inf)
    index = np.full(n, -1, dtype=np.int64)
    is_edge = np.zeros(n, dtype=bool)
    if n == 0:
        return best, index, is_edge
    joined = np.union1d(
        np.minimum(e[:, 0], e[:, 1]) * n_v + np.maximum(e[:, 0], e[:, 1]), np.arange(n_v) * (n_v + 1)
    )

    def apart(a: NDArray[np.int64], b: NDArray[np.int64]) -> NDArray[np.bool_]:
        return ~np.isin(np.minimum(a, b) * n_v + np.maximum(a, b), joined)

    def keep_nearest(k: NDArray[np.int64], dist: NDArray, feature: NDArray, edge: bool) -> None:
        order = np.lexsort((dist, k))
        first = order[np.r_[True, k[order][1:] != k[order][:-1]]] if len(order) else order
        better = dist[first] < best[k[first]]
        chosen = first[better]
        best[k[chosen]], index[k[chosen]], is_edge[k[chosen]] = dist[chosen], feature[chosen], edge

    pairs = _kdtree(v[vertex_ids]).sparse_distance_matrix(_kdtree(v), radius, output_type="ndarray")
    k, j = pairs["i"].astype(np.int64), pairs["j"].astype(np.int64)
    keep = apart(vertex_ids[k], j)
    keep_nearest(k[keep], pairs["v"][keep], j[keep], False)

    lines = shapely.linestrings(np.stack([v[e[:, 0]], v[e[:, 1]]], axis=1))
    k, edge = shapely.STRtree(lines).query(shapely.points(v[vertex_ids]), predicate="dwithin", distance=radius)
    vid = vertex_ids[k]
    keep = apart(vid, e[edge, 0]) & apart(vid, e[edge, 1])
    k, edge, vid = k[keep], edge[keep], vid[keep]
    if len(k):
        p, a, b = v[vid], v[e[edge, 0]], v[e[edge, 1]]
        d = b - a
        t = np.einsum("ij,ij->i", p - a, d) / np.einsum("ij,ij->i", d, d)
        inside = (t > 0) & (t < 1)
        dist = np.linalg.norm(p - (a + t[:, None] * d), axis=1)
        keep_nearest(k[inside], dist[inside], edge[inside], True)
    return best, index, is_edge


def _refuse_loose_ends(graph: Planarized) -> None:
    """Raise where a crease or boundary line ends inside the paper joined to nothing (cuts may)."""
    loose_edge = (_degrees(graph) == 1)[graph.edges] & (graph.assignments != "C")[:, None]
    if not loose_edge.any():
        return
    ends = graph.edges[loose_edge]
    owners = np.nonzero(loose_edge)[0]
    tol = graph.tolerance
    dist, feature, is_edge = _nearest_features(graph, ends, 4 * tol)
    for reach in (40 * tol,):  # farther only for the ends that found nothing near
        far = np.flatnonzero(~np.isfinite(dist))
        if len(far) == 0:
            break
        dist[far], feature[far], is_edge[far] = _nearest_features(graph, ends[far], reach)
    # the end joined to nothing at all first; else the one that needs the largest tolerance
    k = int(np.argmax(np.where(np.isfinite(dist), dist, np.inf)))
    vid, eid = int(ends[k]), int(owners[k])
    x, y = graph.vertices[vid]
    what = f"{_ASSIGNMENT_NAMES[str(graph.assignments[eid])]} edge {eid}"
    count = f" ({len(ends)} such ends)" if len(ends) > 1 else ""
    if np.isfinite(dist[k]):
        near = f"edge {feature[k]}" if is_edge[k] else f"vertex {feature[k]}"
        hint = (
            f"it stops {dist[k]:.3g} from {near}, beyond the drawing tolerance {tol:.3g}: "
            f"--tol {1.5 * dist[k]:.2g} would join them"
        )
    else:
        hint = "creases must end on another crease or on the paper's edge"
    raise InvalidPattern(
        f"{what} ends at ({x:g}, {y:g}) joined to nothing{count}; {hint}", vertices=(vid,), edges=(eid,)
    )


_ASSIGNMENT_NAMES = {
    "B": "boundary", "M": "mountain", "V": "valley", "F": "facet", "U": "unassigned", "C": "cut", "J": "join",
}


def _refuse_near_misses(graph: Planarized, curved: NDArray[np.bool_] | None = None) -> None:
    """Raise where two vertices, or a vertex and an edge, are closer than ``AMBIGUITY``
    tolerances without being joined: the drawing's precision and the tolerance disagree.

    The inner points of a sampled curve (``curved`` (S,) marks its chords) are
    where the curve is, not where someone drew an end: they are not asked.
    """
    tol = graph.tolerance
    asked = np.arange(len(graph.vertices))
    if curved is not None and curved.any():
        chords = curved[graph.stroke_of_edge]
        on_chords = np.bincount(graph.edges[chords].ravel(), minlength=len(graph.vertices))
        asked = np.flatnonzero(~((on_chords == 2) & (_degrees(graph) == 2)))
    dist, feature, is_edge = _nearest_features(graph, asked, AMBIGUITY * tol)
    close = np.flatnonzero(dist <= AMBIGUITY * tol)
    if len(close) == 0:
        return
    at = int(close[np.argmin(dist[close])])
    k = int(asked[at])
    d, x, y = dist[at], *graph.vertices[k]
    near = f"edge {feature[at]}" if is_edge[at] else f"vertex {feature[at]}"
    raise InvalidPattern(
        f"vertex {k} at ({x:g}, {y:g}) is {d:.3g} from {near}: closer than {AMBIGUITY:g} x the drawing "
        f"tolerance {tol:.3g} but not joined ({len(close)} such vertices); if they meet, pass --tol "
        f"{1.5 * d:.2g}; if they are apart, --tol {d / (1.5 * AMBIGUITY):.2g}",
        vertices=(k,) if is_edge[at] else (k, int(feature[at])),
        edges=(int(feature[at]),) if is_edge[at] else (),
    )


def check_faces_against_arrangement(cp: "CreasePattern") -> None:
    """Raise unless the faces of ``cp`` are the bounded faces of its edges' planar arrangement.

    The arrangement is computed independently, by shapely's ``polygonize`` of
    the edges; every face must match exactly one arrangement face of equal
    area (an arrangement face that no face covers is a hole in the paper).
    Catches creases that do not reach the rest of the pattern (an island
    inside a face) and faces that swallow their neighbours.
    """
    if cp.num_faces == 0:
        return
    v, e = cp.vertices_coords, cp.edges_vertices
    lines = shapely.linestrings(np.stack([v[e[:, 0]], v[e[:, 1]]], axis=1))
    with np.errstate(all="ignore"):
        cells = shapely.get_parts(shapely.polygonize(lines))
    sizes = cp.faces_sizes
    rows = np.repeat(np.arange(cp.num_faces), sizes)
    corners = cp.faces_vertices[cp.faces_vertices >= 0]
    faces = shapely.polygons(shapely.linearrings(v[corners], indices=rows))
    broken = ~shapely.is_valid(faces)
    if broken.any():
        faces[broken] = shapely.make_valid(faces[broken])
    cell, face_of_cell = shapely.STRtree(faces).query(shapely.point_on_surface(cells), predicate="intersects")
    cells_per_face = np.bincount(face_of_cell, minlength=cp.num_faces)
    scale = float(np.ptp(v, axis=0).max()) ** 2
    crowded = np.flatnonzero(cells_per_face > 1)
    if len(crowded):
        f = int(crowded[0])
        x, y = shapely.get_coordinates(shapely.point_on_surface(faces[f]))[0]
        raise InvalidPattern(
            f"face {f} near ({x:g}, {y:g}) holds {cells_per_face[f] - 1} more face(s) of the drawing: creases "
            f"inside it do not connect to its sides ({len(crowded)} such faces)",
            faces=(f,),
        )
    empty = np.flatnonzero(cells_per_face == 0)
    if len(empty):
        f = int(empty[0])
        raise InvalidPattern(f"face {f} is not a face of the drawing's planar arrangement", faces=(f,))
    ours = cp.faces_area[face_of_cell]
    theirs = shapely.area(cells[cell])
    wrong = np.flatnonzero(np.abs(ours - theirs) > 1e-9 * scale + 1e-9 * np.abs(theirs))
    if len(wrong):
        f = int(face_of_cell[wrong[0]])
        raise InvalidPattern(
            f"face {f} has area {ours[wrong[0]]:.6g} but the drawing's arrangement has {theirs[wrong[0]]:.6g} "
            "there",
            faces=(f,),
        )


def check_faces_against_graph(cp: "CreasePattern", *, where: str | None = None) -> None:
    """Raise unless the faces a file lists are the faces its edges bound.

    For files that carry their own ``faces_vertices`` (FOLD): the listed faces
    must be exactly the face cycles of the planar graph, each once (a face
    listed twice, a face missing, or a cycle that is not a face is refused).
    The cycles are traced by :func:`fabkit.model.faces_from_graph`.
    """
    from fabkit.model import faces_from_graph

    if cp.num_faces == 0:
        return
    traced = faces_from_graph(cp.vertices_coords, cp.edges_vertices, cp.edges_assignment)
    width = max(cp.faces_vertices.shape[1], traced.shape[1])
    listed_rows, traced_rows = _canonical_cycles(cp.faces_vertices, width), _canonical_cycles(traced, width)
    rows, label = np.unique(np.vstack([listed_rows, traced_rows]), axis=0, return_inverse=True)
    label = label.ravel()
    listed_label, traced_label = label[: len(listed_rows)], label[len(listed_rows) :]
    counts = np.bincount(listed_label, minlength=len(rows))
    twice = np.flatnonzero(counts[listed_label] > 1)
    if len(twice):
        dup = np.flatnonzero(listed_label == listed_label[twice[0]])
        raise InvalidPattern(
            f"faces {index_list(dup)} are one face listed twice ({len(twice) - len(dup) + 1} more such)",
            faces=dup,
            where=where,
        )
    extra = np.flatnonzero(~np.isin(listed_label, traced_label))
    if len(extra):
        raise InvalidPattern(
            f"faces {index_list(extra)} are not faces of the sheet's edges (each must be a region the edges "
            "bound, counter-clockwise)",
            faces=extra,
            where=where,
        )
    missing = np.flatnonzero(~np.isin(traced_label, listed_label))
    if len(missing):
        ring = traced[missing[0]]
        ring = ring[ring >= 0]
        x, y = cp.vertices_coords[ring].mean(axis=0)
        raise InvalidPattern(
            f"faces_vertices leaves out {len(missing)} face(s) the edges bound, e.g. the one of vertices "
            f"{index_list(ring)} around ({x:g}, {y:g})",
            vertices=ring,
            where=where,
        )


def _canonical_cycles(faces: NDArray[np.int64], width: int) -> NDArray[np.int64]:
    """Padded faces (F, K) rotated to start at their smallest vertex, padded to ``width`` with -1."""
    valid = faces >= 0
    sizes = valid.sum(axis=1)
    start = np.argmin(np.where(valid, faces, np.iinfo(np.int64).max), axis=1)
    cols = np.arange(faces.shape[1])[None, :]
    rotated = np.take_along_axis(faces, (cols + start[:, None]) % np.maximum(sizes, 1)[:, None], axis=1)
    rotated = np.where(cols < sizes[:, None], rotated, -1)
    return np.pad(rotated, ((0, 0), (0, width - faces.shape[1])), constant_values=-1)
