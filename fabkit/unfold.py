"""Unfold a folded form into its crease pattern (pure functions over arrays).

A folded form (FOLD ``foldedForm`` frame) gives 3D vertex positions, faces and
edges but no flat sheet. :func:`unfold` lays the faces into the plane breadth
first across the edges they share: every face keeps its 3D side lengths and
corner angles (it must be planar), every new face goes on the far side of the
edge it is placed by. Edges the tree does not cross must close up (the surface
must be developable), the sheet must not overlap itself, and every vertex must
land at one point: a vertex is one vertex in the plane too, and where the
geometry would need it split the unfolding refuses instead of re-indexing.

Cut edges (FOLD ``C``, and ``B`` edges with paper on both sides) are never
unfolded across; a piece reached only through a cut edge is placed by it (its
vertices are shared, so that is the only place it can go). Pieces that share
nothing are laid side by side.

Lengths are in the units of the coordinates; ``rel_tol`` is relative to the
size of the form (the diagonal of its bounding box). Angles are radians.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from fabkit.errors import InvalidPattern, index_list
from fabkit.model import face_corners

DEFAULT_REL_TOL = 1e-5
"""Default length tolerance of :func:`unfold`, relative to the form's size.

Planarity of faces, closure of edges the tree does not cross, a vertex's one
position. Files rounded to 6 decimals on a unit-sized model (the FOLD spec's
square twist) close to ~2e-6."""

SIDE_GAP = 0.1
"""Gap between pieces laid side by side, as a share of the largest piece's extent."""


@dataclass(frozen=True)
class Unfolding:
    """A folded form laid flat.

    Attributes:
        vertices_coords: (V, 2) flat positions, units of the folded form.
        faces_vertices: (F, K) padded with -1, counter-clockwise in the plane
            (the input's faces, some reversed: see ``faces_reversed``).
        faces_reversed: (F,) True where the input listed the face clockwise
            relative to the sheet's orientation (its vertex list was reversed).
        faces_sheet: (F,) index of the separate piece each face belongs to.
        edges_faces: (E, 2) faces [left, right] of every edge in the plane, -1 where none.
        fold_angles: (E,) radians, valley positive: the folded dihedral angles,
            0 on edges with fewer than two faces and on cut edges.
        flat_folded: (E,) True where two faces lie on each other (|angle| at
            180 deg within the tolerance): the geometry cannot say mountain or valley.
        tolerance: the absolute length tolerance used.
        angle_tolerance: the angle below which an edge counts as flat, radians.
    """

    vertices_coords: NDArray[np.float64]
    faces_vertices: NDArray[np.int64]
    faces_reversed: NDArray[np.bool_]
    faces_sheet: NDArray[np.int64]
    edges_faces: NDArray[np.int64]
    fold_angles: NDArray[np.float64]
    flat_folded: NDArray[np.bool_]
    tolerance: float
    angle_tolerance: float


def model_size(coords: NDArray) -> float:
    """Diagonal of the bounding box of ``coords`` (N, D); 1 for an empty or point set."""
    if len(coords) == 0:
        return 1.0
    size = float(np.linalg.norm(np.ptp(coords, axis=0)))
    return size if size > 0 else 1.0


def corner_edges(edges: NDArray, n_vertices: int, faces: NDArray, where: str | None = None) -> tuple[NDArray, ...]:
    """Face corners and the edge of each face side.

    Returns (face, column, vertex, next vertex, edge), each (C,), for the
    padded ``faces`` (F, K); raises naming the face whose side is no edge.
    """
    face_ids, a, b = face_corners(faces)
    cols = np.broadcast_to(np.arange(faces.shape[1])[None, :], faces.shape)[faces >= 0]
    lo, hi = np.minimum(edges[:, 0], edges[:, 1]), np.maximum(edges[:, 0], edges[:, 1])
    keys = lo * n_vertices + hi
    order = np.argsort(keys, kind="stable")
    query = np.minimum(a, b) * n_vertices + np.maximum(a, b)
    pos = np.clip(np.searchsorted(keys, query, sorter=order), 0, max(len(keys) - 1, 0))
    found = keys[order[pos]] == query if len(keys) else np.zeros(len(query), dtype=bool)
    if not found.all():
        i = int(np.flatnonzero(~found)[0])
        raise InvalidPattern(
            f"face {int(face_ids[i])} has side {int(a[i])}-{int(b[i])} that is not an edge",
            faces=(int(face_ids[i]),),
            vertices=(int(a[i]), int(b[i])),
            where=where,
        )
    return face_ids, cols, a, b, order[pos]


