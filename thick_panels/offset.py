"""Weighted inward offsets of simple polygons: the wavefront of a weighted straight skeleton.

Edge ``i`` of a counter-clockwise polygon moves inward, parallel to itself, at
speed ``k_i >= 0`` (millimetres of setback per millimetre of depth): at depth
``d`` its supporting line sits at distance ``k_i d`` from the original. The
offset region at depth ``d`` is the wavefront of the weighted straight skeleton
at time ``d`` (Tachi's volume trim, "different speed for each edge"):

* between events every wavefront vertex is the intersection of its two
  moving lines, so it moves linearly in ``d`` (mitred at reflex corners);
* an *edge event* removes an edge whose length reaches zero;
* a *split event* cuts a polygon in two where a reflex vertex reaches a
  non-adjacent edge.

For a convex polygon this is exactly the intersection of the inward-shifted
half-planes. Between consecutive events the combinatorics are fixed, so the
region swept from depth ``a`` to ``b`` is a union of *layers*: polyhedra whose
side faces are planar (each lies in one edge's trim plane).

Consecutive collinear edges are merged into one line moving at the larger of
their speeds before the wavefront starts (a conservative choice: the weighted
straight skeleton is not defined for collinear neighbours of different speeds).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from fabkit.errors import InputError

COLLINEAR_TOLERANCE = 1e-9
"""|sin| of the turn below which consecutive edges count as collinear."""


@dataclass(frozen=True)
class Lines:
    """Supporting lines of a polygon's edges, moving inward.

    Line ``i`` at depth ``d`` is ``{x : normals[i] . x = offsets[i] + speeds[i] d}``.

    Attributes:
        normals: (L, 2) inward unit normals.
        offsets: (L,) ``normals . x`` of the original edge, mm.
        speeds: (L,) setback per unit depth (dimensionless, >= 0).
        sources: (L,) the first input edge of each line (input edge indices).
    """

    normals: NDArray[np.float64]
    offsets: NDArray[np.float64]
    speeds: NDArray[np.float64]
    sources: NDArray[np.int64]

    def vertices(self, cycle: NDArray[np.int64], depth: float) -> NDArray[np.float64]:
        """Wavefront vertices (m, 2) of a cycle of line indices at ``depth``.

        Vertex ``j`` is the intersection of lines ``cycle[j-1]`` and ``cycle[j]``.
        """
        a, b = _prev(cycle), cycle
        return _intersect(self.normals[a], self.offsets[a] + self.speeds[a] * depth,
                          self.normals[b], self.offsets[b] + self.speeds[b] * depth)

    def velocities(self, cycle: NDArray[np.int64]) -> NDArray[np.float64]:
        """d(vertex)/d(depth) (m, 2) of a cycle's vertices."""
        a, b = _prev(cycle), cycle
        return _intersect(self.normals[a], self.speeds[a], self.normals[b], self.speeds[b])


@dataclass(frozen=True)
class Layer:
    """A slab of the offset between two depths with fixed combinatorics.

    ``cycles`` are the wavefront polygons, each a cycle of line indices; their
    vertices at any depth in ``[start, stop]`` come from :meth:`Lines.vertices`.
    """

    start: float
    stop: float
    cycles: tuple[NDArray[np.int64], ...]


@dataclass(frozen=True)
class Wavefront:
    """The weighted offset of one polygon from depth 0 to ``depth``.

    Attributes:
        lines: the moving supporting lines.
        layers: consecutive slabs covering ``[0, depth]`` (empty cycles once
            the offset has vanished).
        depth: the deepest depth simulated, mm.
        collapse: the depth at which the offset vanished, or ``inf``.
    """

    lines: Lines
    layers: tuple[Layer, ...]
    depth: float
    collapse: float

    def polygons(self, depth: float) -> list[NDArray[np.float64]]:
        """Offset polygons (each (m, 2), counter-clockwise) at ``depth``."""
        layer = self.layer_at(depth)
        if layer is None:
            return []
        return [self.lines.vertices(c, depth) for c in layer.cycles]

    def layer_at(self, depth: float) -> Layer | None:
        if depth < -1e-12 or depth > self.depth * (1 + 1e-12) + 1e-12:
            raise InputError(f"depth {depth:g} outside the simulated range [0, {self.depth:g}]")
        for layer in self.layers:
            if depth <= layer.stop:
                return layer
        return self.layers[-1] if self.layers else None

    def area(self, depth: float) -> float:
        """Area of the offset at ``depth``, mm^2."""
        return float(sum(polygon_area(p) for p in self.polygons(depth)))

    def slabs(self, start: float, stop: float) -> list[Layer]:
        """Layers clipped to ``[start, stop]`` (those of non-zero thickness)."""
        out = []
        for layer in self.layers:
            lo, hi = max(layer.start, start), min(layer.stop, stop)
            if hi > lo and layer.cycles:
                out.append(Layer(lo, hi, layer.cycles))
        return out

    def volume(self, start: float, stop: float) -> float:
        """Volume swept by the offset between two depths, mm^3.

        The area is quadratic in depth within a layer, so Simpson's rule on
        each layer is exact.
        """
        total = 0.0
        for layer in self.slabs(start, stop):
            a, b = layer.start, layer.stop
            areas = [sum(polygon_area(self.lines.vertices(c, d)) for c in layer.cycles) for d in (a, (a + b) / 2, b)]
            total += (b - a) / 6.0 * (areas[0] + 4 * areas[1] + areas[2])
        return total


