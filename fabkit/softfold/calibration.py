"""Calibration of soft hints: the scale that makes a soft fold bend by its magnitude.

The box filter of the paper bends a soft fold by less than its magnitude on
quality meshes (about 0.87 of it). ``normalization="curvature"`` keeps the
filter's shape and scales each soft hint so that, to first order, the
global folding turns the sheet across the hint by exactly the hint's
magnitude: the first-order pair rotations of a unit field (closed form,
:func:`first_order_pair_rotations`), one Laplace solve for all soft hints
(:func:`first_order_turns`), and the bending integrated over the triangles
near each hint (:func:`triangles_near`, :func:`integrated_bending`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from fabkit.softfold.field import (
    CHUNK,
    HintSupport,
    MeshGeometry,
    Polylines,
    point_segment_distance,
    polyline_directions,
)
from fabkit.softfold.mesh import SheetMesh, box_pairs
from fabkit.threads import single_threaded_blas

CALIBRATION_MARGIN = 3.0
"""The bending of a soft hint is integrated over the triangles within its region's half-width
plus this many edge lengths of the hint (where the frames have turned all the way)."""


def wedge_operators(graph, pairs: NDArray[np.int64]) -> NDArray[np.float64]:
    """First-order matching rotations of the wedges of ``pairs`` (K,): (K, 2, 6) linear maps.

    Global folding matches the two local folds of a pair's wedge (its one or
    two shared triangles, six corners ``p_k``) by the rotation ``Q_ab`` that
    best takes node ``b``'s fold onto ``a``'s, points weighted by a third of
    their triangle's area ``A``, triangle normals by ``A^2``
    (:func:`fabkit.softfold.globalfold.pair_rotations_between`). To first
    order a fold lifts ``p_k`` by a height ``z_k`` and tilts a triangle's
    normal by minus the gradient of the heights' linear interpolant, and the
    best rotation is ``I + [omega]_x`` with ``omega_z = 0`` and ``(omega_x,
    omega_y)`` the solution of a 2 x 2 weighted least-squares problem that is
    linear in the height differences ``dz_k = z^b_k - z^a_k``. Returns that
    map: ``(omega_x, omega_y) = M @ dz`` with ``dz`` ordered as the corners of
    ``pair_triangles`` (a missing second triangle has weight zero).
    """
    mesh = graph.mesh
    present = graph.pair_triangles[pairs] >= 0  # (K, 2)
    tri = np.maximum(graph.pair_triangles[pairs], 0)
    area = np.where(present, mesh.triangles_area[tri], 0.0)
    corners = mesh.triangles[tri].reshape(-1, 6)
    px, py = mesh.points[:, 0][corners], mesh.points[:, 1][corners]  # (K, 6)
    w = np.repeat(area / 3.0, 3, axis=1)  # point weights
    total = w.sum(axis=1)
    x = px - (w * px).sum(axis=1)[:, None] / total[:, None]
    y = py - (w * py).sum(axis=1)[:, None] / total[:, None]
    gx, gy = _p1_gradients(mesh)
    gx, gy = gx[tri].reshape(-1, 6), gy[tri].reshape(-1, 6)  # each corner's basis function on its triangle
    v = area**2  # normal weights
    vv, vr = v.sum(axis=1), np.repeat(v, 3, axis=1)
    # normal equations: [Syy + V, -Sxy; -Sxy, Sxx + V] omega = [c1; c2] . dz
    m11 = np.einsum("kc,kc->k", w * y, y) + vv
    m22 = np.einsum("kc,kc->k", w * x, x) + vv
    m12 = -np.einsum("kc,kc->k", w * x, y)
    c1 = -w * y - vr * gy
    c2 = w * x + vr * gx
    den = m11 * m22 - m12 * m12
    out = np.empty((len(pairs), 2, 6))
    out[:, 0] = (m22 / den)[:, None] * c1 - (m12 / den)[:, None] * c2
    out[:, 1] = (m11 / den)[:, None] * c2 - (m12 / den)[:, None] * c1
    return out


def _p1_gradients(mesh: SheetMesh) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Gradients (T, 3) x and y of each triangle's three linear basis functions (1 at one corner, 0 at the others)."""
    p = mesh.points[mesh.triangles]
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    det = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    gx = np.column_stack([e1[:, 1] - e2[:, 1], e2[:, 1], -e1[:, 1]]) / det[:, None]
    gy = np.column_stack([e2[:, 0] - e1[:, 0], -e2[:, 0], e1[:, 0]]) / det[:, None]
    return gx, gy


