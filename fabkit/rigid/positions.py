"""Folded positions from fold angles, and the checks that a state is rigid.

Faces are placed by a breadth-first spanning tree of the face adjacency (hinges and
seams) grown from the face nearest the sheet's centre, which keeps its flat position
(z = 0). Each tree level is placed in one vectorised step. A vertex takes its position
from the first face that holds it; at a closed state every face agrees, and
:func:`closure_error` measures how far they disagree otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass
import weakref

import numpy as np
from numpy.typing import NDArray
import scipy.sparse as sp

from fabkit.model import CreasePattern, FoldedState
from fabkit.rigid.linkage import Hinges, hinges, rotations


@dataclass(frozen=True, eq=False)
class _Tree:
    root: int
    levels: tuple[tuple[NDArray, NDArray, NDArray, NDArray], ...]  # (child, parent, hinge, forward)
    vertex_face: NDArray[np.int64]  # (V,) a face holding each vertex (-1: none)
    hinge_order: NDArray[np.int64]  # tree hinges, level by level
    forward_order: NDArray[np.bool_]
    level_slices: tuple[slice, ...]


_TREES: "weakref.WeakKeyDictionary[CreasePattern, dict]" = weakref.WeakKeyDictionary()


def root_face(cp: CreasePattern) -> int:
    """The face whose vertex centroid is nearest the centre of the sheet's bounding box."""
    faces = cp.faces_vertices
    valid = faces >= 0
    xy = cp.vertices_coords[np.where(valid, faces, 0)]
    centroid = (xy * valid[..., None]).sum(axis=1) / valid.sum(axis=1)[:, None]
    centre = cp.bounds.mean(axis=0)
    return int(np.argmin(np.linalg.norm(centroid - centre, axis=1)))


def _tree(cp: CreasePattern, rigid_facets: bool) -> _Tree:
    cache = _TREES.setdefault(cp, {})
    if rigid_facets in cache:
        return cache[rigid_facets]
    h = hinges(cp, rigid_facets)
    n_f = cp.num_faces
    root = root_face(cp)
    # one hinge per pair of adjacent faces: two faces may share several hinges (a
    # degree-2 vertex between collinear creases; their angles agree at a closed
    # state), and summing their codes in the matrix would name a hinge that is none
    tree_hinges = tree_hinge_ids(h, n_f)
    code = tree_hinges + 1
    graph = sp.coo_matrix(
        (np.r_[code, -code],
         (np.r_[h.from_faces[tree_hinges], h.to_faces[tree_hinges]],
          np.r_[h.to_faces[tree_hinges], h.from_faces[tree_hinges]])),
        shape=(n_f, n_f),
    ).tocsr()
    order, predecessors = sp.csgraph.breadth_first_order(graph, root, directed=True, return_predecessors=True)
    depth = np.zeros(n_f, dtype=np.int64)
    for f in order[1:]:  # BFS order: parents come first (setup, once per pattern)
        depth[f] = depth[predecessors[f]] + 1
    levels = []
    kids_all = order[1:]
    parents_all = predecessors[kids_all]
    codes = (
        np.asarray(graph[parents_all, kids_all]).ravel().astype(np.int64)
        if len(kids_all)
        else np.zeros(0, dtype=np.int64)  # one face, no hinge
    )
    for d in range(1, int(depth.max(initial=0)) + 1):
        sel = depth[kids_all] == d
        code = codes[sel]
        levels.append((kids_all[sel], parents_all[sel], np.abs(code) - 1, code > 0))
    faces = cp.faces_vertices
    vertex_face = np.full(cp.num_vertices, -1, dtype=np.int64)
    fid = np.repeat(np.arange(n_f), faces.shape[1]).reshape(faces.shape)
    valid = faces >= 0
    # prefer shallow faces: write deepest first so that shallow ones win
    by_depth = np.argsort(-depth[fid[valid]], kind="stable")
    vertex_face[faces[valid][by_depth]] = fid[valid][by_depth]
    sizes = [len(lv[0]) for lv in levels]
    bounds = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
    tree = _Tree(
        root,
        tuple(levels),
        vertex_face,
        np.concatenate([lv[2] for lv in levels]) if levels else np.zeros(0, dtype=np.int64),
        np.concatenate([lv[3] for lv in levels]) if levels else np.zeros(0, dtype=bool),
        tuple(slice(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:])),
    )
    cache[rigid_facets] = tree
    return tree


def tree_hinge_ids(h: Hinges, num_faces: int) -> NDArray[np.int64]:
    """The first hinge (H',) of each unordered pair of adjacent faces, in hinge order."""
    lo = np.minimum(h.from_faces, h.to_faces)
    hi = np.maximum(h.from_faces, h.to_faces)
    _, first = np.unique(lo * max(num_faces, 1) + hi, return_index=True)
    return np.sort(first).astype(np.int64)