# ------------------------------------------------------------------ basics
def polygon_area(points: NDArray[np.float64]) -> float:
    """Signed shoelace area of a polygon (m, 2); positive when counter-clockwise."""
    x, y = points[:, 0], points[:, 1]
    return 0.5 * float(np.dot(x[:-1], y[1:]) - np.dot(x[1:], y[:-1]) + x[-1] * y[0] - x[0] * y[-1])


def _next(x: NDArray) -> NDArray:
    """``x`` shifted along its first axis so that row ``i`` holds row ``i + 1`` (``np.roll(x, -1, 0)``, cheaper)."""
    return np.concatenate((x[1:], x[:1]))


def _prev(x: NDArray) -> NDArray:
    """Row ``i`` holds row ``i - 1`` (``np.roll(x, 1, 0)``)."""
    return np.concatenate((x[-1:], x[:-1]))


def _cross2(a: NDArray, b: NDArray) -> NDArray:
    """z of the cross products of 2D vectors (n, 2)."""
    return a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]


def _intersect(n1: NDArray, c1: NDArray, n2: NDArray, c2: NDArray) -> NDArray[np.float64]:
    """Points (m, 2) with n1 . x = c1 and n2 . x = c2 (lines must not be parallel)."""
    det = n1[:, 0] * n2[:, 1] - n1[:, 1] * n2[:, 0]
    x = (c1 * n2[:, 1] - c2 * n1[:, 1]) / det
    y = (n1[:, 0] * c2 - n2[:, 0] * c1) / det
    return np.column_stack([x, y])