def first_order_pair_rotations(
    graph, pairs: NDArray[np.int64], alpha_a: NDArray, theta_a: NDArray, alpha_b: NDArray, theta_b: NDArray
) -> NDArray[np.float64]:
    """Rotation vectors (K, 3) of ``Q_ab`` for small folds at both nodes of ``pairs`` (K,), to first order.

    The derivative at ``theta = 0`` of
    :func:`fabkit.softfold.globalfold.pair_rotations_between` (which is
    ``I + [omega]_x + O(theta^2)``), for folds ``(alpha, theta)`` (K,) at
    each pair's nodes ``a`` and ``b``; ``pairs`` may repeat. A fold of
    direction ``alpha`` at centre ``c`` lifts a corner ``p`` by ``theta |n .
    (p - c)|``, ``n = (-sin alpha, cos alpha)``; see :func:`wedge_operators`.
    """
    along_x = first_order_turns(graph, pairs, np.zeros(len(pairs)), alpha_a, theta_a, alpha_b, theta_b)
    along_y = first_order_turns(graph, pairs, np.full(len(pairs), 0.5 * np.pi), alpha_a, theta_a, alpha_b, theta_b)
    return np.column_stack([along_x, along_y, np.zeros(len(pairs))])


def first_order_turns(
    graph,
    pairs: NDArray[np.int64],
    axis: NDArray[np.float64],
    alpha_a: NDArray,
    theta_a: NDArray,
    alpha_b: NDArray,
    theta_b: NDArray,
) -> NDArray[np.float64]:
    """``omega . (cos axis, sin axis, 0)`` (K,): the first-order turn of ``Q_ab`` about in-plane axes (K,) radians.

    As :func:`first_order_pair_rotations`, projected on the way: the wedge
    operator's two rows are combined before they meet the heights.
    """
    mesh = graph.mesh
    unique, inverse = np.unique(pairs, return_inverse=True)
    operator = wedge_operators(graph, unique)  # (U, 2, 6)
    operator = np.cos(axis)[:, None] * operator[inverse, 0] + np.sin(axis)[:, None] * operator[inverse, 1]  # (K, 6)
    corners = mesh.triangles[np.maximum(graph.pair_triangles[pairs], 0)].reshape(-1, 6)
    px, py = mesh.points[:, 0][corners], mesh.points[:, 1][corners]  # (K, 6)
    centre = mesh.points[graph.node_vertex[graph.pairs[pairs]]]  # (K, 2, 2): a, b

    def lift(alpha: NDArray, theta: NDArray, c: NDArray) -> NDArray:
        ny, nx = np.cos(alpha), -np.sin(alpha)
        offset = c[:, 0] * nx + c[:, 1] * ny
        return theta[:, None] * np.abs(px * nx[:, None] + py * ny[:, None] - offset[:, None])

    dz = lift(alpha_b, theta_b, centre[:, 1]) - lift(alpha_a, theta_a, centre[:, 0])
    return np.einsum("kj,kj->k", operator, dz)


