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

from fabkit.errors import FabkitError, InvalidPattern
from fabkit.freeform.constraints import System
from fabkit.freeform.mesh import FreeformMesh, build_mesh, refuse_odd_vertices
from fabkit.freeform.solve import NotConverged, closest_isometric, fold_driver, project, run
from fabkit.model import CreasePattern, FoldedState

START_PERCENT = 50.0
"""How far the sheet is folded before it is projected (the crease furthest along at
this share of its target): far enough from the flat state, where the constraints
are singular, for the projection to see the folded geometry."""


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
    developed = cp.with_changes(vertices_coords=xy)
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
        start_percent: how far the sheet was folded before projection.
    """

    pattern: CreasePattern
    state: FoldedState
    moves: NDArray[np.float64]
    residuals: dict[str, float]
    start_percent: float

    @property
    def max_move(self) -> float:
        return float(self.moves.max(initial=0.0))

    @property
    def worst_vertex(self) -> int:
        return int(np.argmax(self.moves))


def start_state(mesh: FreeformMesh, percent: float = START_PERCENT) -> NDArray[np.float64]:
    """A folded state (N_v, 3) of the triangulated sheet at ``percent``: isometric to the
    drawing (developable), its facet diagonals free to bend.

    :func:`fabkit.rigid.fold` of the triangulated pattern; where that is blocked, the
    flat sheet driven by :func:`fabkit.freeform.solve.fold_driver` with only
    developability imposed.
    """
    from fabkit import rigid

    tri = mesh.triangulated
    try:
        motion = rigid.fold(tri, percent=percent)
        return np.array(motion.final.vertices_coords)
    except FabkitError:
        system = System(mesh, flat_foldable=False, planar=False)
        X0 = np.column_stack([tri.vertices_coords, np.zeros(tri.num_vertices)])
        rng = np.random.default_rng(0)
        X0[:, 2] = 1e-3 * mesh.size * rng.standard_normal(len(X0))
        X, _ = run(system, X0, fold_driver(system), steps=int(percent / 2), max_move=0.01)
        return X


def repair(
    cp: CreasePattern,
    *,
    percent: float = START_PERCENT,
    tol: float = 1e-13,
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
    X0 = start_state(mesh, percent)
    tri = mesh.triangulated
    try:
        x, _ = closest_isometric(system, X0, tri.edges_length, tol=tol)
    except NotConverged as err:
        raise InvalidPattern(
            f"cannot be made rigid-foldable from a fold at {percent:g}%: {err}", where=where
        ) from None
    x, _, _ = project(system, x, tol)
    developed, state = develop(mesh, x, where=where)
    moves = np.linalg.norm(developed.vertices_coords - cp.vertices_coords, axis=1)
    return Repair(developed, state, moves, system.families(system.residual(x)), percent)