_PLAIN: "weakref.WeakKeyDictionary[Hinges, bool]" = weakref.WeakKeyDictionary()


def _plain_gauges(h: Hinges) -> bool:
    """Whether every hinge's gauge is the identity (no seams), cached per hinge set."""
    plain = _PLAIN.get(h)
    if plain is None:
        plain = _PLAIN[h] = bool(np.array_equal(h.gauges, np.broadcast_to(np.eye(3), h.gauges.shape)))
    return plain


def _hinge_transforms(h: Hinges, idx: NDArray, angles: NDArray, forward: NDArray) -> tuple[NDArray, NDArray]:
    """Transforms (k, 3, 3), (k, 3) taking a child face's flat frame to its parent's."""
    p = h.points[idx]
    g = h.gauges[idx]
    if _plain_gauges(h):
        # no seams: backward is the rotation by -angle about the same line
        rot = rotations(h.axes[idx], np.where(forward, angles, -angles))
        return rot, p - (rot @ p[:, :, None])[:, :, 0]
    rot = rotations(h.axes[idx], angles)
    t_rot = p - np.einsum("kij,kj->ki", rot, p)
    g_rot = np.zeros((len(idx), 3, 3))
    g_rot[:, :2, :2] = g[:, :2, :2]
    g_rot[:, 2, 2] = 1.0
    g_t = np.zeros((len(idx), 3))
    g_t[:, :2] = g[:, :2, 2]
    # forward: X = Rot o G ; backward: X = G^-1 o Rot^-1
    r_f = rot @ g_rot
    t_f = np.einsum("kij,kj->ki", rot, g_t) + t_rot
    r_b = np.transpose(r_f, (0, 2, 1))
    t_b = -np.einsum("kij,kj->ki", r_b, t_f)
    fw = forward[:, None]
    return np.where(fw[..., None], r_f, r_b), np.where(fw, t_f, t_b)


