"""The fold field: one folding operation per mesh vertex, from the fold hints (Sec. 4.1).

Each hint contributes on its *support*:

- a sharp hint (``s = 1``) on its own vertices, with direction the hint's
  tangent and half-angle half its magnitude;
- a soft hint on the vertices whose one-ring meets its *fold region*, the
  hint offset by ``(1 - s) d`` on both sides (flat caps) and restricted, by a
  breadth-first search over the triangles, to the part connected to the hint.
  A box filter spreads the hint's fold angle over the region: vertex ``i``
  has weight ``w_i = sum_j A'_j / sum_j A_j`` over its triangles ``j`` (``A'``
  the part of ``A`` inside the region), and half-angle
  ``theta_i = w_i Theta / sum_k w_k``, where ``Theta`` -- the integral that
  the filter preserves -- is the sum of the half-angles the sharp hint would
  have put on its vertices. The direction is the tangent of the hint at the
  vertex's closest point.

Where the supports of several hints overlap, the contributions at a vertex
are summed by fold summation (:func:`fabkit.softfold.operations.fold_sum`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from fabkit.softfold.clipping import clip_to_polygons, clip_to_rectangle
from fabkit.softfold.mesh import BOX_PAIRS_BRUTE_FORCE, SheetMesh, box_pairs

Weighting = Literal["area", "hat"]

CHUNK = 1 << 22
"""Entries per batch of the chunked distance and overlap computations (temporaries stay small)."""


@dataclass(frozen=True, eq=False)
class HintSupport:
    """Where one hint acts, for one sharpness.

    Attributes:
        vertices: (n,) vertex indices.
        weights: (n,) box-filter weights ``w_i`` in (0, 1] (ones for a sharp hint).
        alpha: (n,) fold directions, radians in ``[0, pi)``.
        hint_vertex_count: number of mesh vertices on the hint.
        sharp: whether the hint is sharp.
        unit: (n,) half-angle per radian of magnitude: ``1/2`` for a sharp hint;
            ``w_i Theta / (m sum_k w_k)`` for a soft one, or the calibrated
            value (see :func:`fabkit.softfold.calibration.calibrate_supports`).
    """

    vertices: NDArray[np.int64]
    weights: NDArray[np.float64]
    alpha: NDArray[np.float64]
    hint_vertex_count: int
    sharp: bool
    unit: NDArray[np.float64]

    def half_angles(self, magnitude: float) -> NDArray[np.float64]:
        """Half-angles (n,) for a fold magnitude (radians)."""
        return self.unit * magnitude


def polyline_directions(polyline: NDArray[np.float64], points: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
    """Tangent direction of a polyline at the closest point of each query point.

    Args:
        polyline: (P, 2) vertices, P >= 2.
        points: (M, 2) query points.

    Returns:
        ``alpha`` (M,) radians in ``[0, pi)`` and distance (M,). At a polyline
        vertex (closest point at a segment's end) the two segment directions
        are averaged.
    """
    a, b = polyline[:-1], polyline[1:]
    d = b - a
    lengths = np.linalg.norm(d, axis=1)
    keep = lengths > 0
    a, d, lengths = a[keep], d[keep], lengths[keep]
    unit = d / lengths[:, None]
    n_seg = len(a)
    best_dist = np.full(len(points), np.inf)
    best_seg = np.zeros(len(points), dtype=np.int64)
    best_t = np.zeros(len(points))
    step = max(1, CHUNK // max(n_seg, 1))
    ax, ay, dx, dy, squared = a[:, 0], a[:, 1], d[:, 0], d[:, 1], lengths**2
    for lo in range(0, len(points), step):
        rx = points[lo : lo + step, 0, None] - ax  # (m, S), by component: no (m, S, 2) temporaries
        ry = points[lo : lo + step, 1, None] - ay
        t = np.clip((rx * dx + ry * dy) / squared, 0.0, 1.0)
        dist = np.hypot(rx - t * dx, ry - t * dy)
        k = np.argmin(dist, axis=1)
        rows = np.arange(len(k))
        best_dist[lo : lo + step] = dist[rows, k]
        best_seg[lo : lo + step] = k
        best_t[lo : lo + step] = t[rows, k]
    tangent = unit[best_seg].copy()
    at_end = (best_t >= 1.0 - 1e-9) & (best_seg < n_seg - 1)
    at_start = (best_t <= 1e-9) & (best_seg > 0)
    tangent[at_end] += unit[best_seg[at_end] + 1]
    tangent[at_start] += unit[best_seg[at_start] - 1]
    alpha = np.mod(np.arctan2(tangent[:, 1], tangent[:, 0]), np.pi)
    return alpha, best_dist


@dataclass(frozen=True, eq=False)
class MeshGeometry:
    """Per-mesh data that the box filter and the calibration reuse: triangle boxes, neighbours, vertex areas."""

    mesh: SheetMesh

    @cached_property
    def triangle_corners(self) -> NDArray[np.float64]:
        """(T, 3, 2) corner coordinates, counter-clockwise."""
        return self.mesh.points[self.mesh.triangles]

    @cached_property
    def triangle_boxes(self) -> NDArray[np.float64]:
        """(T, 4) bounding boxes ``(xmin, ymin, xmax, ymax)``."""
        p = self.triangle_corners
        return np.column_stack([p.min(axis=1), p.max(axis=1)])

    @cached_property
    def triangle_diameters(self) -> NDArray[np.float64]:
        """(T,) longest side lengths."""
        p = self.triangle_corners
        return np.linalg.norm(np.roll(p, -1, axis=1) - p, axis=2).max(axis=1)

    @cached_property
    def triangle_centroids(self) -> NDArray[np.float64]:
        """(T, 2)."""
        return self.triangle_corners.mean(axis=1)

    @cached_property
    def _box_tree(self):
        import shapely

        b = self.triangle_boxes
        return shapely.STRtree(shapely.box(b[:, 0], b[:, 1], b[:, 2], b[:, 3]))

    def triangles_meeting(self, boxes: NDArray[np.float64]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """Pairs ``(box, triangle)``, sorted, of boxes (B, 4) and triangles whose bounding boxes meet (closed).

        All pairs are tested at once when there are few (:func:`box_pairs`);
        beyond, an STR tree of the triangle boxes (built once) answers.
        """
        boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
        if len(boxes) * self.mesh.num_triangles <= BOX_PAIRS_BRUTE_FORCE:
            which, tri = box_pairs(boxes, self.triangle_boxes)
        else:
            import shapely

            which, tri = self._box_tree.query(shapely.box(boxes[:, 0], boxes[:, 1], boxes[:, 2], boxes[:, 3]))
            order = np.lexsort((tri, which))
            which, tri = which[order], tri[order]
        return which.astype(np.int64), tri.astype(np.int64)

    @cached_property
    def is_convex(self) -> bool:
        """Whether the sheet is convex (no holes, a convex boundary): its area is its convex hull's."""
        from scipy.spatial import ConvexHull

        area = float(self.mesh.triangles_area.sum())
        return ConvexHull(self.mesh.points).volume <= area * (1.0 + 1e-9)

    @cached_property
    def triangle_neighbors(self) -> NDArray[np.int64]:
        """(T, 3) the triangles across each triangle's edges (any order), -1 where none."""
        et = self.mesh.edges_triangles
        inner = (et >= 0).all(axis=1)
        own = np.r_[et[inner, 0], et[inner, 1]]
        other = np.r_[et[inner, 1], et[inner, 0]]
        order = np.argsort(own, kind="stable")
        own, other = own[order], other[order]
        first = np.searchsorted(own, np.arange(self.mesh.num_triangles))
        slot = np.arange(len(own)) - first[own]
        out = np.full((self.mesh.num_triangles, 3), -1, dtype=np.int64)
        out[own, slot] = other
        return out

    @cached_property
    def vertex_area(self) -> NDArray[np.float64]:
        """Sum of the areas of the triangles around each vertex (V,)."""
        return np.bincount(
            self.mesh.triangles.ravel(), np.repeat(self.mesh.triangles_area, 3), minlength=self.mesh.num_vertices
        )


def hint_support(
    geometry: MeshGeometry,
    hint: int,
    polyline: NDArray[np.float64],
    sharpness: float,
    max_width: float,
    weighting: Weighting = "area",
) -> HintSupport:
    """The support of hint ``hint`` (its polyline (P, 2)) at a sharpness; see :func:`hint_supports`."""
    return hint_supports(geometry, [hint], [polyline], [sharpness], max_width, weighting)[0]


def hint_supports(
    geometry: MeshGeometry,
    hints: list[int],
    polylines: list[NDArray[np.float64]],
    sharpness: list[float],
    max_width: float,
    weighting: Weighting = "area",
) -> list[HintSupport]:
    """The supports of hints ``hints`` (their polylines (P, 2), parallel lists) at their sharpness.

    A sharp hint acts on its own vertices. A soft hint's region (the hint
    offset by ``(1 - s) max_width``, flat caps, round joins) is met with the
    triangles: a straight two-point hint's region is a rectangle, clipped
    analytically (:func:`clip_to_rectangle`); any other is the polygon that
    GEOS buffers, clipped exactly (:func:`clip_to_polygons`). The hints of
    each kind are done together: one candidate search, one clip, one
    connectivity search (a block-diagonal triangle graph; not needed on a
    convex sheet) and one accumulation keyed by ``(hint,
    vertex)``; the results do not depend on which hints are asked together.

    ``weighting="area"`` is the paper's filter; ``"hat"`` weights each
    triangle's overlap by the vertex's piecewise-linear hat function
    (``w_i = int_R phi_i / int phi_i``), which tends to the sharp hint's
    support as the region narrows below the mesh size.
    """
    if weighting not in ("area", "hat"):
        raise ValueError(f"weighting must be 'area' or 'hat', not {weighting!r}")
    mesh = geometry.mesh
    out: list[HintSupport | None] = [None] * len(hints)
    straight, curved = [], []
    for k, (hint, line, s) in enumerate(zip(hints, polylines, sharpness)):
        line = np.asarray(line, dtype=float)
        radius = (1.0 - s) * max_width
        if s >= 1.0 or radius <= 1e-9 * mesh.edge_length:
            on_hint = mesh.hint_vertices[hint]
            alpha, _ = polyline_directions(line, mesh.points[on_hint])
            out[k] = HintSupport(on_hint, np.ones(len(on_hint)), alpha, len(on_hint), True, np.full(len(on_hint), 0.5))
        elif len(line) == 2 and np.linalg.norm(line[1] - line[0]) > 0:
            straight.append((k, radius))
        else:
            curved.append((k, radius))
    for batch, clip in ((straight, _clip_straight), (curved, _clip_curved)):
        if batch:
            slots = [k for k, _ in batch]
            lines = Polylines.of([polylines[k] for k in slots])
            radii = np.array([r for _, r in batch])
            which, candidates, overlap, centre = clip(geometry, lines, radii)
            supports = _soft_supports(geometry, [hints[k] for k in slots], lines, which, candidates, overlap, centre, weighting)
            for k, sup in zip(slots, supports):
                out[k] = sup
    return out  # type: ignore[return-value]


def _clip_straight(
    geometry: MeshGeometry, lines: Polylines, radii: NDArray
) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """``(hint, triangle)`` candidate pairs (sorted) of straight hints' rectangles, their overlap areas and centroids.

    Candidates are the triangles with a corner in the rectangle grown by the
    longest side of any triangle (every triangle that meets it has one).
    """
    start, end = lines.seg_start[lines.seg_first], lines.seg_end[lines.seg_first]  # (H, 2): one segment each
    d = end - start
    length = np.linalg.norm(d, axis=1)
    axis = d / length[:, None]
    grow = geometry.triangle_diameters.max()
    p, tris = geometry.mesh.points, geometry.mesh.triangles
    which, candidates = [], []
    step = max(1, CHUNK // (4 * len(tris)))
    for lo in range(0, len(start), step):
        sl = slice(lo, lo + step)
        rx, ry = p[None, :, 0] - start[sl, None, 0], p[None, :, 1] - start[sl, None, 1]  # (h, V)
        along = rx * axis[sl, None, 0] + ry * axis[sl, None, 1]
        across = ry * axis[sl, None, 0] - rx * axis[sl, None, 1]
        close = (along > -grow) & (along < length[sl, None] + grow) & (np.abs(across) < radii[sl, None] + grow)
        w, c = np.nonzero(close[:, tris].any(axis=2))  # a corner is close
        which.append(w + lo)
        candidates.append(c)
    which, candidates = np.concatenate(which), np.concatenate(candidates)
    overlap, centre = clip_to_rectangle(geometry.triangle_corners[candidates], start[which], end[which], radii[which])
    return which, candidates, overlap, centre


def _clip_curved(
    geometry: MeshGeometry, lines: Polylines, radii: NDArray
) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """As :func:`_clip_straight` for polyline hints: their GEOS buffers, clipped by :func:`clip_to_polygons`."""
    import shapely

    regions = shapely.buffer(lines.shapes, radii, cap_style="flat", join_style="round")
    which, candidates = geometry.triangles_meeting(shapely.bounds(regions))
    overlap, centre = clip_to_polygons(geometry.triangle_corners[candidates], which, regions)
    return which, candidates, overlap, centre


def _soft_supports(
    geometry: MeshGeometry,
    hints: list[int],
    lines: Polylines,
    which: NDArray[np.int64],
    candidates: NDArray[np.int64],
    overlap: NDArray[np.float64],
    centre: NDArray[np.float64],
    weighting: Weighting,
) -> list[HintSupport]:
    """Supports of H soft hints from their triangles' overlaps with their regions, rows ``(hint, triangle)``.

    Rows must be sorted by ``(hint, triangle)``. Keeps the triangles with an
    overlap that are connected, through shared edges within the hint's set,
    to a triangle touching one of the hint's vertices; weights are the
    covered share of each vertex's one-ring (area or hat-weighted); the
    directions are the hint's tangents at the vertices' closest points.

    On a convex sheet the search is skipped: there every region is connected
    to its hint (each of its points sees its closest point of the hint along
    a segment inside the region and the sheet), so a path inside it from any
    of its triangles to the hint crosses only triangles that overlap it.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    mesh = geometry.mesh
    V, T, H = mesh.num_vertices, mesh.num_triangles, len(hints)
    keep = overlap > 1e-12 * mesh.triangles_area[candidates]
    which, candidates, overlap, centre = which[keep], candidates[keep], overlap[keep], centre[keep]
    corners = mesh.triangles[candidates]  # (C, 3)
    if not geometry.is_convex:
        # seeds: triangles touching their own hint's vertices
        on_keys = np.sort(np.concatenate([h * V + mesh.hint_vertices[g] for h, g in enumerate(hints)]))
        touching = np.isin(which[:, None] * V + corners, on_keys).any(axis=1)
        # connectivity within each hint's candidates: rows keyed (hint, triangle), sorted
        row_keys = which * T + candidates
        nb = geometry.triangle_neighbors[candidates]  # (C, 3)
        nb_keys = which[:, None] * T + nb
        at = np.minimum(np.searchsorted(row_keys, nb_keys), len(row_keys) - 1)
        linked = (nb >= 0) & (row_keys[at] == nb_keys)
        r, side = np.nonzero(linked)
        n = len(candidates)
        _, label = connected_components(coo_matrix((np.ones(len(r)), (r, at[r, side])), shape=(n, n)), directed=False)
        connected = np.isin(label, np.unique(label[touching]))
        which, corners, overlap, centre = which[connected], corners[connected], overlap[connected], centre[connected]
    if weighting == "hat":
        contrib = overlap[:, None] * _barycentric(mesh.points[corners], centre)
        totals = geometry.vertex_area / 3.0
    else:
        contrib = np.repeat(overlap[:, None], 3, axis=1)
        totals = geometry.vertex_area
    keys, inverse = np.unique(which[:, None] * V + corners, return_inverse=True)
    covered = np.bincount(inverse.ravel(), contrib.ravel(), minlength=len(keys))
    keys, covered = keys[covered > 0], covered[covered > 0]
    owner, vertices = keys // V, keys % V
    weights = np.minimum(covered / totals[vertices], 1.0)
    alpha = lines.directions(owner, mesh.points[vertices])
    bounds = np.searchsorted(owner, np.arange(H + 1))
    supports = []
    for h, hint in enumerate(hints):
        sl = slice(bounds[h], bounds[h + 1])
        w = weights[sl]
        count = len(mesh.hint_vertices[hint])
        unit = w * (0.5 * count / w.sum())  # preserves sum(theta) = count * m / 2
        supports.append(HintSupport(vertices[sl], w, alpha[sl], count, False, unit))
    return supports


@dataclass(frozen=True, eq=False)
class Polylines:
    """Several polylines (H), with what the fold field asks of them in batches.

    Attributes:
        lines: the polylines, each (P_h, 2), P_h >= 2.
        straight: (H,) whether a polyline is one segment of positive length.
        direction: (H,) a straight polyline's direction, radians in ``[0, pi)`` (0 for the others).
        boxes: (H, 4) bounding boxes ``(xmin, ymin, xmax, ymax)``.
        seg_owner, seg_start, seg_end: every segment (S,) of every polyline, polyline by polyline.
        seg_first: (H,) each polyline's first segment.
    """

    lines: tuple[NDArray[np.float64], ...]
    straight: NDArray[np.bool_]
    direction: NDArray[np.float64]
    boxes: NDArray[np.float64]
    seg_owner: NDArray[np.int64]
    seg_start: NDArray[np.float64]
    seg_end: NDArray[np.float64]
    seg_first: NDArray[np.int64]

    @classmethod
    def of(cls, lines: list[NDArray[np.float64]]) -> Polylines:
        """The batch of polylines (P_h, 2) given."""
        lines = tuple(np.asarray(line, dtype=np.float64) for line in lines)
        sizes = np.array([len(line) for line in lines])
        seg_owner = np.repeat(np.arange(len(lines)), sizes - 1)
        seg_start = np.concatenate([line[:-1] for line in lines])
        seg_end = np.concatenate([line[1:] for line in lines])
        d = seg_end - seg_start
        length = np.linalg.norm(d, axis=1)
        first = np.r_[0, np.cumsum(sizes - 1)[:-1]]
        straight = (sizes == 2) & (length[first] > 0)
        with np.errstate(invalid="ignore", divide="ignore"):
            unit = d[first] / length[first, None]  # as polyline_directions: the unit vector's angle
        direction = np.where(straight, np.mod(np.arctan2(unit[:, 1], unit[:, 0]), np.pi), 0.0)
        boxes = np.array([np.r_[line.min(axis=0), line.max(axis=0)] for line in lines]).reshape(-1, 4)
        return cls(lines, straight, direction, boxes, seg_owner, seg_start, seg_end, first)

    def __len__(self) -> int:
        return len(self.lines)

    @cached_property
    def lengths(self) -> NDArray[np.float64]:
        """(H,) arc lengths."""
        return np.bincount(self.seg_owner, np.linalg.norm(self.seg_end - self.seg_start, axis=1), minlength=len(self))

    @cached_property
    def shapes(self):
        """Shapely line strings (H,), built in one call."""
        import shapely

        sizes = [len(line) for line in self.lines]
        return shapely.linestrings(np.concatenate(self.lines), indices=np.repeat(np.arange(len(self)), sizes))

    def directions(self, owner: NDArray[np.int64], points: NDArray[np.float64]) -> NDArray[np.float64]:
        """:func:`polyline_directions` (M,) radians at points (M, 2), each for the polyline ``owner`` (M,) names."""
        return self.directions_and_distances(owner, points, distances=False)[0]

    def directions_and_distances(
        self, owner: NDArray[np.int64], points: NDArray[np.float64], distances: bool = True
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """:func:`polyline_directions`: directions and distances (M,) of points (M, 2) to polylines ``owner`` (M,).

        Straight polylines in one pass (a constant direction); the others one polyline at a time.
        """
        alpha = self.direction[owner]
        dist = np.empty(len(points))
        rows = self.straight[owner]
        if distances and rows.any():
            seg = self.seg_first[owner[rows]]
            dist[rows] = point_segment_distance(points[rows], self.seg_start[seg], self.seg_end[seg])
        if not rows.all():
            order = np.argsort(owner, kind="stable")
            bounds = np.searchsorted(owner[order], np.arange(len(self) + 1))
            for h in np.flatnonzero(~self.straight):
                sel = order[bounds[h] : bounds[h + 1]]
                if len(sel):
                    alpha[sel], dist[sel] = polyline_directions(self.lines[h], points[sel])
        return alpha, dist


def point_segment_distance(q: NDArray, a: NDArray, b: NDArray) -> NDArray[np.float64]:
    """Distances (...) of points q (..., 2) to segments a-b (..., 2), broadcast."""
    dx, dy = b[..., 0] - a[..., 0], b[..., 1] - a[..., 1]
    rx, ry = q[..., 0] - a[..., 0], q[..., 1] - a[..., 1]
    t = np.clip((rx * dx + ry * dy) / np.maximum(dx * dx + dy * dy, 1e-300), 0.0, 1.0)
    return np.hypot(rx - t * dx, ry - t * dy)


def _barycentric(tri: NDArray, q: NDArray) -> NDArray:
    """Barycentric coordinates (C, 3) of points q (C, 2) in triangles (C, 3, 2)."""
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    v0, v1, v2 = b - a, c - a, q - a
    den = v0[:, 0] * v1[:, 1] - v0[:, 1] * v1[:, 0]
    l1 = (v2[:, 0] * v1[:, 1] - v2[:, 1] * v1[:, 0]) / den
    l2 = (v0[:, 0] * v2[:, 1] - v0[:, 1] * v2[:, 0]) / den
    return np.column_stack([1.0 - l1 - l2, l1, l2])


@dataclass(frozen=True, eq=False)
class Contributions:
    """Every hint's folding operation at every vertex of its support (rows).

    Attributes:
        vertex, hint: (R,) int.
        alpha, theta: (R,) radians.
        sharp: (R,) bool, whether the row's hint is sharp.
    """

    vertex: NDArray[np.int64]
    hint: NDArray[np.int64]
    alpha: NDArray[np.float64]
    theta: NDArray[np.float64]
    sharp: NDArray[np.bool_]


def contributions(supports: list[HintSupport], magnitudes: NDArray[np.float64]) -> Contributions:
    """The rows of all hints for their magnitudes (radians)."""
    if not supports:
        z = np.zeros(0)
        return Contributions(z.astype(np.int64), z.astype(np.int64), z, z, z.astype(bool))
    return Contributions(
        np.concatenate([s.vertices for s in supports]),
        np.concatenate([np.full(len(s.vertices), i) for i, s in enumerate(supports)]),
        np.concatenate([s.alpha for s in supports]),
        np.concatenate([s.half_angles(m) for s, m in zip(supports, magnitudes)]),
        np.concatenate([np.full(len(s.vertices), s.sharp) for s in supports]),
    )


def sum_rows(
    owner: NDArray[np.int64], alpha: NDArray[np.float64], theta: NDArray[np.float64], count: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """One folding operation per owner (0..count-1) from rows ``(owner, alpha, theta)``.

    Owners with no row are flat; with one row take it; with several, their
    fold summation (equal weights), one batch per number of rows.
    """
    from fabkit.softfold.operations import fold_sum

    out_alpha = np.zeros(count)
    out_theta = np.zeros(count)
    if len(owner) == 0:
        return out_alpha, out_theta
    order = np.argsort(owner, kind="stable")
    owner, alpha, theta = owner[order], alpha[order], theta[order]
    starts = np.flatnonzero(np.r_[True, owner[1:] != owner[:-1]])
    sizes = np.diff(np.r_[starts, len(owner)])
    single = starts[sizes == 1]
    out_alpha[owner[single]] = alpha[single]
    out_theta[owner[single]] = theta[single]
    for k in np.unique(sizes[sizes > 1]):
        first = starts[sizes == k]
        idx = first[:, None] + np.arange(k)[None, :]
        a, t = fold_sum(alpha[idx], theta[idx])
        out_alpha[owner[first]] = a
        out_theta[owner[first]] = t
    return out_alpha, out_theta


# ------------------------------------------------------------- field plan
FIELD_TABLE_LIMIT = 1 << 21
"""Largest number of (row, sampled direction) entries for which :class:`FieldPlan` keeps the
direction-only parts of the fold-summation profile; beyond, they are recomputed per field."""


def _profile_sums(
    x: NDArray, alphas: NDArray, w1: NDArray, ws: NDArray
) -> tuple[NDArray, NDArray, NDArray, NDArray, NDArray]:
    """The direction-dependent sums of the fold-summation profile at directions ``x`` (C,).

    With ``D = (x - alpha_j) mod pi`` over the rows (K, C) and the row
    weights ``w1 = w (1 - cos theta_j)``, ``ws = w sin theta_j``: ``A =
    sum w1 sin^2 D``, ``B = sum w1 sin D cos D``, ``C = sum ws (sin D + (pi/2
    - D) cos D)``, ``E = sum ws sin D``, ``F = sum ws (pi/2 - D) sin D``.
    """
    y = x[None, :] - alphas
    D = y - np.floor(y * (1.0 / np.pi)) * np.pi
    sD, cD = np.sin(D), np.cos(D)
    lever = 0.5 * np.pi - D
    sum_ = lambda u, v: np.einsum("kc,kc->c", u, v)
    E = sum_(ws, sD)
    return sum_(w1, sD * sD), sum_(w1, sD * cD), E + sum_(ws, lever * cD), E, sum_(ws, lever * sD)


@dataclass(frozen=True, eq=False)
class _OverlapGroup:
    """Owners with ``k`` rows each, as fold summation sees them; rows padded to the plan's ``K``.

    Arrays are row-major (K, M): the rows' hints, half-angles per radian
    (zero in padding), directions and weights (one, zero in padding).
    ``tables`` holds, for the ``S = max(16 k, 32)`` directions ``g``
    sampled by :func:`fabkit.softfold.operations.fold_sum`, the parts of
    the profile that depend on the directions only: with ``D = (g -
    alpha_j) mod pi``, ``sin^2 D`` and ``sin D + (pi/2 - D) cos D`` (k, M, S).
    """

    owner: NDArray[np.int64]  # (M,)
    hint: NDArray[np.int64]  # (K, M)
    unit: NDArray[np.float64]  # (K, M)
    alpha: NDArray[np.float64]  # (K, M)
    weight: NDArray[np.float64]  # (K, M)
    k: int
    tables: tuple[NDArray, NDArray] | None

    @property
    def samples(self) -> int:
        return max(16 * self.k, 32)

    def sampled(self, w1: NDArray, ws: NDArray) -> tuple[NDArray, NDArray]:
        """``sum w1 sin^2 D`` and ``sum ws (sin D + (pi/2 - D) cos D)`` (M, S) at the sampled directions."""
        S, k = self.samples, self.k
        if self.tables is not None:
            s2, lever = self.tables
            return np.einsum("kms,km->ms", s2, w1[:k]), np.einsum("kms,km->ms", lever, ws[:k])
        grid = np.arange(S) * (np.pi / S)
        out = [_profile_sums(np.full(len(self.owner), g), self.alpha, w1, ws) for g in grid]
        return np.stack([o[0] for o in out], axis=1), np.stack([o[2] for o in out], axis=1)


@dataclass(frozen=True, eq=False)
class FieldPlan:
    """The fold field of fixed supports as a function of the magnitudes.

    Built once per set of supports (:func:`field_plan`): the node rows
    grouped by owner, the single-row owners, and for the owners where hints
    overlap the direction-only parts of their fold summation. :meth:`field`
    is then a few vectorised passes: the half-angles, two contractions per
    group for the profile at the sampled directions, and one safeguarded
    Newton refinement of every group's candidate minima at once. It is the
    minimisation of :func:`fabkit.softfold.operations.fold_sum` (equal
    weights; the same samples, brackets and tolerances), with the profile's
    sums regrouped (``P - Q`` does not depend on the direction) and Newton
    started at the vertex of the parabola through the three samples around
    each candidate: the same minima, to rounding.
    """

    count: int
    single_owner: NDArray[np.int64]
    single_hint: NDArray[np.int64]
    single_unit: NDArray[np.float64]
    single_alpha: NDArray[np.float64]
    groups: tuple[_OverlapGroup, ...]

    def field(self, magnitudes: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Directions and half-angles (count,), radians, for the hints' magnitudes (H,) radians."""
        m = np.asarray(magnitudes, dtype=np.float64)
        alpha, theta = np.zeros(self.count), np.zeros(self.count)
        alpha[self.single_owner] = self.single_alpha
        theta[self.single_owner] = self.single_unit * m[self.single_hint]
        if not self.groups:
            return alpha, theta
        parts = []
        for group in self.groups:
            t = group.unit * m[group.hint]  # (K, M)
            w1, ws = group.weight * (1.0 - np.cos(t)), group.weight * np.sin(t)
            wsum, w1sum = group.weight.sum(axis=0), w1.sum(axis=0)
            a_sum, c_sum = group.sampled(w1, ws)
            # P = pi/2 (W + A), Q = pi/2 (W - W1 + A), R = C: the profile g = P - sqrt(Q+^2 + R^2)
            q = 0.5 * np.pi * ((wsum - w1sum)[:, None] + a_sum)
            g = 0.5 * np.pi * (wsum[:, None] + a_sum) - np.hypot(np.maximum(q, 0.0), c_sum)
            before, after = np.roll(g, 1, axis=1), np.roll(g, -1, axis=1)
            cand = (g <= before) & (g < after)
            cand[np.arange(len(g)), np.argmin(g, axis=1)] = True  # a flat profile has no strict minimum
            prob, j = np.nonzero(cand)
            step = np.pi / group.samples
            curve = before[prob, j] - 2.0 * g[prob, j] + after[prob, j]
            with np.errstate(divide="ignore", invalid="ignore"):
                shift = np.where(curve > 0, 0.5 * (before[prob, j] - after[prob, j]) / curve, 0.0)
            parts.append((group.owner[prob], j * step, np.full(len(prob), step), np.clip(shift, -0.5, 0.5) * step,
                          group.alpha[:, prob], w1[:, prob], ws[:, prob], wsum[prob], w1sum[prob]))
        owner, grid, step, shift = (np.concatenate([p[k] for p in parts]) for k in range(4))
        A, W1, WS = (np.concatenate([p[k] for p in parts], axis=1) for k in (4, 5, 6))
        wsum, w1sum = (np.concatenate([p[k] for p in parts]) for k in (7, 8))
        x, value, best_theta = _refine_profile_minima(A, W1, WS, wsum, w1sum, grid + shift, grid - step, grid + step)
        order = np.lexsort((value, owner))
        first = order[np.r_[True, owner[order][1:] != owner[order][:-1]]]
        alpha[owner[first]] = np.mod(x[first], np.pi)
        theta[owner[first]] = best_theta[first]
        return alpha, theta


def _refine_profile_minima(
    alphas: NDArray, w1: NDArray, ws: NDArray, wsum: NDArray, w1sum: NDArray, x: NDArray, lo: NDArray, hi: NDArray
) -> tuple[NDArray, NDArray, NDArray]:
    """Local minima of fold-summation profiles (C problems; rows (K, C)) from ``x`` (C,) in ``[lo, hi]``.

    Steps of :func:`fabkit.softfold.operations.profile_newton_step`. Returns the minimiser,
    ``g`` there and the optimal half-angle ``atan2(R, Q+)`` (C,).
    """
    from fabkit.softfold import operations as ops

    half = 0.5 * np.pi
    x, lo, hi = x.copy(), lo.copy(), hi.copy()
    active = np.arange(len(x))
    for _ in range(ops.PROFILE_ITERATIONS):
        if len(active) == 0:
            break
        i = active
        a_sum, b_sum, c_sum, e_sum, f_sum = _profile_sums(x[i], alphas[:, i], w1[:, i], ws[:, i])
        Q, R = half * (wsum[i] - w1sum[i] + a_sum), c_sum
        dQ, dR = np.pi * b_sum, -f_sum
        ddQ, ddR = np.pi * w1sum[i] - 2.0 * np.pi * a_sum, 2.0 * e_sum - c_sum
        x[i], lo[i], hi[i], done = ops.profile_newton_step(x[i], lo[i], hi[i], Q, R, dQ, dR, ddQ, ddR)
        active = i[~done]
    a_sum, _, c_sum, _, _ = _profile_sums(x, alphas, w1, ws)
    Qp = np.maximum(half * (wsum - w1sum + a_sum), 0.0)
    return x, half * (wsum + a_sum) - np.hypot(Qp, c_sum), np.arctan2(c_sum, Qp)


def field_plan(
    owner: NDArray[np.int64], alpha: NDArray[np.float64], unit: NDArray[np.float64], hint: NDArray[np.int64], count: int
) -> FieldPlan:
    """A :class:`FieldPlan` for rows ``(owner, alpha, unit, hint)`` (R,) over ``count`` owners.

    A row contributes the folding operation ``(alpha, unit * m[hint])`` to its
    owner; owners with several rows take their fold summation.
    """
    order = np.argsort(owner, kind="stable")
    owner, alpha, unit, hint = owner[order], alpha[order], unit[order], hint[order]
    starts = np.flatnonzero(np.r_[True, owner[1:] != owner[:-1]])[: len(owner)]
    sizes = np.diff(np.r_[starts, len(owner)])
    single = starts[sizes == 1]
    multi = [int(k) for k in np.unique(sizes[sizes > 1])]
    K = max(multi, default=0)
    tabulate = sum(k * int((sizes == k).sum()) * max(16 * k, 32) for k in multi) <= FIELD_TABLE_LIMIT
    groups = []
    for k in multi:
        first = starts[sizes == k]
        idx = (first[:, None] + np.arange(K)[None, :]).T  # (K, M); rows past k are padding
        pad = np.arange(K)[:, None] >= k
        idx = np.where(pad, first[None, :], idx)
        tables = None
        if tabulate:
            S = max(16 * k, 32)
            grid = np.arange(S) * (np.pi / S)
            a = alpha[idx[:k]][..., None]  # (k, M, 1)
            y = grid - a
            turns = np.floor(y * (1.0 / np.pi))
            D = y - turns * np.pi
            sign = 1.0 - 2.0 * (turns.astype(np.int64) & 1)  # (-1)^turns: sin, cos of y - turns pi
            sa, ca, sg, cg = np.sin(a), np.cos(a), np.sin(grid), np.cos(grid)
            sD, cD = sign * (sg * ca - cg * sa), sign * (cg * ca + sg * sa)
            tables = (sD * sD, sD + (0.5 * np.pi - D) * cD)
        groups.append(_OverlapGroup(
            owner[first], hint[idx], np.where(pad, 0.0, unit[idx]), alpha[idx], np.where(pad, 0.0, np.ones(idx.shape)), k, tables
        ))
    return FieldPlan(count, owner[single], hint[single], unit[single], alpha[single], tuple(groups))
