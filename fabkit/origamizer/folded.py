"""Folded form of an origamized sheet: faces at their 3D places, tucks behind the surface.

Face copies go exactly onto their surface faces. Every edge-tucking molecule folds
flat (axis +pi) onto its tuck proxy: the half-plane through the surface edge that
bisects the back-side angle between its two faces; the half trapezoid there is an
exact isometric copy. The vertex-tucking molecule's inner vertices (ridge nodes) start
behind the vertex at their distance from the corners and are relaxed toward the
sheet's lengths (the corner and axis points held): this part is approximate, its
largest relative length error is reported (``vertex_molecule_strain``); the tuck
proxies and crimps of Tachi's vertex tucks are not modelled.

:func:`penetrations` counts tuck segments that cross a surface face (and tuck points
in front of a face at their own vertex).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from fabkit.model import FoldedState
from fabkit.origamizer.crease_pattern import KIND_EDGE, KIND_FACE, KIND_VERTEX, Sheet, surface_fold_angles
from fabkit.origamizer.layout import Layout
from fabkit.origamizer.mesh import Surface


def vertex_normals(surface: Surface, face_normals: NDArray) -> NDArray:
    """Area-agnostic mean of the incident face normals (V, 3), unit."""
    n = np.zeros((surface.num_vertices, 3))
    for f, face in enumerate(surface.faces):
        n[list(face)] += face_normals[f]
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)


def tuck_directions(surface: Surface, he, face_normals: NDArray) -> NDArray:
    """Unit direction (E, 3) behind each interior edge that bisects its back-side angle, normal to the edge."""
    x = surface.vertices
    out = np.zeros((len(he.edges), 3))
    h = np.flatnonzero(he.twin >= 0)
    e = he.edge[h]
    d = x[he.edges[e, 1]] - x[he.edges[e, 0]]
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    b = -(face_normals[he.face[h]] + face_normals[he.face[he.twin[h]]])
    b -= np.einsum("ij,ij->i", b, d)[:, None] * d
    length = np.linalg.norm(b, axis=1, keepdims=True)
    # faces folded flat onto each other (back angle 0 or 2 pi): fall back to -normal of one face
    fallback = -face_normals[he.face[h]]
    b = np.where(length > 1e-9, b / np.maximum(length, 1e-300), fallback)
    out[e] = b
    return out


def fold(surface: Surface, lay: Layout, sheet: Sheet, *, iterations: int = 200) -> tuple[FoldedState, dict]:
    """The folded state of ``sheet`` and a report (``vertex_molecule_strain``, ``penetrating_segments``)."""
    he = surface.halfedges()
    rings = lay.rings
    cp = sheet.cp
    x = surface.vertices
    _, normals = surface_fold_angles(surface, he)
    tuck = tuck_directions(surface, he, normals)
    vnorm = vertex_normals(surface, normals)
    pos = np.zeros((cp.num_vertices, 3))
    fixed = np.zeros(cp.num_vertices, dtype=bool)
    role, anchor = sheet.vertex_role, sheet.vertex_anchor
    corner = role == "corner"
    pos[corner] = x[anchor[corner]]
    fixed[corner] = True
    for v in np.flatnonzero(role == "axis"):
        i, e = int(anchor[v]), int(sheet.edge_of_axis_point[v])
        a, b = he.edges[e]
        var = rings.edge_var[e]
        j = int(b if i == a else a)
        th = float(lay.theta[var]) * (1.0 if i == a else -1.0)
        w = float(lay.w[var] if i == a else lay.w_far[var])
        ed = (x[j] - x[i]) / np.linalg.norm(x[j] - x[i])
        pos[v] = x[i] + 0.5 * w * (-np.sin(0.5 * th) * ed + np.cos(0.5 * th) * tuck[e])
        fixed[v] = True
    # inner vertex-molecule points: start behind the vertex at their distance from a corner copy
    inner = np.flatnonzero(~fixed)
    edges = cp.edges_vertices
    ef = cp.edges_faces
    kinds = np.where(ef >= 0, sheet.faces_kind[np.maximum(ef, 0)], -1)
    in_vertex_piece = (kinds == KIND_VERTEX).any(axis=1)
    rest = np.linalg.norm(cp.vertices_coords[edges[:, 1]] - cp.vertices_coords[edges[:, 0]], axis=1)
    radius = np.zeros(cp.num_vertices)
    count = np.zeros(cp.num_vertices)
    for (a, b), L in zip(edges[in_vertex_piece], rest[in_vertex_piece]):
        for p, q in ((a, b), (b, a)):
            if not fixed[p] and role[q] == "corner":
                radius[p] += L
                count[p] += 1
    radius = np.where(count > 0, radius / np.maximum(count, 1), 0.0)
    pos[inner] = x[anchor[inner]] - radius[inner, None] * vnorm[anchor[inner]]
    use = in_vertex_piece
    ea, eb, L = edges[use, 0], edges[use, 1], rest[use]
    def worst_strain(p: NDArray) -> float:
        d = p[eb] - p[ea]
        return float((np.abs(np.linalg.norm(d, axis=1) - L) / np.maximum(L, 1e-300)).max(initial=0.0))

    best = (worst_strain(pos), pos.copy())
    for _ in range(iterations if len(inner) else 0):
        d = pos[eb] - pos[ea]
        length = np.maximum(np.linalg.norm(d, axis=1), 1e-300)
        corr = ((length - L) / length)[:, None] * d * 0.5
        delta = np.zeros_like(pos)
        np.add.at(delta, ea, corr)
        np.add.at(delta, eb, -corr)
        deg = np.bincount(np.concatenate([ea, eb]), minlength=cp.num_vertices)[:, None]
        step = delta / np.maximum(deg, 1)
        step[fixed] = 0.0
        pos += step
        now = worst_strain(pos)
        if now < best[0]:
            best = (now, pos.copy())
    pos = best[1]
    d = pos[eb] - pos[ea]
    strain = np.abs(np.linalg.norm(d, axis=1) - L) / np.maximum(L, 1e-300)
    angles = folded_angles(cp, pos)
    state = FoldedState(cp, pos, angles, 100.0)
    report = {
        "vertex_molecule_strain": float(strain.max(initial=0.0)),
        "face_copy_error": face_copy_error(surface, sheet, pos),
        "edge_tuck_strain": piece_strain(cp, pos, sheet.faces_kind == KIND_EDGE),
    }
    report.update(penetrations(surface, sheet, pos, normals))
    return state, report


def piece_strain(cp, pos: NDArray, which: NDArray) -> float:
    """Largest relative change of a side length of the chosen CP faces, flat vs folded."""
    worst = 0.0
    flat = cp.vertices_coords
    faces = cp.faces_list
    for f in np.flatnonzero(which):
        face = faces[f]
        a, b = np.array(face), np.roll(face, -1)
        L = np.linalg.norm(flat[b] - flat[a], axis=1)
        l3 = np.linalg.norm(pos[b] - pos[a], axis=1)
        worst = max(worst, float((np.abs(l3 - L) / np.maximum(L, 1e-300)).max()))
    return worst


def face_copy_error(surface: Surface, sheet: Sheet, pos: NDArray) -> float:
    """Largest distance between a folded face copy's vertex and its surface vertex."""
    worst = 0.0
    for f, copy in enumerate(sheet.face_copies):
        worst = max(worst, float(np.abs(pos[copy] - surface.vertices[list(surface.faces[f])]).max()))
    return worst


