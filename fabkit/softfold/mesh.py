"""Meshing a fold map: a quality constrained Delaunay triangulation (Shewchuk's Triangle).

The planar straight-line graph handed to Triangle holds the boundary, the
holes and every fold hint, each resampled by arc length to the target edge
length ``h``. Points that must be vertices are kept exactly: corners (a
turn of more than :data:`MAX_TURN`), hint ends, the crossings of hints with
one another (computed here, so that no short piece is left next to a
crossing), hint ends on the boundary or on another hint (T-junctions),
pins, and the vertices of stitched arcs. Triangle then adds interior
vertices until no angle is below :data:`MIN_ANGLE` and no triangle is larger
than :data:`AREA_FACTOR` equilateral ones of side ``h``. Steiner points are
kept off the boundary (``-Y``), so the boundary vertices are exactly the
ones placed here: that is what makes stitching exact, since both arcs of a
stitch are given vertices at the same fractions of their length.

Vertices on fold hints are the *constraint vertices* of the paper; the mesh
edges along hint ``i`` carry ``edges_hint == i``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from fabkit.errors import InputError
from fabkit.model import readonly
from fabkit.softfold.foldmap import FoldMap, validate_geometry

MIN_ANGLE = 28.0
"""Smallest triangle angle asked of Triangle, degrees."""
AREA_FACTOR = 1.5
"""Largest triangle area as a multiple of the equilateral area ``sqrt(3)/4 h^2``: with the
angle bound this gives a mean edge length close to ``h``."""

BOUNDARY_MARKER = 2
HINT_MARKER = 10
BOX_PAIRS_BRUTE_FORCE = 1 << 22
"""Most pairs of boxes that :func:`box_pairs` tests all at once (beyond, an STR tree)."""




@dataclass(frozen=True, eq=False)
class SheetMesh:
    """A triangulated sheet with its fold hints and constraints marked.

    Attributes:
        points: (V, 2) flat vertex positions.
        triangles: (T, 3) counter-clockwise vertex indices.
        edges: (E, 2) vertex pairs, ``edges[:, 0] < edges[:, 1]``.
        edges_hint: (E,) index of the fold hint an edge lies on, -1 if none.
        edges_triangles: (E, 2) triangles on each side, -1 on the boundary.
        stitch_pairs: (K, 2) vertex pairs sewn together.
        pin_vertices: (P,) pinned vertices; ``pin_positions`` (P, 3) their targets.
        edge_length: the target edge length ``h``.
        num_hints: number of fold hints.
    """

    points: NDArray[np.float64]
    triangles: NDArray[np.int64]
    edges: NDArray[np.int64]
    edges_hint: NDArray[np.int64]
    edges_triangles: NDArray[np.int64]
    stitch_pairs: NDArray[np.int64]
    pin_vertices: NDArray[np.int64]
    pin_positions: NDArray[np.float64]
    edge_length: float
    num_hints: int

    @property
    def num_vertices(self) -> int:
        return len(self.points)

    @property
    def num_triangles(self) -> int:
        return len(self.triangles)

    @cached_property
    def triangles_area(self) -> NDArray[np.float64]:
        """Areas (T,), positive."""
        p = self.points[self.triangles]
        d1, d2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
        return readonly(0.5 * (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]))

    @cached_property
    def edges_boundary(self) -> NDArray[np.bool_]:
        """Edges (E,) with a triangle on one side only."""
        return readonly((self.edges_triangles < 0).any(axis=1))

    @cached_property
    def hint_vertices(self) -> tuple[NDArray[np.int64], ...]:
        """Vertices on each fold hint (sorted)."""
        on = self.edges_hint >= 0
        V = self.num_vertices
        keys = np.unique(np.repeat(self.edges_hint[on], 2) * V + self.edges[on].ravel())  # (hint, vertex), sorted
        bounds = np.searchsorted(keys, np.arange(self.num_hints + 1) * V)
        return tuple(readonly(keys[bounds[i] : bounds[i + 1]] - i * V) for i in range(self.num_hints))

    @cached_property
    def constraint_vertices(self) -> NDArray[np.int64]:
        """Vertices on any fold hint (the paper's #CV)."""
        return readonly(np.unique(self.edges[self.edges_hint >= 0]))


def _edge_keys(pairs: NDArray, n: int) -> NDArray[np.int64]:
    return np.minimum(pairs[..., 0], pairs[..., 1]) * n + np.maximum(pairs[..., 0], pairs[..., 1])


# ------------------------------------------------------------------ paths
MAX_TURN = math.radians(20.0)
"""A path vertex where the direction turns by more than this is kept as a mesh vertex;
other vertices of a finely sampled curve are resampled away."""


@dataclass
class _Path:
    """A polyline (open) or ring (closed) with points to keep, held as arc-length positions."""

    vertices: NDArray[np.float64]  # (n, 2)
    closed: bool

    def __post_init__(self) -> None:
        v = self.vertices
        self.starts = v if self.closed else v[:-1]
        self.ends = np.roll(v, -1, axis=0) if self.closed else v[1:]
        d = self.ends - self.starts
        self.lengths = np.linalg.norm(d, axis=1)
        self.cum = np.concatenate([[0.0], np.cumsum(self.lengths)])
        self.total = float(self.cum[-1])
        unit = d / np.maximum(self.lengths, 1e-300)[:, None]
        incoming = np.roll(unit, 1, axis=0) if self.closed else unit[:-1]
        outgoing = unit if self.closed else unit[1:]
        turn = np.arccos(np.clip(np.einsum("ij,ij->i", incoming, outgoing), -1.0, 1.0))
        corner = self.cum[:-1][turn > MAX_TURN] if self.closed else self.cum[1:-1][turn > MAX_TURN]
        self.positions: list[float] = list(corner) + ([] if self.closed else [0.0, self.total])
        if self.closed and not self.positions:
            self.positions = [0.0]
        self.locked: list[tuple[float, float]] = []  # arcs [start, start + length) already subdivided

    def project(self, q: NDArray) -> tuple[NDArray, NDArray]:
        """Distances (M,) of points (M, 2) to the path and their arc positions (M,)."""
        dist, t, _ = _project_onto_segments(q, self.starts, self.ends)
        k = np.argmin(dist, axis=1)
        rows = np.arange(len(q))
        return dist[rows, k], self.cum[k] + t[rows, k] * self.lengths[k]

    def point_at(self, s: NDArray) -> NDArray[np.float64]:
        """Coordinates (M, 2) at arc positions (M,) (exact at the path's vertices)."""
        s = np.asarray(s, dtype=np.float64)
        s = np.mod(s, self.total) if self.closed else np.clip(s, 0.0, self.total)
        k = np.clip(np.searchsorted(self.cum, s, side="right") - 1, 0, len(self.starts) - 1)
        t = (s - self.cum[k]) / np.maximum(self.lengths[k], 1e-300)
        a, b = self.starts[k], self.ends[k]
        out = a + t[:, None] * (b - a)
        out[t == 0] = a[t == 0]
        out[t == 1] = b[t == 1]
        return out

    def resampled(self, h: float, snap: float) -> NDArray[np.float64]:
        """The points of the path: kept positions plus uniform splits of the free gaps to <= h.

        A ring's points wrap around (first not repeated); an open path's run
        from its start to its end.
        """
        pos = np.asarray(self.positions, dtype=np.float64)
        pos = np.unique(np.mod(pos, self.total) if self.closed else np.clip(pos, 0.0, self.total))
        keep = np.ones(len(pos), dtype=bool)
        keep[1:] = np.diff(pos) > snap
        if self.closed and len(pos) > 1 and pos[-1] > self.total - snap:
            keep[-1] = False
        pos = pos[keep]
        if not self.closed:
            pos[-1] = self.total
        nxt = np.concatenate([pos[1:], [pos[0] + self.total]]) if self.closed else pos[1:]
        base = pos if self.closed else pos[:-1]
        gaps = nxt - base
        mids = base + 0.5 * gaps
        free = np.ones(len(base), dtype=bool)
        for start, length in self.locked:
            free &= np.mod(mids - start, self.total) >= length
        pieces = np.where(free, np.maximum(1, np.ceil(gaps / h - 1e-9)), 1).astype(np.int64)
        starts = np.repeat(base, pieces)
        step = np.repeat(gaps / pieces, pieces)
        within = np.arange(len(starts)) - np.repeat(np.cumsum(pieces) - pieces, pieces)
        s = starts + within * step
        if not self.closed:
            s = np.concatenate([s, [self.total]])
        return self.point_at(s)


def _smallest_in_component(n: int, pairs: NDArray[np.int64]) -> NDArray[np.int64]:
    """For each of ``n`` points the smallest index in its connected component of the graph ``pairs`` (K, 2).

    Label propagation with pointer jumping: each round takes, for every
    pair, the smaller of its two labels, then shortcuts labels to their
    labels' labels; it stops when nothing changes.
    """
    label = np.arange(n)
    if len(pairs) == 0:
        return label
    i, j = pairs[:, 0], pairs[:, 1]
    while True:
        low = np.minimum(label[i], label[j])
        new = label.copy()
        np.minimum.at(new, i, low)
        np.minimum.at(new, j, low)
        new = new[new]
        if np.array_equal(new, label):
            return label
        label = new


def _resample_open(paths: list[_Path], h: float, snap: float) -> list[NDArray[np.float64]]:
    """:meth:`_Path.resampled` of open, unlocked paths, all at once: the same points (P_k, 2) per path.

    Positions are sorted and deduplicated per path by one lexicographic sort;
    each sampled position finds its segment by a merged sort with the paths'
    segment starts (exact, as ``searchsorted`` on each path's own ``cum``).
    """
    if not paths:
        return []
    P = len(paths)
    total = np.array([p.total for p in paths])
    counts = np.array([len(p.positions) for p in paths])
    owner = np.repeat(np.arange(P), counts)
    pos = np.clip(np.concatenate([np.asarray(p.positions, dtype=np.float64) for p in paths]), 0.0, total[owner])
    order = np.lexsort((pos, owner))
    owner, pos = owner[order], pos[order]
    first = np.r_[True, owner[1:] != owner[:-1]]
    distinct = first | np.r_[True, pos[1:] != pos[:-1]]  # np.unique per path
    owner, pos, first = owner[distinct], pos[distinct], first[distinct]
    keep = first | np.r_[True, np.diff(pos) > snap]
    keep[first] = True
    owner, pos = owner[keep], pos[keep]
    last = np.r_[owner[1:] != owner[:-1], True]
    pos[last] = total[owner[last]]
    base, gap = pos[~last], np.r_[np.diff(pos), 0.0][~last]
    pieces = np.maximum(1, np.ceil(gap / h - 1e-9)).astype(np.int64)
    within = np.arange(int(pieces.sum())) - np.repeat(np.cumsum(pieces) - pieces, pieces)
    sample = np.repeat(base, pieces) + within * np.repeat(gap / pieces, pieces)
    sample_owner = np.repeat(owner[~last], pieces)
    # each path ends at its total length
    sample = np.r_[sample, total]
    sample_owner = np.r_[sample_owner, np.arange(P)]
    order = np.argsort(sample_owner, kind="stable")
    sample, sample_owner = sample[order], sample_owner[order]
    # segment of each sample: searchsorted(cum, s, "right") - 1 within its path, clipped to its segments
    nseg = np.array([len(p.starts) for p in paths])
    cum = np.concatenate([p.cum[:-1] for p in paths])
    cum_owner = np.repeat(np.arange(P), nseg)
    kind = np.r_[np.zeros(len(cum), dtype=np.int64), np.ones(len(sample), dtype=np.int64)]  # starts first at ties
    merged = np.lexsort((kind, np.r_[cum, sample], np.r_[cum_owner, sample_owner]))
    starts_before = np.cumsum(kind[merged] == 0)
    at = np.empty(len(merged), dtype=np.int64)
    at[merged] = starts_before
    seg_offset = np.r_[0, np.cumsum(nseg)[:-1]]
    k = np.clip(at[len(cum):] - seg_offset[sample_owner] - 1, 0, nseg[sample_owner] - 1) + seg_offset[sample_owner]
    a = np.concatenate([p.starts for p in paths])[k]
    b = np.concatenate([p.ends for p in paths])[k]
    lengths = np.concatenate([p.lengths for p in paths])[k]
    t = (sample - cum[k]) / np.maximum(lengths, 1e-300)
    out = a + t[:, None] * (b - a)
    out[t == 0] = a[t == 0]
    out[t == 1] = b[t == 1]
    return np.split(out, np.cumsum(np.bincount(sample_owner, minlength=P))[:-1])


def _add_hint_crossings(paths: list[_Path], tol: float) -> None:
    """Add to both paths the arc positions where segments of two different hints meet (ends included).

    Segment pairs whose boxes, grown by ``tol``, meet (:func:`box_pairs`) are
    intersected as lines, the meeting parameters allowed ``1e-12`` beyond
    each segment's ends.
    """
    if len(paths) < 2:
        return
    owner = np.concatenate([np.full(len(p.starts), i) for i, p in enumerate(paths)])
    starts = np.concatenate([p.starts for p in paths])
    ends = np.concatenate([p.ends for p in paths])
    cum = np.concatenate([p.cum[:-1] for p in paths])
    lengths = np.concatenate([p.lengths for p in paths])
    boxes = np.column_stack([np.minimum(starts, ends) - tol, np.maximum(starts, ends) + tol])
    i, j = box_pairs(boxes, boxes)
    other = owner[i] < owner[j]
    i, j = i[other], j[other]
    p, r = starts[i], ends[i] - starts[i]
    q, s = starts[j], ends[j] - starts[j]
    den = r[:, 0] * s[:, 1] - r[:, 1] * s[:, 0]
    qp = q - p
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (qp[:, 0] * s[:, 1] - qp[:, 1] * s[:, 0]) / den
        u = (qp[:, 0] * r[:, 1] - qp[:, 1] * r[:, 0]) / den
    eps = 1e-12
    hit = (np.abs(den) > 1e-300) & (t >= -eps) & (t <= 1 + eps) & (u >= -eps) & (u <= 1 + eps)
    path = np.r_[owner[i[hit]], owner[j[hit]]]
    position = np.r_[cum[i[hit]] + np.clip(t[hit], 0, 1) * lengths[i[hit]], cum[j[hit]] + np.clip(u[hit], 0, 1) * lengths[j[hit]]]
    order = np.argsort(path, kind="stable")
    path, position = path[order], position[order]
    bounds = np.searchsorted(path, np.arange(len(paths) + 1))
    for k in np.flatnonzero(np.diff(bounds)):
        paths[k].positions.extend(position[bounds[k] : bounds[k + 1]].tolist())


def box_pairs(a: NDArray[np.float64], b: NDArray[np.float64]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Index pairs ``(i, j)``, sorted, of boxes ``a`` (n, 4) and ``b`` (m, 4) that meet, boundaries included.

    Boxes are ``(xmin, ymin, xmax, ymax)``. All pairs are tested at once up
    to :data:`BOX_PAIRS_BRUTE_FORCE` of them; beyond, an STR tree of ``b`` answers.
    """
    n, m = len(a), len(b)
    if n * m > BOX_PAIRS_BRUTE_FORCE:
        import shapely

        i, j = shapely.STRtree(shapely.box(b[:, 0], b[:, 1], b[:, 2], b[:, 3])).query(
            shapely.box(a[:, 0], a[:, 1], a[:, 2], a[:, 3])
        )
        order = np.lexsort((j, i))
        return i[order].astype(np.int64), j[order].astype(np.int64)
    hit = (
        (a[:, None, 0] <= b[None, :, 2])
        & (a[:, None, 2] >= b[None, :, 0])
        & (a[:, None, 1] <= b[None, :, 3])
        & (a[:, None, 3] >= b[None, :, 1])
    )
    i, j = np.nonzero(hit)
    return i.astype(np.int64), j.astype(np.int64)


def _arc(rings: list[_Path], ends: NDArray, snap: float, what: str) -> tuple[int, float, float]:
    """(ring, start position, signed length) of the shorter boundary arc between two points."""
    best = []
    for r, ring in enumerate(rings):
        dist, s = ring.project(ends)
        if (dist <= 10 * snap).all():
            best.append((r, s))
    if not best:
        raise InputError(f"{what}: its two ends are not on one and the same boundary ring")
    r, (s0, s1) = best[0]
    forward = (s1 - s0) % rings[r].total
    length = forward if forward <= 0.5 * rings[r].total else forward - rings[r].total
    if abs(length) <= snap:
        raise InputError(f"{what}: its two ends coincide")
    return r, float(s0), float(length)


def _circular_overlap(start_a: float, len_a: float, start_b: float, len_b: float, total: float) -> float:
    """Length common to two arcs ``[start, start + len)`` of a circle of circumference ``total``."""
    d = (start_b - start_a) % total
    first = max(0.0, min(len_a, d + len_b) - d)
    second = max(0.0, min(len_a, d + len_b - total))
    return first + second


def _add_stitches(fold_map: FoldMap, rings: list[_Path], h: float, snap: float) -> list[tuple[int, NDArray, int, NDArray]]:
    """Give both arcs of every stitch vertices at the same fractions; lock those arcs.

    Returns per stitch (ring a, positions on a, ring b, positions on b), in
    corresponding order.
    """
    arcs = []
    for i, st in enumerate(fold_map.stitches):
        a = _arc(rings, st.a, snap, f"stitches[{i}].a")
        b = _arc(rings, st.b, snap, f"stitches[{i}].b")
        arcs.append((a, b))
    # no two arcs may share more than an end point
    flat = [(i, side, arc) for i, pair in enumerate(arcs) for side, arc in zip("ab", pair)]
    for x in range(len(flat)):
        for y in range(x + 1, len(flat)):
            (i, si, (ri, s0i, li)), (j, sj, (rj, s0j, lj)) = flat[x], flat[y]
            if ri != rj:
                continue
            overlap = _circular_overlap(
                s0i if li > 0 else s0i + li, abs(li), s0j if lj > 0 else s0j + lj, abs(lj), rings[ri].total
            )
            if overlap > 10 * snap:
                raise InputError(f"stitches[{i}].{si} and stitches[{j}].{sj} overlap along the boundary")
    result = []
    for (ra, sa, la), (rb, sb, lb) in arcs:
        fractions = []
        for r, s0, length in ((ra, sa, la), (rb, sb, lb)):
            rel = np.mod((np.asarray(rings[r].positions) - s0) * np.sign(length), rings[r].total) / abs(length)
            fractions.append(rel[(rel > 0) & (rel < 1)])
        required = np.unique(np.concatenate([[0.0, 1.0], *fractions]))
        n = max(1, math.ceil(max(abs(la), abs(lb)) / h - 1e-9))
        uniform = np.arange(1, n) / n
        if len(uniform):
            near = np.min(np.abs(uniform[:, None] - required[None, :]), axis=1) < 0.3 / n
            uniform = uniform[~near]
        f = np.unique(np.concatenate([required, uniform]))
        pa, pb = sa + f * la, sb + f * lb
        rings[ra].positions.extend(pa.tolist())
        rings[rb].positions.extend(pb.tolist())
        rings[ra].locked.append((sa if la > 0 else sa + la, abs(la)))
        rings[rb].locked.append((sb if lb > 0 else sb + lb, abs(lb)))
        result.append((ra, pa, rb, pb))
    return result


# ------------------------------------------------------------------ hints
def _project_onto_segments(q: NDArray, a: NDArray, b: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """For points (M, 2) and segments a->b (S, 2): distance (M, S), parameter (M, S), foot (M, S, 2)."""
    d = b - a
    den = np.maximum(np.sum(d * d, axis=1), 1e-300)
    t = np.clip(np.einsum("msk,sk->ms", q[:, None, :] - a[None], d) / den, 0.0, 1.0)
    foot = a[None] + t[..., None] * d[None]
    return np.linalg.norm(q[:, None, :] - foot, axis=2), t, foot


def _snap_ends(hints: list[NDArray], pins: NDArray, tol: float) -> None:
    """T-junctions: move hint ends and pins lying within ``tol`` of another hint onto it (in place)."""
    if not hints:
        return
    seg_a = np.vstack([h[:-1] for h in hints])
    seg_b = np.vstack([h[1:] for h in hints])
    seg_owner = np.concatenate([np.full(len(h) - 1, i) for i, h in enumerate(hints)])
    ends = np.vstack([h[[0, -1]] for h in hints] + ([pins] if len(pins) else []))
    end_owner = np.concatenate([np.repeat(np.arange(len(hints)), 2), np.full(len(pins), -1)])
    for lo in range(0, len(ends), 256):
        q = ends[lo : lo + 256]
        dist, _, foot = _project_onto_segments(q, seg_a, seg_b)
        dist[end_owner[lo : lo + 256, None] == seg_owner[None, :]] = np.inf  # not onto its own hint
        k = np.argmin(dist, axis=1)
        rows = np.arange(len(q))
        near = (dist[rows, k] <= tol) & (dist[rows, k] > 0)
        for r in np.flatnonzero(near):
            i = lo + r
            if i < 2 * len(hints):
                hints[i // 2][0 if i % 2 == 0 else -1] = foot[r, k[r]]
            else:
                pins[i - 2 * len(hints)] = foot[r, k[r]]


def _check_hint_overlaps(fold_map: FoldMap, snap: float) -> None:
    import shapely

    if len(fold_map.folds) < 2:
        return
    sizes = [len(f.points) for f in fold_map.folds]
    lines = shapely.linestrings(np.concatenate([f.points for f in fold_map.folds]), indices=np.repeat(np.arange(len(sizes)), sizes))
    a, b = shapely.STRtree(lines).query(lines, predicate="intersects")
    keep = a < b
    a, b = a[keep], b[keep]
    common = shapely.intersection(lines[a], lines[b])
    long = np.flatnonzero(shapely.length(common) > 100 * snap)
    if len(long):
        k = long[0]
        p = shapely.get_coordinates(common[k].representative_point())[0]
        raise InputError(
            f"folds[{int(a[k])}] and folds[{int(b[k])}] overlap along a common line near ({p[0]:.6g}, {p[1]:.6g})"
        )


# ------------------------------------------------------------------- mesh
def mesh_fold_map(fold_map: FoldMap, *, min_angle: float = MIN_ANGLE) -> SheetMesh:
    """Triangulate a fold map's sheet with its hints, stitches and pins as constraints."""
    import shapely
    import triangle
    from scipy.spatial import cKDTree

    validate_geometry(fold_map)
    _check_hint_overlaps(fold_map, fold_map.snap)
    h = fold_map.resolution
    snap = fold_map.snap
    tol = 10 * snap
    rings = [_Path(np.asarray(r), True) for r in (fold_map.boundary, *fold_map.holes)]
    hints = [np.array(f.points) for f in fold_map.folds]
    pins = np.array([p.at for p in fold_map.pins]).reshape(-1, 2)

    # points on the boundary: hint vertices and pins near a ring go onto it (all hints at once per ring)
    split = np.cumsum([len(poly) for poly in hints])[:-1]
    for ring in rings:
        if hints:
            points = np.vstack(hints)
            dist, s = ring.project(points)
            near = dist <= tol
            ring.positions.extend(s[near].tolist())
            points[near] = ring.point_at(s[near])
            hints = np.split(points, split)
        if len(pins):
            dist, s = ring.project(pins)
            near = dist <= tol
            ring.positions.extend(s[near].tolist())
            pins[near] = ring.point_at(s[near])
    _snap_ends(hints, pins, tol)
    paths = [_Path(poly, False) for poly in hints]
    # hint vertices that touch a ring, crossings and T-junctions between hints, pins on hints
    if hints:
        on_ring = np.zeros(int(sum(len(poly) for poly in hints)), dtype=bool)
        for ring in rings:
            on_ring |= ring.project(np.vstack(hints))[0] <= snap
        for path, touches in zip(paths, np.split(on_ring, split)):
            path.positions.extend(path.cum[np.flatnonzero(touches)].tolist())
    if len(pins):
        for path in paths:
            dist, s = path.project(pins)
            path.positions.extend(s[dist <= snap].tolist())
    _add_hint_crossings(paths, tol)
    stitched = _add_stitches(fold_map, rings, h, snap)

    ring_points = [ring.resampled(h, snap) for ring in rings]
    hint_points = _resample_open(paths, h, snap)
    pieces = ring_points + hint_points + ([pins] if len(pins) else [])
    raw = np.vstack(pieces)
    # one vertex per point (within the snapping distance)
    tree = cKDTree(raw)
    pairs = tree.query_pairs(tol, output_type="ndarray")
    rep = _smallest_in_component(len(raw), pairs)
    uniq, index = np.unique(rep, return_inverse=True)
    vertices = raw[uniq]
    offsets = np.cumsum([0] + [len(p) for p in pieces])
    segments, markers = [], []
    for r in range(len(rings)):
        idx = index[offsets[r] : offsets[r + 1]]
        segments.append(np.column_stack([idx, np.roll(idx, -1)]))
        markers.append(np.full(len(idx), BOUNDARY_MARKER))
    for i in range(len(hints)):
        k = len(rings) + i
        idx = index[offsets[k] : offsets[k + 1]]
        segments.append(np.column_stack([idx[:-1], idx[1:]]))
        markers.append(np.full(len(idx) - 1, HINT_MARKER + i))
    segments = np.vstack(segments)
    markers = np.concatenate(markers)
    ok = segments[:, 0] != segments[:, 1]
    segments, markers = segments[ok], markers[ok]

    area = AREA_FACTOR * math.sqrt(3) / 4 * h * h
    pslg = {"vertices": vertices, "segments": segments, "segment_markers": markers[:, None]}
    holes = [shapely.get_coordinates(shapely.Polygon(hr).representative_point())[0] for hr in fold_map.holes]
    if holes:
        pslg["holes"] = np.array(holes)
    out = triangle.triangulate(pslg, f"pq{min_angle:.6f}a{area:.20f}YQ")
    points = np.asarray(out["vertices"], dtype=np.float64)
    tris = np.asarray(out["triangles"], dtype=np.int64)
    if len(tris) == 0:
        raise InputError("the sheet could not be triangulated (is it degenerate?)")
    if not np.allclose(points[: len(vertices)], vertices):
        raise InputError("Triangle moved input vertices; the fold map has features below its resolution")
    p = points[tris]
    signed = (p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1]) - (p[:, 1, 1] - p[:, 0, 1]) * (p[:, 2, 0] - p[:, 0, 0])
    tris[signed < 0] = tris[signed < 0][:, ::-1]
    used = np.zeros(len(points), dtype=bool)
    used[tris.ravel()] = True
    if not used.all():
        # Triangle keeps input vertices that fall in holes or outside: drop them
        renumber = np.cumsum(used) - 1
        dropped = np.flatnonzero(~used)
        if (dropped < len(vertices)).any():
            q = points[dropped[0]]
            raise InputError(f"point ({q[0]:.6g}, {q[1]:.6g}) of the fold map is not in the sheet")
        points, tris = points[used], renumber[tris]

    n = len(points)
    rolled = np.roll(tris, -1, axis=1)
    keys = (np.minimum(tris, rolled) * n + np.maximum(tris, rolled)).ravel()
    order = np.argsort(keys, kind="stable")  # each edge's sides in triangle order
    sorted_keys = keys[order]
    first = np.r_[True, sorted_keys[1:] != sorted_keys[:-1]]
    edge_of = np.cumsum(first) - 1
    edge_keys = sorted_keys[first]
    edges = np.column_stack([edge_keys // n, edge_keys % n])
    edges_triangles = np.full((len(edges), 2), -1, dtype=np.int64)
    tri_of_side = order // 3
    edges_triangles[edge_of[first], 0] = tri_of_side[first]
    edges_triangles[edge_of[~first], 1] = tri_of_side[~first]

    seg = np.asarray(out["segments"], dtype=np.int64)
    seg_marker = np.asarray(out["segment_markers"], dtype=np.int64).ravel()
    edges_hint = np.full(len(edges), -1, dtype=np.int64)
    is_hint = seg_marker >= HINT_MARKER
    pos = np.searchsorted(edge_keys, _edge_keys(seg[is_hint], n))
    edges_hint[pos] = seg_marker[is_hint] - HINT_MARKER

    locate = cKDTree(points) if stitched or len(pins) else None
    stitch_pairs = []
    for ra, pa, rb, pb in stitched:
        _, ia = locate.query(rings[ra].point_at(pa))
        _, ib = locate.query(rings[rb].point_at(pb))
        stitch_pairs.append(np.column_stack([ia, ib]))
    stitch_pairs = np.vstack(stitch_pairs) if stitch_pairs else np.zeros((0, 2), dtype=np.int64)
    stitch_pairs = stitch_pairs[stitch_pairs[:, 0] != stitch_pairs[:, 1]]
    pin_vertices = locate.query(pins)[1] if len(pins) else np.zeros(0, dtype=np.int64)
    pin_positions = np.array([p.to for p in fold_map.pins]).reshape(-1, 3)
    return SheetMesh(
        readonly(points),
        readonly(tris),
        readonly(edges),
        readonly(edges_hint),
        readonly(edges_triangles),
        readonly(stitch_pairs.astype(np.int64)),
        readonly(np.asarray(pin_vertices, dtype=np.int64)),
        readonly(pin_positions),
        float(h),
        len(fold_map.folds),
    )