def face_frames(coords: NDArray, faces: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """Each face in its own plane.

    ``coords`` (V, 3), ``faces`` (F, K) padded. Returns ``local`` (F, K, 2):
    corners in the face's plane, vertex 0 at the origin, side 0-1 along +x,
    counter-clockwise about the face's normal (right-hand rule of its vertex
    order); ``normals`` (F, 3), unit (Newell); ``deviation`` (F,): the largest
    distance of a corner from the face's plane (through the corners' centroid).
    """
    valid = faces >= 0
    idx = np.where(valid, faces, 0)
    p = coords[idx]  # (F, K, 3)
    sizes = valid.sum(axis=1)
    cols = np.arange(faces.shape[1])
    nxt = np.where(cols[None, :] + 1 < sizes[:, None], cols[None, :] + 1, 0)
    q = np.take_along_axis(p, nxt[..., None], axis=1)
    newell = np.where(valid[..., None], np.cross(p, q), 0.0).sum(axis=1)
    norm = np.linalg.norm(newell, axis=1)
    normals = newell / np.where(norm > 0, norm, 1.0)[:, None]
    centre = (p * valid[..., None]).sum(axis=1) / sizes[:, None]
    deviation = np.where(valid, np.abs(np.einsum("fkd,fd->fk", p - centre[:, None], normals)), 0.0).max(axis=1)
    side = p[:, 1] - p[:, 0]
    e1 = side / np.where((s := np.linalg.norm(side, axis=1)) > 0, s, 1.0)[:, None]
    e2 = np.cross(normals, e1)
    rel = p - p[:, :1]
    local = np.stack([np.einsum("fkd,fd->fk", rel, e1), np.einsum("fkd,fd->fk", rel, e2)], axis=-1)
    local[~valid] = 0.0
    return local, normals, deviation


def _edge_faces(n_edges: int, face_ids: NDArray, a: NDArray, eids: NDArray, edges: NDArray, where: str | None):
    """Up to two faces per edge (E, 2) and whether each runs the edge forward (E, 2)."""
    counts = np.bincount(eids, minlength=n_edges)
    if (counts > 2).any():
        bad = np.flatnonzero(counts > 2)
        raise InvalidPattern(
            f"edges {index_list(bad)} have {int(counts[bad[0]])} faces (a sheet of paper has at most 2 at an edge)",
            edges=bad,
            where=where,
        )
    order = np.argsort(eids, kind="stable")
    slot = np.zeros(len(eids), dtype=np.int64)
    sorted_e = eids[order]
    first = np.r_[True, sorted_e[1:] != sorted_e[:-1]] if len(sorted_e) else np.zeros(0, dtype=bool)
    slot[order] = np.where(first, 0, 1)
    faces2 = np.full((n_edges, 2), -1, dtype=np.int64)
    forward = np.zeros((n_edges, 2), dtype=bool)
    corner = np.full((n_edges, 2), -1, dtype=np.int64)
    faces2[eids, slot] = face_ids
    forward[eids, slot] = edges[eids, 0] == a
    corner[eids, slot] = np.arange(len(eids))
    return faces2, forward, corner


def _bfs_forest(n_faces: int, graph_edges: tuple[NDArray, NDArray, NDArray]) -> tuple[NDArray, NDArray, NDArray]:
    """BFS forest over faces joined by ``graph_edges`` (face, face, edge): order, parent, depth, each (F,).

    Each piece starts at its lowest-numbered face.
    """
    f0, f1, _ = graph_edges
    ones = np.ones(2 * len(f0))
    graph = sp.coo_matrix((ones, (np.r_[f0, f1], np.r_[f1, f0])), shape=(n_faces, n_faces)).tocsr()
    parent = np.full(n_faces, -1, dtype=np.int64)
    depth = np.full(n_faces, -1, dtype=np.int64)
    orders = []
    for root in range(n_faces):
        if depth[root] >= 0:
            continue
        order, pred = sp.csgraph.breadth_first_order(graph, int(root), directed=False, return_predecessors=True)
        orders.append(order)
        depth[root] = 0
        kids = order[1:]
        parent[kids] = pred[kids]
        for f in kids:  # BFS order: parents first
            depth[f] = depth[parent[f]] + 1
    order = np.concatenate(orders) if orders else np.zeros(0, dtype=np.int64)
    return order, parent, depth


def _edge_between(graph_edges: tuple[NDArray, NDArray, NDArray], n_faces: int, p: NDArray, c: NDArray) -> NDArray:
    """An edge (one of possibly several) shared by faces p[i] and c[i] among ``graph_edges``."""
    f0, f1, e = graph_edges
    lo, hi = np.minimum(f0, f1), np.maximum(f0, f1)
    keys = lo * n_faces + hi
    order = np.argsort(keys, kind="stable")
    q = np.minimum(p, c) * n_faces + np.maximum(p, c)
    pos = np.searchsorted(keys, q, sorter=order)
    return e[order[pos]]


def _place(local: NDArray, sizes: NDArray, child: NDArray, child_cols: NDArray, target: NDArray, mirror: NDArray) -> NDArray:
    """Corners (N, K, 2) of faces ``child`` moved rigidly so their side at ``child_cols`` lands on ``target``.

    ``child_cols`` (N, 2) columns of the two edge vertices in each child,
    ``target`` (N, 2, 2) their positions; ``mirror`` (N,) reflects the child's
    local corners (y -> -y) first.
    """
    q = local[child].copy()
    q[..., 1] = np.where(mirror[:, None], -q[..., 1], q[..., 1])
    qa = np.take_along_axis(q, child_cols[:, :1, None].repeat(2, axis=2), axis=1)[:, 0]
    qb = np.take_along_axis(q, child_cols[:, 1:, None].repeat(2, axis=2), axis=1)[:, 0]
    pa, pb = target[:, 0], target[:, 1]
    ang = np.arctan2(*(pb - pa).T[::-1]) - np.arctan2(*(qb - qa).T[::-1])
    c, s = np.cos(ang), np.sin(ang)
    rot = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)  # (N, 2, 2)
    moved = np.einsum("nij,nkj->nki", rot, q - qa[:, None]) + pa[:, None]
    valid = np.arange(local.shape[1])[None, :] < sizes[child][:, None]
    return np.where(valid[..., None], moved, 0.0)


