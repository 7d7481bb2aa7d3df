"""Several sheets in one crease pattern: split into connected sheets, fold each, assemble.

A page of examples, or a kirigami pattern cut into pieces, holds several sheets:
groups of faces connected through shared hinges (non-boundary edges) and seams.
Pieces that touch only at a vertex, or along a cut (``C``) or boundary edge, are
different sheets. Each sheet folds on its own (its own percent: the crease furthest
along *in that sheet* reaches P%), and stays where it was drawn: one face of it, its
*base face*, keeps its flat position.

The folded states share the source pattern's vertex indices, so a vertex where
sheets touch has one position: each sheet's base face is chosen among those holding
the most such shared vertices (then nearest the sheet's centre), which keeps them in
place when each sheet holds them on one face (two pieces across a cut, a corner
where two pieces meet); where the sheets still fold a shared vertex to different
places, the fold is refused, naming it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
import scipy.sparse as sp

from fabkit.model import INDEXED_KEYS, CreasePattern
from fabkit.rigid.linkage import SEAM_KEY, SOURCE_KEY, START_KEY, _seams

SHARED_TOLERANCE = 1e-9
"""Largest distance, relative to the pattern's size, between the places two sheets
give a vertex they share."""


@dataclass(frozen=True, eq=False)
class Sheet:
    """One connected sheet of a crease pattern.

    Attributes:
        number: 1-based, in the order of the sheets' smallest face.
        count: how many sheets the pattern holds.
        faces: (f,) source faces, ascending.
        vertices: (v,) source vertices of those faces, ascending.
        edges: (e,) source edges on those faces' sides, ascending.
        crease_pattern: the sheet alone; its vertex ``i`` is ``vertices[i]`` (edges,
            faces likewise), metadata ``fabkit:sheet_source`` maps them back.
    """

    number: int
    count: int
    faces: NDArray[np.int64]
    vertices: NDArray[np.int64]
    edges: NDArray[np.int64]
    crease_pattern: CreasePattern

    @property
    def name(self) -> str:
        """``sheet 2 of 3 (faces 14-27)`` for messages."""
        return f"sheet {self.number} of {self.count} (faces {index_ranges(self.faces)})"


def index_ranges(indices: NDArray, limit: int = 6) -> str:
    """``0-13`` or ``0-5, 9, 12-14`` (at most ``limit`` runs, then ``...``)."""
    idx = np.unique(np.asarray(indices, dtype=np.int64))
    if len(idx) == 0:
        return "none"
    breaks = np.flatnonzero(np.diff(idx) != 1)
    starts = np.r_[idx[0], idx[breaks + 1]]
    stops = np.r_[idx[breaks], idx[-1]]
    runs = [f"{a}" if a == b else f"{a}-{b}" for a, b in zip(starts.tolist(), stops.tolist())]
    more = len(runs) - limit
    return ", ".join(runs[:limit]) + (f", ... (+{more} runs)" if more > 0 else "")


def sheet_labels(cp: CreasePattern) -> tuple[NDArray[np.int64], int]:
    """Sheet of every face (F,), numbered by smallest face, and the number of sheets.

    Faces are joined across non-boundary edges (hinges: creases and facet edges)
    and across seams (``fabkit:seams``), not across cuts, boundary edges or vertices.
    """
    n_f = cp.num_faces
    if n_f == 0:
        return np.zeros(0, dtype=np.int64), 0
    ef = cp.edges_faces
    hinge = ~cp.boundary_edges & (ef >= 0).all(axis=1)
    pairs = _seams(cp)[0]
    a = np.r_[ef[hinge, 0], ef[pairs[:, 0]].max(axis=1)]
    b = np.r_[ef[hinge, 1], ef[pairs[:, 1]].max(axis=1)]
    graph = sp.coo_matrix((np.ones(len(a)), (a, b)), shape=(n_f, n_f))
    count, labels = sp.csgraph.connected_components(graph, directed=False)
    # number the sheets by their smallest face
    first = np.full(count, n_f, dtype=np.int64)
    np.minimum.at(first, labels, np.arange(n_f))
    rank = np.empty(count, dtype=np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(count)
    return rank[labels], int(count)


def split_sheets(cp: CreasePattern) -> tuple[Sheet, ...]:
    """The connected sheets of ``cp``, each as a crease pattern of its own."""
    labels, count = sheet_labels(cp)
    order = np.argsort(labels, kind="stable")
    bounds = np.searchsorted(labels[order], np.arange(count + 1))
    return tuple(
        _sheet(cp, np.sort(order[bounds[k] : bounds[k + 1]]), k + 1, count) for k in range(count)
    )


def _sheet(cp: CreasePattern, faces: NDArray[np.int64], number: int, count: int) -> Sheet:
    fv = cp.faces_vertices[faces]
    width = int(cp.faces_sizes[faces].max())
    fv = fv[:, :width]
    valid = fv >= 0
    vertices = np.unique(fv[valid])
    edges = np.unique(cp.faces_edges[faces][:, :width][valid])
    local_v = np.full(cp.num_vertices, -1, dtype=np.int64)
    local_v[vertices] = np.arange(len(vertices))
    local_e = np.full(cp.num_edges, -1, dtype=np.int64)
    local_e[edges] = np.arange(len(edges))
    meta = {
        k: v
        for k, v in cp.metadata.items()
        if k not in (SEAM_KEY, START_KEY, SOURCE_KEY) and k not in INDEXED_KEYS
        and not k.startswith(("faces_", "edges_", "vertices_"))
    }
    if START_KEY in cp.metadata:
        meta[START_KEY] = np.asarray(cp.metadata[START_KEY], dtype=np.float64)[edges].tolist()
    pairs = _seams(cp)[0]
    if len(pairs):
        mine = np.flatnonzero(np.isin(pairs[:, 0], edges))
        if len(mine):
            spec = cp.metadata[SEAM_KEY]
            seams = {"edges": local_e[pairs[mine]].tolist()}
            if spec.get("foldAngle") is not None:
                seams["foldAngle"] = np.asarray(spec["foldAngle"], dtype=np.float64)[mine].tolist()
            if spec.get("assignment") is not None:
                seams["assignment"] = "".join(str(spec["assignment"])[i] for i in mine)
            meta[SEAM_KEY] = seams
    source = {"vertices": vertices, "edges": edges, "faces": faces}
    for a in source.values():
        a.flags.writeable = False
    meta[SOURCE_KEY] = source
    sub = CreasePattern(
        cp.vertices_coords[vertices],
        local_v[cp.edges_vertices[edges]],
        cp.edges_assignment[edges],
        cp.edges_foldAngle[edges],
        np.where(valid, local_v[np.where(valid, fv, 0)], -1),
        frame_unit=cp.frame_unit,
        metadata=meta,
    )
    return Sheet(number, count, faces, vertices, edges, sub)


def shared_vertices(cp: CreasePattern, sheets: tuple[Sheet, ...]) -> NDArray[np.bool_]:
    """Vertices (V,) of more than one sheet (pieces touching at a vertex or along a cut)."""
    counts = np.zeros(cp.num_vertices, dtype=np.int64)
    for s in sheets:
        counts[s.vertices] += 1
    return counts > 1


def base_face(sheet: Sheet, shared: NDArray[np.bool_]) -> int:
    """The sheet's face (local index) that keeps its flat position.

    The face nearest the sheet's centre (as for one sheet,
    :func:`fabkit.rigid.positions.root_face`), unless the sheet shares vertices
    with others: then among the faces holding most of them, the one nearest the
    centre.
    """
    from fabkit.rigid.positions import root_face

    cp = sheet.crease_pattern
    mine = shared[sheet.vertices]
    if not mine.any():
        return root_face(cp)
    fv = cp.faces_vertices
    held = np.where(fv >= 0, mine[np.where(fv >= 0, fv, 0)], False).sum(axis=1)
    candidates = np.flatnonzero(held == held.max())
    valid = fv[candidates] >= 0
    xy = cp.vertices_coords[np.where(valid, fv[candidates], 0)]
    centroid = (xy * valid[..., None]).sum(axis=1) / valid.sum(axis=1)[:, None]
    centre = cp.bounds.mean(axis=0)
    return int(candidates[np.argmin(np.linalg.norm(centroid - centre, axis=1))])