def calibrate_supports(
    graph, geometry: MeshGeometry, supports: list[HintSupport], polylines: list[NDArray], radii: list[float]
) -> list[HintSupport]:
    """Rescale soft supports so that their bending integrates to magnitude x hint length.

    The paper's box filter keeps ``sum theta_i`` equal to that of the sharp
    hint, but global folding turns a soft band of V-shaped local folds by less
    than the sum suggests (about 0.87 of the magnitude on quality Delaunay
    meshes, whatever the resolution). Here the filter's shape (``theta_i``
    proportional to ``w_i``) is kept and only its scale is set, from the
    linearised global response. For small folds the pair rotations are
    ``I + [omega]_x`` with ``omega`` linear in the half-angles
    (:func:`first_order_pair_rotations`, closed form; only the turn about
    the hint's tangent is needed, :func:`first_order_turns`), and the frame solve
    is linear in them: one solve with the factored graph Laplacian (all soft
    hints at once, one right-hand side each) gives each node's frame
    rotation ``psi`` about the hint's tangent per unit scale, whose
    integrated bending :func:`integrated_bending` over the band and
    :data:`CALIBRATION_MARGIN` edge lengths around it should be ``m L``.
    """
    soft = [k for k, s in enumerate(supports) if not s.sharp]
    if not soft:
        return list(supports)
    mesh = graph.mesh
    n, V, H = graph.num_nodes, mesh.num_vertices, len(soft)
    a, b = graph.pairs[:, 0], graph.pairs[:, 1]
    # the rows (hint column, pair) of every pair with a node in the column's support, and each end's
    # support row (-1 outside), from a table (columns, V) of support rows, a few columns at a time
    offset = np.cumsum([0] + [len(supports[k].vertices) for k in soft])
    va, vb = graph.node_vertex[a], graph.node_vertex[b]
    col, pair, row_a, row_b = [], [], [], []
    step = max(1, CHUNK // max(V, len(a)))
    for lo in range(0, H, step):
        table = np.full((min(step, H - lo), V), -1, dtype=np.int64)
        for c in range(lo, lo + len(table)):
            table[c - lo, supports[soft[c]].vertices] = np.arange(offset[c], offset[c + 1])
        ra, rb = table[:, va], table[:, vb]  # (h, P)
        w, q = np.nonzero((ra >= 0) | (rb >= 0))
        col.append(w + lo)
        pair.append(q)
        row_a.append(ra[w, q])
        row_b.append(rb[w, q])
    col, pair, row_a, row_b = (np.concatenate(x) for x in (col, pair, row_a, row_b))
    sup_alpha = np.concatenate([supports[k].alpha for k in soft])
    sup_theta = np.concatenate([supports[k].weights for k in soft])
    pick = lambda values, row: np.where(row >= 0, values[np.maximum(row, 0)], 0.0)
    # the bending rotation: about the hint's tangent at the pair's midpoint
    lines = Polylines.of([polylines[k] for k in soft])
    centre = mesh.points[graph.node_vertex]
    tangent = lines.directions(col, 0.5 * (centre[a[pair]] + centre[b[pair]]))
    turn = first_order_turns(
        graph, pair, tangent, pick(sup_alpha, row_a), pick(sup_theta, row_a), pick(sup_alpha, row_b), pick(sup_theta, row_b)
    )
    flux = graph.pair_weights[pair] * turn
    rhs = (np.bincount(b[pair] * H + col, flux, minlength=n * H) - np.bincount(a[pair] * H + col, flux, minlength=n * H))
    rhs = rhs.reshape(n, H)
    free, lap = graph.frame_laplacian
    psi = np.zeros_like(rhs)
    with single_threaded_blas():  # many small supernodal BLAS calls: threads only contend
        psi[free] = lap.solve(np.ascontiguousarray(rhs[free]))
    # each hint's bending over the triangles within its region's half-width and a margin of the hint
    reach = np.array([radii[k] for k in soft]) + CALIBRATION_MARGIN * mesh.edge_length
    owner, tris = triangles_near(geometry, lines, reach)
    along = lines.directions(owner, geometry.triangle_centroids[tris])
    density = _bending_density(mesh, psi[mesh.triangles[tris], owner[:, None]], tris, along)
    bending_all = np.bincount(owner, density, minlength=H)
    out = list(supports)
    for c, k in enumerate(soft):
        sup = supports[k]
        bending = float(bending_all[c])
        length = float(lines.lengths[c])
        if not np.isfinite(bending) or abs(bending) < 1e-12 * length:
            continue
        out[k] = HintSupport(
            sup.vertices, sup.weights, sup.alpha, sup.hint_vertex_count, False, sup.weights * (length / abs(bending))
        )
    return out


def triangles_near(
    geometry: MeshGeometry, lines: Polylines, reach: NDArray[np.float64]
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Pairs ``(polyline, triangle)``, sorted, of triangles at distance at most ``reach`` (H,) from polylines (H,).

    A triangle is near when a corner is within ``reach``, and far when every
    corner is beyond ``reach`` plus its longest side. Between the two, per
    polyline segment (the closest points of a triangle and a segment that do
    not cross include a corner or an end of the segment): near when an end
    is within ``reach`` of a side or inside, or the segment crosses a side.
    """
    mesh = geometry.mesh
    V, tris = mesh.num_vertices, mesh.triangles
    owner, tri, closest = [], [], []
    straight = np.flatnonzero(lines.straight)
    step = max(1, CHUNK // (4 * len(tris)))
    for lo in range(0, len(straight), step):  # straight polylines: every vertex's distance, then the corners'
        h = straight[lo : lo + step]
        seg = lines.seg_first[h]
        dist = point_segment_distance(mesh.points[None], lines.seg_start[seg][:, None], lines.seg_end[seg][:, None])
        corner = dist[:, tris].min(axis=2)  # (h, T)
        w, t = np.nonzero(corner <= (reach[h] + geometry.triangle_diameters.max())[:, None])
        owner.append(h[w])
        tri.append(t)
        closest.append(corner[w, t])
    curved = np.flatnonzero(~lines.straight)
    if len(curved):  # the others: the triangles in their grown boxes, each vertex's distance once
        w, t = geometry.triangles_meeting(lines.boxes[curved] + np.outer(reach[curved], [-1, -1, 1, 1]))
        keys, inverse = np.unique(curved[w, None] * V + tris[t], return_inverse=True)
        _, dist = lines.directions_and_distances(keys // V, mesh.points[keys % V])
        owner.append(curved[w])
        tri.append(t)
        closest.append(dist[inverse.reshape(-1, 3)].min(axis=1))
    owner, tri, closest = np.concatenate(owner), np.concatenate(tri), np.concatenate(closest)
    order = np.lexsort((tri, owner))
    owner, tri, closest = owner[order], tri[order], closest[order]
    near = closest <= reach[owner]
    shell = np.flatnonzero(~near & (closest <= reach[owner] + geometry.triangle_diameters[tri]))
    if len(shell):
        seg_owner, seg_a, seg_b = lines.seg_owner, lines.seg_start, lines.seg_end
        r = reach[seg_owner]
        seg_boxes = np.column_stack([np.minimum(seg_a, seg_b) - r[:, None], np.maximum(seg_a, seg_b) + r[:, None]])
        row, seg = box_pairs(geometry.triangle_boxes[tri[shell]], seg_boxes)
        mine = seg_owner[seg] == owner[shell[row]]
        row, seg = row[mine], seg[mine]
        hit = _segments_reach_triangles(geometry.triangle_corners[tri[shell[row]]], seg_a[seg], seg_b[seg], r[seg])
        near[shell[np.unique(row[hit])]] = True
    return owner[near], tri[near]


def _segments_reach_triangles(p: NDArray, a: NDArray, b: NDArray, r: NDArray) -> NDArray[np.bool_]:
    """Whether segments a-b (K, 2) come within ``r`` (K,) of triangles (K, 3, 2) that no corner of is within ``r``.

    Then the closest points are an end of the segment and a side, unless
    the segment crosses a side or lies inside.
    """
    q = np.roll(p, -1, axis=1)
    cross = lambda u, w: u[..., 0] * w[..., 1] - u[..., 1] * w[..., 0]
    side = q - p
    sa, sb = cross(side, a[:, None] - p), cross(side, b[:, None] - p)  # the ends against each side's line
    d = (b - a)[:, None]
    pa, pq = cross(d, p - a[:, None]), cross(d, q - a[:, None])  # each side's ends against the segment's line
    hit = ((sa * sb <= 0) & (pa * pq <= 0)).any(axis=1) | (sa >= 0).all(axis=1)  # crosses, or starts inside
    for end in (a, b):
        hit |= (point_segment_distance(end[:, None], p, q) <= r[:, None]).any(axis=1)
    return hit


def integrated_bending(
    mesh: SheetMesh, rotation: NDArray[np.float64], triangles: NDArray[np.int64], polyline: NDArray[np.float64]
) -> float:
    """``int int d(psi)/dn dA`` over ``triangles`` for a small bending rotation field.

    ``rotation`` (V,) is each vertex's frame rotation about the hint's
    tangent, ``n`` the hint's in-plane normal at the triangle's centroid, and
    the derivative the P1 gradient. For a band bent by ``kappa`` about the
    hint this is ``int int kappa dA``, which a fold of magnitude ``m`` along a
    hint of length ``L`` should make ``m L``.
    """
    alpha, _ = polyline_directions(polyline, mesh.points[mesh.triangles[triangles]].mean(axis=1))
    return float(np.sum(_bending_density(mesh, rotation[mesh.triangles[triangles]], triangles, alpha)))


def _bending_density(
    mesh: SheetMesh, corner_rotation: NDArray[np.float64], triangles: NDArray[np.int64], alpha: NDArray[np.float64]
) -> NDArray[np.float64]:
    """``A d(psi)/dn`` (K,) per triangle (K,) from its corners' rotations (K, 3) and hint directions (K,) rad."""
    p = mesh.points[mesh.triangles[triangles]]  # (K, 3, 2)
    normal = np.column_stack([-np.sin(alpha), np.cos(alpha)])
    s = corner_rotation
    d1, d2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    det = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    g1, g2 = s[:, 1] - s[:, 0], s[:, 2] - s[:, 0]
    gx = (g1 * d2[:, 1] - g2 * d1[:, 1]) / det
    gy = (g2 * d1[:, 0] - g1 * d2[:, 0]) / det
    return 0.5 * np.abs(det) * (gx * normal[:, 0] + gy * normal[:, 1])
