"""Exact areas and centroids of triangles clipped to fold regions (the box filter's ``A'``).

Two kinds of region: the rectangle of a straight hint offset by ``r`` on both
sides (:func:`clip_to_rectangle`, analytic, in each band's own frame) and any
polygon, e.g. the GEOS buffer of a curved hint (:func:`clip_to_polygons`,
exact by Green's theorem, vectorised over every triangle-polygon pair; GEOS
clips only the few triangles its rules cannot settle, such as near-tangencies).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from fabkit.softfold.mesh import box_pairs


def clip_to_rectangle(
    tri: NDArray[np.float64], start: NDArray[np.float64], end: NDArray[np.float64], radius: float | NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Area (C,) and centroid (C, 2) of triangles (C, 3, 2) clipped to the band of half-width ``radius``.

    The band is the rectangle around the segment ``start``-``end`` with flat
    caps (the segment's ``buffer(radius, cap_style="flat")``). ``start``,
    ``end`` (2,) or (C, 2) and ``radius`` (scalar or (C,)) may differ per
    triangle, so that the bands of many hints are clipped in one call.
    Sutherland-Hodgman against its four sides, vectorised over the
    triangles. Centroids of empty pieces are zeros.
    """
    n = len(tri)
    start = np.broadcast_to(np.asarray(start, dtype=float), (n, 2))
    d = np.broadcast_to(np.asarray(end, dtype=float), (n, 2)) - start
    length = np.linalg.norm(d, axis=1)
    radius = np.broadcast_to(np.asarray(radius, dtype=float), (n,))
    axis = d / length[:, None]
    normal = np.column_stack([-axis[:, 1], axis[:, 0]])
    rel = tri - start[:, None, :]
    local = np.stack([np.einsum("cvk,ck->cv", rel, axis), np.einsum("cvk,ck->cv", rel, normal)], axis=-1)
    s, t = local[..., 0], local[..., 1]
    area = np.zeros(n)
    centre = np.zeros((n, 2))
    L, r = length[:, None], radius[:, None]
    whole = ((s > 0) & (s < L) & (np.abs(t) < r)).all(axis=1)
    outside = (s <= 0).all(axis=1) | (s >= L).all(axis=1) | (t <= -r).all(axis=1) | (t >= r).all(axis=1)
    e1, e2 = tri[whole, 1] - tri[whole, 0], tri[whole, 2] - tri[whole, 0]
    area[whole] = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    centre[whole] = tri[whole].mean(axis=1)
    cut = np.flatnonzero(~whole & ~outside)
    area[cut], centre[cut] = _clip_local(local[cut], start[cut], axis[cut], normal[cut], length[cut], radius[cut])
    return area, centre