def unfold(
    coords: NDArray,
    faces: NDArray,
    edges: NDArray,
    cut: NDArray,
    *,
    rel_tol: float = DEFAULT_REL_TOL,
    where: str | None = None,
) -> Unfolding:
    """Lay a folded form flat.

    Args:
        coords: (V, 3) or (V, 2) folded positions.
        faces: (F, K) padded with -1, vertex indices.
        edges: (E, 2) vertex indices; every face side must be an edge.
        cut: (E,) True on edges never unfolded across (FOLD ``C``, ``B``).
        rel_tol: length tolerance relative to :func:`model_size`.
        where: the file, for messages.

    Raises:
        InvalidPattern: a face that is not planar (naming it and its
            deviation), faces that do not close up in the plane (naming the
            faces, the vertex and how far apart), a vertex the unfolding would
            have to split, an unfolded sheet that overlaps itself (naming two
            faces), an edge with more than two faces, a vertex on no face.
    """
    coords = np.asarray(coords, dtype=np.float64)
    if coords.ndim != 2 or coords.shape[1] not in (2, 3):
        raise InvalidPattern(f"folded vertices_coords must be (V, 3), got shape {coords.shape}", where=where)
    if coords.shape[1] == 2:
        coords = np.column_stack([coords, np.zeros(len(coords))])
    faces = np.asarray(faces, dtype=np.int64)
    edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    cut = np.asarray(cut, dtype=bool)
    n_v, n_e, n_f = len(coords), len(edges), len(faces)
    if n_f == 0:
        raise InvalidPattern("a folded form without faces cannot be unfolded", where=where)
    size = model_size(coords)
    tol = rel_tol * size
    angle_tol = max(10 * rel_tol, 1e-9)
    valid = faces >= 0
    sizes = valid.sum(axis=1)

    # -- every vertex on a face
    on_face = np.zeros(n_v, dtype=bool)
    on_face[faces[valid]] = True
    if not on_face.all():
        bad = np.flatnonzero(~on_face)
        raise InvalidPattern(
            f"vertices {index_list(bad)} lie on no face: a folded form is unfolded face by face", vertices=bad, where=where
        )
    face_ids, cols, a, b, eids = corner_edges(edges, n_v, faces, where)
    faceless = np.flatnonzero(np.bincount(eids, minlength=n_e) == 0)
    if len(faceless):
        raise InvalidPattern(
            f"edges {index_list(faceless)} are no face's side: a folded form's edges are the sides of its faces",
            edges=faceless,
            where=where,
        )
    faces2, forward, corner = _edge_faces(n_e, face_ids, a, eids, edges, where)

    # -- each face in its plane
    local, _, deviation = face_frames(coords, faces)
    flat_area = _local_areas(local, valid)
    bad = np.flatnonzero(deviation > tol)
    if len(bad):
        worst = int(bad[np.argmax(deviation[bad])])
        raise InvalidPattern(
            f"faces {index_list(bad)} are not planar: face {worst} has a corner {deviation[worst]:.3g} from its plane "
            f"(tolerance {tol:.3g}, {rel_tol:g} of the form's size); a folded form's faces are flat pieces of paper",
            faces=bad,
            where=where,
        )
    bad = np.flatnonzero(flat_area <= (tol * size))
    if len(bad):
        raise InvalidPattern(
            f"faces {index_list(bad)} have no area (face {int(bad[0])}: {flat_area[bad[0]]:.3g})", faces=bad, where=where
        )

    # -- breadth first within pieces joined by uncut edges
    two = (faces2 >= 0).all(axis=1)
    hinge = np.flatnonzero(two & ~cut)
    links = np.flatnonzero(two & cut)
    graph_edges = (faces2[hinge, 0], faces2[hinge, 1], hinge)
    order, parent, depth = _bfs_forest(n_f, graph_edges)
    comp_root = np.arange(n_f)
    for f in order:  # roots first within each piece
        if parent[f] >= 0:
            comp_root[f] = comp_root[parent[f]]
    placed = np.zeros_like(local)
    mirrored = np.zeros(n_f, dtype=bool)
    roots = order[depth[order] == 0]
    placed[roots] = local[roots]
    tree_edge = np.full(n_f, -1, dtype=np.int64)
    kids_all = order[depth[order] > 0]
    if len(kids_all):
        tree_edge[kids_all] = _edge_between(graph_edges, n_f, parent[kids_all], kids_all)
    for d in range(1, int(depth.max(initial=0)) + 1):
        kids = order[depth[order] == d]
        if not len(kids):
            continue
        placed[kids], mirrored[kids] = _place_across(
            local, sizes, placed, mirrored, parent[kids], kids, tree_edge[kids], faces2, forward, corner, cols, a, b
        )

    # -- pieces reached through cut edges are placed by them; the rest side by side
    sheet = _link_pieces(
        local, sizes, placed, mirrored, comp_root, links, faces2, forward, corner, cols, a, b, n_f
    )
    _lay_side_by_side(placed, valid, sheet)

    # -- orientation: each sheet counter-clockwise by majority, the odd faces reversed
    for s in np.unique(sheet):
        members = sheet == s
        if mirrored[members].sum() * 2 > members.sum():
            placed[members, :, 0] *= -1
            mirrored[members] = ~mirrored[members]

    # -- one position per vertex
    corner_xy = placed[valid]  # (C, 2), in corner order
    rank = np.empty(n_f, dtype=np.int64)
    rank[order] = np.arange(n_f)
    vid = faces[valid]
    first = np.lexsort((rank[face_ids], vid))
    keep = np.r_[True, vid[first][1:] != vid[first][:-1]]
    home = first[keep]  # corner that places each vertex (vertices in increasing order)
    xy = np.zeros((n_v, 2))
    xy[vid[home]] = corner_xy[home]
    gap = np.linalg.norm(corner_xy - xy[vid], axis=1)
    if (gap > tol).any():
        _refuse_gap(gap, tol, vid, face_ids, home, coords, faces, edges, eids, cut, sheet, two, where, rel_tol)

    # -- final faces counter-clockwise in the plane
    out_faces = _reverse_rows(faces, sizes, mirrored)
    ef = _edges_faces(edges, n_v, out_faces, where)
    _check_overlaps(xy, out_faces, tol, size, where)
    angles, flat_folded = dihedral_angles(coords, out_faces, edges, ef, angle_tol)
    angles = np.where(cut, 0.0, angles)
    flat_folded &= ~cut
    return Unfolding(xy, out_faces, mirrored, sheet, ef, angles, flat_folded, tol, angle_tol)