def folded_angles(cp, pos: NDArray) -> NDArray:
    """Signed fold angles (E,) of a folded sheet, valley positive; flat folds take the sign of the target."""
    normals = np.zeros((cp.num_faces, 3))
    for f, face in enumerate(cp.faces_list):
        p = pos[face]
        n = np.cross(p, np.roll(p, -1, axis=0)).sum(axis=0)
        normals[f] = n / max(np.linalg.norm(n), 1e-300)
    ef = cp.edges_faces
    out = np.zeros(cp.num_edges)
    both = (ef >= 0).all(axis=1)
    a, b = cp.edges_vertices[both, 0], cp.edges_vertices[both, 1]
    ed = pos[b] - pos[a]
    ed /= np.maximum(np.linalg.norm(ed, axis=1, keepdims=True), 1e-300)
    nl, nr = normals[ef[both, 0]], normals[ef[both, 1]]
    ang = -np.arctan2(np.einsum("ij,ij->i", np.cross(nl, nr), ed), np.einsum("ij,ij->i", nl, nr))
    target = cp.edges_foldAngle[both]
    flat = np.abs(np.abs(ang) - np.pi) < 1e-6
    ang = np.where(flat, np.sign(target) * np.pi, ang)
    out[both] = ang
    return out


def _segment_hits(p0: NDArray, p1: NDArray, tri: NDArray, eps: float) -> NDArray:
    """(S, T) bool: segment s crosses triangle t strictly inside both (Moller-Trumbore)."""
    d = p1 - p0
    e1 = tri[:, 1] - tri[:, 0]
    e2 = tri[:, 2] - tri[:, 0]
    h = np.cross(d[:, None, :], e2[None, :, :])
    det = np.einsum("tk,stk->st", e1, h)
    ok = np.abs(det) > 1e-14
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = p0[:, None, :] - tri[None, :, 0]
    u = np.einsum("stk,stk->st", s, h) * inv
    q = np.cross(s, e1[None, :, :])
    v = np.einsum("sk,stk->st", d, q) * inv
    t = np.einsum("tk,stk->st", e2, q) * inv
    return ok & (u > eps) & (v > eps) & (u + v < 1 - eps) & (t > eps) & (t < 1 - eps)


