"""Freeform design in one call: start folded, drive, develop (what ``fabkit freeform`` runs).

:func:`design` folds the pattern slightly and makes it exact (the repair of
:mod:`fabkit.freeform.repair`), then drives the folded vertices by constrained steps
toward a target surface and/or dragged points, and develops the final folded state
into its crease pattern. Every accepted step keeps ``G``, ``F`` and planarity to
``tol``; :attr:`Design.worst_step_residual` is the largest residual over all steps.
The developed pattern carries the designed fold angles as its rest state
(``fabkit:start_foldAngle``): ``fabkit fold`` of the output folds on from the design.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from fabkit.errors import InputError, InvalidPattern
from fabkit.freeform.bounds import sign_bounds
from fabkit.freeform.constraints import System
from fabkit.freeform.mesh import build_mesh, refuse_odd_vertices
from fabkit.freeform.repair import START_PERCENT, develop, exact_start
from fabkit.freeform.collapse import collapse_degenerate
from fabkit.freeform.solve import MAX_MOVE, TOL, NotConverged, StepLog, drag_driver, polish, project, run, sum_drivers
from fabkit.freeform.targets import Surface, parse_surface, surface_driver, surface_energy
from fabkit.model import CreasePattern, FoldedState, fold_percent
from fabkit.rigid.linkage import START_KEY


DEGENERATE_AREA = 1e-6
"""A triangle whose folded area falls below this share of the squared mean edge length
is degenerate: the design stops and collapses its shortest edge (keeping Maekawa)."""


@dataclass(frozen=True)
class Design:
    """Outcome of :func:`design`.

    Attributes:
        pattern: the developed crease pattern (indices of the input).
        state: the designed folded state on it.
        residuals: largest |G|, |F|, planarity (and options) of the final state.
        worst_step_residual: largest residual max-norm over every accepted step.
        moves: (V,) how far each vertex of the pattern moved from the input's.
        distances: (k,) distance of each attracted vertex to the target (empty without one).
        log: the steps (:class:`fabkit.freeform.solve.StepLog`).
        seconds: wall time.
        vertex_map: (V_in,) each input vertex's id in ``pattern`` (the identity unless
            edges were collapsed).
        collapsed: the edges ``(a, b)`` collapsed (:mod:`fabkit.freeform.collapse`), in
            the ids of the triangulated pattern they were collapsed in; a collapse turns
            ``pattern`` into the triangulated sheet.
    """

    pattern: CreasePattern
    state: FoldedState
    residuals: dict[str, float]
    worst_step_residual: float
    moves: NDArray[np.float64]
    distances: NDArray[np.float64]
    log: StepLog = field(default_factory=StepLog)
    seconds: float = 0.0
    vertex_map: NDArray[np.int64] | None = None
    collapsed: tuple[tuple[int, int], ...] = ()

    @property
    def max_move(self) -> float:
        return float(self.moves.max(initial=0.0))

    @property
    def rms_distance(self) -> float | None:
        return float(np.sqrt(np.mean(self.distances**2))) if len(self.distances) else None

    @property
    def max_distance(self) -> float | None:
        """Largest vertex-to-surface distance (the vertices' side of the Hausdorff distance)."""
        return float(self.distances.max()) if len(self.distances) else None


def parse_drag(text: str, n_vertices: int) -> tuple[int, NDArray[np.float64]]:
    """``V:x,y,z`` as (vertex, point (3,)); raises InputError naming the problem."""
    head, sep, rest = text.partition(":")
    try:
        v = int(head)
        p = np.array([float(t) for t in rest.split(",")])
    except ValueError:
        raise InputError(f"{text!r} is not V:x,y,z (a vertex index and three numbers)", where="--drag") from None
    if not sep or p.shape != (3,) or not np.isfinite(p).all():
        raise InputError(f"{text!r} is not V:x,y,z (a vertex index and three numbers)", where="--drag")
    if not 0 <= v < n_vertices:
        raise InputError(f"vertex {v} does not exist (the pattern has {n_vertices})", where="--drag")
    return v, p


def design(
    cp: CreasePattern,
    *,
    target: Surface | str | None = None,
    attract: ArrayLike | None = None,
    drags: Sequence[tuple[int, ArrayLike]] = (),
    steps: int = 20,
    percent: float = START_PERCENT,
    max_move: float = MAX_MOVE,
    tol: float = TOL,
    progress: Callable[[int, NDArray], None] | None = None,
    keep_signs: float | None = None,
    where: str | None = None,
) -> Design:
    """Design a folded form from ``cp`` and develop it.

    Args:
        cp: the crease pattern (quads are split by facet diagonals and kept planar).
        target: a :class:`Surface`, or its text (``sphere:R`` ...) placed at the centroid of
            the start state; ``attract`` the vertices it pulls (default all).
        drags: (vertex, point (3,)) pairs to pull toward, in the start state's frame.
        steps: constrained steps (none: only the repair).
        percent: how far the sheet is folded before the constraints are imposed.
        max_move: largest vertex move asked per step, a share of the mean edge length.
        tol: max-norm residual kept at every step.
        progress: ``progress(k, X)`` after every step.
        keep_signs: None, or a margin (radians, >= 0): every M crease keeps a fold angle
            <= -margin, every V one >= margin, at every step (active-set inequalities,
            :mod:`fabkit.freeform.bounds`).

    Raises:
        InvalidPattern: odd-degree vertices (no flat-foldability), a start the
            constraints cannot reach; InputError: bad arguments.
    """
    t0 = time.perf_counter()
    if steps < 0:
        raise InputError(f"steps must be >= 0, got {steps}", where="--steps")
    if not 0.0 < percent < 100.0:
        raise InputError(f"percent must be in (0, 100), got {percent:g}", where="--percent")
    mesh = build_mesh(cp, where)
    refuse_odd_vertices(mesh, where)
    system = System(mesh)
    x = exact_start(mesh, system, percent, tol, where)
    X = x.reshape(-1, 3)
    worst = float(np.abs(system.residual(x)).max(initial=0.0))
    surface = None
    if target is not None:
        surface = parse_surface(target, X.mean(axis=0), where="--target") if isinstance(target, str) else target
    vertex_map = np.arange(cp.num_vertices)  # input vertex -> vertex of the current mesh
    collapsed: list[tuple[int, int]] = []
    log = StepLog()
    remaining = steps if (surface is not None or drags) else 0
    while remaining > 0:
        drivers = []
        chosen = None if attract is None else np.unique(vertex_map[np.asarray(attract, dtype=np.int64)])
        if surface is not None:
            drivers.append(surface_driver(surface, chosen))
        if drags:
            vs = vertex_map[np.array([int(v) for v, _ in drags])]
            ps = np.array([np.asarray(p, dtype=float) for _, p in drags])
            drivers.append(drag_driver(vs, ps))
        energy = surface_energy(surface, chosen) if surface is not None else None
        bounds = None if keep_signs is None else sign_bounds(mesh, margin=keep_signs)
        X, part = run(system, X, sum_drivers(*drivers), steps=remaining, max_move=max_move, tol=tol,
                      energy=energy, progress=progress, bounds=bounds, min_area=DEGENERATE_AREA)
        _append(log, part)
        worst = max([worst, *part.residuals])
        remaining -= len(part.residuals)
        if part.degenerate < 0:
            break
        # a triangle squeezed flat: collapse its shortest edge if Maekawa survives, else stop
        try:
            tri_cp, X2, done = collapse_degenerate(mesh.triangulated, X, rel_area=DEGENERATE_AREA, where=where)
            new_mesh = build_mesh(tri_cp, where)
            refuse_odd_vertices(new_mesh, where)
            new_system = System(new_mesh)
            x2, _, err = project(new_system, X2.ravel(), tol)
        except (InvalidPattern, NotConverged) as err:
            log.stopped = f"{part.stopped}; not collapsed: {err}"
            break
        for a, b in done:
            vertex_map = np.where(vertex_map == b, a, vertex_map)
            vertex_map = vertex_map - (vertex_map > b)
        collapsed += done
        log.stopped = ""
        mesh, system, X = new_mesh, new_system, x2.reshape(-1, 3)
        worst = max(worst, err)
    X = polish(system, X).reshape(-1, 3)
    developed, state = develop(mesh, X, where=where)
    # the designed form is the rest state its motions start from (fabkit.rigid.fold and
    # `fabkit fold` read it): a strongly shaped design folds its creases at very unequal
    # rates, and the rigid simulator's start from the flat sheet (every crease along its
    # assignment alike) does not find that branch
    meta = dict(developed.metadata)
    meta[START_KEY] = np.degrees(np.where(developed.boundary_edges, 0.0, state.edges_foldAngle)).tolist()
    developed = developed.with_changes(metadata=meta)
    state = FoldedState(developed, state.vertices_coords, state.edges_foldAngle,
                        float(fold_percent(state.edges_foldAngle, developed.edges_foldAngle)))
    moves = np.linalg.norm(developed.vertices_coords[vertex_map] - cp.vertices_coords, axis=1)
    if surface is not None:
        idx = np.arange(len(X)) if attract is None else np.unique(vertex_map[np.asarray(attract, dtype=np.int64)])
        distances = surface.distances(X[idx])
    else:
        distances = np.zeros(0)
    return Design(
        developed, state, system.families(system.residual(X.ravel())), worst, moves, distances, log,
        time.perf_counter() - t0, vertex_map, tuple(collapsed),
    )


def _append(log: StepLog, part: StepLog) -> None:
    """Add the steps of ``part`` to ``log`` (in place)."""
    log.residuals += part.residuals
    log.moves += part.moves
    log.energies += part.energies
    log.held += part.held
    log.rejected += part.rejected
    log.newton_iterations += part.newton_iterations
    log.stopped = part.stopped
    log.degenerate = part.degenerate