def _local_areas(local: NDArray, valid: NDArray) -> NDArray:
    x, y = local[..., 0], local[..., 1]
    sizes = valid.sum(axis=1)
    cols = np.arange(local.shape[1])
    nxt = np.where(cols[None, :] + 1 < sizes[:, None], cols[None, :] + 1, 0)
    xn, yn = np.take_along_axis(x, nxt, 1), np.take_along_axis(y, nxt, 1)
    return 0.5 * np.where(valid, x * yn - xn * y, 0.0).sum(axis=1)


def _place_across(local, sizes, placed, mirrored, parents, kids, tree_edges, faces2, forward, corner, cols, a, b):
    """Placements (N, K, 2) and mirror flags (N,) of faces ``kids`` by their edges to placed ``parents``."""
    slot_p = np.where(faces2[tree_edges, 0] == parents, 0, 1)
    slot_c = 1 - slot_p
    cp_, cc_ = corner[tree_edges, slot_p], corner[tree_edges, slot_c]
    # the parent's side runs a -> b at columns (cols, next); the child holds the same two vertices
    pa_col = cols[cp_]
    pb_col = np.where(pa_col + 1 < sizes[parents], pa_col + 1, 0)
    target = np.stack([placed[parents, pa_col], placed[parents, pb_col]], axis=1)
    same_dir = forward[tree_edges, slot_p] == forward[tree_edges, slot_c]
    mirror = mirrored[parents] ^ same_dir
    c_col = cols[cc_]
    c_next = np.where(c_col + 1 < sizes[kids], c_col + 1, 0)
    # child columns holding the parent's a and b
    child_a = np.where(a[cc_] == a[cp_], c_col, c_next)
    child_b = np.where(a[cc_] == a[cp_], c_next, c_col)
    return _place(local, sizes, kids, np.stack([child_a, child_b], 1), target, mirror), mirror