def _clip_local(
    poly: NDArray, start: NDArray, axis: NDArray, normal: NDArray, length: NDArray, radius: NDArray
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """:func:`clip_to_rectangle` for triangles (C, 3, 2) given in their bands' frames (along, across).

    ``start``, ``axis``, ``normal`` (C, 2) and ``length``, ``radius`` (C,) are each triangle's band.
    """
    count = np.full(len(poly), 3)
    zero = np.zeros(len(poly))
    for a, b in (((1.0, 0.0), zero), ((-1.0, 0.0), length), ((0.0, 1.0), radius), ((0.0, -1.0), radius)):
        f = poly @ np.asarray(a) + b[:, None]
        cut = np.flatnonzero(((np.arange(poly.shape[1]) < count[:, None]) & (f < 0)).any(axis=1))
        if len(cut) == 0:  # no polygon reaches past this side
            continue
        piece, piece_count = _clip_half_plane(poly[cut], f[cut], count[cut])
        if piece.shape[1] > poly.shape[1]:
            poly = np.concatenate([poly, np.zeros((len(poly), piece.shape[1] - poly.shape[1], 2))], axis=1)
        poly[cut, : piece.shape[1]] = piece
        count[cut] = piece_count
    k = np.arange(poly.shape[1])
    valid = k < count[:, None]
    nxt = np.where(k + 1 < count[:, None], k + 1, 0)
    q = np.take_along_axis(poly, nxt[..., None], axis=1)
    cross = np.where(valid, poly[..., 0] * q[..., 1] - poly[..., 1] * q[..., 0], 0.0)
    signed = 0.5 * cross.sum(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        cs = np.where(signed[:, None] != 0, np.einsum("cm,cmk->ck", cross, poly + q) / (6.0 * signed[:, None]), 0.0)
    centre = start + cs[:, :1] * axis + cs[:, 1:] * normal
    return np.abs(signed), np.where(signed[:, None] != 0, centre, 0.0)


def _clip_half_plane(poly: NDArray, f: NDArray, count: NDArray) -> tuple[NDArray, NDArray]:
    """One Sutherland-Hodgman step: polygons (C, m, 2) of ``count`` (C,) vertices cut to ``f >= 0`` (f (C, m)).

    Returns the pieces (C, m', 2) and their vertex counts (C,).
    """
    m = poly.shape[1]
    k = np.arange(m)
    valid = k < count[:, None]
    nxt = np.where(k + 1 < count[:, None], k + 1, 0)
    q = np.take_along_axis(poly, nxt[..., None], axis=1)
    fq = np.take_along_axis(f, nxt, axis=1)
    keep = valid & (f >= 0)
    cross = valid & ((f >= 0) != (fq >= 0))
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(cross, f / (f - fq), 0.0)
    out = np.stack([poly, poly + t[..., None] * (q - poly)], axis=2).reshape(len(poly), 2 * m, 2)
    mask = np.stack([keep, cross], axis=2).reshape(len(poly), 2 * m)
    order = np.argsort(~mask, axis=1, kind="stable")
    count = mask.sum(axis=1)
    width = max(int(count.max(initial=0)), 1)
    return np.take_along_axis(out, order[:, :width, None], axis=1), count


SNAP_FRACTION = 1e-14
"""Grid of the snap-rounded fallback overlay, as a fraction of the largest coordinate (about 45 ulps)."""

CLIP_TIE = 1e-12
"""Boundary pieces shorter than this fraction of their edge, and crossings closer than this
(in units of a triangle side) along a triangle's boundary, count as one point."""


def _shoelace(p: NDArray, q: NDArray) -> NDArray[np.float64]:
    """Green's theorem terms (..., 3) of directed segments p -> q (..., 2): area, x and y first moments."""
    cross = p[..., 0] * q[..., 1] - q[..., 0] * p[..., 1]
    return np.stack([0.5 * cross, (p[..., 0] + q[..., 0]) * cross / 6.0, (p[..., 1] + q[..., 1]) * cross / 6.0], axis=-1)


def _perimeter_points(tri: NDArray, position: NDArray) -> NDArray[np.float64]:
    """Points (K, 2) at perimeter positions (K,) in ``[0, 3]`` of triangles (K, 3, 2): ``k + t`` is on side ``k``."""
    k = np.minimum(np.floor(position), 2).astype(np.int64)
    r = np.arange(len(k))
    return tri[r, k] + (position - k)[:, None] * (tri[r, (k + 1) % 3] - tri[r, k])


def clip_to_polygons(tri: NDArray[np.float64], owner: NDArray[np.int64], regions) -> tuple[NDArray, NDArray]:
    """Area (C,) and centroid (C, 2) of triangles (C, 3, 2) inside ``regions[owner]`` (shapely (multi-)polygons).

    Exact, vectorised, by Green's theorem: the boundary of ``T & P`` is the
    part of ``P``'s boundary strictly inside ``T`` (each edge clipped by
    Cyrus-Beck against the three sides), closed by arcs of ``T``'s boundary
    that run counter-clockwise from each point where ``P``'s boundary leaves
    ``T`` to the next point where it enters. A triangle that no boundary
    crosses is wholly inside or outside, as its centroid. The few that the
    rules cannot settle (crossings that do not alternate, e.g. at a
    near-tangency, or a boundary loop wholly inside one triangle) are
    clipped by GEOS. Triangles are counter-clockwise; centroids of empty
    pieces are zeros.
    """
    import shapely

    n = len(tri)
    parts, part_region = shapely.get_parts(regions, return_index=True)  # multi-polygons into polygons
    oriented = shapely.orient_polygons(parts, exterior_cw=False)  # every ring with its region on the left
    rings, ring_part = shapely.get_rings(oriented, return_index=True)
    coords, ring_of = shapely.get_coordinates(rings, return_index=True)
    same = ring_of[1:] == ring_of[:-1]
    ea, eb = coords[:-1][same], coords[1:][same]
    edge_region = part_region[ring_part[ring_of[:-1][same]]]
    c, e = box_pairs(np.column_stack([tri.min(axis=1), tri.max(axis=1)]), np.column_stack([np.minimum(ea, eb), np.maximum(ea, eb)]))
    mine = owner[c] == edge_region[e]
    origin = tri[:, 0]  # Green's theorem about each triangle's first corner: no cancellation
    local = tri - origin[:, None]
    c = c[mine]
    a, d = ea[e[mine]] - origin[c], eb[e[mine]] - ea[e[mine]]
    # Cyrus-Beck: s in (s_lo, s_hi) where f_k(a + s d) > 0 on all three sides
    v = local[c]
    side = np.roll(v, -1, axis=1) - v
    fa = side[..., 0] * (a[:, None, 1] - v[..., 1]) - side[..., 1] * (a[:, None, 0] - v[..., 0])
    fb = fa + side[..., 0] * d[:, None, 1] - side[..., 1] * d[:, None, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = fa / (fa - fb)
    lower = np.where((fa <= 0) & (fb > 0), s, -np.inf)  # enters across side k
    upper = np.where((fa > 0) & (fb <= 0), s, np.inf)  # leaves across side k
    k_lo, k_hi = np.argmax(lower, axis=1), np.argmin(upper, axis=1)
    rows = np.arange(len(c))
    lo, hi = lower[rows, k_lo], upper[rows, k_hi]
    s_lo, s_hi = np.maximum(lo, 0.0), np.minimum(hi, 1.0)
    ok = ~((fa <= 0) & (fb <= 0)).any(axis=1) & (s_hi - s_lo > CLIP_TIE)
    c, a, d, v, side = c[ok], a[ok], d[ok], v[ok], side[ok]
    s_lo, s_hi, k_lo, k_hi, lo, hi = s_lo[ok], s_hi[ok], k_lo[ok], k_hi[ok], lo[ok], hi[ok]
    p0, p1 = a + s_lo[:, None] * d, a + s_hi[:, None] * d
    moments = np.zeros((n, 3))
    np.add.at(moments, c, _shoelace(p0, p1))

    def position(sel: NDArray, point: NDArray, k: NDArray) -> NDArray:
        r = np.flatnonzero(sel)
        vk, sk = v[r, k[r]], side[r, k[r]]
        t = np.einsum("kd,kd->k", point[r] - vk, sk) / np.einsum("kd,kd->k", sk, sk)
        return k[r] + np.clip(t, 0.0, 1.0)

    enters, leaves = np.isfinite(lo), np.isfinite(hi)
    ev_c = np.r_[c[leaves], c[enters]]
    ev_pos = np.mod(np.r_[position(leaves, p1, k_hi), position(enters, p0, k_lo)], 3.0)
    ev_pos[ev_pos > 3.0 - CLIP_TIE] = 0.0
    ev_in = np.r_[np.zeros(leaves.sum(), dtype=bool), np.ones(enters.sum(), dtype=bool)]
    order = np.lexsort((ev_in, ev_pos, ev_c))
    ev_c, ev_pos, ev_in = ev_c[order], ev_pos[order], ev_in[order]
    # an entry and an exit at one point are two pieces that meet on the side: the exit comes first
    swap = np.flatnonzero((ev_c[1:] == ev_c[:-1]) & (ev_pos[1:] - ev_pos[:-1] <= CLIP_TIE) & ev_in[:-1] & ~ev_in[1:])
    ev_in[swap], ev_in[swap + 1], ev_pos[swap + 1] = False, True, ev_pos[swap]
    first = np.flatnonzero(np.r_[True, ev_c[1:] != ev_c[:-1]])[: len(ev_c)]
    nxt = np.arange(len(ev_c)) + 1
    nxt[np.r_[first[1:], len(ev_c)][: len(first)] - 1] = first  # cyclic within each triangle
    unsettled = np.zeros(n, dtype=bool)
    unsettled[ev_c[ev_in == ev_in[nxt]]] = True  # crossings that do not alternate
    arc = np.flatnonzero(~ev_in & ~unsettled[ev_c])
    q0, q1 = ev_pos[arc], ev_pos[nxt[arc]]
    q1 = np.where(q1 < q0, q1 + 3.0, q1)
    vt = local[ev_c[arc]]
    start, end = _perimeter_points(vt, q0), _perimeter_points(vt, np.mod(q1, 3.0))
    corner = np.floor(q0)[:, None] + np.arange(1, 4)  # the corners passed on the way, at most three
    path = np.where((corner < q1[:, None])[..., None], vt[np.arange(len(vt))[:, None], corner.astype(np.int64) % 3], end[:, None])
    path = np.concatenate([start[:, None], path, end[:, None]], axis=1)
    np.add.at(moments, ev_c[arc], _shoelace(path[:, :-1], path[:, 1:]).sum(axis=1))
    crossed = np.zeros(n, dtype=bool)
    crossed[ev_c] = True
    looped = np.zeros(n, dtype=bool)
    looped[c] = True
    unsettled |= looped & ~crossed
    quiet = np.flatnonzero(~looped)
    g = tri[quiet].mean(axis=1)
    whole = quiet[shapely.contains_xy(regions[owner[quiet]], g[:, 0], g[:, 1])]
    moments[whole] = _shoelace(local[whole], np.roll(local[whole], -1, axis=1)).sum(axis=1)
    rest = np.flatnonzero(unsettled)
    if len(rest):
        # the undecided triangles are the near-degenerate ones, where GEOS's floating overlay can
        # silently fail (coincident edges): overlay them snap-rounded, on a grid far below rounding
        hosts = regions[owner[rest]]
        grid = SNAP_FRACTION * max(float(np.abs(tri[rest]).max()), float(np.abs(shapely.bounds(hosts)).max()), 1e-300)
        pieces = shapely.intersection(shapely.polygons(tri[rest]), hosts, grid_size=grid)
        area = shapely.area(pieces)
        solid = area > 0
        centre = np.zeros((len(rest), 2))
        centre[solid] = shapely.get_coordinates(shapely.centroid(pieces[solid]))
        moments[rest] = np.column_stack([area, area[:, None] * (centre - origin[rest])])
    area = moments[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        centre = np.where(area[:, None] > 0, origin + moments[:, 1:] / area[:, None], 0.0)
    return np.maximum(area, 0.0), centre
