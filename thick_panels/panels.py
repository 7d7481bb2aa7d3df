"""The hinge model: panels of a crease pattern and their rigid placements.

The crease pattern is the zero-thickness hinge layer. A *panel* is a region
bounded by creases (``M V U``), cuts and the boundary: faces that share a facet
(``F``) or join (``J``) edge belong to one panel. Each panel is one planar rigid
body over the motion; its placement in a folded state is the rigid transform
of its flat vertices onto their folded positions (Kabsch fit, exact when the
faces move isometrically).
"""

from __future__ import annotations

import contextlib
import contextvars
from dataclasses import dataclass
from typing import Iterator

import numpy as np
from numpy.typing import NDArray

from fabkit.errors import InvalidPattern, index_list
from fabkit.model import CreasePattern, FoldedState

MERGED_ASSIGNMENTS = ("F", "J")
"""Edges across which faces are one panel."""

RIGID_TOLERANCE = 1e-6
"""Largest residual of a panel's rigid fit, relative to the panel's size."""

PANEL_TOLERANCE_MM = 0.1
"""Default ``--panel-tol``: the largest residual (mm) of a panel's rigid fit that a state from
the compliant solver may leave (its panels are then placed by their best rigid fit)."""

_PANEL_TOL: contextvars.ContextVar[float | None] = contextvars.ContextVar("panel_tolerance_mm", default=None)


@contextlib.contextmanager
def panel_tolerance(mm: float) -> Iterator[None]:
    """Within the block, panel placements accept rigid-fit residuals up to ``mm`` (absolute)."""
    token = _PANEL_TOL.set(float(mm))
    try:
        yield
    finally:
        _PANEL_TOL.reset(token)


@dataclass(frozen=True, eq=False)
class PanelOutline:
    """One panel of the flat sheet.

    Attributes:
        index: panel number.
        faces: (f,) crease-pattern faces merged into it.
        vertices: (n,) crease-pattern vertices of its outline, counter-clockwise.
        edges: (n,) crease-pattern edge of each side (side i from vertex i to i+1).
        polygon: (n, 2) flat coordinates of the outline, mm.
    """

    index: int
    faces: NDArray[np.int64]
    vertices: NDArray[np.int64]
    edges: NDArray[np.int64]
    polygon: NDArray[np.float64]

    @property
    def label(self) -> str:
        return panel_label(self.index)


def panel_label(index: int) -> str:
    """``P012`` for panel 12."""
    return f"P{index:03d}"


def face_panels(cp: CreasePattern) -> NDArray[np.int64]:
    """Panel index (F,) of every face: connected components across F/J edges."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    ef = cp.edges_faces
    merge = np.isin(cp.edges_assignment, MERGED_ASSIGNMENTS) & (ef >= 0).all(axis=1)
    a, b = ef[merge, 0], ef[merge, 1]
    n = cp.num_faces
    graph = coo_matrix((np.ones(len(a)), (a, b)), shape=(n, n))
    return connected_components(graph, directed=False)[1].astype(np.int64)


def extract_panels(cp: CreasePattern) -> tuple[PanelOutline, ...]:
    """The panels of a crease pattern, each with its counter-clockwise outline.

    Raises:
        InvalidPattern: a panel whose outline is not one simple loop (a panel
            with a hole, or faces that touch only at a vertex).
    """
    labels = face_panels(cp)
    face_ids = np.repeat(np.arange(cp.num_faces), cp.faces_sizes)
    valid = cp.faces_vertices >= 0
    starts = cp.faces_vertices[valid]
    sizes = cp.faces_sizes
    cols = np.arange(cp.faces_vertices.shape[1])
    nxt_cols = np.where(cols[None, :] + 1 < sizes[:, None], cols[None, :] + 1, 0)
    ends = np.take_along_axis(cp.faces_vertices, nxt_cols, axis=1)[valid]
    edges = cp.faces_edges[valid]
    panel_of = labels[face_ids]
    ef = cp.edges_faces
    inner = np.isin(cp.edges_assignment, MERGED_ASSIGNMENTS) & (ef >= 0).all(axis=1)
    inner &= labels[np.maximum(ef[:, 0], 0)] == labels[np.maximum(ef[:, 1], 0)]
    keep = ~inner[edges]
    order = np.argsort(panel_of[keep], kind="stable")
    s, e, g, p = starts[keep][order], ends[keep][order], edges[keep][order], panel_of[keep][order]
    bounds = np.searchsorted(p, np.arange(labels.max() + 2))
    panels = []
    for k in range(labels.max() + 1):
        lo, hi = bounds[k], bounds[k + 1]
        loop_v, loop_e = _chain(s[lo:hi], e[lo:hi], g[lo:hi], k)
        panels.append(
            PanelOutline(
                k,
                _ro(np.flatnonzero(labels == k)),
                _ro(loop_v),
                _ro(loop_e),
                _ro(cp.vertices_coords[loop_v].astype(np.float64)),
            )
        )
    return tuple(panels)


def _chain(starts: NDArray, ends: NDArray, edges: NDArray, panel: int) -> tuple[NDArray, NDArray]:
    """Order a panel's boundary half-edges into one loop."""
    following = {}
    for i, v in enumerate(starts.tolist()):
        if v in following:
            raise InvalidPattern(
                f"panel {panel_label(panel)} touches itself at vertex {v}: its outline is not a simple loop",
                vertices=(v,),
            )
        following[v] = i
    loop = [0]
    while True:
        j = following.get(int(ends[loop[-1]]))
        if j is None:  # pragma: no cover - faces are closed loops
            raise InvalidPattern(f"panel {panel_label(panel)} has an open outline")
        if j == 0:
            break
        loop.append(j)
        if len(loop) > len(starts):  # pragma: no cover
            raise InvalidPattern(f"panel {panel_label(panel)} has a tangled outline")
    if len(loop) != len(starts):
        raise InvalidPattern(
            f"panel {panel_label(panel)} has a hole or several outlines "
            f"({len(starts) - len(loop)} boundary sides not on its outer loop)",
            edges=edges[np.setdiff1d(np.arange(len(starts)), loop)],
        )
    idx = np.asarray(loop)
    return starts[idx].astype(np.int64), edges[idx].astype(np.int64)