def _link_pieces(local, sizes, placed, mirrored, comp_root, links, faces2, forward, corner, cols, a, b, n_f):
    """Move pieces reached through cut edges into place; returns the sheet of every face (F,)."""
    roots = np.unique(comp_root)
    piece = np.searchsorted(roots, comp_root)
    n_p = len(roots)
    sheet = np.arange(n_p)
    if len(links) == 0:
        return sheet[piece]
    pf0, pf1 = piece[faces2[links, 0]], piece[faces2[links, 1]]
    cross = pf0 != pf1
    links, pf0, pf1 = links[cross], pf0[cross], pf1[cross]
    done = np.zeros(n_p, dtype=bool)
    for start in range(n_p):
        if done[start]:
            continue
        done[start] = True
        sheet[start] = start
        frontier = [start]
        while frontier:
            p = frontier.pop(0)
            for k in np.flatnonzero((pf0 == p) | (pf1 == p)):
                other = int(pf1[k] if pf0[k] == p else pf0[k])
                if done[other]:
                    continue
                e = links[k]
                pface = int(faces2[e, 0] if pf0[k] == p else faces2[e, 1])
                cface = int(faces2[e, 1] if pf0[k] == p else faces2[e, 0])
                # where cface would go, and the rigid map from its current placement
                new, mirror = _place_across(
                    local, sizes, placed, mirrored, np.array([pface]), np.array([cface]), np.array([e]),
                    faces2, forward, corner, cols, a, b,
                )
                members = piece == other
                flip = bool(mirror[0] != mirrored[cface])
                old = placed[cface].copy()
                if flip:
                    old[:, 1] *= -1
                # rigid map old -> new from the face's first side
                o0, o1, n0, n1 = old[0], old[1], new[0, 0], new[0, 1]
                ang = np.arctan2(*(n1 - n0)[::-1]) - np.arctan2(*(o1 - o0)[::-1])
                c, s = np.cos(ang), np.sin(ang)
                rot = np.array([[c, -s], [s, c]])
                pts = placed[members].copy()
                if flip:
                    pts[..., 1] *= -1
                moved = (pts - o0) @ rot.T + n0
                vmask = np.arange(local.shape[1])[None, :] < sizes[members][:, None]
                placed[members] = np.where(vmask[..., None], moved, 0.0)
                mirrored[members] ^= flip
                done[other] = True
                sheet[other] = sheet[p]
                frontier.append(other)
    return sheet[piece]


