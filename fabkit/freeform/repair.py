"""Repair an almost-foldable drawing; develop a designed folded state into its crease pattern.

A crease pattern whose coordinates were rounded or drawn by hand is not exactly
rigid-foldable: a quad mesh is over-constrained, and its vertices are a little off
Kawasaki. :func:`repair` folds it slightly (the triangulated sheet, whose diagonals
may bend, by :func:`fabkit.rigid.fold`), moves the folded vertices onto
``G = F = planarity = 0`` with the smallest change of edge lengths
(:func:`fabkit.freeform.solve.closest_isometric`), and unfolds the result
(:func:`develop`, breadth first by :func:`fabkit.unfold.unfold`). Planar quads,
developable, flat-foldable vertices in one folded state: the developed pattern is
exactly flat- and rigid-foldable (Tachi, "Rigid Origami": one static state with
developability, flat-foldability and planarity of panels is enough).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from fabkit.errors import FabkitError, InvalidPattern, index_list
from fabkit.freeform.constraints import System
from fabkit.freeform.mesh import FreeformMesh, build_mesh, refuse_odd_vertices
from fabkit.freeform.solve import TOL, NotConverged, closest_isometric, fold_driver, polish, project, run
from fabkit.model import CreasePattern, FoldedState
from fabkit.rigid.linkage import START_KEY

START_PERCENT = 20.0
"""How far the sheet is folded before it is projected (the crease furthest along at
this share of its target): far enough from the flat state, where the constraints
are singular, for the projection to see the folded geometry; not so far that the
facet diagonals of a triangulated fold bend much (at 50% a 16 x 16 Miura's bend by
24 deg and the projection diverged)."""

KEEP_SHARE = 0.25
"""A crease that keeps less than this share of its start angle through the projection
has stopped folding (a degenerate branch): the start is folded further."""


def align(points: NDArray, reference: NDArray) -> NDArray[np.float64]:
    """``points`` (V, 2) moved rigidly (rotation and translation, no reflection) onto
    ``reference`` (V, 2) in least squares (Kabsch)."""
    p = np.asarray(points, dtype=np.float64)
    q = np.asarray(reference, dtype=np.float64)
    pc, qc = p.mean(axis=0), q.mean(axis=0)
    u, _, vt = np.linalg.svd((p - pc).T @ (q - qc))
    d = np.sign(np.linalg.det(u @ vt)) or 1.0
    rot = u @ np.diag([1.0, d]) @ vt
    return (p - pc) @ rot + qc


def develop(mesh: FreeformMesh, X: NDArray, *, where: str | None = None) -> tuple[CreasePattern, FoldedState]:
    """The crease pattern of a folded state ``X`` (N_v, 3) whose faces are planar,
    aligned rigidly to the mesh's pattern, and the state on it.

    The pattern keeps the original's edges, assignments, target angles and faces;
    only its vertices move. The state's fold angles are the dihedral angles of X.

    Raises:
        InvalidPattern: from the unfolding (faces not planar, the sheet overlaps itself).
    """
    from fabkit.unfold import dihedral_angles, unfold

    cp = mesh.pattern
    X = np.asarray(X, dtype=np.float64).reshape(-1, 3)
    flat = unfold(X, cp.faces_vertices, cp.edges_vertices, cp.boundary_edges, rel_tol=1e-7, where=where)
    xy = align(flat.vertices_coords, cp.vertices_coords)
    # a generator's parameters no longer describe the sheet, nor the drawing's rest state its geometry
    meta = {k: v for k, v in cp.metadata.items() if k not in ("fabkit:pattern", "fabkit:parameters", START_KEY)}
    if "frame_title" in meta:
        meta["frame_title"] = f"{meta['frame_title']} (freeform)"
    developed = cp.with_changes(vertices_coords=xy, metadata=meta)
    angles, _ = dihedral_angles(X, developed.faces_vertices, developed.edges_vertices, developed.edges_faces)
    angles = np.where(developed.boundary_edges, 0.0, angles)
    return developed, FoldedState(developed, X, angles)


@dataclass(frozen=True)
class Repair:
    """Outcome of :func:`repair`.

    Attributes:
        pattern: the repaired crease pattern (same indices as the drawing).
        state: the folded state it was developed from.
        moves: (V,) how far each vertex moved, in the drawing's units.
        residuals: largest |G|, |F|, planarity of the folded state.
    """

    pattern: CreasePattern
    state: FoldedState
    moves: NDArray[np.float64]
    residuals: dict[str, float]

    @property
    def max_move(self) -> float:
        return float(self.moves.max(initial=0.0))

    @property
    def worst_vertex(self) -> int:
        return int(np.argmax(self.moves))


def start_state(mesh: FreeformMesh, percent: float = START_PERCENT, *, try_rigid: bool = True) -> NDArray[np.float64]:
    """A folded state (N_v, 3) at ``percent``, isometric to the drawing (developable).

    :func:`fabkit.rigid.fold` of the pattern itself where it is rigid-foldable (its
    quads stay planar; tried when ``try_rigid``); else of the triangulated pattern,
    whose facet diagonals may bend; where that is blocked too, the flat sheet driven
    by :func:`fabkit.freeform.solve.fold_driver` with only developability imposed.
    """
    from fabkit import rigid

    if try_rigid:
        try:
            return np.array(rigid.fold(mesh.pattern, percent=percent).final.vertices_coords)
        except FabkitError:
            pass
    tri = mesh.triangulated
    try:
        return np.array(rigid.fold(tri, percent=percent).final.vertices_coords)
    except FabkitError:
        system = System(mesh, flat_foldable=False, planar=False)
        X0 = np.column_stack([tri.vertices_coords, np.zeros(tri.num_vertices)])
        rng = np.random.default_rng(0)
        X0[:, 2] = 1e-3 * mesh.size * rng.standard_normal(len(X0))
        X, _ = run(system, X0, fold_driver(system), steps=max(1, int(percent / 2)), max_move=0.1)
        return X


def kept_folding(mesh: FreeformMesh, start: NDArray, end: NDArray, share: float = KEEP_SHARE) -> NDArray[np.int64]:
    """Creases (edge ids) that the projection from ``start`` to ``end`` (N_v, 3) stopped
    folding: turned against their target's sign, or kept less than ``share`` of their
    start angle. Empty when the folding mode survived."""
    from fabkit.freeform.constraints import fold_angles

    target = np.sign(mesh.triangulated.edges_foldAngle[mesh.crease_edges])
    a0, _ = fold_angles(np.asarray(start).reshape(-1, 3), mesh.crease_quads)
    a1, _ = fold_angles(np.asarray(end).reshape(-1, 3), mesh.crease_quads)
    bad = (target != 0) & ((np.sign(a1) != target) | (np.abs(a1) < share * np.abs(a0)))
    return mesh.crease_edges[bad]


def exact_start(
    mesh: FreeformMesh,
    system: System,
    percent: float = START_PERCENT,
    tol: float = TOL,
    where: str | None = None,
    *,
    try_rigid: bool = True,
) -> NDArray[np.float64]:
    """:func:`start_state` moved onto the constraints with the least change of edge
    lengths (:func:`fabkit.freeform.solve.closest_isometric`): (3 N_v,).

    The projection of a drawing far from foldable can land on a degenerate branch
    where a crease no longer folds (it then never folds, and the pattern cannot fold
    from flat along its assignment): then the sheet is folded further and projected
    again (``percent`` times 1.5, 2.25, ... below 80%).

    Raises:
        InvalidPattern: when no projection converges onto a state that keeps folding.
    """
    tries = [percent]
    while tries[-1] * 1.5 < 80.0:
        tries.append(tries[-1] * 1.5)
    message = ""
    for p in tries:
        X0 = start_state(mesh, p, try_rigid=try_rigid)
        try:
            if float(np.abs(system.residual(X0.ravel())).max(initial=0.0)) <= 1e-11:
                return project(system, X0.ravel(), tol)[0]
            x, _ = closest_isometric(system, X0, mesh.triangulated.edges_length, tol=tol)
        except NotConverged as err:
            message = str(err)
            continue
        lost = kept_folding(mesh, X0, x)
        if not len(lost):
            return x
        message = f"creases {index_list(lost)} stop folding"
    shown = ", ".join(f"{t:.3g}" for t in tries)
    raise InvalidPattern(
        f"cannot be made flat- and rigid-foldable from a fold at {shown}%: {message}", where=where
    )


def repair(
    cp: CreasePattern,
    *,
    percent: float = START_PERCENT,
    tol: float = TOL,
    where: str | None = None,
) -> Repair:
    """Make ``cp`` exactly flat- and rigid-foldable with the least change of its shape.

    Args:
        cp: the drawing: creases M/V/U, facet diagonals (if any) F; quads stay quads.
        percent: how far to fold before projecting (0, 100).
        tol: max-norm residual of G, F and planarity in the folded state.
        where: the file, for messages.

    Raises:
        InvalidPattern: vertices with an odd number of creases; a drawing the
            projection cannot reach (naming the residual), or whose repaired
            state does not unfold.
    """
    mesh = build_mesh(cp, where)
    refuse_odd_vertices(mesh, where)
    system = System(mesh)
    # a drawing to repair is not rigid-foldable as drawn: fold its triangulated sheet
    x = exact_start(mesh, system, percent, tol, where, try_rigid=False)
    x = polish(system, x)
    developed, state = develop(mesh, x, where=where)
    moves = np.linalg.norm(developed.vertices_coords - cp.vertices_coords, axis=1)
    return Repair(developed, state, moves, system.families(system.residual(x)))
