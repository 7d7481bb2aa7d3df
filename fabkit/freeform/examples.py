"""Freeform examples of the lecture: a generalized Ron Resch pattern (glued tucks), a
waterbomb tessellation shaped by attraction, and crumpled paper.

* :func:`resch_design` - :func:`fabkit.patterns.resch` folded (rigidly, ``percent``
  of its tucks-closed target), the three side midpoints of every tuck triangle
  glued to one point (two glue rows of :class:`~fabkit.freeform.constraints.Options`
  each), then the top surface (every vertex but the tuck centroids) attracted to a
  target. Developability only: the pattern is not flat-foldable (Maekawa fails at
  every vertex) and has no quads.
* :func:`waterbomb_design` - :func:`fabkit.patterns.waterbomb` folded and attracted
  with developability, flat-foldability and planar quads.
* :func:`crumpled` - a triangulated square sheet, its perimeter fixed (every boundary
  edge's length held), the interior driven by random displacements projected onto
  developability: ``G = 0`` at every step.

Every example returns an :class:`Example`: the final folded state, the step log,
the worst residual over the steps (max-norm, :func:`fabkit.freeform.solve.run`) and the
developed pattern.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from fabkit.errors import InputError, InvalidPattern
from fabkit.freeform.constraints import System, make_options
from fabkit.freeform.mesh import FreeformMesh, build_mesh
from fabkit.freeform.repair import develop
from fabkit.freeform.solve import StepLog, polish, project, run
from fabkit.freeform.targets import Surface, parse_surface, surface_driver, surface_energy
from fabkit.model import CreasePattern, FoldedState


MODES = 6
"""Plane waves in one random displacement field of :func:`crumpled`."""

MIN_AREA = 0.02
"""Smallest folded triangle area :func:`crumpled` accepts, a share of the squared mean
edge length (a flat right triangle of the grid: 0.5 / (1 + 1 + 2) ~ 0.29)."""


@dataclass(frozen=True)
class Example:
    """Outcome of an example design.

    Attributes:
        mesh: the freeform mesh of the input pattern.
        system: the constraints kept.
        X: (N_v, 3) the final folded vertices.
        log: the steps.
        worst_step_residual: largest residual max-norm over every accepted step and the start.
        residuals: largest residual of each family at the end.
        pattern, state: the developed crease pattern and the folded state on it.
        distances: (k,) distances of the attracted vertices to the target (empty without one).
    """

    mesh: FreeformMesh
    system: System
    X: NDArray[np.float64]
    log: StepLog
    worst_step_residual: float
    residuals: dict[str, float]
    pattern: CreasePattern
    state: FoldedState
    distances: NDArray[np.float64]

    @property
    def rms_distance(self) -> float:
        return float(np.sqrt(np.mean(self.distances**2))) if len(self.distances) else 0.0


def resch_tucks(cp: CreasePattern) -> NDArray[np.int64]:
    """(T, 3) the side midpoints of every whole tuck triangle of a Resch pattern: the
    valley ends of each vertex with three mountain and three valley creases (a tuck's
    centroid; lattice points have M - V = -4)."""
    ev, kind = cp.edges_vertices, cp.edges_assignment
    out = []
    for v in cp.interior_vertices:
        inc = np.flatnonzero((ev == v).any(axis=1))
        m, val = inc[kind[inc] == "M"], inc[kind[inc] == "V"]
        if len(inc) == 6 and len(m) == 3 and len(val) == 3:
            ends = ev[val].ravel()
            out.append(ends[ends != v])
    return np.asarray(out, dtype=np.int64).reshape(-1, 3)


def _finish(mesh: FreeformMesh, system: System, X: NDArray, log: StepLog, worst: float,
            surface: Surface | None, attract: NDArray | None, where: str | None) -> Example:
    X = polish(system, X).reshape(-1, 3)
    pattern, state = develop(mesh, X, where=where)
    worst = max([worst, *log.residuals])
    distances = surface.distances(X[attract]) if surface is not None else np.zeros(0)
    return Example(mesh, system, X, log, worst, system.families(system.residual(X.ravel())), pattern, state, distances)


def _start(cp: CreasePattern, percent: float) -> NDArray[np.float64]:
    from fabkit import rigid

    return np.array(rigid.fold(cp, percent=percent).final.vertices_coords)


def resch_design(
    cp: CreasePattern,
    *,
    target: str | None = "sphere:2",
    steps: int = 10,
    percent: float = 95.0,
    where: str | None = None,
) -> Example:
    """Generalized Ron Resch: tucks glued, the top surface attracted to ``target``.

    Args:
        cp: a :func:`fabkit.patterns.resch` pattern (or any with its tuck vertices).
        target: ``sphere:R`` ... as :func:`fabkit.freeform.targets.parse_surface`, the
            numbers in units of the sheet's size (bounding-box diagonal), placed at the
            centroid of the glued start; None: glue only.
        steps: constrained steps of attraction.
        percent: how far the pattern is folded rigidly before the tucks are glued.

    Raises:
        InvalidPattern: a pattern without a whole tuck; the gluing does not converge.
    """
    tucks = resch_tucks(cp)
    if not len(tucks):
        raise InvalidPattern("no tuck triangle (a vertex with 3 mountain and 3 valley creases) to glue", where=where)
    mesh = build_mesh(cp, where)
    glue = np.concatenate([tucks[:, [0, 1]], tucks[:, [0, 2]]])
    system = System(mesh, make_options(cp.num_vertices, glue=glue), flat_foldable=False, planar=False)
    x, _, err = project(system, _start(cp, percent).ravel())
    X = x.reshape(-1, 3)
    return _drive(mesh, system, X, err, target, top_surface(cp), steps, where)


def top_surface(cp: CreasePattern) -> NDArray[np.int64]:
    """Vertices of the top surface of a Resch pattern: all but its tuck centroids."""
    ev, kind = cp.edges_vertices, cp.edges_assignment
    keep = np.ones(cp.num_vertices, dtype=bool)
    for v in cp.interior_vertices:
        inc = np.flatnonzero((ev == v).any(axis=1))
        if len(inc) == 6 and (kind[inc] == "M").sum() == 3 and (kind[inc] == "V").sum() == 3:
            keep[v] = False
    return np.flatnonzero(keep)


def _drive(mesh, system, X, err, target, attract, steps, where) -> Example:
    surface = None
    log = StepLog()
    if target is not None:
        surface = _scaled_surface(target, mesh.size, X[attract].mean(axis=0))
        X, log = run(system, X, surface_driver(surface, attract), steps=steps,
                     energy=surface_energy(surface, attract))
    return _finish(mesh, system, X, log, err, surface, attract, where)


def _scaled_surface(target: str, size: float, centre: NDArray) -> Surface:
    """``target`` with its numbers in units of ``size`` (the hypar's k in 1 / size)."""
    kind, _, rest = target.partition(":")
    try:
        numbers = [float(t) for t in rest.split(",")]
    except ValueError:
        raise InputError(f"{target!r}: parameters must be numbers", where="target") from None
    scale = 1.0 / size if kind.strip().lower() == "hypar" else size
    return parse_surface(f"{kind}:" + ",".join(f"{n * scale!r}" for n in numbers), centre, where="target")


def waterbomb_design(
    cp: CreasePattern,
    *,
    target: str | None = "sphere:1",
    steps: int = 10,
    percent: float = 30.0,
    where: str | None = None,
) -> Example:
    """A waterbomb tessellation folded rigidly to ``percent`` and attracted to ``target``
    (numbers in units of the sheet's size, as :func:`resch_design`), keeping
    developability, flat-foldability and planar quads at every step."""
    mesh = build_mesh(cp, where)
    system = System(mesh)
    x, _, err = project(system, _start(cp, percent).ravel())
    return _drive(mesh, system, x.reshape(-1, 3), err, target, np.arange(cp.num_vertices), steps, where)


def grid_sheet(n: int, size: float = 100.0) -> CreasePattern:
    """A square ``size`` across of n x n cells, each split by a diagonal (alternating),
    every interior edge an unassigned crease: the sheet :func:`crumpled` crumples."""
    if not 2 <= n <= 200:
        raise InputError(f"n must be in [2, 200], got {n}", where="n")
    i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
    xy = np.column_stack([i.ravel(), j.ravel()]) * (size / n)
    vid = lambda a, b: a * (n + 1) + b  # noqa: E731
    edges, kinds = [], []
    for a in range(n + 1):
        for b in range(n + 1):
            if a < n:
                edges.append((vid(a, b), vid(a + 1, b)))
                kinds.append("B" if b in (0, n) else "U")
            if b < n:
                edges.append((vid(a, b), vid(a, b + 1)))
                kinds.append("B" if a in (0, n) else "U")
            if a < n and b < n:
                edges.append((vid(a, b), vid(a + 1, b + 1)) if (a + b) % 2 == 0 else (vid(a + 1, b), vid(a, b + 1)))
                kinds.append("U")
    return CreasePattern(xy, edges, kinds)


def crumpled(
    cp: CreasePattern,
    *,
    steps: int = 20,
    amplitude: float = 0.3,
    seed: int = 0,
    where: str | None = None,
) -> Example:
    """Crumple ``cp`` (all triangles) with its perimeter fixed: developability at every
    interior vertex and every boundary edge at its length, driven by random smooth
    displacements of the interior vertices (:data:`MODES` plane waves of random
    direction, wavelength and phase, a new draw each step, seeded; the largest
    vertex displacement ``amplitude`` times the mean edge length), projected. A draw no halved
    step can follow (a crease would snap through), or whose step leaves a triangle
    below :data:`MIN_AREA` (developability leaves interior lengths free), is replaced by
    a new one.

    The start is the sheet bent slightly on a cylinder (radius twice its size) and
    projected: the flat sheet itself is a singular point of developability.
    """
    mesh = build_mesh(cp, where)
    tri = mesh.triangulated
    boundary = np.flatnonzero(tri.boundary_edges)
    system = System(
        mesh,
        make_options(cp.num_vertices, length_edges=boundary, lengths=tri.edges_length[boundary]),
        flat_foldable=False,
        planar=False,
    )
    xy = tri.vertices_coords - tri.vertices_coords.mean(axis=0)
    R = 2.0 * mesh.size
    X0 = np.column_stack([R * np.sin(xy[:, 0] / R), xy[:, 1], R * (np.cos(xy[:, 0] / R) - 1.0)])
    x, _, err = project(system, X0.ravel())
    interior = tri.interior_vertices
    rng = np.random.default_rng(seed)
    scale = amplitude * mesh.edge_scale

    flat = tri.vertices_coords[interior]
    span = mesh.size

    def noise(X: NDArray) -> NDArray:
        # a smooth random field: MODES plane waves, wavelengths from 1/2 the sheet's size
        # down to 3 mean edge lengths, random directions and phases, 3D amplitudes
        k = rng.uniform(2.0, max(2.0, span / (3.0 * mesh.edge_scale)), MODES) * 2 * np.pi / span
        theta = rng.uniform(0, 2 * np.pi, MODES)
        phase = rng.uniform(0, 2 * np.pi, MODES)
        waves = np.sin(flat @ (np.column_stack([np.cos(theta), np.sin(theta)]) * k[:, None]).T + phase)
        field = waves @ rng.standard_normal((MODES, 3))
        d = np.zeros_like(X)
        d[interior] = field * (scale / max(float(np.abs(field).max()), 1e-300))
        return d

    # a draw that no step can follow (it would snap a crease through in one step), or
    # whose step squeezes a triangle, is skipped for a fresh one, up to ``steps`` times
    X, log = x.reshape(-1, 3), StepLog()
    skipped = 0
    while len(log.residuals) < steps and skipped <= steps:
        Y, one = run(system, X, noise, steps=1, max_move=amplitude, min_area=MIN_AREA)
        if one.stopped:  # no step held, or a triangle squeezed: back, and a new draw
            skipped += 1
            continue
        X = Y
        log.residuals += one.residuals
        log.moves += one.moves
        log.rejected += one.rejected
        log.newton_iterations += one.newton_iterations
    if len(log.residuals) < steps:
        log.stopped = f"stopped after {len(log.residuals)} of {steps} steps: {skipped} draws could not be followed"
    return _finish(mesh, system, X, log, err, None, None, where)