def _lay_side_by_side(placed: NDArray, valid: NDArray, sheet: NDArray) -> None:
    """Translate sheets after the first to the right of one another, in place."""
    ids = np.unique(sheet)
    if len(ids) < 2:
        return
    lo = np.array([placed[sheet == s][valid[sheet == s]].min(axis=0) for s in ids])
    hi = np.array([placed[sheet == s][valid[sheet == s]].max(axis=0) for s in ids])
    gap = SIDE_GAP * float((hi - lo).max())
    x = hi[0, 0]
    for i, s in enumerate(ids[1:], start=1):
        shift = np.array([x + gap - lo[i, 0], lo[0, 1] - lo[i, 1]])
        m = sheet == s
        placed[m] = np.where(valid[m][..., None], placed[m] + shift, 0.0)
        x = hi[i, 0] + shift[0]


def _reverse_rows(faces: NDArray, sizes: NDArray, flip: NDArray) -> NDArray:
    cols = np.arange(faces.shape[1])[None, :]
    source = np.where(flip[:, None] & (cols < sizes[:, None]), sizes[:, None] - 1 - cols, cols)
    return np.take_along_axis(faces, source, axis=1)


def _edges_faces(edges: NDArray, n_v: int, faces: NDArray, where: str | None) -> NDArray:
    """[left, right] faces of every edge for counter-clockwise ``faces`` (E, 2), -1 where none."""
    face_ids, _, a, _, eids = corner_edges(edges, n_v, faces, where)
    fwd = edges[eids, 0] == a
    out = np.full((len(edges), 2), -1, dtype=np.int64)
    ahead = np.bincount(eids[fwd], minlength=len(edges))
    back = np.bincount(eids[~fwd], minlength=len(edges))
    bad = np.flatnonzero((ahead > 1) | (back > 1))
    if len(bad):
        raise InvalidPattern(
            f"edges {index_list(bad)} run the same way in both of their faces: the sheet folds through itself "
            "there (not orientable)",
            edges=bad,
            where=where,
        )
    out[eids[fwd], 0] = face_ids[fwd]
    out[eids[~fwd], 1] = face_ids[~fwd]
    return out