def _ro(a: NDArray) -> NDArray:
    a = np.ascontiguousarray(a)
    a.flags.writeable = False
    return a


# --------------------------------------------------------------- placement
def panel_transforms(
    panels: tuple[PanelOutline, ...], state: FoldedState, *, tolerance: float = RIGID_TOLERANCE,
    return_residuals: bool = False,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Rigid transforms of panels from the flat sheet (z = 0) to a folded state.

    A least-squares rigid fit (Kabsch) of each panel's flat outline vertices
    onto their folded positions, batched over panels.

    Returns:
        ``(rotations (P, 3, 3), translations (P, 3))``: folded = R @ flat + t.

    Raises:
        InvalidPattern: a panel that does not move rigidly in ``state`` (its
            residual, relative to its size, exceeds ``tolerance``, and, inside
            :func:`panel_tolerance`, exceeds that many mm), naming the worst panel.

    With ``return_residuals`` also the residuals (P,) mm.
    """
    sizes = np.array([len(p.vertices) for p in panels])
    k = int(sizes.max())
    idx = np.zeros((len(panels), k), dtype=np.int64)
    mask = np.arange(k)[None, :] < sizes[:, None]
    idx[mask] = np.concatenate([p.vertices for p in panels])
    flat2 = state.crease_pattern.vertices_coords[idx]
    flat = np.concatenate([flat2, np.zeros(flat2.shape[:2] + (1,))], axis=2)
    folded = state.vertices_coords[idx]
    w = mask[..., None].astype(np.float64)
    n = sizes[:, None].astype(np.float64)
    cf = (flat * w).sum(axis=1) / n
    cm = (folded * w).sum(axis=1) / n
    a = (flat - cf[:, None]) * w
    b = (folded - cm[:, None]) * w
    h = np.einsum("pki,pkj->pij", a, b)
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(np.einsum("pij,pjk->pik", u, vt)))
    d = np.where(d == 0, 1.0, d)
    fix = np.ones((len(panels), 3))
    fix[:, 2] = d
    rot = np.einsum("pji,pj,pkj->pik", vt, fix, u)  # R = V diag(1,1,d) U^T
    trans = cm - np.einsum("pij,pj->pi", rot, cf)
    moved = np.einsum("pij,pkj->pki", rot, flat) + trans[:, None]
    residual = (np.linalg.norm(moved - folded, axis=2) * mask).max(axis=1)
    extent = np.linalg.norm(a, axis=2).max(axis=1)
    absolute = _PANEL_TOL.get()
    limit = tolerance * np.maximum(extent, 1e-300)
    if absolute is not None:
        limit = np.maximum(limit, absolute)
    bad = np.flatnonzero(residual > limit)
    if len(bad):
        i = int(bad[np.argmax(residual[bad])])
        raise InvalidPattern(
            f"panels {index_list([panels[j].index for j in bad])} do not move rigidly "
            + (f"at {state.percent:g}% " if state.percent is not None and np.isfinite(state.percent) else "")
            + f"(panel {panels[i].label}: residual {residual[i]:.3g} mm on a panel of radius {extent[i]:.3g} mm"
            + (f", --panel-tol {absolute:g} mm" if absolute is not None else "")
            + "); fold with rigid facets"
            + (", or allow more with --panel-tol" if absolute is not None else ""),
            faces=panels[i].faces,
        )
    if return_residuals:
        return rot, trans, residual  # type: ignore[return-value]
    return rot, trans


def panel_residuals(panels: tuple[PanelOutline, ...], state: FoldedState) -> NDArray[np.float64]:
    """Worst distance (P,) mm between each panel's folded vertices and its best rigid placement."""
    token = _PANEL_TOL.set(np.inf)
    try:
        return panel_transforms(panels, state, return_residuals=True)[2]  # type: ignore[misc]
    finally:
        _PANEL_TOL.reset(token)
