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
from fabkit.freeform.solve import MAX_MOVE, TOL, StepLog, drag_driver, polish, run, sum_drivers
from fabkit.freeform.targets import Surface, parse_surface, surface_driver, surface_energy
from fabkit.model import CreasePattern, FoldedState, fold_percent
from fabkit.rigid.linkage import START_KEY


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
    """

    pattern: CreasePattern
    state: FoldedState
    residuals: dict[str, float]
    worst_step_residual: float
    moves: NDArray[np.float64]
    distances: NDArray[np.float64]
    log: StepLog = field(default_factory=StepLog)
    seconds: float = 0.0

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
    drivers = []
    surface = None
    if target is not None:
        surface = parse_surface(target, X.mean(axis=0), where="--target") if isinstance(target, str) else target
        drivers.append(surface_driver(surface, attract))
    if drags:
        vs = np.array([int(v) for v, _ in drags])
        ps = np.array([np.asarray(p, dtype=float) for _, p in drags])
        drivers.append(drag_driver(vs, ps))
    log = StepLog()
    if drivers and steps:
        energy = surface_energy(surface, attract) if surface is not None else None
        bounds = None if keep_signs is None else sign_bounds(mesh, margin=keep_signs)
        X, log = run(system, X, sum_drivers(*drivers), steps=steps, max_move=max_move, tol=tol,
                     energy=energy, progress=progress, bounds=bounds)
        worst = max([worst, *log.residuals])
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
    moves = np.linalg.norm(developed.vertices_coords - cp.vertices_coords, axis=1)
    if surface is not None:
        idx = np.arange(len(X)) if attract is None else np.asarray(attract, dtype=np.int64)
        distances = surface.distances(X[idx])
    else:
        distances = np.zeros(0)
    return Design(
        developed, state, system.families(system.residual(X.ravel())), worst, moves, distances, log,
        time.perf_counter() - t0,
    )