def penetrations(surface: Surface, sheet: Sheet, pos: NDArray, normals: NDArray, *, max_pairs: int = 5e7) -> dict:
    """Tuck segments crossing a surface face, and tuck points in front of a face at their own vertex."""
    cp = sheet.cp
    ef = cp.edges_faces
    kinds = np.where(ef >= 0, sheet.faces_kind[np.maximum(ef, 0)], KIND_FACE)
    tuck_edge = (kinds != KIND_FACE).all(axis=1)
    segs = cp.edges_vertices[tuck_edge]
    tris = []
    for face in surface.faces:
        for k in range(1, len(face) - 1):
            tris.append((face[0], face[k], face[k + 1]))
    tri_v = np.asarray(tris)
    tri = surface.vertices[tri_v]
    scale = float(np.ptp(surface.vertices, axis=0).max())
    checked = len(segs) * len(tri) <= max_pairs
    crossing = 0
    if checked and len(segs):
        for start in range(0, len(segs), max(1, int(2e6 // max(len(tri), 1)))):
            s = segs[start: start + max(1, int(2e6 // max(len(tri), 1)))]
            hits = _segment_hits(pos[s[:, 0]], pos[s[:, 1]], tri, 1e-9)
            # a hit on a triangle at the segment's own vertex is a touch, not a crossing
            own = sheet.vertex_anchor[s]
            touch = (tri_v[None, :, :, None] == own[:, None, None, :]).any(axis=(2, 3))
            crossing += int((hits & ~touch).any(axis=1).sum())
    tuck_pts = np.flatnonzero(sheet.vertex_role != "corner")
    faces_of: list[list[int]] = [[] for _ in range(surface.num_vertices)]
    for f, face in enumerate(surface.faces):
        for v in face:
            faces_of[v].append(f)
    front = 0
    for p in tuck_pts:
        v = sheet.vertex_anchor[p]
        ahead = normals[faces_of[v]] @ (pos[p] - surface.vertices[v])
        front += bool(len(ahead)) and float(ahead.max()) > 1e-9 * scale
    return {"penetrating_segments": crossing, "tuck_points_in_front": int(front), "penetration_checked": bool(checked)}