def dihedral_angles(
    coords: NDArray, faces: NDArray, edges: NDArray, edges_faces: NDArray, angle_tol: float = 1e-9
) -> tuple[NDArray, NDArray]:
    """Fold angles (E,) radians, valley positive, of a folded form, and where they are +-180 deg (E,).

    ``faces`` (F, K) are counter-clockwise in the flat sheet (so their
    right-hand normals in ``coords`` (V, 3) are the sheet's top side);
    ``edges_faces`` (E, 2) [left, right] faces in the flat sheet. The angle
    is ``atan2(-(n_L x n_R) . d, n_L . n_R)`` with ``d`` the unit edge
    direction: positive when the faces turn towards their top sides (valley).
    Edges with fewer than two faces get 0. Where the faces lie on each other
    (within ``angle_tol`` of 180 deg) the sign is noise: ``flat_folded``.
    """
    coords = np.asarray(coords, dtype=np.float64)
    if coords.shape[1] == 2:
        coords = np.column_stack([coords, np.zeros(len(coords))])
    _, normals, _ = face_frames(coords, faces)
    two = (edges_faces >= 0).all(axis=1)
    out = np.zeros(len(edges))
    flat_folded = np.zeros(len(edges), dtype=bool)
    if not two.any():
        return out, flat_folded
    e = np.flatnonzero(two)
    nl, nr = normals[edges_faces[e, 0]], normals[edges_faces[e, 1]]
    d = coords[edges[e, 1]] - coords[edges[e, 0]]
    length = np.linalg.norm(d, axis=1)
    d /= np.where(length > 0, length, 1.0)[:, None]
    sin = -np.einsum("ij,ij->i", np.cross(nl, nr), d)
    cos = np.einsum("ij,ij->i", nl, nr)
    theta = np.arctan2(sin, cos)
    folded_flat = np.abs(np.abs(theta) - np.pi) < angle_tol
    out[e] = theta
    flat_folded[e] = folded_flat
    return out, flat_folded


def _check_overlaps(xy: NDArray, faces: NDArray, tol: float, size: float, where: str | None) -> None:
    """Refuse two faces whose interiors overlap in the plane (snap-rounded overlay)."""
    import shapely

    valid = faces >= 0
    rings = [xy[row[m]] for row, m in zip(faces, valid)]
    polys = np.array([shapely.Polygon(r) for r in rings], dtype=object)
    invalid = np.flatnonzero(~shapely.is_valid(polys))
    if len(invalid):
        raise InvalidPattern(
            f"faces {index_list(invalid)} cross themselves when laid flat", faces=invalid, where=where
        )
    tree = shapely.STRtree(polys)
    i, j = tree.query(polys, predicate="intersects")
    keep = i < j
    i, j = i[keep], j[keep]
    if not len(i):
        return
    grid = 1e-12 * max(1.0, float(np.abs(xy).max()))
    with np.errstate(divide="ignore", invalid="ignore"):
        overlap = shapely.area(shapely.intersection(polys[i], polys[j], grid_size=grid))
    limit = tol * size
    bad = np.flatnonzero(overlap > limit)
    if len(bad):
        k = bad[np.argmax(overlap[bad])]
        f, g = int(i[k]), int(j[k])
        raise InvalidPattern(
            f"the unfolded sheet overlaps itself: faces {f} and {g} cover a common area of {overlap[k]:.3g} "
            f"in the plane ({len(bad)} such pair{'s' if len(bad) > 1 else ''}); a folded form unfolds to one "
            "layer of paper",
            faces=(f, g),
            where=where,
        )