def polygon_lines(polygon: ArrayLike, speeds: ArrayLike) -> tuple[Lines, NDArray[np.int64]]:
    """Moving lines of a counter-clockwise polygon, collinear neighbours merged.

    Args:
        polygon: (n, 2) vertices, counter-clockwise, edge ``i`` from vertex i to i+1.
        speeds: (n,) setback per unit depth of each edge, >= 0.

    Returns:
        The lines and the initial cycle (indices into the lines).

    Raises:
        InputError: a polygon that is not counter-clockwise, has repeated
            vertices, or negative or non-finite speeds.
    """
    p = np.asarray(polygon, dtype=np.float64)
    k = np.asarray(speeds, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 3 or k.shape != (len(p),):
        raise InputError(f"need a polygon (n >= 3, 2) and (n,) speeds, got {p.shape} and {k.shape}")
    if not (np.isfinite(k).all() and (k >= 0).all()):
        bad = int(np.flatnonzero(~np.isfinite(k) | (k < 0))[0])
        raise InputError(f"edge {bad} has setback speed {k[bad]:g}; speeds must be finite and >= 0")
    d = _next(p) - p
    length = np.sqrt(np.einsum("ij,ij->i", d, d))
    scale = float(np.ptp(p, axis=0).max())
    if (length <= 1e-12 * scale).any():
        raise InputError(f"polygon edge {int(np.argmin(length))} has zero length")
    if polygon_area(p) <= 0:
        raise InputError("polygon is not counter-clockwise")
    u = d / length[:, None]
    u_prev = _prev(u)
    turn = _cross2(u_prev, u)  # turn at vertex i (from edge i-1 to edge i)
    straight = (np.abs(turn) < COLLINEAR_TOLERANCE) & ((u_prev * u).sum(axis=1) > 0)
    if straight.all():
        raise InputError("polygon is degenerate: all its vertices are collinear")
    # groups of collinear consecutive edges: a new group starts where the turn is real
    start = int(np.flatnonzero(~straight)[0])
    order = np.roll(np.arange(len(p)), -start)
    group = np.cumsum(~straight[order]) - 1
    n_groups = int(group[-1]) + 1
    first = order[np.searchsorted(group, np.arange(n_groups))]
    speed = np.zeros(n_groups)
    np.maximum.at(speed, group, k[order])
    normal = np.column_stack([-u[first, 1], u[first, 0]])
    offset = (normal * p[first]).sum(axis=1)
    lines = Lines(normal, offset, speed, first.astype(np.int64))
    return lines, np.arange(n_groups, dtype=np.int64)


# --------------------------------------------------------------- wavefront
def weighted_offset(polygon: ArrayLike, speeds: ArrayLike, depth: float) -> Wavefront:
    """Simulate the weighted wavefront of a polygon from depth 0 to ``depth``.

    Args:
        polygon: (n, 2) counter-clockwise simple polygon, mm.
        speeds: (n,) setback per unit depth of each edge (``cot(delta/2)`` for
            a trimmed crease, 0 for an untrimmed edge).
        depth: deepest depth wanted, mm (>= 0).

    Returns:
        The :class:`Wavefront`, whose layers cover ``[0, depth]``.
    """
    lines, cycle = polygon_lines(polygon, speeds)
    if not np.isfinite(depth) or depth < 0:
        raise InputError(f"offset depth must be finite and >= 0, got {depth:g}")
    p = np.asarray(polygon, dtype=np.float64)
    scale = float(np.ptp(p, axis=0).max())
    eps = 1e-10 * scale
    area_eps = 1e-12 * scale * scale
    cycles: list[NDArray[np.int64]] = [cycle]
    layers: list[Layer] = []
    t = 0.0
    collapse = np.inf
    for _ in range(20 * len(p) + 10):
        if not cycles:
            collapse = t
            break
        event = None
        for ci, c in enumerate(cycles):
            found = _next_event(lines, c, t, eps)
            if found is not None and (event is None or found[0] < event[0]):
                event = (found[0], ci, found[1], found[2])
        stop = depth if event is None else min(event[0], depth)
        if stop > t:
            layers.append(Layer(t, stop, tuple(cycles)))
            t = stop
        if event is None or event[0] > depth:
            break
        t_e, ci, kind, where = event
        t = max(t, t_e)
        cycles = cycles[:ci] + _apply_event(lines, cycles[ci], kind, where, t, eps, area_eps) + cycles[ci + 1 :]
    else:  # pragma: no cover - every event removes an edge or splits a polygon
        raise RuntimeError("weighted offset did not terminate")
    if not cycles and t < depth:
        layers.append(Layer(t, depth, ()))
    if not layers:
        layers.append(Layer(0.0, depth, tuple(cycles)))
    return Wavefront(lines, tuple(layers), float(depth), float(collapse))


def weighted_offsets(
    polygons: list[NDArray[np.float64]], speeds: list[NDArray[np.float64]], depth: float
) -> list[Wavefront | None]:
    """:func:`weighted_offset` of many polygons at once where it is one layer, None elsewhere.

    Polygons of the same vertex count are taken together, vectorised: those
    that are strictly convex (no collinear or reflex corner) and lose no edge
    before ``depth`` have the wavefront :func:`weighted_offset` would give
    (the same lines, to the bit, and one layer from 0 to ``depth``); every
    other polygon (events, bad input) gets None, for :func:`weighted_offset`
    to handle (and to refuse with its message).
    """
    out: list[Wavefront | None] = [None] * len(polygons)
    if not np.isfinite(depth) or depth <= 0:
        return out
    by_size: dict[int, list[int]] = {}
    for i, p in enumerate(polygons):
        if p.ndim == 2 and p.shape[1] == 2 and len(p) >= 3 and np.shape(speeds[i]) == (len(p),):
            by_size.setdefault(len(p), []).append(i)
    for n, members in by_size.items():
        P = np.stack([np.asarray(polygons[i], dtype=np.float64) for i in members])  # (K, n, 2)
        k = np.stack([np.asarray(speeds[i], dtype=np.float64) for i in members])  # (K, n)
        d = np.concatenate((P[:, 1:], P[:, :1]), axis=1) - P
        length = np.sqrt(np.einsum("kij,kij->ki", d, d))
        scale = np.ptp(P, axis=1).max(axis=1)
        x, y = P[..., 0], P[..., 1]
        xn, yn = np.concatenate((x[:, 1:], x[:, :1]), axis=1), np.concatenate((y[:, 1:], y[:, :1]), axis=1)
        area = 0.5 * ((x * yn).sum(axis=1) - (xn * y).sum(axis=1))
        ok = np.isfinite(k).all(axis=1) & (k >= 0).all(axis=1) & (length > 1e-12 * scale[:, None]).all(axis=1)
        ok &= area > 0
        with np.errstate(divide="ignore", invalid="ignore"):
            u = d / length[..., None]
        u_prev = np.concatenate((u[:, -1:], u[:, :-1]), axis=1)
        turn = u_prev[..., 0] * u[..., 1] - u_prev[..., 1] * u[..., 0]
        ok &= (turn >= COLLINEAR_TOLERANCE).all(axis=1)  # strictly convex: no merge, no split event
        normal = np.stack([-u[..., 1], u[..., 0]], axis=-1)  # (K, n, 2)
        offset = (normal * P).sum(axis=2)
        # edge events: lengths along the edges at depth 0 and their rates (as _next_event)
        na, nb = np.concatenate((normal[:, -1:], normal[:, :-1]), axis=1), normal
        ca, cb = np.concatenate((offset[:, -1:], offset[:, :-1]), axis=1), offset
        sa, sb = np.concatenate((k[:, -1:], k[:, :-1]), axis=1), k
        with np.errstate(divide="ignore", invalid="ignore"):
            det = na[..., 0] * nb[..., 1] - na[..., 1] * nb[..., 0]
            vx = np.stack([(ca * nb[..., 1] - cb * na[..., 1]) / det, (na[..., 0] * cb - nb[..., 0] * ca) / det], -1)
            vel = np.stack([(sa * nb[..., 1] - sb * na[..., 1]) / det, (na[..., 0] * sb - nb[..., 0] * sa) / det], -1)
            along = np.stack([normal[..., 1], -normal[..., 0]], axis=-1)
            nxt = lambda a: np.concatenate((a[:, 1:], a[:, :1]), axis=1)  # noqa: E731
            edge_length = ((nxt(vx) - vx) * along).sum(axis=2)
            rate = ((nxt(vel) - vel) * along).sum(axis=2)
            when = np.where(rate < 0, np.maximum(edge_length, 0.0) / -rate, np.inf)
        eps = 1e-10 * scale
        ok &= (edge_length > eps[:, None]).all(axis=1)
        ok &= (when > depth * (1.0 + 1e-9) + eps[:, None]).all(axis=1) & np.isfinite(det).all(axis=1)
        cycle = np.arange(n, dtype=np.int64)
        cycle.setflags(write=False)
        sources = cycle
        for row in np.flatnonzero(ok).tolist():
            lines = Lines(normal[row], offset[row], k[row].copy(), sources)
            out[members[row]] = Wavefront(lines, (Layer(0.0, float(depth), (cycle,)),), float(depth), float(np.inf))
    return out


def _next_event(lines: Lines, cycle: NDArray[np.int64], t: float, eps: float):
    """Earliest event of one wavefront polygon at or after ``t``: (time, kind, where) or None.

    ``kind`` is ``"edge"`` (where = position of the vanishing edge) or
    ``"split"`` (where = (reflex vertex position, hit edge position)).
    """
    m = len(cycle)
    x = lines.vertices(cycle, t)
    v = lines.velocities(cycle)
    n = lines.normals[cycle]
    u = np.column_stack([n[:, 1], -n[:, 0]])  # edge directions (counter-clockwise travel)
    # edge j runs from vertex j to vertex j + 1 along line cycle[j]
    nxt = _next(np.arange(m))
    length = ((x[nxt] - x) * u).sum(axis=1)
    rate = ((v[nxt] - v) * u).sum(axis=1)
    best = None
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # a crawl: never
        when = np.where(rate < 0, t + np.maximum(length, 0.0) / -rate, np.inf)
    # an edge of zero length that does not grow (between collinear neighbours) goes now
    when = np.where((length <= eps) & (rate <= eps), t, when)
    j = int(np.argmin(when))
    if np.isfinite(when[j]):
        best = (float(when[j]), "edge", j)
    # split events: reflex vertex j (turn from line cycle[j-1] to cycle[j] is clockwise)
    u_prev = _prev(u)
    reflex = np.flatnonzero(_cross2(u_prev, u) < -COLLINEAR_TOLERANCE)
    if len(reflex) and m > 3:
        k_all = np.arange(m)
        for j in reflex:
            others = k_all[(k_all != j) & (k_all != (j - 1) % m)]
            c = lines.offsets[cycle[others]] + lines.speeds[cycle[others]] * t
            s = (n[others] * x[j]).sum(axis=1) - c
            closing = (n[others] * v[j]).sum(axis=1) - lines.speeds[cycle[others]]
            ok = (closing < 0) & (s >= -eps)
            if not ok.any():
                continue
            with np.errstate(over="ignore"):  # closing at a crawl: never
                tau = np.where(ok, np.maximum(s, 0.0) / np.where(ok, -closing, 1.0), np.inf)
            for k in others[np.argsort(tau)]:
                i = int(np.flatnonzero(others == k)[0])
                if not np.isfinite(tau[i]) or (best is not None and t + tau[i] >= best[0]):
                    break
                te = t + float(tau[i])
                hit = x[j] + v[j] * tau[i]
                a = x[k] + v[k] * tau[i]
                b = x[(k + 1) % m] + v[(k + 1) % m] * tau[i]
                seg = float(((b - a) * u[k]).sum())
                lam = float(((hit - a) * u[k]).sum())
                if seg > eps and -eps <= lam <= seg + eps:
                    best = (te, "split", (int(j), int(k)))
                    break
    return best


def _apply_event(lines: Lines, cycle: NDArray[np.int64], kind: str, where, t: float, eps: float, area_eps: float):
    """The polygons (0, 1 or 2 cycles) that replace ``cycle`` after an event at depth ``t``."""
    m = len(cycle)
    if kind == "edge":
        pieces = [np.delete(cycle, where)]
    else:
        j, k = where
        a = [cycle[(j + i) % m] for i in range((k - j) % m + 1)]  # e_j .. e_k
        b = [cycle[(k + i) % m] for i in range((j - 1 - k) % m + 1)]  # e_k .. e_{j-1}
        pieces = [np.asarray(a, dtype=np.int64), np.asarray(b, dtype=np.int64)]
    out = []
    for piece in pieces:
        piece = _merge_parallel(lines, piece, t, eps)
        if piece is None or len(piece) < 3:
            continue
        if polygon_area(lines.vertices(piece, t)) <= area_eps:
            continue
        out.append(piece)
    return out


def _merge_parallel(lines: Lines, cycle: NDArray[np.int64], t: float, eps: float) -> NDArray[np.int64] | None:
    """Resolve consecutive parallel lines left by an event at depth ``t``.

    Same-direction neighbours meet at the event: the slower one is dropped.
    Antiparallel neighbours that coincide are a strip that has closed up:
    both go. Antiparallel neighbours apart cannot arise; None is returned.
    """
    while len(cycle) >= 3:
        n = lines.normals[cycle]
        prev = np.roll(n, 1, axis=0)
        parallel = np.abs(np.cross(prev, n)) < COLLINEAR_TOLERANCE
        if not parallel.any():
            return cycle
        j = int(np.flatnonzero(parallel)[0])
        i = (j - 1) % len(cycle)
        if float((prev[j] * n[j]).sum()) < 0:
            ci = lines.offsets[cycle[i]] + lines.speeds[cycle[i]] * t
            cj = lines.offsets[cycle[j]] + lines.speeds[cycle[j]] * t
            if abs(ci + cj) > eps:
                return None
            cycle = np.delete(cycle, [i, j])
            continue
        slower = i if lines.speeds[cycle[i]] < lines.speeds[cycle[j]] else j
        cycle = np.delete(cycle, slower)
    return cycle


# ------------------------------------------------------------ convex check
def halfplane_offset(polygon: ArrayLike, speeds: ArrayLike, depth: float) -> NDArray[np.float64]:
    """Offset of a *convex* polygon as the intersection of shifted half-planes (m, 2).

    An independent construction (successive clipping) for checking the
    wavefront on convex panels; returns an empty (0, 2) array when empty.
    """
    p = np.asarray(polygon, dtype=np.float64)
    k = np.asarray(speeds, dtype=np.float64)
    d = np.roll(p, -1, axis=0) - p
    u = d / np.linalg.norm(d, axis=1)[:, None]
    normals = np.column_stack([-u[:, 1], u[:, 0]])
    region = p.copy()
    for n, c in zip(normals, (normals * p).sum(axis=1) + k * depth):
        if len(region) == 0:
            break
        s = region @ n - c
        nxt = np.roll(np.arange(len(region)), -1)
        out = []
        for i in range(len(region)):
            a, b = region[i], region[nxt[i]]
            sa, sb = s[i], s[nxt[i]]
            if sa >= 0:
                out.append(a)
            if (sa >= 0) != (sb >= 0):
                out.append(a + (b - a) * (sa / (sa - sb)))
        region = np.asarray(out).reshape(-1, 2)
    if len(region) < 3 or polygon_area(region) <= 0:
        return np.zeros((0, 2))
    return region