def face_transforms(
    cp: CreasePattern, fold_angles: NDArray, *, rigid_facets: bool = False
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Rigid transforms of every face, ``x -> R[f] @ x + t[f]`` on flat points (x, y, 0).

    Args:
        fold_angles: (E,) radians, valley positive (seam edges carry their hinge angle).

    Returns:
        R (F, 3, 3) and t (F, 3); the root face (:func:`root_face`) keeps identity.
    """
    tree = _tree(cp, rigid_facets)
    h = hinges(cp, rigid_facets)
    angles = np.where(h.variables >= 0, np.asarray(fold_angles, dtype=np.float64)[_hinge_edges(cp, rigid_facets)], 0.0)
    n_f = cp.num_faces
    R = np.zeros((n_f, 3, 3))
    t = np.zeros((n_f, 3))
    R[tree.root] = np.eye(3)
    hinge_all = tree.hinge_order
    r_x, t_x = _hinge_transforms(h, hinge_all, angles[hinge_all], tree.forward_order)
    for (child, parent, _, _), sl in zip(tree.levels, tree.level_slices):
        R[child] = R[parent] @ r_x[sl]
        t[child] = np.einsum("kij,kj->ki", R[parent], t_x[sl]) + t[parent]
    return R, t


BATCH_FACES = 300_000
"""Faces placed per pass of :func:`motion_positions` (states x faces)."""


def motion_positions(
    cp: CreasePattern, fold_angles: NDArray, *, rigid_facets: bool = False, batch: int | None = None
) -> NDArray[np.float64]:
    """Vertex positions (N, V, 3) of N states given by fold angles (N, E) radians.

    The same placement as :func:`face_transforms` and :func:`vertex_positions`, done for
    ``batch`` states at once: one pass over the tree's levels per batch, not per state
    (default: about 300,000 faces per batch: 30 MB). The transforms are kept by component
    (rotations (9, states, faces), translations (3, states, faces)), faces in tree order
    (each level's children one slice), and composed by products of components: a stacked
    3 x 3 ``matmul`` costs ~0.3 us a product, and scattering into faces by index as much.
    """
    angles = np.asarray(fold_angles, dtype=np.float64).reshape(-1, cp.num_edges)
    if batch is None:
        batch = max(1, BATCH_FACES // max(cp.num_faces, 1))
    tree = _tree(cp, rigid_facets)
    h = hinges(cp, rigid_facets)
    hinge_all = tree.hinge_order
    var_of_hinge = (h.variables >= 0)[hinge_all]
    edges = _hinge_edges(cp, rigid_facets)[hinge_all]
    x, y = cp.vertices_coords[:, 0], cp.vertices_coords[:, 1]  # z = 0 in the flat sheet
    order = np.concatenate([[tree.root]] + [lv[0] for lv in tree.levels]).astype(np.int64)
    place = np.full(cp.num_faces, len(order), dtype=np.int64)  # position of each face in tree order
    place[order] = np.arange(len(order))  # a face the tree misses (another sheet): the zero slot at the end
    levels = [(place[parent], sl) for (_, parent, _, _), sl in zip(tree.levels, tree.level_slices)]
    f = place[np.where(tree.vertex_face >= 0, tree.vertex_face, tree.root)]
    out = np.empty((len(angles), cp.num_vertices, 3))
    k = len(hinge_all)
    plain = _plain_gauges(h)
    eye = np.eye(3).reshape(9, 1, 1)
    if plain:  # Rodrigues about each hinge line: R = I + sin K + (1 - cos) K^2, t = p - R p
        sign = np.where(tree.forward_order, 1.0, -1.0)  # backward crossings turn back
        skew = np.zeros((k, 3, 3))
        ax = h.axes[hinge_all]
        skew[:, 0, 1], skew[:, 0, 2], skew[:, 1, 2] = -ax[:, 2], ax[:, 1], -ax[:, 0]
        skew -= np.transpose(skew, (0, 2, 1))
        skew2 = skew @ skew
        p = h.points[hinge_all][:, :, None]
        skew_p, skew2_p = (skew @ p)[:, :, 0].T[:, None], (skew2 @ p)[:, :, 0].T[:, None]  # (3, 1, k)
        skew9, skew2_9 = skew.reshape(k, 9).T[:, None], skew2.reshape(k, 9).T[:, None]  # (9, 1, k)
    for start in range(0, len(angles), batch):
        part = angles[start : start + batch]
        n = len(part)
        a = np.where(var_of_hinge[None], part[:, edges], 0.0)  # (n, k) in tree order
        if plain:
            sin, cos1 = np.sin(a * sign)[None], (1.0 - np.cos(a))[None]  # (1, n, k)

            def hinge(sl: slice) -> tuple[NDArray, NDArray]:
                """Rotations (9, n, kids) and translations (3, n, kids) of one level's hinges."""
                s_, c_ = sin[:, :, sl], cos1[:, :, sl]
                return eye + s_ * skew9[:, :, sl] + c_ * skew2_9[:, :, sl], -(s_ * skew_p[:, :, sl] + c_ * skew2_p[:, :, sl])

        else:
            r_all, t_all = _hinge_transforms(h, np.tile(hinge_all, n), a.ravel(), np.tile(tree.forward_order, n))
            r_all = r_all.reshape(n, k, 9).transpose(2, 0, 1)
            t_all = t_all.reshape(n, k, 3).transpose(2, 0, 1)

            def hinge(sl: slice) -> tuple[NDArray, NDArray]:
                return r_all[:, :, sl], t_all[:, :, sl]

        # faces in tree order (the root, then each level's children: one slice per level)
        R = np.empty((9, n, len(order) + 1))
        t = np.empty((3, n, len(order) + 1))
        R[:, :, 0], t[:, :, 0] = eye[:, :, 0], 0.0
        R[:, :, -1], t[:, :, -1] = 0.0, 0.0
        for parent, sl in levels:
            r_x, t_c = hinge(sl)  # (j, n, kids)
            r_p = R[:, :, parent].reshape(3, 3, 1, n, -1)  # (i, j, 1, n, kids)
            r_c = r_x.reshape(3, 1, 3, n, -1)  # (j, 1, k, n, kids)
            kids = slice(sl.start + 1, sl.stop + 1)
            R[:, :, kids] = (r_p[:, 0] * r_c[0] + r_p[:, 1] * r_c[1] + r_p[:, 2] * r_c[2]).reshape(9, n, -1)
            t[:, :, kids] = r_p[:, 0, 0] * t_c[0] + r_p[:, 1, 0] * t_c[1] + r_p[:, 2, 0] * t_c[2] + t[:, :, parent]
        r_f, t_f = R[:, :, f], t[:, :, f]  # (9, n, V), (3, n, V)
        for i in range(3):
            out[start : start + n, :, i] = r_f[3 * i] * x + r_f[3 * i + 1] * y + t_f[i]
    return out


def _hinge_edges(cp: CreasePattern, rigid_facets: bool) -> NDArray[np.int64]:
    """Crease-pattern edge of each hinge (interior edges, then seam edge a)."""
    from fabkit.rigid.linkage import _seams

    inner = np.flatnonzero(~cp.boundary_edges)
    pairs = _seams(cp)[0]
    return np.concatenate([inner, pairs[:, 0]]).astype(np.int64)


def vertex_positions(cp: CreasePattern, R: NDArray, t: NDArray) -> NDArray[np.float64]:
    """Positions (V, 3) of the vertices, each from one face holding it."""
    tree = _tree_any(cp)
    xyz = np.column_stack([cp.vertices_coords, np.zeros(cp.num_vertices)])
    f = np.where(tree.vertex_face >= 0, tree.vertex_face, tree.root)
    return np.einsum("vij,vj->vi", R[f], xyz) + t[f]


def _tree_any(cp: CreasePattern) -> _Tree:
    cache = _TREES.get(cp, {})
    return cache.get(False) or cache.get(True) or _tree(cp, False)


def folded_state(
    cp: CreasePattern, fold_angles: NDArray, *, rigid_facets: bool = False, percent: float | None = None
) -> FoldedState:
    """The folded state (positions from the face tree) for fold angles (E,) radians."""
    angles = np.asarray(fold_angles, dtype=np.float64)
    if angles.shape != (cp.num_edges,):
        from fabkit.errors import InputError

        raise InputError(f"fold angles have shape {angles.shape}, expected ({cp.num_edges},)")
    _tree(cp, rigid_facets)
    R, t = face_transforms(cp, angles, rigid_facets=rigid_facets)
    return FoldedState(cp, vertex_positions(cp, R, t), angles, percent)


def closure_error(cp: CreasePattern, fold_angles: NDArray, *, rigid_facets: bool = False) -> float:
    """Largest distance (mm) between the positions one vertex gets from its faces.

    Zero, up to rounding, exactly when every loop closes (including seams: glued
    vertices are compared across the seam).
    """
    R, t = face_transforms(cp, fold_angles, rigid_facets=rigid_facets)
    faces = cp.faces_vertices
    valid = faces >= 0
    fid = np.broadcast_to(np.arange(cp.num_faces)[:, None], faces.shape)[valid]
    vid = faces[valid]
    xyz = np.column_stack([cp.vertices_coords, np.zeros(cp.num_vertices)])
    pos = np.einsum("cij,cj->ci", R[fid], xyz[vid]) + t[fid]
    ref = vertex_positions(cp, R, t)
    err = float(np.linalg.norm(pos - ref[vid], axis=1).max(initial=0.0))
    from fabkit.rigid.linkage import _seams

    pairs = _seams(cp)[0]
    if len(pairs):
        # glued vertices: the placed partner edge must land on the edge
        ev = cp.edges_vertices
        a, b = pairs[:, 0], pairs[:, 1]
        pa = ref[ev[a]]
        pb = ref[ev[b]]
        d = np.minimum(
            np.linalg.norm(pa - pb, axis=2).max(axis=1), np.linalg.norm(pa - pb[:, ::-1], axis=2).max(axis=1)
        )
        err = max(err, float(d.max()))
    return err


def isometry_errors(state: FoldedState) -> dict[str, float]:
    """How far a folded state is from rigid: every face congruent to its flat shape.

    Returns ``edge`` and ``diagonal``: the largest relative error of face side
    lengths and of face diagonals (distances between non-adjacent corners), each
    divided by the face's flat size (longest side); ``planarity``: the largest
    distance of a corner from its face's best-fit plane, relative to the face size.
    """
    cp = state.crease_pattern
    faces = cp.faces_vertices
    K = faces.shape[1]
    valid = faces >= 0
    idx = np.where(valid, faces, 0)
    flat = np.column_stack([cp.vertices_coords, np.zeros(cp.num_vertices)])[idx]  # (F, K, 3)
    fold = state.vertices_coords[idx]
    d_flat = np.linalg.norm(flat[:, :, None] - flat[:, None, :], axis=-1)
    d_fold = np.linalg.norm(fold[:, :, None] - fold[:, None, :], axis=-1)
    pair_valid = valid[:, :, None] & valid[:, None, :]
    sizes = valid.sum(axis=1)
    i, j = np.meshgrid(np.arange(K), np.arange(K), indexing="ij")
    gap = np.abs(i - j)[None]
    adjacent = (gap == 1) | (gap == (sizes[:, None, None] - 1))
    side = np.where(adjacent & pair_valid, d_flat, 0.0).max(axis=(1, 2))
    rel = np.abs(d_fold - d_flat) / side[:, None, None]
    edge = float(np.where(adjacent & pair_valid, rel, 0.0).max(initial=0.0))
    diag = float(np.where(~adjacent & pair_valid & (gap > 0), rel, 0.0).max(initial=0.0))
    # planarity: smallest singular value of the centred corners
    centre = (fold * valid[..., None]).sum(axis=1) / sizes[:, None]
    centred = np.where(valid[..., None], fold - centre[:, None], 0.0)
    quads = sizes > 3
    planarity = 0.0
    if quads.any():
        s = np.linalg.svd(centred[quads], compute_uv=False)[:, -1]
        planarity = float((s / side[quads]).max())
    return {"edge": edge, "diagonal": diag, "planarity": planarity}