def _refuse_gap(gap, tol, vid, face_ids, home, coords, faces, edges, eids, cut, sheet, two, where, rel_tol) -> None:
    """Name the worst vertex whose faces put it at different points in the plane."""
    k = int(np.argmax(gap))
    v = int(vid[k])
    f = int(face_ids[k])
    home_of = np.full(len(coords), -1, dtype=np.int64)
    home_of[vid[home]] = face_ids[home]
    g = int(home_of[v])
    n_bad = int(len(np.unique(vid[gap > tol])))
    head = (
        f"faces {g} and {f} put vertex {v} at points {gap[k]:.3g} apart in the plane "
        f"(tolerance {tol:.3g}, {rel_tol:g} of the form's size"
        + (f"; {n_bad} vertices like this" if n_bad > 1 else "")
        + ")"
    )
    if sheet[f] != sheet[g]:
        raise InvalidPattern(
            head + f": the two faces are in separate pieces of paper that meet only at vertex {v}; "
            "a vertex shared by separate pieces cannot be unfolded (give each piece its own vertex)",
            faces=(g, f),
            vertices=(v,),
            where=where,
        )
    at_v = np.isin(edges, v).any(axis=1)
    on_cut = bool((at_v & cut & two).any())
    if on_cut:
        raise InvalidPattern(
            head + f": vertex {v} is on a slit (C edges) whose sides move apart when laid flat; FOLD's one vertex "
            "cannot be in two places (give each side of the slit its own vertex)",
            faces=(g, f),
            vertices=(v,),
            where=where,
        )
    # corner angles in 3D: a developable interior vertex sums to 360 deg; name the worst one
    sums = corner_angle_sums(coords, faces)
    on_rim = np.zeros(len(coords), dtype=bool)
    on_rim[edges[cut | ~two].ravel()] = True
    excess = np.where(on_rim, 0.0, np.abs(sums - 2 * np.pi))
    w = int(np.argmax(excess))
    if excess[w] > 1e-6:
        detail = f"interior vertex {w}'s corner angles sum to {np.degrees(sums[w]):.6g} deg, not 360"
        named = (v, w) if w != v else (v,)
    else:
        detail = f"vertex {v}'s corner angles sum to {np.degrees(sums[v]):.6g} deg"
        named = (v,)
    raise InvalidPattern(
        head + f": the folded form is not developable ({detail})",
        faces=(g, f),
        vertices=named,
        where=where,
    )


def corner_angle_sums(coords: NDArray, faces: NDArray) -> NDArray[np.float64]:
    """Sum (V,) of the 3D corner angles of the faces at every vertex, radians."""
    valid = faces >= 0
    idx = np.where(valid, faces, 0)
    sizes = valid.sum(axis=1)
    cols = np.arange(faces.shape[1])
    nxt = np.where(cols[None, :] + 1 < sizes[:, None], cols[None, :] + 1, 0)
    prv = np.where(cols[None, :] > 0, cols[None, :] - 1, sizes[:, None] - 1)
    p = coords[idx]
    u = np.take_along_axis(p, prv[..., None], axis=1) - p
    w = np.take_along_axis(p, nxt[..., None], axis=1) - p
    cos = np.einsum("fkd,fkd->fk", u, w) / np.maximum(np.linalg.norm(u, axis=-1) * np.linalg.norm(w, axis=-1), 1e-300)
    angle = np.arccos(np.clip(cos, -1.0, 1.0))
    return np.bincount(faces[valid], weights=angle[valid], minlength=len(coords))


def mirror(unfolding: Unfolding) -> Unfolding:
    """The same unfolding seen from the other side of the paper.

    x -> -x, every face reversed (so still counter-clockwise), left and right
    faces of every edge swapped, fold angles negated (mountain <-> valley).
    Use it when the form's face orientation names the other side as the top
    (its mountain-valley assignment disagrees with every fold).
    """
    u = unfolding
    xy = u.vertices_coords * np.array([-1.0, 1.0]) + 0.0  # no -0.0
    faces = u.faces_vertices
    sizes = (faces >= 0).sum(axis=1)
    return Unfolding(
        xy,
        _reverse_rows(faces, sizes, np.ones(len(faces), dtype=bool)),
        ~u.faces_reversed,
        u.faces_sheet,
        u.edges_faces[:, ::-1].copy(),
        -u.fold_angles,
        u.flat_folded,
        u.tolerance,
        u.angle_tolerance,
    )
